"""The preview's base-colour texels (docs/architecture.md §Kernels): a texture's linear values
through a 3×3 matrix (:func:`matrix_map`), float code values rounded after a dither
(:func:`dither_codes`), the mip pyramid of float code values (:func:`halve`) and the texel
table's colour-matching sums (:func:`weighted_sums`), each one serial pass with no float
temporaries of the texture's (or the table's spectra's) size.

The preview draws in a thread of its own beside the physical renders, so these run on one core
(no parallel region to wait for, no BLAS threads) and without ``fastmath``: each value is the
one numpy's expression in the docstring gives, operation for operation in float64 (the matrix
product's sums in k's order, where BLAS may take another and differ in the last bit), so the
8-bit texels the preview uploads are the ones numpy's expressions make
(tests/test_preview_texels.py).
"""

from __future__ import annotations

import numpy as np

from .jit import exact_serial

__all__ = ["matrix_map", "dither_codes", "halve", "weighted_sums"]


@exact_serial
def _matrix_map(texels, factor, m, out):
    # out[j] = max(Σ_k (texels[j, k] · factor[k]) · m[k, c], 0), the sum in k's order.
    for j in range(texels.shape[0]):
        a0 = texels[j, 0] * factor[0]
        a1 = texels[j, 1] * factor[1]
        a2 = texels[j, 2] * factor[2]
        for c in range(3):
            x = a0 * m[0, c] + a1 * m[1, c] + a2 * m[2, c]
            out[j, c] = x if not x < 0.0 else 0.0
    return 0


def matrix_map(texels: np.ndarray, factor, m: np.ndarray) -> np.ndarray:
    """``np.maximum((texels · factor) @ m, 0)`` for ``(..., 3)`` texels (float64, read-only
    ones too), ``factor`` a number or three, ``m`` 3×3: a new float64 array of the texels'
    shape."""
    t = np.ascontiguousarray(texels, np.float64)
    flat = t.reshape(-1, 3)
    out = np.empty_like(flat)
    f = np.ascontiguousarray(np.broadcast_to(np.asarray(factor, np.float64), (3,)))
    _matrix_map(flat, f, np.ascontiguousarray(m, np.float64), out)
    return out.reshape(t.shape)


@exact_serial
def _dither_codes(codes, noise, out):
    # out = rint(clip(codes + noise, 0, 255)) as uint8, element by element (flat arrays).
    for i in range(codes.size):
        x = codes[i] + noise[i]
        if x < 0.0:
            x = 0.0
        elif x > 255.0:
            x = 255.0
        out[i] = np.uint8(np.rint(x))
    return 0


def dither_codes(codes: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """``np.rint(np.clip(codes + noise, 0, 255)).astype(np.uint8)`` for float64 code values
    and a noise array of their shape, in one pass."""
    c = np.ascontiguousarray(codes, np.float64)
    n = np.ascontiguousarray(noise, np.float64)
    if c.shape != n.shape:
        raise ValueError(f"codes {c.shape} and noise {n.shape} differ")
    out = np.empty(c.shape, np.uint8)
    _dither_codes(c.reshape(-1), n.reshape(-1), out.reshape(-1))
    return out


@exact_serial
def _halve(src, fh, fw, out):
    # out[i, j, c]: the mean of src's fh × fw block at (fh·i, fw·j), summed in the block's row
    # order (numpy's for .mean(axis=(1, 3)) of the (H/fh, fh, W/fw, fw, C) view), then / (fh·fw).
    hh, ww, n = out.shape
    count = np.float64(fh * fw)
    for i in range(hh):
        for j in range(ww):
            for c in range(n):
                s = 0.0
                for di in range(fh):
                    for dj in range(fw):
                        s += src[fh * i + di, fw * j + dj, c]
                out[i, j, c] = s / count
    return 0


def halve(level: np.ndarray) -> np.ndarray:
    """The next mip level of ``(H, W, C)`` float64 values: the mean of each 2 × 2 block (of
    2 × 1 or 1 × 2 where a side is down to 1), as
    ``level.reshape(H/fh, fh, W/fw, fw, C).mean(axis=(1, 3))``."""
    a = np.ascontiguousarray(level, np.float64)
    h, w, n = a.shape
    fh, fw = (2 if h > 1 else 1), (2 if w > 1 else 1)
    out = np.empty((h // fh, w // fw, n), np.float64)
    _halve(a, fh, fw, out)
    return out


@exact_serial
def _weighted_sums(rows, weights, out):
    # out[i, c] = Σ_k rows[i, k] · weights[k, c], the sum in k's order.
    n, m = rows.shape
    for i in range(n):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(m):
            r = rows[i, k]
            s0 += r * weights[k, 0]
            s1 += r * weights[k, 1]
            s2 += r * weights[k, 2]
        out[i, 0] = s0
        out[i, 1] = s1
        out[i, 2] = s2
    return 0


def weighted_sums(rows: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``rows @ weights`` for ``(N, K)`` rows and ``(K, 3)`` weights, float64, each sum in
    k's order: one pass over the rows, no temporaries (spectra on a 1 nm grid times the
    weights of a colour-matching sum; numpy's BLAS product spends as long on threads as on
    the arithmetic here)."""
    r = np.ascontiguousarray(rows, np.float64)
    w = np.ascontiguousarray(weights, np.float64)
    if r.ndim != 2 or w.shape != (r.shape[1], 3):
        raise ValueError(f"rows {r.shape} and weights {w.shape} do not multiply to (N, 3)")
    out = np.empty((r.shape[0], 3), np.float64)
    _weighted_sums(r, w, out)
    return out
