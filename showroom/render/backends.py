"""Render back-ends: one registry, one dispatcher, one result type.

A back-end is a function ``fn(scene, **options) -> RenderResult`` taking a
:class:`~showroom.scene.model.Scene` and the options ``illuminant`` (a CIE name or SPD file
replacing every light's spectrum), ``spp``, ``size = (width, height)``, ``variant`` (the
back-end's own, e.g. a Mitsuba variant), ``seed``, ``progress`` and ``colourway``; each ``None``
means the scene's own setting.  ``"mitsuba"`` (spectral, physical) lives here; other modules
register theirs with :func:`register_backend` when imported, and :data:`BACKEND_MODULES` names
the module to import for a back-end not registered yet (``"pyrender"``: the preview in
:mod:`showroom.render.preview`), so that ``render_scene(scene, backend="pyrender")`` works
without the caller importing it, and nothing heavy is imported before it is asked for.

Example::

    from showroom.scene import load_scene
    from showroom.render.backends import render_scene

    result = render_scene(load_scene("scenes/cups.toml"), illuminant="A", spp=16, size=(96, 96))
    result.xyz            # (96, 96, 3) float32 CIE XYZ, white under unit irradiance Y = 1
    result.timings        # {"setup": …, "build": …, "load": …, "render": …, "convert": …}
"""

from __future__ import annotations

import importlib
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from ..errors import InputError

__all__ = [
    "RenderResult",
    "RENDER_BACKENDS",
    "BACKEND_MODULES",
    "DEFAULT_BACKEND",
    "register_backend",
    "backend_names",
    "validate_backend",
    "render_scene",
    "render_mitsuba",
    "apply_options",
    "overhead_keys",
]

log = logging.getLogger("showroom.render")

DEFAULT_BACKEND = "mitsuba"
# Time spent around the renderer itself: the project's own overhead (goal ≤ 10 % of a render: docs/architecture.md §Rendering).
_OVERHEAD = ("build", "load", "convert")
# Added by callers: writing the outputs, reading the scene file.
_CALLER_OVERHEAD = ("write", "scene")


@dataclass(frozen=True, eq=False)
class RenderResult:
    """A rendered image and how it was made.

    ``xyz`` ``(H, W, 3)`` float32 CIE XYZ on the reflectance-factor scale (a white diffuser under
    an irradiance of luminance weight 1 has Y = 1; :mod:`showroom.render.mitsuba_render`);
    ``colorimetric`` False where a back-end cannot promise that (a preview's display-gamma
    pixels turned back into XYZ).  ``timings`` in seconds: ``setup`` (importing the renderer,
    choosing its variant), ``build`` (scene → the renderer's description: meshes, texture maps
    decoded), ``load`` (the renderer's loading: textures uploaded, acceleration structure),
    ``render`` (the renderer's own work, JIT compilation included), ``convert`` (the image back
    into an array, checks), ``total``; a caller that writes files adds ``write``, one that read
    the scene file ``scene`` (:meth:`with_timing`).
    ``fallback`` says why a slower variant was taken (empty when none); ``notes`` what a user
    should know (upsampled bitmaps, clamped α maps).
    """

    xyz: np.ndarray
    backend: str
    variant: str | None
    spp: int
    width: int
    height: int
    seed: int
    timings: Mapping[str, float]
    illuminant: str | None = None
    colourway: str | None = None
    scene: str = ""
    fallback: str = ""
    notes: tuple[str, ...] = ()
    colorimetric: bool = True
    observer: str = "CIE 1931 2 Degree Standard Observer"
    extra: Mapping[str, object] = field(default_factory=dict)

    @property
    def overhead_s(self) -> float:
        """Seconds of the project's own work around the renderer (build, load, convert and,
        where a caller recorded them, write and scene: reading the scene file)."""
        return float(sum(self.timings.get(k, 0.0) for k in overhead_keys(self.timings)))

    @property
    def overhead_share(self) -> float:
        """:attr:`overhead_s` over the wall time (setup excluded: paid once per process)."""
        wall = sum(self.timings.get(k, 0.0) for k in overhead_keys(self.timings)) \
            + self.timings.get("render", 0.0)
        return self.overhead_s / wall if wall > 0 else math.nan

    def with_timing(self, key: str, seconds: float) -> "RenderResult":
        """A copy with one more timing (e.g. ``write`` by the caller); ``total`` grows by it."""
        t = dict(self.timings)
        t[key] = t.get(key, 0.0) + float(seconds)
        t["total"] = t.get("total", 0.0) + float(seconds)
        return _replace(self, timings=t)

    def to_dict(self) -> dict:
        """Everything but the pixels, for JSON reports."""
        return {
            "backend": self.backend,
            "variant": self.variant,
            "scene": self.scene,
            "colourway": self.colourway,
            "illuminant": self.illuminant,
            "width": self.width,
            "height": self.height,
            "spp": self.spp,
            "seed": self.seed,
            "observer": self.observer,
            "colorimetric": self.colorimetric,
            "fallback": self.fallback or None,
            "notes": list(self.notes),
            "timings_s": {k: round(float(v), 4) for k, v in self.timings.items()},
            "overhead_share": round(self.overhead_share, 4),
            **({"extra": dict(self.extra)} if self.extra else {}),
        }


