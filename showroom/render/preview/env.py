"""The preview's OpenGL environment: pyrender imported after ``PYOPENGL_PLATFORM=egl`` is set
(off-screen rendering without a display), whether a context can be made here, and an EGL context
torn down without ending the process's other renderers.

pyrender 0.1.45 is unmaintained: it uses ``np.infty`` (removed in NumPy 2; hit by ``Mesh.bounds``)
and picks its OpenGL platform from ``PYOPENGL_PLATFORM`` when OpenGL is first imported, so
:func:`configure_environment` sets ``np.infty = np.inf`` and ``PYOPENGL_PLATFORM=egl`` (unless
set) before pyrender and OpenGL are imported.  Nothing here imports them at module import.
"""

from __future__ import annotations

import functools
import logging
import os
import sys

import numpy as np

from ...errors import ShowroomError

log = logging.getLogger("showroom.render")


class PreviewUnavailable(ShowroomError):
    """pyrender, PyOpenGL or an OpenGL context (EGL, a display) is not available."""


# --- environment --------------------------------------------------------------------------------


def have_display() -> bool:
    """Whether an X11 or Wayland display is named in the environment."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def configure_environment(interactive: bool = False) -> str | None:
    """Prepare the process for pyrender; call before anything imports ``OpenGL``.

    Sets ``np.infty = np.inf`` (NumPy 2 removed the alias that pyrender 0.1.45 uses in
    ``Mesh.bounds``) and, for off-screen rendering, ``PYOPENGL_PLATFORM=egl`` unless the user set
    a platform: EGL renders without a display (Mesa's llvmpipe on a machine without a GPU).  An
    interactive window leaves the platform to pyglet (GLX).  Returns the platform in effect.
    """
    if not hasattr(np, "infty"):
        setattr(np, "infty", np.inf)  # pyrender 0.1.45 (mesh.py, scene.py) still spells it so
    if not interactive and "PYOPENGL_PLATFORM" not in os.environ:
        if "OpenGL" in sys.modules:
            log.warning("OpenGL was imported before the preview set PYOPENGL_PLATFORM=egl; "
                        "off-screen rendering may need a display")
        else:
            os.environ["PYOPENGL_PLATFORM"] = "egl"
    return os.environ.get("PYOPENGL_PLATFORM")


def import_pyrender(interactive: bool = False):
    """pyrender, imported after :func:`configure_environment`; :class:`PreviewUnavailable`
    (one line) when it or its OpenGL libraries are missing."""
    configure_environment(interactive)
    try:
        import pyrender
    except ImportError as exc:
        raise PreviewUnavailable(
            f"the preview needs pyrender and PyOpenGL ({exc}); pip install 'pyrender>=0.1.45'"
        ) from None
    except Exception as exc:  # noqa: BLE001 - PyOpenGL raises various errors for missing libGL/EGL
        raise PreviewUnavailable(f"pyrender could not load OpenGL: {type(exc).__name__}: "
                                 f"{first_line(exc)}") from None
    return pyrender


def first_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else repr(exc)


@functools.lru_cache(maxsize=1)
def preview_available() -> tuple[bool, str]:
    """``(True, "")`` when an off-screen OpenGL context can be made here (a 4×4 test render),
    else ``(False, reason)``; for tests and the CLI to skip or explain."""
    try:
        pr = import_pyrender()
        r = pr.OffscreenRenderer(4, 4)
        r.delete()
    except PreviewUnavailable as exc:
        return False, str(exc)
    except Exception as exc:  # noqa: BLE001 - EGL/GL failures come as many types
        return False, f"no off-screen OpenGL context ({type(exc).__name__}: {first_line(exc)})"
    return True, ""


def destroy_egl_context(platform) -> None:
    """Destroy one pyrender EGL platform's context.  pyrender's own ``delete_context`` also calls
    ``eglTerminate`` on the display, which all renderers of a process share (EGL's default
    device), and so kills every other live renderer; the display stays initialised instead."""
    from OpenGL.EGL import EGL_NO_CONTEXT, EGL_NO_SURFACE, eglDestroyContext, eglMakeCurrent

    if platform._egl_display is not None and platform._egl_context is not None:
        eglMakeCurrent(platform._egl_display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT)
        eglDestroyContext(platform._egl_display, platform._egl_context)
    platform._egl_context = None

