"""The ``linear`` mapping on 8- and 16-bit sRGB images by the fused kernels
(docs/architecture.md §Mapping).

The float reference (:func:`showroom.texture.mapping.map_linear`) decodes every pixel to float64,
computes ``U = α·S`` with ``α = Y/mean(Y)`` (Y the linear luminance) and encodes ``U`` back: a
handful of full-size float arrays.  Here the mapping takes two passes over the stored integers:

1. ``Σ Y`` and ``Σ Y²`` over the region (:func:`showroom.kernels.luma.luminance_moments`): the
   mean luminance and the constant test;
2. the synthesis in logs, ``log U_c = log Y − log mean(Y) + log S_c``
   (:func:`showroom.kernels.linear.synthesise_linear`): the code of ``rint(top·encode(U))``
   clipped to [0, top], up to float rounding at a threshold.  A pixel is clipped where any
   ``U_c > 1``, as the reference counts it.

A ``mean`` target takes one more pass (the code histograms, from which the region's encoded and
linear means are exact).  8-bit images from
:data:`~showroom.texture.fused_interreflection.COLOUR_TABLE_MIN_PIXELS` are faster still through
the table of their colours (:func:`recolour_linear_colours`): ``U`` computed once per distinct
colour with the float reference's float64 arithmetic, so its codes are the reference's (equal up
to float rounding at a threshold).
"""

from __future__ import annotations

import numpy as np

from ..colour.encoding import srgb_encode
from ..colour.targets import ColourTarget
from ..kernels.code_tables import decode_tables
from ..kernels.colour_table import counted_colours, key_codes, lookup_codes
from ..kernels.interreflection import code_histograms
from ..kernels.linear import synthesise_linear
from ..kernels.luma import luminance_moments
from ..shading import Y_LINEAR_SRGB, require_luminance
from .fused_interreflection import histogram_statistics
from .mapping import MappingResult, require_pixels, require_texture, target_from_means

__all__ = ["recolour_linear", "recolour_linear_colours"]


def recolour_linear(src: np.ndarray, target: ColourTarget,
                    mask: np.ndarray | None = None) -> MappingResult:
    """The ``linear`` mapping of an integer sRGB image ``(H, W, 3)`` (``mask`` or all): the body
    term with β = 0 in linear light, ``U = α·S``, ``α = Y/mean(Y)`` (the chapter's eq. 6.10 with
    β = 0; :func:`showroom.texture.mapping.map_linear`).

    Same result as :func:`showroom.texture.mapping.recolour` with ``method="linear"`` followed by
    ``rint(top·v)``: equal codes up to float rounding at a threshold, the same clipped count and
    target colour.  Returns a :class:`MappingResult` whose ``rgb`` has ``src``'s dtype; outside
    the mask the pixels are kept.
    """
    if src.dtype not in (np.uint8, np.uint16) or src.ndim != 3 or src.shape[-1] != 3:
        raise ValueError("src must be (H, W, 3) uint8 or uint16!")
    if mask is not None and mask.shape != src.shape[:2]:
        raise ValueError("mask must be (H, W) like the image!")
    n = int(np.count_nonzero(mask)) if mask is not None else src.shape[0] * src.shape[1]
    require_pixels(n)
    s, s2 = luminance_moments(src, mask)
    mean_y = s / n
    require_texture(float(np.sqrt(max(s2 / n - mean_y * mean_y, 0.0))))
    require_luminance(mean_y)
    if target.is_mean:
        _, _, mean_enc, mean_lin = histogram_statistics(code_histograms(src, mask))
    else:
        mean_enc = mean_lin = None  # not read
    t_enc, t_lin, in_gamut, notes = target_from_means(target, mean_enc, mean_lin)
    # log S_c of a channel at 0 (a target clipped into the gamut) made finite: U_c ≈ 0, code 0.
    ls = np.log(np.maximum(np.asarray(t_lin, np.float64), 1e-300))
    out, clipped = synthesise_linear(src, ls - np.log(mean_y), mask)
    return MappingResult(out, "linear", clipped, n, t_enc, in_gamut, notes)


def recolour_linear_colours(src: np.ndarray, target: ColourTarget,
                            mask: np.ndarray | None = None) -> MappingResult:
    """The ``linear`` mapping of an 8-bit sRGB image ``(H, W, 3)`` (``mask`` or all): the body
    term with β = 0 in linear light, ``U = α·S``, ``α = Y/mean(Y)`` (the chapter's eq. 6.10 with
    β = 0; :func:`showroom.texture.mapping.map_linear`), computed once per distinct colour.

    Same result as :func:`showroom.texture.mapping.recolour` with ``method="linear"`` followed by
    ``rint(255·v)``: equal codes up to float rounding at a threshold, the same clipped count and
    target colour.
    """
    if src.dtype != np.uint8:
        raise ValueError("recolour_linear_colours takes an 8-bit image!")
    with counted_colours(src, mask) as (keys, cnt, table):
        n = int(cnt.sum())
        require_pixels(n)
        codes = key_codes(keys)
        weights = cnt.astype(np.float64)
        lin, _ = decode_tables(255)
        colours = lin[codes].T  # (K, 3) linear RGB of each colour
        y = colours @ Y_LINEAR_SRGB
        mean_y = weights @ y / n
        require_texture(np.sqrt(weights @ (y - mean_y) ** 2 / n))  # mapping's test, exactly
        require_luminance(mean_y)
        mean_enc = weights @ (codes.T / 255.0) / n
        mean_lin = weights @ colours / n
        t_enc, t_lin, in_gamut, notes = target_from_means(target, mean_enc, mean_lin)
        u = (y / mean_y)[:, None] * np.asarray(t_lin, dtype=np.float64)[None, :]
        clipped = int(weights[(u > 1.0).any(axis=1)].sum())
        new = np.rint(np.clip(srgb_encode(u), 0.0, 1.0) * 255.0).astype(np.uint32)
        table[keys] = new[:, 0] | (new[:, 1] << 8) | (new[:, 2] << 16)
        return MappingResult(lookup_codes(src, mask, table), "linear", clipped, n, t_enc,
                             in_gamut, notes)
