"""The distinct rows of an array of 32-bit values, and each row's place among them, in one pass
(docs/architecture.md §Kernels): :func:`distinct_rows`.

A recoloured texture's region of 8-bit codes holds a few thousand colours among a million
texels; a step that costs per colour (Mitsuba's spectral upsampling of a bitmap,
:mod:`showroom.render.mitsuba.session`) runs on those alone.  ``np.unique(..., axis=0,
return_inverse=True)`` sorts every row (seconds for a million); this is an open-addressing hash
table over the rows' bits (FNV-1a, linear probing; rows compared whole, so no two rows that
differ in a bit share an entry), linear in the rows.
"""

from __future__ import annotations

import numpy as np

from .jit import exact_serial

__all__ = ["distinct_rows"]


@exact_serial
def _row_hash(bits: np.ndarray, i: int) -> np.uint64:  # pragma: no cover
    h = np.uint64(14695981039346656037)
    for j in range(bits.shape[1]):
        h = (h ^ np.uint64(bits[i, j])) * np.uint64(1099511628211)
    return h


@exact_serial
def _factorise(bits: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:  # pragma: no cover
    n, c = bits.shape
    size = 1 << 12  # grown (doubled, rehashed) past half full: small tables stay in cache
    table = np.full(size, -1, np.int64)
    first = np.empty(n, np.int64)
    inverse = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        s = np.int64(_row_hash(bits, i) & np.uint64(size - 1))
        while True:
            t = table[s]
            if t < 0:
                table[s] = m
                first[m] = i
                inverse[i] = m
                m += 1
                break
            r = first[t]
            same = True
            for j in range(c):
                if bits[r, j] != bits[i, j]:
                    same = False
                    break
            if same:
                inverse[i] = t
                break
            s = (s + 1) & (size - 1)
        if 2 * m > size:
            size *= 2
            table = np.full(size, -1, np.int64)
            for k in range(m):
                s = np.int64(_row_hash(bits, first[k]) & np.uint64(size - 1))
                while table[s] >= 0:
                    s = (s + 1) & (size - 1)
                table[s] = k
    return first, inverse, m


def distinct_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(distinct, inverse)`` of ``rows`` ``(N, C)`` of a 32-bit dtype (float32, int32,
    uint32): its distinct rows, bit for bit, in the order they first occur, and each row's index
    among them (``distinct[inverse]`` is ``rows``)."""
    a = np.ascontiguousarray(rows)
    if a.ndim != 2 or a.dtype.itemsize != 4:
        raise ValueError(f"distinct_rows takes (N, C) 32-bit rows, not {a.dtype}{a.shape}")
    first, inverse, m = _factorise(a.view(np.uint32))
    return a[first[:m]], inverse
