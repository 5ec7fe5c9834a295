"""Fused numba kernels for the interreflection mapping on 8- and 16-bit sRGB images.

The float reference (:func:`showroom.texture.mapping.map_interreflection`) decodes every pixel to
float64, takes logs, solves ``(log g, m) = P·log V + q`` per pixel, finds the body colour ``S'`` by
Newton's method over all pixels and encodes ``g·S'^m`` back: a dozen full-size float arrays.  Here
the same mapping takes three passes over the stored integers and never makes a float image:

1. per-channel code histograms of the region (:func:`code_histograms`): from them, exactly, the
   pixel count, the reference colour ``R = exp(mean log V)``, the region's mean colour (the
   ``mean`` target) and the code range of each channel;
2. a histogram of ``m`` weighted by ``g`` (:func:`m_histogram`): ``Σ_p g_p·S^{m_p}``, the linear
   mean that :func:`showroom.shading.body_for_mean` solves for, depends on the pixels only through
   it.  Each bin carries ``Σ g`` and ``Σ g·(m − centre)``, so ``m`` is the g-weighted centroid of
   its bin and the binning error is second order: ``≤ x²·Δ²/8`` relative for ``x = log S'_n`` and
   bin width ``Δ`` (measured ≤ 4e-6 in ``S'``, ≤ 2e-5 ΔE00 in the mean colour on two real textures;
   tests/test_kernels_interreflection.py checks it against the per-pixel solve);
3. the synthesis (:func:`synthesise_codes`): ``log U_n = Σ_k W_nk·log V_k + b_n`` (``W = P_0 +
   log S'_n·P_1``), then the output code from a table over ``log U`` fine enough that each of its
   cells holds at most one rounding threshold, and one comparison with that threshold: the same
   code as ``rint(top·encode(U))`` up to float rounding at the thresholds.

Codes are decoded through IEC 61966-2-1 tables built with :func:`showroom.colour.encoding.srgb_decode`;
the arithmetic is float32 for 8-bit images and float64 for 16-bit ones (where float32 ``log U``
would move about 1 % of the codes by one).  Rows are flat interleaved arrays, split into one chunk
per thread for the histograms and run in parallel over rows for the synthesis.

16-bit images take the same three passes through :mod:`showroom.texture._deep_kernels`, built for
images whose colours are nearly all distinct: the first pass sums ``log V`` and takes each
channel's code range per pixel instead of histogramming 65 536 codes a channel (the region's
means, needed only for the ``mean`` target, still come from the histograms), with the
constant-image test on a subset of the rows first (:func:`_deep_statistics`); the m histogram and
the synthesis compute ``e^y`` and the encoding per pixel rather than looking ``log U`` up in a
1.3 MB table of thresholds that misses the cache.  Codes are the same as before (checked on
24 Mpix: one in 66 000 differs by one, at a threshold); the passes take 0.7–0.85× the time of the
table version: the per-pixel exponential and encoding in float64 are now most of it.

8-bit images take two passes instead of three (:mod:`showroom.texture.kernels_colours`): the
pixels' colours are counted into a table over all 2²⁴ keys ``r | g<<8 | b<<16`` (64 MB per chunk
of the image, at most four chunks, kept by the process between calls); everything the three
passes compute per pixel depends on the pixel only through its colour, so the code histograms,
the constant test, the m histogram (each colour weighted by its count) and the new codes (step
3's arithmetic, in float64) are computed once per distinct colour, and a second pass looks each
pixel's new codes up in the same table.  A 24-Mpix
texture holds thousands to a few million colours (the tiled wicker: 7 499), so the per-colour work
is small beside the two passes.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..colour.targets import ColourTarget
from ..colour.encoding import srgb_decode, srgb_encode
from ..shading import (
    LOG_FLOOR,
    Y_LINEAR_SRGB,
    body_for_mean,
    interreflection_matrix,
    solve_body_with_ridge,
)
from .kernels import _mask_args, _rows, parallel_jit  # the integer-image layout both kernel modules share
from .mapping import (
    CONSTANT_SIGMA,
    RIDGE,
    MappingResult,
    into_gamut,
    require_pixels,
    require_texture,
)

__all__ = [
    "M_BIN_WIDTH",
    "code_histograms",
    "histogram_statistics",
    "coefficient_range",
    "code_ends",
    "code_range_coefficients",
    "m_bins",
    "m_histogram",
    "body_from_m_histogram",
    "synthesise_codes",
    "recolour_interreflection",
]


def __getattr__(name: str):
    # The colour-table path lives in kernels_colours (it builds on this module's kernels).
    if name == "colour_counts":
        from .kernels_colours import colour_counts

        return colour_counts
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

# Target width of an m bin: the centroid-corrected binning error is ≤ x²·Δ²/8 relative, ≈ 1e-5 for
# a dark channel (x = log S' = −9, the floor) and ≈ 1e-6 for x = −3.
M_BIN_WIDTH = 1e-3
M_BINS_MIN, M_BINS_MAX = 4096, 65536
# 8-bit images from this many pixels take the two-pass path over a table of their colours: with
# the tables kept between calls it is faster from about ¼ Mpix (measured on the tiled wicker,
# 2 cores: 5.0 against 7.3 ms at 256², 6.7 against 19 ms at 1024²).
COLOUR_TABLE_MIN_PIXELS = 1 << 18

_KERNELS: dict[str, object] = {}


def _compile():
    if _KERNELS:
        return _KERNELS
    import numba as nb

    jit = parallel_jit()

    @jit
    def histograms(rows, mask, use_mask, ncodes, nchunks):
        # Counts of each code per channel.  Four interleaved copies (pixel j in copy j mod 4) break
        # the store-to-load chains of neighbouring pixels with equal codes.
        h = rows.shape[0]
        w = rows.shape[1] // 3
        n3 = 3 * ncodes
        hist = np.zeros((nchunks, 4 * n3), dtype=np.uint32)
        for ch in nb.prange(nchunks):
            hc = hist[ch]
            for i in range(ch * h // nchunks, (ch + 1) * h // nchunks):
                row = rows[i]
                if use_mask:
                    for j in range(w):
                        inside = np.uint32(1) if mask[i, j] else np.uint32(0)
                        base = (j & 3) * n3
                        hc[base + np.intp(row[3 * j])] += inside
                        hc[base + ncodes + np.intp(row[3 * j + 1])] += inside
                        hc[base + 2 * ncodes + np.intp(row[3 * j + 2])] += inside
                    continue
                # Unmasked: four pixels a step (measured ~20 % faster than the loop above).
                j = 0
                while j + 4 <= w:
                    for lane in range(4):
                        base = lane * n3
                        at = 3 * (j + lane)
                        hc[base + np.intp(row[at])] += 1
                        hc[base + ncodes + np.intp(row[at + 1])] += 1
                        hc[base + 2 * ncodes + np.intp(row[at + 2])] += 1
                    j += 4
                while j < w:
                    hc[np.intp(row[3 * j])] += 1
                    hc[ncodes + np.intp(row[3 * j + 1])] += 1
                    hc[2 * ncodes + np.intp(row[3 * j + 2])] += 1
                    j += 1
        return hist

    @jit
    def mhist(rows, mask, use_mask, gt, pt, nbins, nchunks):
        # gt[n·ncodes + c]: the factor of g from code c of channel n (Π over n is g);
        # pt[n·ncodes + c]: its share of the bin position (Σ over n is the position of m).
        # Bin k = ⌊pos⌋ gets Σ g and Σ g·(pos − k − ½).
        # gt and pt side by side (tab[2·(n·ncodes + c)] = pt, tab[… + 1] = gt, float32): one
        # cache line a channel where the tables do not fit the cache (16-bit: 1.5 MB).
        h = rows.shape[0]
        w = rows.shape[1] // 3
        ncodes = gt.shape[0] // 3
        tab = np.empty(6 * ncodes, dtype=np.float32)
        for c in range(3 * ncodes):
            tab[2 * c] = pt[c]
            tab[2 * c + 1] = gt[c]
        acc = np.zeros((nchunks, 2 * nbins), dtype=np.float64)
        last = nbins - 1
        half = np.float32(0.5)
        for ch in nb.prange(nchunks):
            a = acc[ch]
            for i in range(ch * h // nchunks, (ch + 1) * h // nchunks):
                row = rows[i]
                for j in range(w):
                    if use_mask and not mask[i, j]:
                        continue
                    c0 = 2 * np.intp(row[3 * j])
                    c1 = 2 * (np.intp(row[3 * j + 1]) + ncodes)
                    c2 = 2 * (np.intp(row[3 * j + 2]) + 2 * ncodes)
                    g = np.float64(tab[c0 + 1] * tab[c1 + 1] * tab[c2 + 1])
                    pos = tab[c0] + tab[c1] + tab[c2]
                    k = min(max(np.intp(pos), 0), last)
                    d = pos - np.float32(k) - half
                    a[2 * k] += g
                    a[2 * k + 1] += g * d
        return acc

    @jit
    def synth(rows, mask, use_mask, lv, W, b, lut, scale, thr, out, cast, ft):
        # u_n = log U_n − lo = Σ_k W_nk·lv_k + b_n (b already shifted by −lo); the code is
        # lut[⌊u·scale⌋] or one more where u reaches the next threshold (thr shifted by −lo too).
        # The masked and unmasked loops are written apart and codes go through int32: a select on
        # the mask per pixel, or a direct conversion to the stored width, keeps LLVM from
        # vectorising the loop.  (No helper function for the shared body: a kernel calling a
        # function made in this closure is not found in numba's cache.)
        h = rows.shape[0]
        w = rows.shape[1] // 3
        w00, w01, w02 = ft(W[0, 0]), ft(W[0, 1]), ft(W[0, 2])
        w10, w11, w12 = ft(W[1, 0]), ft(W[1, 1]), ft(W[1, 2])
        w20, w21, w22 = ft(W[2, 0]), ft(W[2, 1]), ft(W[2, 2])
        b0, b1, b2 = ft(b[0]), ft(b[1]), ft(b[2])
        fs = ft(scale)
        last = ft(lut.shape[0] - 1)
        zero = ft(0.0)
        one = ft(b[3])  # u of U = 1: above it encode(U) > 1, clipped (mapping.recolour's count)
        clipped = 0
        for i in nb.prange(h):
            row = rows[i]
            orow = out[i]
            rc = 0
            if use_mask:
                mrow = mask[i]
                for j in range(w):
                    l0 = lv[np.intp(row[3 * j])]
                    l1 = lv[np.intp(row[3 * j + 1])]
                    l2 = lv[np.intp(row[3 * j + 2])]
                    u0 = w00 * l0 + w01 * l1 + w02 * l2 + b0
                    u1 = w10 * l0 + w11 * l1 + w12 * l2 + b1
                    u2 = w20 * l0 + w21 * l1 + w22 * l2 + b2
                    bad = max(u0, max(u1, u2)) > one
                    k0 = np.int32(lut[np.int32(min(max(u0 * fs, zero), last))])
                    k1 = np.int32(lut[np.int32(min(max(u1 * fs, zero), last))])
                    k2 = np.int32(lut[np.int32(min(max(u2 * fs, zero), last))])
                    k0 += np.int32(u0 >= thr[k0 + 1])
                    k1 += np.int32(u1 >= thr[k1 + 1])
                    k2 += np.int32(u2 >= thr[k2 + 1])
                    rc += bad & mrow[j]
                    orow[3 * j] = cast(k0)
                    orow[3 * j + 1] = cast(k1)
                    orow[3 * j + 2] = cast(k2)
                for j in range(w):  # outside the mask the pixel is kept
                    if not mrow[j]:
                        orow[3 * j] = row[3 * j]
                        orow[3 * j + 1] = row[3 * j + 1]
                        orow[3 * j + 2] = row[3 * j + 2]
            else:
                for j in range(w):
                    l0 = lv[np.intp(row[3 * j])]
                    l1 = lv[np.intp(row[3 * j + 1])]
                    l2 = lv[np.intp(row[3 * j + 2])]
                    u0 = w00 * l0 + w01 * l1 + w02 * l2 + b0
                    u1 = w10 * l0 + w11 * l1 + w12 * l2 + b1
                    u2 = w20 * l0 + w21 * l1 + w22 * l2 + b2
                    bad = max(u0, max(u1, u2)) > one
                    k0 = np.int32(lut[np.int32(min(max(u0 * fs, zero), last))])
                    k1 = np.int32(lut[np.int32(min(max(u1 * fs, zero), last))])
                    k2 = np.int32(lut[np.int32(min(max(u2 * fs, zero), last))])
                    k0 += np.int32(u0 >= thr[k0 + 1])
                    k1 += np.int32(u1 >= thr[k1 + 1])
                    k2 += np.int32(u2 >= thr[k2 + 1])
                    rc += bad
                    orow[3 * j] = cast(k0)
                    orow[3 * j + 1] = cast(k1)
                    orow[3 * j + 2] = cast(k2)
            clipped += rc
        return clipped

    @jit
    def luminance_moments(rows, mask, use_mask, ylut):
        # Σ Y, Σ Y² of linear luminance; ylut[n·ncodes + c] = w_n·decode(c).
        h = rows.shape[0]
        w = rows.shape[1] // 3
        ncodes = ylut.shape[0] // 3
        s = 0.0
        s2 = 0.0
        for i in nb.prange(h):
            row = rows[i]
            rs = 0.0
            rs2 = 0.0
            for j in range(w):
                if use_mask and not mask[i, j]:
                    continue
                y = (ylut[np.intp(row[3 * j])] + ylut[np.intp(row[3 * j + 1]) + ncodes]
                     + ylut[np.intp(row[3 * j + 2]) + 2 * ncodes])
                rs += y
                rs2 += y * y
            s += rs
            s2 += rs2
        return s, s2

    _KERNELS.update(
        histograms=histograms, mhist=mhist, synth=synth, moments=luminance_moments,
    )
    return _KERNELS


def _threads() -> int:
    import numba as nb

    return int(nb.get_num_threads())


@lru_cache(maxsize=2)
def _decode_tables(top: int):
    """Linear value and ``log max(linear, LOG_FLOOR)`` of every code (IEC 61966-2-1 eq. 1)."""
    lin = srgb_decode(np.arange(top + 1) / top)
    lv = np.log(np.maximum(lin, LOG_FLOOR))
    for a in (lin, lv):
        a.flags.writeable = False
    return lin, lv


@lru_cache(maxsize=2)
def _encode_tables(top: int):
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


def _chunks(rows: np.ndarray) -> int:
    # One chunk of rows per thread for the histograms (uint32 counters: < 2³² pixels a chunk).
    pixels = rows.shape[0] * (rows.shape[1] // 3)
    return max(1, min(rows.shape[0], max(_threads(), -(-pixels // 2**31))))


def code_histograms(src: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Counts ``(3, top + 1)`` of each code value per channel over the region (``mask`` or all)."""
    rows = _rows(src)
    m, use = _mask_args(src.shape, mask)
    ncodes = int(np.iinfo(src.dtype).max) + 1
    nchunks = _chunks(rows)
    hist = _compile()["histograms"](rows, m, use, ncodes, nchunks)
    return hist.reshape(nchunks * 4, 3, ncodes).sum(axis=0, dtype=np.int64)


