"""The Mitsuba 3 back-end (``"mitsuba"``, :class:`~showroom.render.protocol.Renderer`): owns one
render of a scene — options applied, variant chosen, scene translated and loaded (or updated in a
:class:`~showroom.render.mitsuba.session.MitsubaSession`), rendered to CIE XYZ with its timings —
and registers itself with :mod:`showroom.render.backends`.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from ...colour.cie import observer_name
from ...errors import InputError
from ..backends import register_backend
from ..protocol import RenderOptions, RenderResult, apply_options
from .render import render_xyz
from .scene import load_mitsuba_scene, multijitter_count, register_scene_plugins, translate_scene
from .session import jit_timer
from .variants import choose_variant, select_variant

__all__ = ["render_mitsuba"]

log = logging.getLogger("showroom.render")


def render_mitsuba(scene, options: RenderOptions = RenderOptions(), /, *, mesh_cache=None,
                   alpha_clamp: str = "wavelength", observer: str | int = 2,
                   more_seeds=(), session=None, halves: bool = False,
                   crop=None) -> RenderResult:
    """Render ``scene`` spectrally with Mitsuba 3 → :class:`RenderResult` (CIE XYZ); called
    through :func:`showroom.render.backends.render_scene` (``backend="mitsuba"``).

    The variant: ``options.variant``, else the scene's ``[render] variant``, else the automatic choice
    of :func:`~showroom.render.mitsuba.variants.select_variant` (CUDA, LLVM, else scalar with a
    warning; the reason is kept in ``fallback``).  ``mesh_cache``, ``alpha_clamp`` and
    ``observer``: :func:`~showroom.render.mitsuba.scene.translate_scene`.  ``more_seeds``:
    further renders of the same loaded scene with these seeds (a Monte-Carlo noise estimate
    without translating and loading the scene again), in ``extra["more_xyz"]``.  ``halves``: the
    picture's samples taken in two halves with their own seeds (:func:`~showroom.render.mitsuba.
    render.render_xyz`), kept in ``extra["halves"]`` (two XYZ images) and ``extra["half_spp"]``
    (their sample counts): the render's own noise at the cost of its samples alone.  ``crop``
    ``(x, y, w, h)``: only that film window (its pixels as in the whole frame).  ``session``: a
    :class:`~showroom.render.mitsuba.session.MitsubaSession` that keeps the loaded scene between
    calls and changes only what differs (a colourway's texture, a light's spectrum), so a grid of
    renders loads and compiles once; ``timings["load"]`` is then the update, and
    ``extra["load"]`` says which it was.  ``timings["compile"]`` is the part of ``render`` Dr.Jit
    spent compiling kernels (zero when its cache had them).
    """
    t0 = time.perf_counter()
    scene = apply_options(scene, options)
    settings = scene.render
    chosen, fallback = _variant(options.variant if options.variant is not None
                                else settings.variant)
    notes = []
    spp_used = multijitter_count(settings.spp)
    if spp_used != settings.spp:
        notes.append(f"{settings.spp} spp rounded up to {spp_used}, the multijitter sampler's "
                     "strata")
    t1 = time.perf_counter()
    tr = translate_scene(scene, spp=spp_used, mesh_cache=mesh_cache, observer=observer,
                         alpha_clamp=alpha_clamp)
    _crop_film(tr.scene_dict["camera"]["film"], crop, settings.width, settings.height)
    t2 = time.perf_counter()
    if session is None:
        loaded, sensor, how, upsample_s = load_mitsuba_scene(tr.scene_dict, chosen), None, \
            "loaded", None
    else:
        prep = session.prepare(tr.scene_dict, chosen)
        loaded, sensor, how, upsample_s = prep.scene, prep.sensor, prep.how, prep.upsample_s
    t3 = time.perf_counter()
    parts: list | None = [] if halves else None
    with _quiet_mitsuba(), jit_timer() as jit:  # passes are re-stratified: Mitsuba warns
        xyz, *more = [np.ascontiguousarray(render_xyz(loaded, spp_used, seed=int(s),
                                                      progress=options.progress and k == 0,
                                                      sensor=sensor,
                                                      halves=parts if k == 0 else None),
                                           dtype=np.float32)
                      for k, s in enumerate((settings.seed, *more_seeds))]
    t4 = time.perf_counter()
    if parts:
        spp_used = sum(n for _, n in parts)  # what the two halves took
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
        illuminant=None if options.illuminant is None else str(options.illuminant),
        colourway=scene.colourway, scene=scene.name, fallback=fallback, notes=tuple(notes),
        observer=observer_name(observer),
        extra={"meshes": len(tr.meshes), "textures": tr.textures, "load": how,
               **({"upsample_s": upsample_s} if upsample_s is not None else {}),
               **({"more_xyz": more, "more_seeds": [int(s) for s in more_seeds]}
                  if more else {}),
               **({"halves": [a for a, _ in parts], "half_spp": [n for _, n in parts]}
                  if parts else {})},
    )


def _crop_film(film: dict, crop, width: int, height: int) -> None:
    """Set the film's crop window ``(x, y, width, height)`` (None: the whole frame), refused
    outside the frame: Mitsuba samples only the window's pixels, the XYZ is ``(h, w, 3)``."""
    if crop is None:
        return
    x, y, w, h = (int(v) for v in crop)
    if x < 0 or y < 0 or w < 1 or h < 1 or x + w > width or y + h > height:
        raise InputError(f"crop window {x},{y} {w}x{h} lies outside the {width}x{height} film")
    film.update(crop_offset_x=x, crop_offset_y=y, crop_width=w, crop_height=h)


def _variant(requested: str | None) -> tuple[str, str]:
    """The variant selected for ``requested`` (the project's plugins registered for it) and, where
    the automatic choice fell back to ``scalar_spectral``, why."""
    chosen = select_variant(requested)
    register_scene_plugins()
    fallback = ""
    if chosen == "scalar_spectral" and requested is None:
        fallback = choose_variant(None)[1] or "no faster spectral variant works here"
    return chosen, fallback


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
