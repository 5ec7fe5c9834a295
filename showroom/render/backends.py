"""The render back-ends' registry and dispatcher: :func:`render_scene` runs a scene through a
back-end by name, :func:`validate_backend` refuses an unknown name with the list of choices.

Every back-end implements :class:`~showroom.render.protocol.Renderer` (a scene and the common
options in, a :class:`~showroom.render.protocol.RenderResult` out).  :data:`BACKEND_MODULES` names
the module that registers each built-in back-end (:func:`register_backend`) when it is imported —
``"mitsuba"`` (spectral, physical: :mod:`showroom.render.mitsuba.backend`) and ``"pyrender"`` (the
real-time preview: :mod:`showroom.render.preview.backend`) — so that
``render_scene(scene, backend="pyrender")`` works without the caller importing it, and nothing
heavy is imported before it is asked for.

Example::

    from showroom.io.scene_toml import load_scene
    from showroom.render.backends import render_scene

    result = render_scene(load_scene("scenes/cups.toml"), illuminant="A", spp=16, size=(96, 96))
    result.xyz            # (96, 96, 3) float32 CIE XYZ, white under unit irradiance Y = 1
    result.timings        # {"setup": …, "build": …, "load": …, "render": …, "convert": …}
"""

from __future__ import annotations

import importlib

from ..errors import InputError
from .protocol import Renderer, RenderOptions, RenderResult

__all__ = [
    "RENDER_BACKENDS",
    "BACKEND_MODULES",
    "DEFAULT_BACKEND",
    "register_backend",
    "backend_names",
    "validate_backend",
    "render_scene",
]

DEFAULT_BACKEND = "mitsuba"

RENDER_BACKENDS: dict[str, Renderer] = {}
# Back-ends registered by importing a module (which calls register_backend).
BACKEND_MODULES: dict[str, str] = {"mitsuba": "showroom.render.mitsuba.backend",
                                   "pyrender": "showroom.render.preview.backend"}


def register_backend(name: str, fn: Renderer) -> None:
    """Add (or replace) back-end ``name``: ``fn(scene, options, **backend_options) ->
    RenderResult`` (:class:`~showroom.render.protocol.Renderer`)."""
    if not isinstance(name, str) or not name:
        raise ValueError("a back-end needs a non-empty name!")
    if not callable(fn):
        raise ValueError(f"back-end {name!r} must be callable!")
    RENDER_BACKENDS[name] = fn


def backend_names() -> list[str]:
    """The back-ends a module registers on import, in their declared order, then any other
    registered one (the order does not depend on which was imported first)."""
    return list(dict.fromkeys([*BACKEND_MODULES, *RENDER_BACKENDS]))


def validate_backend(name: str) -> Renderer:
    """The back-end function for ``name``, importing its module if needed; an
    :class:`InputError` lists the choices."""
    if name in RENDER_BACKENDS:
        return RENDER_BACKENDS[name]
    if name in BACKEND_MODULES:
        module = BACKEND_MODULES[name]
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise InputError(f"render back-end {name!r} is not available ({exc})") from None
        if name in RENDER_BACKENDS:
            return RENDER_BACKENDS[name]
        raise InputError(f"render back-end {name!r}: {module} did not register it")
    raise InputError(f"unknown render back-end {name!r}; choose one of: "
                     f"{', '.join(backend_names())}")


def render_scene(scene, *, backend: str = DEFAULT_BACKEND, illuminant=None, spp=None, size=None,
                 variant=None, seed=None, progress: bool = True, colourway=None,
                 **options) -> RenderResult:
    """Render ``scene`` with ``backend`` (default Mitsuba): the common options
    (:class:`~showroom.render.protocol.RenderOptions`) by keyword, back-end specific ones
    (e.g. Mitsuba's ``session``, the preview's ``colour``) passed through."""
    fn = validate_backend(backend)
    common = RenderOptions(illuminant=illuminant, spp=spp, size=size, variant=variant, seed=seed,
                           progress=progress, colourway=colourway)
    return fn(scene, common, **options)