def histogram_statistics(hist: np.ndarray):
    """From code histograms ``(3, top + 1)``: ``(n, mean_log_linear, mean_encoded, mean_linear)``.

    ``mean_log_linear`` is the per-channel mean of ``log max(decode, LOG_FLOOR)`` (the log of the
    reference colour ``R``), ``mean_encoded`` the mean of the encoded values in [0, 1], and
    ``mean_linear`` the linear mean: all exact, in float64.
    """
    top = hist.shape[1] - 1
    n = int(hist[0].sum())
    if n == 0:
        return 0, np.zeros(3), np.zeros(3), np.zeros(3)
    lin, lv = _decode_tables(top)
    counts = hist.astype(np.float64)
    codes = np.arange(top + 1, dtype=np.float64)
    return n, counts @ lv / n, counts @ codes / (n * top), counts @ lin / n


def coefficient_range(hist: np.ndarray, P: np.ndarray, q: np.ndarray):
    """Bounds ``(lo, hi)`` ``(2,)`` of ``(log g, m) = P·log V + q`` over the region's pixels.

    Interval sums over the codes present in each channel (``hist`` from :func:`code_histograms`):
    every pixel's coefficients lie inside, so the m histogram needs no clamping.
    """
    return code_range_coefficients(code_ends(hist), hist.shape[1] - 1, P, q)


