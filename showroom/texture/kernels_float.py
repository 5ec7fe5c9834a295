"""Fused numba kernels for every mapping method on half and float images (linear EXR in and out).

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
  :mod:`showroom.texture.kernels_interreflection`, binning error ≤ 4e-6 in ``S'``); then
  ``U_n = exp(Σ_k W_nk·log V_k + b_n)`` clipped at 1.

The sRGB curves (IEC 61966-2-1) and the logarithms and exponentials are evaluated by short
polynomials on the float32 bit pattern, which LLVM vectorises (numba calls the scalar libm
otherwise): ``log`` to 2e-6 absolute, ``exp`` to 2e-6 relative for arguments within ±20
(measured on 10⁷ values against numpy in float64), so a result matches the float reference to ≤ 1e-4 relative
(tests/test_kernels_float.py).  Moments and histograms accumulate in float64.
"""

from __future__ import annotations

import numpy as np

from ..colour.targets import ColourTarget
from ..errors import InputError
from ..shading import interreflection_matrix, require_luminance, solve_body_with_ridge
from .mapping import (
    RIDGE,
    MappingResult,
    into_gamut,
    require_pixels,
    require_texture,
    scaled_gain,
)

__all__ = ["recolour_float", "fast_log", "fast_exp", "srgb_encode_fast", "srgb_decode_fast"]

_KERNELS: dict[str, object] = {}


def _compile():
    if _KERNELS:
        return _KERNELS
    from . import _float_kernels as F

    _KERNELS.update(stats=F.stats, affine=F.affine, scale_luminance=F.scale_luminance,
                    mhist=F.mhist, power_synth=F.power_synth, elementwise=F.elementwise)
    return _KERNELS


def _elementwise(x, which: int) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=np.float32).ravel()
    out = np.empty_like(x)
    _compile()["elementwise"](x, which, out)
    return out


def fast_log(x):
    """The kernels' natural logarithm of positive float32 values (for tests)."""
    return _elementwise(x, 0)


def fast_exp(x):
    """The kernels' exponential, for arguments in about [−86, 86] (for tests)."""
    return _elementwise(x, 1)


def srgb_encode_fast(x):
    """The kernels' IEC 61966-2-1 encoding (for tests)."""
    return _elementwise(x, 2)


def srgb_decode_fast(x):
    """The kernels' IEC 61966-2-1 decoding (for tests)."""
    return _elementwise(x, 3)


def _threads() -> int:
    import numba as nb

    return int(nb.get_num_threads())


def _std(s, s2, n) -> float:
    mean = s / n
    return float(np.sqrt(max(s2 / n - mean * mean, 0.0)))


def recolour_float(rgb: np.ndarray, encoding: str, target: ColourTarget, method: str, mask=None,
                   **params) -> MappingResult:
    """Any mapping method on a float image ``(H, W, 3)`` (``encoding`` ``"linear"`` or
    ``"srgb"``), returning float32 in the same encoding: what the float reference path of
    :func:`showroom.texture.engine.recolour_image` returns, to ≤ 1e-4 relative."""
    from .kernels import _mask_args

    if rgb.ndim != 3 or rgb.shape[-1] != 3 or rgb.dtype.kind != "f":
        raise ValueError("rgb must be (H, W, 3) float!")
    src = rgb if rgb.dtype in (np.float32, np.float64) else rgb.astype(np.float32)
    rows = np.ascontiguousarray(src).reshape(src.shape[0], -1)
    m, use = _mask_args(src.shape, mask)
    linear_in = encoding != "srgb"
    k = _compile()
    # Encoded sums: for the encoded-space methods, a mean target, and sRGB-encoded files (free).
    need_enc = method in ("additive", "scaled") or target.is_mean or not linear_in
    # Y601 of each encoded pixel, kept from the statistics for the affine pass.
    ybuf = np.empty((rows.shape[0], rows.shape[1] // 3) if need_enc else (1, 1), np.float32)
    acc = k["stats"](rows, m, use, linear_in, method == "interreflection", need_enc, ybuf)
    tot = acc[:, :14].sum(axis=0)
    n = int(tot[13])
    require_pixels(n)
    from ..colour.encoding import srgb_encode

    mean_enc, mean_lin = tot[4:7] / n, tot[7:10] / n
    if target.is_mean:
        t_enc, t_lin = mean_enc, mean_lin
    else:
        t_lin = target.linear_srgb()
        t_enc = srgb_encode(t_lin)
    t_enc, t_lin, in_gamut, notes = into_gamut(target, t_enc, t_lin)
    out = np.empty(rows.shape, np.float32)
    if method in ("additive", "scaled"):
        mean_y, sigma_y = tot[0] / n, _std(tot[0], tot[1], n)
        require_texture(sigma_y)
        gain = np.ones(3) if method == "additive" else scaled_gain(t_enc, mean_y, sigma_y,
                                                                    **params)
        clipped = k["affine"](rows, ybuf, m, use, linear_in, np.asarray(t_enc, np.float64),
                              np.asarray(gain, np.float64), mean_y, out)
    elif method == "linear":
        require_texture(_std(tot[2], tot[3], n))
        mean_y = tot[2] / n
        require_luminance(mean_y)
        clipped = k["scale_luminance"](rows, m, use, linear_in, np.asarray(t_lin, np.float64),
                                       mean_y, out)
    elif method == "interreflection":
        require_texture(_std(tot[2], tot[3], n))
        clipped = _interreflection(k, rows, m, use, linear_in, acc, tot, n, t_lin, notes,
                                   params.get("ridge", RIDGE), out)
    else:
        raise InputError(f"no fused float path for the method {method!r}")
    return MappingResult(out.reshape(src.shape), method, int(clipped), n, np.asarray(t_enc),
                         in_gamut, notes)


def _interreflection(k, rows, m, use, linear_in, acc, tot, n, t_lin, notes, ridge, out):
    from .kernels_interreflection import body_from_m_histogram, m_bins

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
        nchunks = max(1, min(rows.shape[0], _threads()))
        h = k["mhist"](rows, m, use, linear_in, P, q, float(hi[0]), float(lo[1]), width,
                       nbins, nchunks).reshape(nchunks, nbins, 4, 2).sum(axis=(0, 2))
        centres = lo[1] + (np.arange(nbins) + 0.5) * width
        return P, q, body_from_m_histogram(centres, h[:, 0], h[:, 1] * width, n, t_lin,
                                           float(hi[0]))

    P, q, body = solve_body_with_ridge(solve, ridge, notes)
    ls = np.log(np.maximum(body, np.finfo(np.float64).tiny))  # as interreflection_synthesise
    W = P[0][None, :] + ls[:, None] * P[1][None, :]
    b = q[0] + ls * q[1]
    return k["power_synth"](rows, m, use, linear_in, W, b, out)