def _replace(result: RenderResult, **changes) -> RenderResult:
    from dataclasses import replace

    return replace(result, **changes)


def overhead_keys(timings: Mapping[str, float]) -> list[str]:
    return [k for k in (*_OVERHEAD, *_CALLER_OVERHEAD) if k in timings]


# --- the registry --------------------------------------------------------------------------------

RENDER_BACKENDS: dict[str, Callable[..., RenderResult]] = {}
# Back-ends registered by importing a module (which calls register_backend).
BACKEND_MODULES: dict[str, str] = {"pyrender": "showroom.render.preview"}


def register_backend(name: str, fn: Callable[..., RenderResult]) -> None:
    """Add (or replace) back-end ``name``: ``fn(scene, **options) -> RenderResult``."""
    if not isinstance(name, str) or not name:
        raise ValueError("a back-end needs a non-empty name!")
    if not callable(fn):
        raise ValueError(f"back-end {name!r} must be callable!")
    RENDER_BACKENDS[name] = fn


def backend_names() -> list[str]:
    """Registered back-ends and those a module will register on import."""
    return list(dict.fromkeys([*RENDER_BACKENDS, *BACKEND_MODULES]))


def validate_backend(name: str) -> Callable[..., RenderResult]:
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
    """Render ``scene`` with ``backend`` (default Mitsuba); options as the module docstring
    says, back-end specific ones passed through."""
    fn = validate_backend(backend)
    return fn(scene, illuminant=illuminant, spp=spp, size=size, variant=variant, seed=seed,
              progress=progress, colourway=colourway, **options)


def apply_options(scene, *, illuminant=None, spp=None, size=None, seed=None, colourway=None):
    """The scene with the common options applied (a colourway first, then the illuminant, so that
    ``--illuminant`` wins over a colourway's lights)."""
    if colourway is not None:
        scene = scene.with_colourway(colourway)
    if illuminant is not None:
        scene = scene.with_illuminant(illuminant)
    settings = {}
    if spp is not None:
        settings["spp"] = _whole(spp, "spp", 1)
    if size is not None:
        try:
            w, h = size
        except (TypeError, ValueError):
            raise InputError(f"size must be (width, height), not {size!r}") from None
        settings["width"], settings["height"] = _whole(w, "width", 1), _whole(h, "height", 1)
    if seed is not None:
        settings["seed"] = _whole(seed, "seed", 0)
    return scene.with_render(**settings) if settings else scene