def code_ends(hist: np.ndarray) -> np.ndarray:
    """``(3, 2)``: each channel's lowest and highest code present in histograms ``(3, top + 1)``."""
    return np.array([[np.flatnonzero(h)[0], np.flatnonzero(h)[-1]] for h in hist])


def code_range_coefficients(ends: np.ndarray, top: int, P: np.ndarray, q: np.ndarray):
    """:func:`coefficient_range` from each channel's lowest and highest code ``ends`` ``(3, 2)``."""
    _, lv = _decode_tables(top)
    lo, hi = np.array(q, np.float64), np.array(q, np.float64)
    for n in range(3):
        span = np.outer(P[:, n], lv[np.asarray(ends[n], np.intp)])  # (2 coefficients, 2 ends)
        lo += span.min(axis=1)
        hi += span.max(axis=1)
    return lo, hi


def m_bins(m_lo: float, m_hi: float) -> int:
    """Bins of the m histogram: width :data:`M_BIN_WIDTH` within [M_BINS_MIN, M_BINS_MAX]."""
    return int(np.clip(np.ceil((m_hi - m_lo) / M_BIN_WIDTH), M_BINS_MIN, M_BINS_MAX))


def m_histogram(src, P, q, m_lo: float, m_hi: float, nbins: int, mask=None,
                log_g_max: float = 0.0):
    """``(centres, g_sum, g_offset)``: the g-weighted histogram of ``m`` over the region.

    With ``(log g, m) = P·log V + q`` per pixel, bin ``k`` of ``nbins`` over ``[m_lo, m_hi]`` holds
    ``Σ g'`` and ``Σ g'·(m − centre_k)``, ``g' = g·e^{−log_g_max}``; ``m_lo``, ``m_hi`` must bound
    ``m`` and ``log_g_max`` should bound ``log g`` (:func:`coefficient_range`), so that no ``g'``
    overflows whatever the ridge.
    """
    rows = _rows(src)
    m, use = _mask_args(src.shape, mask)
    top = int(np.iinfo(src.dtype).max)
    _, lv = _decode_tables(top)
    width = (m_hi - m_lo) / nbins if m_hi > m_lo else 1.0
    centres = m_lo + (np.arange(nbins) + 0.5) * width
    if src.dtype == np.uint16:
        from . import _deep_kernels as D

        # log g' = P_0·lv + q_0 − log_g_max, pos = (P_1·lv + q_1 − m_lo)/width, in float64.
        Pm = np.stack([P[0], P[1] / width])
        qm = np.array([q[0] - log_g_max, (q[1] - m_lo) / width])
        nchunks = _chunks(rows)
        acc = D.mhist(rows, m, use, lv, Pm, qm, int(nbins), nchunks)
        acc = acc.reshape(nchunks, nbins, 2).sum(axis=0)
        return centres, acc[:, 0], acc[:, 1] * width
    # g' = Π_n exp(P_0n·lv_n) · e^{q_0 − log_g_max}; pos = Σ_n P_1n·lv_n/width + (q_1 − m_lo)/width.
    gt = np.exp(P[0][:, None] * lv[None, :] + np.array([q[0] - log_g_max, 0.0, 0.0])[:, None])
    pt = P[1][:, None] * lv[None, :] / width
    pt[0] += (q[1] - m_lo) / width
    nchunks = _chunks(rows)
    acc = _compile()["mhist"](rows, m, use, gt.ravel(), pt.astype(np.float32).ravel(),
                              int(nbins), nchunks)
    acc = acc.reshape(nchunks, nbins, 2).sum(axis=0)
    return centres, acc[:, 0], acc[:, 1] * width


