"""One preview frame of a scene (:func:`render_preview`), written as a PNG that says what it is
(:func:`write_preview_png`), or pyrender's interactive viewer on it (:func:`open_viewer`).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ...errors import InputError, ShowroomError
from ...io.images import write_planes
from .colour import preview_metadata
from .env import PreviewUnavailable, first_line, have_display, import_pyrender
from .scene import Preview
from .shader import showroom_classes

__all__ = ["render_preview", "write_preview_png", "open_viewer"]

log = logging.getLogger("showroom.render")


def render_preview(scene, width: int | None = None, height: int | None = None,
                   **kwargs) -> tuple[np.ndarray, dict]:
    """One frame of ``scene``: ``(uint8 sRGB image, Preview.info())`` (see :class:`Preview`)."""
    with Preview(scene, width, height, **kwargs) as p:
        image = p.render()
        return image, p.info()


def write_preview_png(path, image: np.ndarray, info: dict) -> Path:
    """Write a preview frame as an 8-bit PNG atomically, with :func:`preview_metadata`."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InputError("a preview is written as PNG; give -o NAME.png", path)
    img = np.ascontiguousarray(image, dtype=np.uint8)
    if img.ndim != 3 or img.shape[-1] != 3:
        raise ValueError("image must be (H, W, 3) uint8!")
    write_planes(path, img, ("R", "G", "B"), "uint8", preview_metadata(info))
    return path


def open_viewer(scene, width: int | None = None, height: int | None = None, **kwargs):
    """pyrender's interactive viewer on ``scene`` (needs a display; the exact colour mode's
    shader is used by swapping pyrender.viewer's Renderer for the patched one).  Blocks until
    the window is closed."""
    if not have_display():
        raise PreviewUnavailable("no display for an interactive window (DISPLAY is not set); "
                                 "render a PNG instead")
    pr = import_pyrender(interactive=True)
    preview = Preview(scene, width, height, **kwargs)
    if preview.colour == "gamma":
        log.warning("the viewer shows pyrender's 2.2-gamma output (the gamma mode re-encodes "
                    "only saved frames)")
    import pyrender.viewer as viewer_module

    stock = viewer_module.Renderer
    if preview.colour == "exact":
        viewer_module.Renderer = showroom_classes()[0]
    try:
        pr.Viewer(preview._pscene, viewport_size=(preview.width, preview.height),
                  use_raymond_lighting=False, use_direct_lighting=False,
                  shadows=preview.shadows, window_title=f"showroom preview: {scene.name}")
    except ShowroomError:
        raise
    except Exception as exc:  # noqa: BLE001 - pyglet/GLX failures come as many types
        raise PreviewUnavailable(f"cannot open a window ({type(exc).__name__}: "
                                 f"{first_line(exc)})") from None
    finally:
        viewer_module.Renderer = stock
    return preview
