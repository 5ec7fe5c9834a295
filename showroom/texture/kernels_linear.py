"""A fused numba kernel for the ``linear`` mapping on 8- and 16-bit sRGB images.

The float reference (:func:`showroom.texture.mapping.map_linear`) decodes every pixel to float64,
computes ``U = α·S`` with ``α = Y/mean(Y)`` (Y the linear luminance) and encodes ``U`` back: a
handful of full-size float arrays.  Here the mapping takes two passes over the stored integers:

1. ``Σ Y`` and ``Σ Y²`` over the region (the luminance-moments kernel of
   :mod:`showroom.texture.kernels_interreflection`): the mean luminance and the constant test;
2. the synthesis, in logs: ``log U_c = log Y − log mean(Y) + log S_c``, so each pixel costs three
   decode-table lookups (Y = Σ w_n·decode(code_n), weights ``Y_LINEAR_SRGB``), one log, and for
   each channel a lookup in the table over ``log U`` of
   :func:`~showroom.texture.kernels_interreflection._encode_tables` plus one comparison with the
   rounding threshold in its cell: the code of ``rint(top·encode(U))`` clipped to [0, top], up to
   float rounding at a threshold.  A pixel is clipped where any ``U_c > 1``, as the reference
   counts it.

Codes are decoded through IEC 61966-2-1 tables (:func:`showroom.colour.encoding.srgb_decode`); the
arithmetic is float64.  16-bit images take the synthesis of
:mod:`showroom.texture._deep_kernels` instead (the logarithm and the encoding computed per pixel,
not looked up in the 1.3 MB threshold table that misses the cache).  A ``mean`` target takes one more pass (the code histograms, from which the
region's encoded and linear means are exact).  8-bit images from
:data:`~showroom.texture.kernels_interreflection.COLOUR_TABLE_MIN_PIXELS` are faster still through
the table of their colours (:func:`showroom.texture.kernels_colours.recolour_linear_colours`).
"""

from __future__ import annotations

import numpy as np

from ..colour.targets import ColourTarget
from ..shading import Y_LINEAR_SRGB, require_luminance
from .kernels import _mask_args, _rows, parallel_jit
from .kernels_interreflection import (
    _compile as _interreflection_kernels,
)
from .kernels_interreflection import (
    _decode_tables,
    _encode_tables,
    _resolve_target,
    code_histograms,
    histogram_statistics,
)
from .mapping import MappingResult, require_pixels, require_texture

__all__ = ["recolour_linear"]

_KERNELS: dict[str, object] = {}


def _compile():
    """The synthesis kernel (compiled on first use, cached on disk by numba)."""
    if _KERNELS:
        return _KERNELS
    import numba as nb

    jit = parallel_jit()

    @jit
    def linear_synth(rows, mask, use_mask, ylut, b, lut, scale, thr, out, cast):
        # u_c = log U_c − lo = log Y + b_c, b_c = log S_c − log mean(Y) − lo; the code is
        # lut[⌊u·scale⌋] or one more where u reaches the next threshold (thr shifted by −lo).
        # b[3] = −lo is u at U = 1, above which a pixel is clipped.
        h = rows.shape[0]
        w = rows.shape[1] // 3
        ncodes = ylut.shape[0] // 3
        b0, b1, b2 = b[0], b[1], b[2]
        one = b[3]
        fs = scale
        last = np.float64(lut.shape[0] - 1)
        tiny = 1e-300  # Y = 0 (a black pixel): log Y finite, every code 0
        clipped = 0
        for i in nb.prange(h):
            row = rows[i]
            orow = out[i]
            rc = 0
            for j in range(w):
                if use_mask and not mask[i, j]:
                    orow[3 * j] = row[3 * j]
                    orow[3 * j + 1] = row[3 * j + 1]
                    orow[3 * j + 2] = row[3 * j + 2]
                    continue
                y = (ylut[np.intp(row[3 * j])] + ylut[np.intp(row[3 * j + 1]) + ncodes]
                     + ylut[np.intp(row[3 * j + 2]) + 2 * ncodes])
                ly = np.log(max(y, tiny))
                u0 = ly + b0
                u1 = ly + b1
                u2 = ly + b2
                rc += 1 if max(u0, max(u1, u2)) > one else 0
                k0 = np.int32(lut[np.intp(min(max(u0 * fs, 0.0), last))])
                k1 = np.int32(lut[np.intp(min(max(u1 * fs, 0.0), last))])
                k2 = np.int32(lut[np.intp(min(max(u2 * fs, 0.0), last))])
                k0 += np.int32(u0 >= thr[k0 + 1])
                k1 += np.int32(u1 >= thr[k1 + 1])
                k2 += np.int32(u2 >= thr[k2 + 1])
                orow[3 * j] = cast(k0)
                orow[3 * j + 1] = cast(k1)
                orow[3 * j + 2] = cast(k2)
            clipped += rc
        return clipped

    _KERNELS.update(linear_synth=linear_synth)
    return _KERNELS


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
    rows = _rows(src)  # validates the array: (H, W, 3) uint8 or uint16
    m, use = _mask_args(src.shape, mask)
    n = int(np.count_nonzero(m)) if use else src.shape[0] * src.shape[1]
    require_pixels(n)
    top = int(np.iinfo(src.dtype).max)
    lin, _ = _decode_tables(top)
    ylut = (Y_LINEAR_SRGB[:, None] * lin[None, :]).ravel()  # ylut[c·ncodes + code] = w_c·decode
    s, s2 = _interreflection_kernels()["moments"](rows, m, use, ylut)
    mean_y = s / n
    require_texture(float(np.sqrt(max(s2 / n - mean_y * mean_y, 0.0))))
    require_luminance(mean_y)
    if target.is_mean:
        _, _, mean_enc, mean_lin = histogram_statistics(code_histograms(src, mask))
    else:
        mean_enc = mean_lin = None  # not read
    t_enc, t_lin, in_gamut, notes = _resolve_target(target, mean_enc, mean_lin)
    # log S_c of a channel at 0 (a target clipped into the gamut) made finite: U_c ≈ 0, code 0.
    ls = np.log(np.maximum(np.asarray(t_lin, np.float64), 1e-300))
    if src.dtype == np.uint16:
        from . import _deep_kernels as D

        out = np.empty_like(rows)
        clipped = D.linear_synthesise(rows, m, use, lin, Y_LINEAR_SRGB, ls - np.log(mean_y), top,
                                      out)
        return MappingResult(out.reshape(src.shape), "linear", int(clipped), n, t_enc,
                             in_gamut, notes)
    lut, thr, lo, scale = _encode_tables(top)
    b = np.append(ls - np.log(mean_y) - lo, -lo)
    # thr's ±∞ ends as large finite numbers (fastmath assumes no infinities).
    thr_u = np.clip(thr - lo, -1e300, 1e300)
    cast = np.uint8 if src.dtype == np.uint8 else np.uint16
    out = np.empty_like(rows)
    clipped = _compile()["linear_synth"](rows, m, use, ylut, b, lut, scale, thr_u, out, cast)
    return MappingResult(out.reshape(src.shape), "linear", int(clipped), n, t_enc, in_gamut,
                         notes)
