"""An image as the kernels read it (docs/architecture.md §Kernels): an ``(H, W, 3)`` array as
``H`` rows of ``3·W`` interleaved channels, and an optional region mask as ``(mask, use_mask)``.

Every kernel takes both forms of the mask through one signature: without a region the mask is a
``(1, 1)`` placeholder that no loop reads (``use_mask`` is false).
"""

from __future__ import annotations

import numpy as np


def as_rows(src: np.ndarray) -> np.ndarray:
    """The ``(H, 3·W)`` rows of an integer image ``(H, W, 3)`` (uint8 or uint16), contiguous."""
    if src.dtype not in (np.uint8, np.uint16) or src.ndim != 3 or src.shape[-1] != 3:
        raise ValueError("src must be (H, W, 3) uint8 or uint16!")
    return np.ascontiguousarray(src).reshape(src.shape[0], -1)


def as_float_rows(src: np.ndarray) -> np.ndarray:
    """The ``(H, 3·W)`` rows of a float image ``(H, W, 3)``, contiguous (no copy where it is)."""
    return np.ascontiguousarray(src).reshape(src.shape[0], -1)


def mask_args(shape, mask: np.ndarray | None) -> tuple[np.ndarray, bool]:
    """``(mask, use_mask)`` for an image of ``shape``: the mask as contiguous booleans, or a
    ``(1, 1)`` placeholder and ``False`` where there is none."""
    if mask is None:
        return np.zeros((1, 1), dtype=np.bool_), False
    if mask.shape != tuple(shape[:2]):
        raise ValueError("mask must be (H, W) like the image!")
    return np.ascontiguousarray(mask, dtype=np.bool_), True
