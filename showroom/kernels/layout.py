"""An image as the kernels read it (docs/architecture.md §Kernels): an ``(H, W, 3)`` array as
``H`` rows of ``3·W`` interleaved channels, and an optional region mask as ``(mask, use_mask)``.

Every kernel takes both forms of the mask through one signature: without a region the mask is a
``(1, 1)`` placeholder that no loop reads (``use_mask`` is false).  Outside the region a kernel
keeps the stored pixel (:func:`keep_outside`, :func:`keep_pixel`).
"""

from __future__ import annotations

import numpy as np

from .jit import inline


def as_rows(src: np.ndarray) -> np.ndarray:
    """The ``(H, 3·W)`` rows of an integer image ``(H, W, 3)`` (uint8 or uint16), contiguous."""
    if src.dtype not in (np.uint8, np.uint16) or src.ndim != 3 or src.shape[-1] != 3:
        raise ValueError("src must be (H, W, 3) uint8 or uint16!")
    return np.ascontiguousarray(src).reshape(src.shape[0], -1)


def as_float_rows(src: np.ndarray) -> np.ndarray:
    """The ``(H, 3·W)`` rows of a float image ``(H, W, 3)``, contiguous (no copy where it is)."""
    return np.ascontiguousarray(src).reshape(src.shape[0], -1)


@inline
def keep_pixel(row, orow, j):
    # Pixel j of a row keeps its stored channels.
    orow[3 * j] = row[3 * j]
    orow[3 * j + 1] = row[3 * j + 1]
    orow[3 * j + 2] = row[3 * j + 2]


@inline
def keep_outside(row, orow, mrow):
    # The pixels of a row outside its mask row keep their stored channels: a loop of its own
    # after the row's synthesis (a select on the mask per pixel keeps LLVM from vectorising it).
    for j in range(row.shape[0] // 3):
        if not mrow[j]:
            keep_pixel(row, orow, j)


def mask_args(shape, mask: np.ndarray | None) -> tuple[np.ndarray, bool]:
    """``(mask, use_mask)`` for an image of ``shape``: the mask as contiguous booleans, or a
    ``(1, 1)`` placeholder and ``False`` where there is none."""
    if mask is None:
        return np.zeros((1, 1), dtype=np.bool_), False
    if mask.shape != tuple(shape[:2]):
        raise ValueError("mask must be (H, W) like the image!")
    return np.ascontiguousarray(mask, dtype=np.bool_), True
