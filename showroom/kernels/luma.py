"""Brightness of integer sRGB pixels (docs/architecture.md §Kernels): the moments of equation
(6.2)'s luma ``Y = 0.299 R + 0.587 G + 0.114 B`` and of linear luminance, and the affine maps of
equations (6.3) and (6.4) on the stored codes.

numpy's broadcasting of a (3,) vector over interleaved RGB makes several passes and float
temporaries (~70 Mpix/s here); these kernels make one pass per statistic over each row as a flat
array of interleaved integers, in parallel over rows.  tests/test_kernels_luma.py checks them against
the float reference in :mod:`showroom.texture.mapping` (≤ 1 code value, almost all exact).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .code_tables import luminance_table
from .jit import inline, jit
from .layout import as_rows, keep_outside, mask_args

f32 = np.float32


@jit
def luma_sums(rows, mask, use_mask):
    # Σ Y, Σ Y², n over the region; Y from equation (6.2) in code units.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    s = 0.0
    s2 = 0.0
    n = 0
    for i in nb.prange(h):
        row = rows[i]
        rs = 0.0
        rs2 = 0.0
        rn = 0
        for j in range(w):
            inside = (not use_mask) or mask[i, j]
            y = f32(0.299) * f32(row[3 * j]) + f32(0.587) * f32(row[3 * j + 1]) + f32(
                0.114
            ) * f32(row[3 * j + 2])
            y = y if inside else f32(0.0)
            rs += y
            rs2 += y * y
            rn += 1 if inside else 0
        s += rs
        s2 += rs2
        n += rn
    return s, s2, n


@inline
def affine_row(row, orow, mrow, use_mask, offset, gain, top, cast):
    # One row of (6.3)/(6.4) in code units; returns its clipped region pixels.  Codes go
    # float → int32 → cast, and the pixels outside the mask are restored in a second loop: a
    # per-pixel select on the mask, or a direct float → uint8 conversion, keeps LLVM from
    # vectorising and made this ~4× slower.  Called with use_mask a constant, so each case
    # compiles to its own loop.
    w = row.shape[0] // 3
    o0, o1, o2 = f32(offset[0]), f32(offset[1]), f32(offset[2])
    g0, g1, g2 = f32(gain[0]), f32(gain[1]), f32(gain[2])
    ft = f32(top)
    zero = f32(0.0)
    half = f32(0.5)
    rc = 0
    for j in range(w):
        y = f32(0.299) * f32(row[3 * j]) + f32(0.587) * f32(row[3 * j + 1]) + f32(
            0.114
        ) * f32(row[3 * j + 2])
        v0 = o0 + g0 * y
        v1 = o1 + g1 * y
        v2 = o2 + g2 * y
        bad = (min(v0, min(v1, v2)) < zero) | (max(v0, max(v1, v2)) > ft)
        k0 = np.int32(min(max(v0 + half, zero), ft))
        k1 = np.int32(min(max(v1 + half, zero), ft))
        k2 = np.int32(min(max(v2 + half, zero), ft))
        if use_mask:
            rc += bad & mrow[j]
        else:
            rc += bad
        orow[3 * j] = cast(k0)
        orow[3 * j + 1] = cast(k1)
        orow[3 * j + 2] = cast(k2)
    if use_mask:
        keep_outside(row, orow, mrow)
    return rc


@jit
def affine(rows, mask, use_mask, offset, gain, top, out, cast):
    # Equations (6.3) and (6.4) in code units: out_n = clip(round(offset_n + gain_n·Y)).
    clipped = 0
    for i in nb.prange(rows.shape[0]):
        if use_mask:
            clipped += affine_row(rows[i], out[i], mask[i], True, offset, gain, top, cast)
        else:
            clipped += affine_row(rows[i], out[i], mask[0], False, offset, gain, top, cast)
    return clipped


@jit
def luminance_sums(rows, mask, use_mask, ylut):
    # Σ Y, Σ Y² of linear luminance; ylut[n·ncodes + c] = w_n·decode(c).
    h = rows.shape[0]
    w = rows.shape[1] // 3
    ncodes = ylut.shape[0] // 3
    s = 0.0
    s2 = 0.0
    for i in nb.prange(h):
        row = rows[i]
        rs = 0.0
        rs2 = 0.0
        for j in range(w):
            if use_mask and not mask[i, j]:
                continue
            y = (ylut[np.intp(row[3 * j])] + ylut[np.intp(row[3 * j + 1]) + ncodes]
                 + ylut[np.intp(row[3 * j + 2]) + 2 * ncodes])
            rs += y
            rs2 += y * y
        s += rs
        s2 += rs2
    return s, s2


def luma_moments(src: np.ndarray, mask: np.ndarray | None = None) -> tuple[float, float, int]:
    """``(mean, std, n)`` of equation (6.2)'s Y over the region, in the integers' code units."""
    r = as_rows(src)
    m, use = mask_args(src.shape, mask)
    s, s2, n = luma_sums(r, m, use)
    if n == 0:
        return 0.0, 0.0, 0
    mean = s / n
    var = max(s2 / n - mean * mean, 0.0)
    return float(mean), float(np.sqrt(var)), int(n)


def affine_luma(src: np.ndarray, offset, gain, mask: np.ndarray | None = None):
    """``U_n = offset_n + gain_n·Y`` in code units for an integer image ``(H, W, 3)``.

    Rounds half up (the float reference rounds half to even: they differ only on exact ties).
    Returns ``(out, clipped_pixels)``; ``out`` has ``src``'s dtype; outside the mask ``out = src``.
    """
    r = as_rows(src)
    m, use = mask_args(src.shape, mask)
    out = np.empty_like(r)
    top = float(np.iinfo(src.dtype).max)
    cast = np.uint8 if src.dtype == np.uint8 else np.uint16
    clipped = affine(r, m, use, np.asarray(offset, np.float64), np.asarray(gain, np.float64), top,
                     out, cast)
    return out.reshape(src.shape), int(clipped)


def luminance_moments(src: np.ndarray, mask: np.ndarray | None = None) -> tuple[float, float]:
    """``(Σ Y, Σ Y²)`` of the linear luminance of an integer sRGB image over the region (IEC
    61966-2-1 decoding through :func:`.code_tables.luminance_table`)."""
    r = as_rows(src)
    m, use = mask_args(src.shape, mask)
    s, s2 = luminance_sums(r, m, use, luminance_table(int(np.iinfo(src.dtype).max)))
    return float(s), float(s2)
