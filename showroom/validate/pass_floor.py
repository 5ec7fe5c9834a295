"""The Monte-Carlo noise floor of a progressive render, estimated from its own passes.

A progressive render (``render/mitsuba/progressive.py``) keeps its independent passes as two
interleaved halves ``A`` (odd passes) and ``B`` (even passes), each the mean of ``N/2`` passes;
the picture shown is their mean ``(A + B) / 2``.  With independent, unbiased passes of variance
``σ²`` a pixel, ``A − B`` has variance ``4σ²/N`` and the picture's own error ``(A + B)/2 − truth``
has ``σ²/N``: the same distribution as ``(A − B) / 2``.  The estimate of the picture's noise in
a region is therefore

    floor = ΔE00(mean_A over the region, mean_B over the region) / 2

(CIEDE2000, ISO/CIE 11664-6, in CIELAB of the scene's white; ΔE00 is close to linear in so small
a difference, which the halving needs).  It is one draw of that error, not its bound: a
product-wide figure is the largest over its regions.  The same estimator per pixel (the mean of
the pixels' ΔE00 between the halves, halved) is the grain a viewer sees, reported beside it.
"""

from __future__ import annotations

import numpy as np

from .crossval_product import region_delta_e

__all__ = ["split_half_floor"]


def split_half_floor(half_a, half_b, regions: dict, white_Y: float, white_xy) -> dict:
    """The noise floor of the mean of ``half_a`` and ``half_b`` (XYZ ``(H, W, 3)``, the two
    halves' means) over each of ``regions`` (``{name: bool (H, W) mask}``; an empty mask is left
    out): ``{"regions": {name: {"floor_dE00", "pixel_floor_dE00", "pixels"}}, "floor_dE00"``
    (the largest region's floor, None without a region) ``, "pixel_floor_dE00"`` (likewise)``}``
    (module docstring)."""
    out: dict = {}
    for name, mask in regions.items():
        mask = np.asarray(mask, dtype=bool)
        if not mask.any():
            continue
        stats, _ = region_delta_e(half_a, half_b, mask, white_Y, white_xy, 0.5)
        out[name] = {"floor_dE00": round(float(stats["dE00_of_means"]), 4),
                     "pixel_floor_dE00": round(float(stats["dE00_mean"]), 4),
                     "pixels": int(stats["pixels"])}
    worst = max((r["floor_dE00"] for r in out.values()), default=None)
    grain = max((r["pixel_floor_dE00"] for r in out.values()), default=None)
    return {"regions": out, "floor_dE00": worst, "pixel_floor_dE00": grain}
