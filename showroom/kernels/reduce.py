"""Images reduced by whole blocks (docs/architecture.md §Kernels): :func:`box_downsample` (any
array, its values averaged as they are) and :func:`block_means` (8-bit sRGB codes, in linear light).

A texture at a fraction of its side, each texel the mean of the ``f × f`` block it stands for in
linear light (IEC 61966-2-1 decoding through :func:`~.code_tables.decode_tables`), as a graphics
card makes a mip level of an sRGB texture.  One pass over the stored codes with the float sums of
one row of blocks: no full-size float image is made (numpy's table look-up and reshaped sums
allocate four bytes a channel of the whole texture, which costs more than the arithmetic).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .code_tables import decode_tables
from .jit import exact_serial, jit

__all__ = ["box_downsample", "block_means", "masked_table_mean"]


def box_downsample(img: np.ndarray, factor: int) -> np.ndarray:
    """The mean of each ``factor × factor`` block, float64 (the last rows and columns that do
    not fill a block are dropped; ``factor`` 1 or less: ``img`` itself)."""
    if factor <= 1:
        return np.asarray(img)
    a = np.asarray(img, np.float64)
    h, w = a.shape[0] // factor * factor, a.shape[1] // factor * factor
    a = a[:h, :w]
    return a.reshape(h // factor, factor, w // factor, factor, *a.shape[2:]).mean(axis=(1, 3))


@jit
def _block_means(codes, f, lut, out):
    # out[i, j, c]: the mean of lut[codes] over the block of rows f·i … f·i + f − 1 and columns
    # f·j … f·j + f − 1, channel c; alpha (a fourth channel) averaged as stored codes.
    hh, ww, n = out.shape
    scale = 1.0 / (f * f)
    for i in nb.prange(hh):
        acc = np.zeros((ww, n), dtype=np.float64)
        for r in range(f * i, f * i + f):
            row = codes[r]
            for j in range(ww):
                for k in range(f * j, f * j + f):
                    for c in range(n):
                        v = row[k, c]
                        acc[j, c] += lut[v] if c < 3 else np.float64(v)
        for j in range(ww):
            for c in range(n):
                out[i, j, c] = acc[j, c] * scale
    return 0


def block_means(codes: np.ndarray, factor: int, table: np.ndarray | None = None) -> np.ndarray:
    """``(H // factor, W // factor, C)`` float64: the mean of each ``factor²`` block of ``codes``
    (``(H, W, 3|4)`` uint8 sRGB codes, alpha last), the colour channels in linear light, alpha as
    its codes; edges that do not fill a block are left out.  ``table``: the value of each code
    (float64, indexed by the codes: uint8 or uint16) in place of the sRGB decoding, for the first
    three channels of ``(H, W, C)`` codes (the mean of ``table[codes]`` without making it)."""
    h, w, n = codes.shape
    out = np.empty((h // factor, w // factor, n), dtype=np.float64)
    lut = decode_tables(255)[0] if table is None else np.ascontiguousarray(table, np.float64)
    _block_means(np.ascontiguousarray(codes), int(factor), lut, out)
    return out


@exact_serial
def _masked_table_mean(codes, mask, table, out):
    # out[c] = the mean of table[codes[i, j, c]] over the texels where mask[i, j], summed in
    # row order (numpy's order for the mean over axis 0 of the gathered (N, C) values).
    h, w, n = codes.shape
    acc = np.zeros(n)
    count = 0
    for i in range(h):
        for j in range(w):
            if mask[i, j]:
                count += 1
                for c in range(n):
                    acc[c] += table[codes[i, j, c]]
    for c in range(n):
        out[c] = acc[c] / count if count else np.nan
    return count


def masked_table_mean(codes: np.ndarray, mask: np.ndarray, table: np.ndarray) -> np.ndarray:
    """``(C,)`` float64: the mean of ``table[codes]`` (``(H, W, C)`` uint8 or uint16 codes, the
    value of each code in ``table``) over the texels where ``mask`` ``(H, W)`` is set, in one
    pass over the codes (the numbers of ``table[codes[mask]].mean(axis=0)`` without gathering
    the region's texels); NaN where the mask is empty."""
    codes = np.ascontiguousarray(codes)
    mask = np.ascontiguousarray(mask, dtype=np.bool_)
    if codes.ndim != 3 or codes.shape[:2] != mask.shape:
        raise ValueError(f"codes {codes.shape} and mask {mask.shape} differ")
    out = np.empty(codes.shape[2])
    _masked_table_mean(codes, mask, np.ascontiguousarray(table, np.float64), out)
    return out