def synthesise_codes(src, W, b, mask=None):
    """``(out, clipped)``: codes of ``U_n = exp(Σ_k W_nk·log V_k + b_n)`` in ``src``'s dtype.

    ``log V`` is ``log max(decode(code), LOG_FLOOR)``; the code is ``rint(top·encode(U))``
    clipped to [0, top]; ``clipped`` counts region pixels with ``U > 1`` in any channel; outside
    the mask ``out = src``.
    """
    rows = _rows(src)
    m, use = _mask_args(src.shape, mask)
    top = int(np.iinfo(src.dtype).max)
    if src.dtype == np.uint16:
        from . import _deep_kernels as D

        out = np.empty_like(rows)
        _, lv = _decode_tables(top)
        clipped = D.synthesise(rows, m, use, lv, np.asarray(W, np.float64),
                               np.asarray(b, np.float64), top, out)
        return out.reshape(src.shape), int(clipped)
    # float32 log U moves ≈ 3e-4 of an 8-bit code (harmless) but ≈ 0.1 of a 16-bit one.
    ft = np.float32 if src.dtype == np.uint8 else np.float64
    cast = np.uint8 if src.dtype == np.uint8 else np.uint16
    _, lv = _decode_tables(top)
    lut, thr, lo, scale = _encode_tables(top)
    # Everything relative to lo, the bottom of the table: u = log U − lo ≥ 0 in the table's range;
    # the last entry of b is u at U = 1, above which a pixel is clipped.
    shifted = np.append(np.asarray(b, np.float64) - lo, -lo)
    out = np.empty_like(rows)
    clipped = _compile()["synth"](
        rows, m, use, lv.astype(ft), np.asarray(W, np.float64), shifted, lut, scale,
        (thr - lo).astype(ft), out, cast, ft,
    )
    return out.reshape(src.shape), int(clipped)


