"""Radiance RGBE (``.hdr``) pictures: linear RGB written as shared-exponent bytes, flat scanlines
(Ward, "Real Pixels", Graphics Gems II, 1991), as three.js's RGBELoader and model-viewer read
an ``environment-image``."""

from __future__ import annotations

import numpy as np

__all__ = ["rgbe_bytes"]


def rgbe_bytes(linear: np.ndarray) -> bytes:
    """``(H, W, 3)`` non-negative linear RGB (top row first) as the bytes of an RGBE file."""
    rgb = np.clip(np.asarray(linear, dtype=np.float64), 0.0, None)
    h, w = rgb.shape[:2]
    top = rgb.max(axis=-1)
    mant, expo = np.frexp(top)  # top = mant · 2^expo, mant in [0.5, 1)
    scale = np.where(top > 1e-32, mant * 256.0 / np.where(top > 0, top, 1.0), 0.0)
    out = np.zeros((h, w, 4), np.uint8)
    out[..., :3] = np.clip(np.floor(rgb * scale[..., None]), 0, 255).astype(np.uint8)
    out[..., 3] = np.where(top > 1e-32, expo + 128, 0).astype(np.uint8)
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n".encode("ascii")
    return header + out.tobytes()