def _whole(value, what: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise InputError(f"{what} must be a whole number >= {lo}, not {value!r}")
    return int(value)


# --- Mitsuba --------------------------------------------------------------------------------------


def render_mitsuba(scene, *, illuminant=None, spp=None, size=None, variant=None, seed=None,
                   progress: bool = True, colourway=None, mesh_cache=None,
                   alpha_clamp: str = "wavelength", observer: str | int = 2,
                   more_seeds=(), session=None) -> RenderResult:
    """Render ``scene`` spectrally with Mitsuba 3 → :class:`RenderResult` (CIE XYZ).

    The variant: ``variant``, else the scene's ``[render] variant``, else the automatic choice
    of :func:`~showroom.render.mitsuba_setup.select_variant` (CUDA, LLVM, else scalar with a
    warning; the reason is kept in ``fallback``).  ``mesh_cache``, ``alpha_clamp`` and
    ``observer``: :func:`~showroom.render.mitsuba_scene.translate_scene`.  ``more_seeds``:
    further renders of the same loaded scene with these seeds (a Monte-Carlo noise estimate
    without translating and loading the scene again), in ``extra["more_xyz"]``.  ``session``: a
    :class:`~showroom.render.mitsuba_session.MitsubaSession` that keeps the loaded scene between
    calls and changes only what differs (a colourway's texture, a light's spectrum), so a grid of
    renders loads and compiles once; ``timings["load"]`` is then the update, and
    ``extra["load"]`` says which it was.  ``timings["compile"]`` is the part of ``render`` Dr.Jit
    spent compiling kernels (zero when its cache had them).
    """
    from ..colour.cie import observer_name

    t0 = time.perf_counter()
    scene = apply_options(scene, illuminant=illuminant, spp=spp, size=size, seed=seed,
                          colourway=colourway)
    settings = scene.render
    requested = variant if variant is not None else settings.variant

    from .mitsuba_render import render_xyz
    from .mitsuba_scene import (
        load_mitsuba_scene, multijitter_count, register_scene_plugins, translate_scene,
    )
    from .mitsuba_setup import choose_variant, select_variant

    chosen = select_variant(requested)
    register_scene_plugins()
    fallback = ""
    if chosen == "scalar_spectral" and requested is None:
        fallback = choose_variant(None)[1] or "no faster spectral variant works here"
    notes = []
    spp_used = multijitter_count(settings.spp)
    if spp_used != settings.spp:
        notes.append(f"{settings.spp} spp rounded up to {spp_used}, the multijitter sampler's "
                     "strata")
    t1 = time.perf_counter()
    tr = translate_scene(scene, spp=spp_used, mesh_cache=mesh_cache, observer=observer,
                         alpha_clamp=alpha_clamp)
    t2 = time.perf_counter()
    if session is None:
        loaded, sensor, how, upsample_s = load_mitsuba_scene(tr.scene_dict, chosen), None, \
            "loaded", None
    else:
        prep = session.prepare(tr.scene_dict, chosen)
        loaded, sensor, how, upsample_s = prep.scene, prep.sensor, prep.how, prep.upsample_s
    t3 = time.perf_counter()
    from .mitsuba_session import jit_timer

    with _quiet_mitsuba(), jit_timer() as jit:  # passes are re-stratified: Mitsuba warns
        xyz = render_xyz(loaded, spp_used, seed=settings.seed, progress=progress, sensor=sensor)
        more = [np.ascontiguousarray(render_xyz(loaded, spp_used, seed=int(s), progress=False,
                                                sensor=sensor), dtype=np.float32)
                for s in more_seeds]
    t4 = time.perf_counter()
    xyz = np.ascontiguousarray(xyz, dtype=np.float32)
    bad = int(np.count_nonzero(~np.isfinite(xyz).all(axis=-1)))
    if bad:
        raise InputError(f"scene {scene.name!r}: the render has {bad} NaN or infinite pixel(s)")
    t5 = time.perf_counter()
    notes.extend(tr.notes)
    for note in notes:
        log.info("%s", note)
    timings = {"setup": t1 - t0, "build": t2 - t1, "load": t3 - t2, "render": t4 - t3,
               "compile": jit.compile_s, "convert": t5 - t4, "total": t5 - t0}
    return RenderResult(
        xyz=xyz, backend="mitsuba", variant=chosen, spp=spp_used, width=settings.width,
        height=settings.height, seed=settings.seed, timings=timings,
        illuminant=None if illuminant is None else str(illuminant),
        colourway=scene.colourway, scene=scene.name, fallback=fallback, notes=tuple(notes),
        observer=observer_name(observer),
        extra={"meshes": len(tr.meshes), "textures": tr.textures, "load": how,
               **({"upsample_s": upsample_s} if upsample_s is not None else {}),
               **({"more_xyz": more, "more_seeds": [int(s) for s in more_seeds]}
                  if more else {})},
    )


class _quiet_mitsuba:
    """Mitsuba's log at errors only, for the duration (its level restored after)."""

    def __enter__(self):
        import mitsuba as mi

        self._mi, self._level = mi, mi.log_level()
        mi.set_log_level(mi.LogLevel.Error)

    def __exit__(self, *exc):
        self._mi.set_log_level(self._level)
        return False


register_backend("mitsuba", render_mitsuba)