def _require_texture(src, mask, hist, n) -> None:
    """mapping's constant-image test (σ of linear luminance over the region below CONSTANT_SIGMA
    raises :class:`InputError`, :func:`showroom.texture.mapping.require_texture`).

    The marginals settle it almost always: ``‖Σ w_n X_n‖ ≥ w_a σ_a − Σ_{k≠a} w_k σ_k`` (triangle
    inequality in L²); only where that bound is small is Y computed per pixel.
    """
    top = hist.shape[1] - 1
    lin, _ = _decode_tables(top)
    p = hist.astype(np.float64) / n
    sd = np.sqrt(np.maximum(p @ lin**2 - (p @ lin) ** 2, 0.0)) * Y_LINEAR_SRGB
    if 2 * sd.max() - sd.sum() >= 2 * CONSTANT_SIGMA:
        return
    rows = _rows(src)
    m, use = _mask_args(src.shape, mask)
    ylut = (Y_LINEAR_SRGB[:, None] * lin[None, :]).ravel()
    s, s2 = _compile()["moments"](rows, m, use, ylut)
    mean = s / n
    require_texture(float(np.sqrt(max(s2 / n - mean * mean, 0.0))))

# The constant-image test of a 16-bit region looks at every SAMPLE_STEP-th row first.
SAMPLE_STEP = 16


