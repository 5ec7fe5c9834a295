"""IEC 61966-2-1 tables over the integer codes of 8- and 16-bit sRGB images (docs/architecture.md
§Kernels): what the kernels look up instead of decoding or encoding a pixel.

:func:`decode_tables` gives each code's linear value (IEC 61966-2-1 eq. 1) and its log, floored at
:data:`showroom.shading.LOG_FLOOR`; :func:`encode_tables` turns ``log U`` into the code
``rint(top·encode(U))`` (eq. 2) by a table fine enough that each cell holds at most one rounding
threshold, and one comparison with that threshold.  :func:`lookup_channels` gives an image's
codes their values from a table per channel in one pass.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ..colour.encoding import srgb_decode
from ..shading import LOG_FLOOR, Y_LINEAR_SRGB
from .jit import exact_serial, inline


@lru_cache(maxsize=2)
def decode_tables(top: int) -> tuple[np.ndarray, np.ndarray]:
    """Linear value and ``log max(linear, LOG_FLOOR)`` of every code ``0…top`` (read-only)."""
    lin = srgb_decode(np.arange(top + 1) / top)
    lv = np.log(np.maximum(lin, LOG_FLOOR))
    for a in (lin, lv):
        a.flags.writeable = False
    return lin, lv


@lru_cache(maxsize=2)
def encode_tables(top: int):
    """``(lut, thr, lo, scale)`` turning ``log U`` into ``rint(top·encode(U))`` clipped to [0, top].

    ``thr[j]`` (j = 1…top) is the ``log U`` where the code reaches ``j``,
    ``log decode((j − ½)/top)``; ``thr[0] = −∞``, ``thr[top + 1] = +∞``.  ``lut`` covers
    ``[lo, 0]`` in cells narrower than the closest two thresholds, so a cell holds at most one:
    its code is ``lut[cell]`` or one more.
    """
    thr = np.empty(top + 2)
    thr[0], thr[-1] = -np.inf, np.inf
    thr[1:-1] = np.log(srgb_decode((np.arange(1, top + 1) - 0.5) / top))
    gap = min(float(np.diff(thr[1:-1]).min()), -float(thr[top]))
    lo = float(thr[1]) - 1.0
    cells = int(np.ceil(-lo / (0.9 * gap))) + 1
    scale = (cells - 1) / -lo
    edges = lo + np.arange(cells) / scale
    lut = np.searchsorted(thr[1:-1], edges, side="right").astype(np.uint16)
    for a in (lut, thr):
        a.flags.writeable = False
    return lut, thr, lo, scale


class ShiftedCodes(NamedTuple):
    """:func:`encode_tables` relative to its ``lo``, as a kernel reads it: the code of ``u = log U
    − lo`` is ``lut[⌊u·scale⌋]`` or one more where ``u`` reaches ``thr[k + 1]`` (``thr`` shifted
    by ``−lo`` too, in the kernel's float type); see :func:`table_code`."""
    lut: np.ndarray
    thr: np.ndarray
    scale: float


@inline
def table_code(u, cell, codes):
    # The code of u = log U − lo (ShiftedCodes) in its cell ⌊u·scale⌋ (clamped to the table,
    # converted by the caller: int32 for float32 u, where a conversion to intp or to the stored
    # width keeps LLVM from vectorising; intp for float64, 5 % faster than int32 there): the
    # cell's code, or one more where u reaches the next threshold.
    k = np.int32(codes.lut[cell])
    return k + np.int32(u >= codes.thr[k + 1])


@lru_cache(maxsize=2)
def luminance_table(top: int) -> np.ndarray:
    """``(3·(top + 1),)``: entry ``n·(top + 1) + c`` is ``w_n·decode(c)``, ``w`` the luminance
    weights of linear sRGB (:data:`showroom.shading.Y_LINEAR_SRGB`): Y of a pixel is the sum of
    its three channels' entries."""
    lin, _ = decode_tables(top)
    table = (Y_LINEAR_SRGB[:, None] * lin[None, :]).ravel()
    table.flags.writeable = False
    return table


@exact_serial
def _lookup_channels(codes, tables, out):
    # out[i, c] = tables[c, codes[i, c]]
    for i in range(codes.shape[0]):
        for c in range(codes.shape[1]):
            out[i, c] = tables[c, codes[i, c]]
    return 0


def lookup_channels(codes: np.ndarray, tables: np.ndarray) -> np.ndarray:
    """``(..., C)`` of the dtype of ``tables``: each code of ``codes`` (``(..., C)`` uint8 or
    uint16) replaced by its value in its channel's table (``tables`` ``(C, 2^bits)``), in one
    serial pass into a new array: the numbers of ``tables[c].take(codes[..., c])`` without
    numpy's index array of the image's size (a 2048² RGB texture: 100 MB of 64-bit indices)."""
    a = np.ascontiguousarray(codes)
    if a.dtype not in (np.uint8, np.uint16) or tables.ndim != 2 \
            or tables.shape[0] != a.shape[-1] or tables.shape[1] < np.iinfo(a.dtype).max + 1:
        raise ValueError(f"codes {a.dtype}{a.shape} and tables {tables.shape} do not fit")
    out = np.empty(a.shape, tables.dtype)
    _lookup_channels(a.reshape(-1, a.shape[-1]), np.ascontiguousarray(tables),
                     out.reshape(-1, a.shape[-1]))
    return out
