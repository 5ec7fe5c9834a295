"""Every mapping method on half and float images (linear EXR in and out) by the fused kernels of
:mod:`showroom.kernels.floats` (docs/architecture.md §Mapping).

The float reference (:func:`showroom.texture.mapping.recolour` behind
:func:`showroom.texture.engine.recolour_image`) encodes a linear image to sRGB in float64, maps it,
clips, and decodes it back: a dozen full-size float64 arrays and a power function per channel,
245–790× a copy of the image.  Here each method takes two or three passes over the stored float
pixels with no float64 temporaries of the image's size:

* ``additive``, ``scaled`` (equations (6.3), (6.4), encoded space): the moments of Y (6.2) and the
  region's means, keeping each pixel's Y (a float32 array a third of the image's size); then
  ``U = t + gain·(Y − mean Y)``, clipped, decoded;
* ``linear``: the moments of the luminance; then ``U = α·S``, ``α = Y/mean(Y)``, clipped;
* ``interreflection``: the means and range of ``log V``; a g-weighted histogram of ``m`` (as in
  :mod:`showroom.texture.fused_interreflection`, binning error ≤ 4e-6 in ``S'``); then
  ``U_n = exp(Σ_k W_nk·log V_k + b_n)`` clipped at 1.

A result matches the float reference to ≤ 1e-4 relative (tests/test_kernels_floats.py).
"""

from __future__ import annotations

import numpy as np

from ..colour.targets import ColourTarget
from ..errors import InputError
from ..kernels import floats
from ..kernels.jit import threads
from ..kernels.layout import as_float_rows, mask_args
from ..shading import interreflection_matrix, require_luminance, solve_body_with_ridge
from .fused_interreflection import body_from_m_histogram, m_bins
from .mapping import (
    RIDGE,
    MappingResult,
    require_pixels,
    require_texture,
    scaled_gain,
    target_from_means,
)

__all__ = ["recolour_float"]


def _std(s, s2, n) -> float:
    mean = s / n
    return float(np.sqrt(max(s2 / n - mean * mean, 0.0)))


def recolour_float(rgb: np.ndarray, encoding: str, target: ColourTarget, method: str, mask=None,
                   **params) -> MappingResult:
    """Any mapping method on a float image ``(H, W, 3)`` (``encoding`` ``"linear"`` or
    ``"srgb"``), returning float32 in the same encoding: what the float reference path of
    :func:`showroom.texture.engine.recolour_image` returns, to ≤ 1e-4 relative."""
    if rgb.ndim != 3 or rgb.shape[-1] != 3 or rgb.dtype.kind != "f":
        raise ValueError("rgb must be (H, W, 3) float!")
    src = rgb if rgb.dtype in (np.float32, np.float64) else rgb.astype(np.float32)
    rows = as_float_rows(src)
    m, use = mask_args(src.shape, mask)
    linear_in = encoding != "srgb"
    # Encoded sums: for the encoded-space methods, a mean target, and sRGB-encoded files (free).
    need_enc = method in ("additive", "scaled") or target.is_mean or not linear_in
    # Y601 of each encoded pixel, kept from the statistics for the affine pass.
    ybuf = np.empty((rows.shape[0], rows.shape[1] // 3) if need_enc else (1, 1), np.float32)
    acc = floats.stats(rows, m, use, linear_in, method == "interreflection", need_enc, ybuf)
    tot = acc[:, :14].sum(axis=0)
    n = int(tot[13])
    require_pixels(n)
    t_enc, t_lin, in_gamut, notes = target_from_means(target, tot[4:7] / n, tot[7:10] / n)
    out = np.empty(rows.shape, np.float32)
    if method in ("additive", "scaled"):
        mean_y, sigma_y = tot[0] / n, _std(tot[0], tot[1], n)
        require_texture(sigma_y)
        gain = np.ones(3) if method == "additive" else scaled_gain(t_enc, mean_y, sigma_y,
                                                                    **params)
        clipped = floats.affine(rows, ybuf, m, use, linear_in, np.asarray(t_enc, np.float64),
                                np.asarray(gain, np.float64), mean_y, out)
    elif method == "linear":
        require_texture(_std(tot[2], tot[3], n))
        mean_y = tot[2] / n
        require_luminance(mean_y)
        clipped = floats.scale_luminance(rows, m, use, linear_in, np.asarray(t_lin, np.float64),
                                         mean_y, out)
    elif method == "interreflection":
        require_texture(_std(tot[2], tot[3], n))
        W, b = _interreflection_synthesis(rows, (m, use), linear_in, acc, n, t_lin, notes,
                                          params.get("ridge", RIDGE))
        clipped = floats.power_synth(rows, m, use, linear_in, W, b, out)
    else:
        raise InputError(f"no fused float path for the method {method!r}")
    return MappingResult(out.reshape(src.shape), method, int(clipped), n, np.asarray(t_enc),
                         in_gamut, notes)


def _interreflection_synthesis(rows, mask, linear_in, acc, n, t_lin, notes, ridge):
    """``(W, b)`` of the interreflection synthesis, from the statistics ``acc`` of
    :func:`showroom.kernels.floats.stats` and the g-weighted m histogram."""
    m, use = mask
    tot = acc[:, :14].sum(axis=0)
    mean_lv = tot[10:13] / n
    lmin = acc[:, 14:17].min(axis=0)
    lmax = acc[:, 17:20].max(axis=0)

    def solve(r):
        P, q = interreflection_matrix(np.exp(mean_lv), r)
        # Bounds of (log g, m) over the region from the per-channel range of log V.
        ends = P[:, :, None] * np.stack([lmin, lmax], axis=1)[None]  # (2, 3, 2)
        lo = q + ends.min(axis=2).sum(axis=1)
        hi = q + ends.max(axis=2).sum(axis=1)
        nbins = m_bins(lo[1], hi[1])
        width = (hi[1] - lo[1]) / nbins if hi[1] > lo[1] else 1.0
        nchunks = max(1, min(rows.shape[0], threads()))
        k = floats.MHist(P, q, float(hi[0]), float(lo[1]), float(width), int(nbins))
        h = floats.mhist(rows, m, use, linear_in, k, nchunks).reshape(nchunks, nbins, 4,
                                                                      2).sum(axis=(0, 2))
        centres = lo[1] + (np.arange(nbins) + 0.5) * width
        return P, q, body_from_m_histogram(centres, h[:, 0], h[:, 1] * width, n, t_lin,
                                           float(hi[0]))

    P, q, body = solve_body_with_ridge(solve, ridge, notes)
    ls = np.log(np.maximum(body, np.finfo(np.float64).tiny))  # as interreflection_synthesise
    return P[0][None, :] + ls[:, None] * P[1][None, :], q[0] + ls * q[1]