def _deep_statistics(src, mask):
    """``(n, mean_lv, ends)`` of a 16-bit region in one pass, and its constant-image test.

    The test (σ of linear luminance below CONSTANT_SIGMA raises) needs no full pass where a
    subset of the pixels already shows the texture: for any subset S of the N region pixels,
    ``N·σ² = Σ (Y − Ȳ)² ≥ Σ_S (Y − Ȳ_S)² = |S|·σ_S²``, so ``σ ≥ σ_S·√(|S|/N)``; only where that
    bound from every SAMPLE_STEP-th row is below the limit are all pixels' moments taken.
    """
    from . import _deep_kernels as D

    rows = _rows(src)
    m, use = _mask_args(src.shape, mask)
    lin, lv = _decode_tables(65535)
    per_row = D.statistics(rows, m, use, lv)
    n = int(per_row[:, 9].sum())
    require_pixels(n)
    mean_lv = per_row[:, :3].sum(axis=0) / n
    ends = np.stack([per_row[:, 3:6].min(axis=0), per_row[:, 6:9].max(axis=0)], axis=1)
    ylut = (Y_LINEAR_SRGB[:, None] * lin[None, :]).ravel()
    k = _compile()

    def sigma_bound(step: int) -> float:
        # σ_S·√(|S|/N) over every step-th row (0 where those rows hold no region pixel).
        part = src[::step]
        sub = _rows(part)
        sm, suse = _mask_args(part.shape, None if mask is None else mask[::step])
        count = int(np.count_nonzero(sm)) if suse else part.shape[0] * part.shape[1]
        if count == 0:
            return 0.0
        s1, s2 = k["moments"](sub, sm, suse, ylut)
        mean = s1 / count
        return float(np.sqrt(max(s2 / count - mean * mean, 0.0)) * np.sqrt(count / n))

    if sigma_bound(SAMPLE_STEP) < CONSTANT_SIGMA:
        require_texture(sigma_bound(1))  # all pixels: the bound is then σ itself
    return n, mean_lv, ends.astype(np.intp)


