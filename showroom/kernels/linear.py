"""The ``linear`` mapping's synthesis on integer sRGB images (docs/architecture.md §Kernels).

``U_c = (Y/mean Y)·S_c`` in logs: ``log U_c = log Y + log S_c − log mean(Y)``, so each pixel
costs three decode-table look-ups (``Y = Σ w_n·decode(code_n)``), one log, and for each channel a
look-up in the table over ``log U`` of :func:`.code_tables.encode_tables` plus one comparison
with the rounding threshold in its cell: the code of ``rint(top·encode(U))`` clipped to
[0, top], up to float rounding at a threshold, in float64.  16-bit images take the per-pixel
synthesis of :mod:`.deep` instead (the log and the encoding computed, not looked up in a 1.3 MB
threshold table that misses the cache).  The method around it is
:mod:`showroom.texture.fused_linear`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..shading import Y_LINEAR_SRGB
from . import deep
from .code_tables import (
    ShiftedCodes,
    decode_tables,
    encode_tables,
    luminance_table,
    table_code,
)
from .jit import jit
from .layout import as_rows, keep_pixel, mask_args


@jit
def linear_synth(rows, mask, use_mask, ylut, b, codes, out):
    # 8-bit codes: u_c = log U_c − lo = log Y + b_c, b_c = log S_c − log mean(Y) − lo, by the
    # ShiftedCodes of float64 log U.  b[3] = −lo is u at U = 1, above which a pixel is clipped.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    ncodes = ylut.shape[0] // 3
    b0, b1, b2 = b[0], b[1], b[2]
    one = b[3]
    fs = codes.scale
    last = np.float64(codes.lut.shape[0] - 1)
    tiny = 1e-300  # Y = 0 (a black pixel): log Y finite, every code 0
    clipped = 0
    for i in nb.prange(h):
        row = rows[i]
        orow = out[i]
        rc = 0
        for j in range(w):
            if use_mask and not mask[i, j]:
                keep_pixel(row, orow, j)
                continue
            y = (ylut[np.intp(row[3 * j])] + ylut[np.intp(row[3 * j + 1]) + ncodes]
                 + ylut[np.intp(row[3 * j + 2]) + 2 * ncodes])
            ly = np.log(max(y, tiny))
            u0 = ly + b0
            u1 = ly + b1
            u2 = ly + b2
            rc += 1 if max(u0, max(u1, u2)) > one else 0
            orow[3 * j] = np.uint8(table_code(u0, np.intp(min(max(u0 * fs, 0.0), last)), codes))
            orow[3 * j + 1] = np.uint8(table_code(u1, np.intp(min(max(u1 * fs, 0.0), last)), codes))
            orow[3 * j + 2] = np.uint8(table_code(u2, np.intp(min(max(u2 * fs, 0.0), last)), codes))
        clipped += rc
    return clipped


def synthesise_linear(src: np.ndarray, log_gain, mask: np.ndarray | None = None):
    """``(out, clipped)``: the codes of ``U_c = Y·exp(log_gain_c)`` (``log_gain = log S −
    log mean(Y)``, ``(3,)``) in ``src``'s dtype, ``Y`` each pixel's linear luminance; ``clipped``
    counts the region's pixels with ``U > 1`` in a channel; outside the mask ``out = src``."""
    r = as_rows(src)
    m, use = mask_args(src.shape, mask)
    top = int(np.iinfo(src.dtype).max)
    out = np.empty_like(r)
    log_gain = np.asarray(log_gain, np.float64)
    if src.dtype == np.uint16:
        lin, _ = decode_tables(top)
        clipped = deep.linear_synthesise(r, m, use, lin, Y_LINEAR_SRGB, log_gain, top, out)
        return out.reshape(src.shape), int(clipped)
    lut, thr, lo, scale = encode_tables(top)
    b = np.append(log_gain - lo, -lo)
    # thr's ±∞ ends as large finite numbers (fastmath assumes no infinities).
    thr_u = np.clip(thr - lo, -1e300, 1e300)
    clipped = linear_synth(r, m, use, luminance_table(top), b, ShiftedCodes(lut, thr_u, scale),
                           out)
    return out.reshape(src.shape), int(clipped)
