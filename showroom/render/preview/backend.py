"""The pyrender back-end (``"pyrender"``, :class:`~showroom.render.protocol.Renderer`): one preview
frame of a scene as a :class:`~showroom.render.protocol.RenderResult` marked not colorimetric, and
its registration with :mod:`showroom.render.backends`.
"""

from __future__ import annotations

import time

import numpy as np

from ...colour.spaces import linear_srgb_to_XYZ
from ...errors import InputError
from ..backends import register_backend
from ..protocol import RenderOptions, RenderResult, apply_options
from .colour import PREVIEW_NOTE, illuminant_rgb, reference_light, srgb8_to_linear
from .env import import_pyrender
from .scene import DEFAULT_COLOUR_MODE, Preview

__all__ = ["render_pyrender", "headroom_exposure", "frame_xyz"]


def headroom_exposure(scene) -> float:
    """The exposure a preview of ``scene`` is rendered at: 1 / the largest channel of its
    reference light's white (at most 1), so that the 8-bit frame does not clip a warm light's
    whites (A's white reaches linear red ≈ 1.8 unadapted); :func:`frame_xyz` scales it back."""
    if not scene.lights:
        return 1.0
    ref = reference_light(scene)
    return 1.0 / max(1.0, float(np.max(illuminant_rgb(ref.spectrum))))


def frame_xyz(preview: Preview, rfilter: str = "gaussian") -> np.ndarray:
    """A new frame of ``preview`` as CIE XYZ ``(H, W, 3)`` float32 on the render's scale: in the
    exact mode its linear floating-point frame, unclipped (nothing outside the gamut is lost
    before a caller's own display encoding), in the 8-bit modes the sRGB frame decoded
    (IEC 61966-2-1); divided by the preview's exposure, and filtered by ``rfilter``
    (:func:`render_pyrender`)."""
    if rfilter not in ("gaussian", "box"):
        raise InputError(f"reconstruction filter {rfilter!r}; choose gaussian or box")
    frame = preview.render()
    linear = (preview.linear() if preview.colour == "exact" else srgb8_to_linear(frame)) \
        / preview.exposure
    if rfilter == "gaussian":
        # Mitsuba's default reconstruction filter (a Gaussian of σ = 0.5 px), as the physical
        # render's pixels have it: silhouettes and texture edges then compare like for like.
        from scipy.ndimage import gaussian_filter

        linear = np.stack([gaussian_filter(linear[..., c], 0.5, mode="nearest", truncate=4.0)
                           for c in range(3)], -1)
    return linear_srgb_to_XYZ(linear).astype(np.float32)


def render_pyrender(scene, common: RenderOptions = RenderOptions(), /, *,
                    colour: str = DEFAULT_COLOUR_MODE, rfilter: str = "gaussian", **options):
    """The ``"pyrender"`` back-end of :mod:`showroom.render.backends`: one preview frame as a
    :class:`~showroom.render.protocol.RenderResult` with ``colorimetric=False``; its XYZ is the
    8-bit sRGB frame decoded (IEC 61966-2-1) on the render's scale (the frame rendered with an
    exposure of 1 / the largest channel of the reference light's white, unless ``exposure`` is
    given, so that a warm light's whites do not clip, and scaled back: :func:`headroom_exposure`),
    filtered by ``rfilter``: ``"gaussian"`` (default) Mitsuba's default pixel filter, ``"box"``
    the 4× multisampled frame as it is (:func:`frame_xyz`).  ``spp``, ``variant`` and
    ``seed`` mean nothing to a rasteriser and are ignored; ``colour`` and the other keywords of
    :class:`Preview` pass through."""
    t0 = time.perf_counter()
    # spp, variant and seed mean nothing to a rasteriser: only the scene-changing options apply.
    scene = apply_options(scene, RenderOptions(illuminant=common.illuminant, size=common.size,
                                               colourway=common.colourway))
    import_pyrender()
    if rfilter not in ("gaussian", "box"):
        raise InputError(f"reconstruction filter {rfilter!r}; choose gaussian or box")
    t1 = time.perf_counter()
    if "exposure" not in options:
        options["exposure"] = headroom_exposure(scene)
    with Preview(scene, colour=colour, **options) as p:
        t2 = time.perf_counter()
        xyz = frame_xyz(p, rfilter)
        t3 = time.perf_counter()
        info = p.info()
    timings = {"setup": t1 - t0, "build": t2 - t1, "render": t3 - t2, "convert": 0.0,
               "total": t3 - t0}
    return RenderResult(
        xyz=xyz, backend="pyrender", variant=colour, spp=1, width=p.width, height=p.height,
        seed=0, timings=timings,
        illuminant=None if common.illuminant is None else str(common.illuminant),
        colourway=scene.colourway, scene=scene.name, notes=(PREVIEW_NOTE, *info["notes"]),
        colorimetric=False, extra={"preview": info},
    )


register_backend("pyrender", render_pyrender)