def _resolve_target(target: ColourTarget, mean_encoded, mean_linear):
    if target.is_mean:
        t_enc, t_lin = np.asarray(mean_encoded), np.asarray(mean_linear)
    else:
        t_lin = target.linear_srgb()
        t_enc = srgb_encode(t_lin)
    return into_gamut(target, t_enc, t_lin)


def body_from_m_histogram(centres, g_sum, g_offset, n: int, target_linear,
                          log_g_max: float = 0.0):
    """The body colour ``S'`` from the g-weighted m histogram (:func:`body_for_mean` on its bins).

    Bin ``k`` stands for its pixels as one coefficient pair ``(log(Σ_all g/n), m̄_k)`` with weight
    ``Σ_k g``, ``m̄_k`` the g-weighted centroid of the bin: then
    ``Σ_k w_k·exp(c_0 + m̄_k·x)/Σ w`` is the region's mean of ``g·e^{m x}`` up to
    ``x²·var_k(m)/2`` relative, ``≤ x²Δ²/8`` for bin width ``Δ`` (measured: ≤ 4e-6 in ``S'``,
    ≤ 2e-5 ΔE00 in the mean, on the Beach knit and the wicker with the default bins).
    ``log_g_max`` is the scale :func:`m_histogram` took out.
    """
    keep = g_sum > 0
    gs, offs = g_sum[keep], g_offset[keep]
    m_bar = centres[keep] + offs / gs
    c0 = np.log(gs.sum() / n) + log_g_max
    coeffs = np.stack([np.full(m_bar.shape, c0), m_bar], axis=1)
    return body_for_mean(coeffs, np.clip(target_linear, LOG_FLOOR, None), weights=gs)


def recolour_interreflection(src: np.ndarray, target: ColourTarget, mask=None,
                             ridge: float = RIDGE) -> MappingResult:
    """The interreflection mapping of an integer sRGB image ``(H, W, 3)`` (``mask`` or all).

    Same result as :func:`showroom.texture.mapping.recolour` with ``method="interreflection"``
    followed by ``rint(top·v)``: codes within one of it (almost all equal), the same clipped count
    and mean colour.  Returns a :class:`MappingResult` whose ``rgb`` has ``src``'s dtype.
    """
    _rows(src)  # validates the array
    if src.dtype == np.uint8 and COLOUR_TABLE_MIN_PIXELS <= src.shape[0] * src.shape[1] < 2**32:
        from .kernels_colours import recolour_interreflection_colours

        return recolour_interreflection_colours(src, target, mask, ridge)
    if src.dtype == np.uint16 and not target.is_mean:
        # Per pixel sums instead of code histograms (whose 768 kB of counters a thread miss the
        # cache); the region's means are needed only for the "mean" target.
        n, mean_lv, ends = _deep_statistics(src, mask)
        mean_enc = mean_lin = np.full(3, np.nan)
    else:
        hist = code_histograms(src, mask)
        n, mean_lv, mean_enc, mean_lin = histogram_statistics(hist)
        require_pixels(n)
        _require_texture(src, mask, hist, n)
        ends = code_ends(hist)
    t_enc, t_lin, in_gamut, notes = _resolve_target(target, mean_enc, mean_lin)

    def solve(r):
        P, q = interreflection_matrix(np.exp(mean_lv), r)
        lo, hi = code_range_coefficients(ends, int(np.iinfo(src.dtype).max), P, q)
        hist_m = m_histogram(src, P, q, lo[1], hi[1], m_bins(lo[1], hi[1]), mask, hi[0])
        return P, q, body_from_m_histogram(*hist_m, n, t_lin, hi[0])

    P, q, body = solve_body_with_ridge(solve, ridge, notes)
    ls = np.log(np.maximum(body, np.finfo(np.float64).tiny))  # as interreflection_synthesise
    W = P[0][None, :] + ls[:, None] * P[1][None, :]
    b = q[0] + ls * q[1]
    out, clipped = synthesise_codes(src, W, b, mask)
    return MappingResult(out, "interreflection", clipped, n, t_enc, in_gamut, notes)
