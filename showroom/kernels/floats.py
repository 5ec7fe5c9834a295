"""Every mapping method's passes on half and float images, linear or sRGB-encoded
(docs/architecture.md §Kernels); the method around them is :mod:`showroom.texture.fused_float`.

The sRGB curves (IEC 61966-2-1) and the logarithms and exponentials are evaluated by short
polynomials on the float32 bit pattern, which LLVM vectorises (numba calls the scalar libm
otherwise): ``log`` to 2e-6 absolute, ``exp`` to 2e-6 relative for arguments within ±20
(measured on 10⁷ values against numpy in float64).  Moments and histograms accumulate in float64.
Each kernel's row function takes its flags (the mask, linear or encoded input, which sums are
needed) as constants from one dispatch per row, so every combination compiles to its own loop.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from .jit import inline, jit, serial

f32 = np.float32
ln2 = f32(0.6931471805599453)


@serial
def flog(x):
    # log of a positive normal float32: x = 2^e·m, m in [√½, √2); log m = 2·atanh(t),
    # t = (m − 1)/(m + 1), |t| ≤ 0.172, by its series to t⁹ (truncation < 3e-9).
    u = np.int32(f32(x).view(np.int32)) - np.int32(0x3F3504F3)
    e = u >> 23
    m = np.int32((u & np.int32(0x7FFFFF)) + np.int32(0x3F3504F3)).view(np.float32)
    t = (m - f32(1.0)) / (m + f32(1.0))
    t2 = t * t
    p = f32(1.0) + t2 * (f32(1 / 3) + t2 * (f32(0.2) + t2 * (f32(1 / 7) + t2 * f32(1 / 9))))
    return f32(e) * ln2 + f32(2.0) * t * p


@serial
def fexp(y):
    # e^y = 2^n·2^f, n = round(y·log2 e), |f| ≤ ½; 2^f by its Taylor series to the 6th power
    # (truncation < 2e-8); 2^n from the exponent bits (|n| ≤ 125: no overflow, no denormals).
    z = max(min(f32(y) * f32(1.4426950408889634), f32(125.0)), f32(-125.0))
    n = np.floor(z + f32(0.5))
    f = (z - n) * ln2
    p = f32(1.0) + f * (f32(1.0) + f * (f32(0.5) + f * (f32(1 / 6) + f * (
        f32(1 / 24) + f * (f32(1 / 120) + f * f32(1 / 720))))))
    return p * np.int32((np.int32(n) + np.int32(127)) << 23).view(np.float32)


@serial
def encode(v):
    # IEC 61966-2-1 eq. 2 (negatives stay linear, as srgb_encode).
    lin = f32(12.92) * v
    pw = f32(1.055) * fexp(flog(max(v, f32(0.0031308))) * f32(1 / 2.4)) - f32(0.055)
    return lin if v <= f32(0.0031308) else pw


@serial
def decode(e):
    # IEC 61966-2-1 eq. 1.
    lin = e * f32(1 / 12.92)
    pw = fexp(f32(2.4) * flog((max(e, f32(0.04045)) + f32(0.055)) * f32(1 / 1.055)))
    return lin if e <= f32(0.04045) else pw


@serial
def to_linear(v, linear_in):
    # The reference decodes encode(max(v, 0)) for linear files: max(v, 0) to rounding.
    return max(v, f32(0.0)) if linear_in else decode(v)


@serial
def to_encoded(v, linear_in):
    return encode(max(v, f32(0.0))) if linear_in else v


@serial
def keep(row, orow, j, linear_in):
    # A pixel outside the region, as the reference returns it.
    for c in range(3):
        v = f32(row[3 * j + c])
        orow[3 * j + c] = max(v, f32(0.0)) if linear_in else v


@inline
def linear_pixel(row, j, linear_in):
    # Pixel j's linear values.
    return (to_linear(f32(row[3 * j]), linear_in), to_linear(f32(row[3 * j + 1]), linear_in),
            to_linear(f32(row[3 * j + 2]), linear_in))


@inline
def encoded_pixel(row, j, linear_in):
    # Pixel j's encoded values.
    return (to_encoded(f32(row[3 * j]), linear_in), to_encoded(f32(row[3 * j + 1]), linear_in),
            to_encoded(f32(row[3 * j + 2]), linear_in))


@inline
def log_pixel(row, j, linear_in):
    # log max(linear, LOG_FLOOR) of pixel j (LOG_FLOOR of showroom.shading), one expression per
    # channel: through linear_pixel the masked m histogram measured 1.5× slower.  The writes of
    # a pixel stay in each span: an inlined helper writing the three channels measured 3× slower
    # masked once the kernel was loaded from numba's cache (equal when freshly compiled).
    floor = f32(1e-4)
    return (flog(max(to_linear(f32(row[3 * j]), linear_in), floor)),
            flog(max(to_linear(f32(row[3 * j + 1]), linear_in), floor)),
            flog(max(to_linear(f32(row[3 * j + 2]), linear_in), floor)))


@inline
def clip_unit(u0, u1, u2):
    # U clipped to [0, 1], and 1 where a channel lay outside.
    zero = f32(0.0)
    one = f32(1.0)
    bad = 1 if min(u0, min(u1, u2)) < zero or max(u0, max(u1, u2)) > one else 0
    return min(max(u0, zero), one), min(max(u1, zero), one), min(max(u2, zero), one), bad


def row_function(span):
    """The row function of ``span`` that a kernel's parallel loop calls: ``span(row, mask, i,
    use_mask, linear_in, k, buf)`` (``k`` the kernel's coefficients, ``buf`` the per-row arrays it
    reads or writes) with its flags as constants, one loop each: a branch on them per pixel keeps
    LLVM from vectorising (measured 2.7× slower).  Not inlined into the parallel loop: written
    inline in the prange body the same loops ran ~5× slower (their counters and sums were not
    kept in registers)."""
    def row(pixels, mask, i, use_mask, linear_in, k, buf):
        if use_mask:
            return span(pixels, mask, i, True, linear_in, k, buf)
        if linear_in:
            return span(pixels, mask, i, False, True, k, buf)
        return span(pixels, mask, i, False, False, k, buf)

    row.__name__ = row.__qualname__ = "row_" + span.py_func.__name__.removeprefix("span_")
    return serial(row)


@inline
def span_stats(row, mask, i, use_mask, linear_in, need_log, need_enc, a, yrow):
    # Over the region's pixels of a row: Σ Y601(encoded), Σ Y601², Σ Y(linear), Σ Y²,
    # Σ encoded (3), Σ linear (3), Σ log max(linear, floor) (3), min and max of that log
    # (3 + 3), count; Y601 of each pixel into yrow where the encoded values are needed (the
    # affine pass reads it instead of encoding the pixel again).  One loop over the row for each
    # group of sums (the row is still in the cache for the next): with all twenty accumulators
    # in one loop they no longer fit the vector registers, and the loop ran ~2.5× slower.
    w = row.shape[0] // 3
    floor = f32(1e-4)  # LOG_FLOOR of showroom.shading
    sye = sye2 = syl = syl2 = 0.0
    se0 = se1 = se2 = sl0 = sl1 = sl2 = sg0 = sg1 = sg2 = 0.0
    lo0 = lo1 = lo2 = f32(np.inf)
    hi0 = hi1 = hi2 = f32(-np.inf)
    cnt = 0
    if need_enc:
        for j in range(w):
            if use_mask and not mask[i, j]:
                continue
            # The encoded values only where they are needed (a power function each).
            e0, e1, e2 = encoded_pixel(row, j, linear_in)
            ye = 0.299 * e0 + 0.587 * e1 + 0.114 * e2
            yrow[j] = f32(ye)
            sye += ye
            sye2 += ye * ye
            se0 += e0
            se1 += e1
            se2 += e2
    for j in range(w):
        if use_mask and not mask[i, j]:
            continue
        l0, l1, l2 = linear_pixel(row, j, linear_in)
        yl = 0.2126 * l0 + 0.7152 * l1 + 0.0722 * l2
        syl += yl
        syl2 += yl * yl
        sl0 += l0
        sl1 += l1
        sl2 += l2
        cnt += 1
    if need_log:
        for j in range(w):
            if use_mask and not mask[i, j]:
                continue
            g0, g1, g2 = log_pixel(row, j, linear_in)
            sg0 += g0
            sg1 += g1
            sg2 += g2
        # The range of the logs from that of the stored values (to_linear and flog increase),
        # in a loop of its own: min and max beside the logs made that loop 2.5× slower.
        for j in range(w):
            if use_mask and not mask[i, j]:
                continue
            v0 = f32(row[3 * j])
            v1 = f32(row[3 * j + 1])
            v2 = f32(row[3 * j + 2])
            lo0 = min(lo0, v0)
            lo1 = min(lo1, v1)
            lo2 = min(lo2, v2)
            hi0 = max(hi0, v0)
            hi1 = max(hi1, v1)
            hi2 = max(hi2, v2)
        if cnt > 0:
            lo0 = flog(max(to_linear(lo0, linear_in), floor))
            lo1 = flog(max(to_linear(lo1, linear_in), floor))
            lo2 = flog(max(to_linear(lo2, linear_in), floor))
            hi0 = flog(max(to_linear(hi0, linear_in), floor))
            hi1 = flog(max(to_linear(hi1, linear_in), floor))
            hi2 = flog(max(to_linear(hi2, linear_in), floor))
    a[0], a[1], a[2], a[3] = sye, sye2, syl, syl2
    a[4], a[5], a[6], a[7], a[8], a[9] = se0, se1, se2, sl0, sl1, sl2
    a[10], a[11], a[12], a[13] = sg0, sg1, sg2, cnt
    a[14], a[15], a[16], a[17], a[18], a[19] = lo0, lo1, lo2, hi0, hi1, hi2


@serial
def row_stats(row, mask, i, use_mask, linear_in, need_log, need_enc, a, yrow):
    # As row_function, with the statistics' two further flags.
    if use_mask:
        return span_stats(row, mask, i, True, linear_in, need_log, need_enc, a, yrow)
    if linear_in:
        if need_log:
            if need_enc:
                return span_stats(row, mask, i, False, True, True, True, a, yrow)
            return span_stats(row, mask, i, False, True, True, False, a, yrow)
        if need_enc:
            return span_stats(row, mask, i, False, True, False, True, a, yrow)
        return span_stats(row, mask, i, False, True, False, False, a, yrow)
    if need_log:
        return span_stats(row, mask, i, False, False, True, True, a, yrow)
    return span_stats(row, mask, i, False, False, False, True, a, yrow)


@jit
def stats(rows, mask, use_mask, linear_in, need_log, need_enc, ybuf):
    # ybuf: (H, W) where need_enc, else (1, 1) and not written.
    acc = np.zeros((rows.shape[0], 20))
    for i in nb.prange(rows.shape[0]):
        row_stats(rows[i], mask, i, use_mask, linear_in, need_log, need_enc, acc[i],
                  ybuf[i * np.intp(need_enc)])
    return acc


class Affine(NamedTuple):
    """The affine map's coefficients in float32: U = t + k·(Y601 − yb) (6.3)/(6.4)."""
    t0: np.float32
    t1: np.float32
    t2: np.float32
    k0: np.float32
    k1: np.float32
    k2: np.float32
    yb: np.float32


@inline
def span_affine(row, mask, i, use_mask, linear_in, k, buf):
    # (6.3)/(6.4): U = t + gain·(Y − mean Y) in encoded values, clipped, decoded for linear;
    # Y601 of the encoded pixel from yrow (written by stats).  k: Affine; buf: (yrow, orow).
    yrow, orow = buf
    w = row.shape[0] // 3
    bad = 0
    for j in range(w):
        if use_mask and not mask[i, j]:
            keep(row, orow, j, linear_in)
            continue
        dy = yrow[j] - k.yb
        c0, c1, c2, b = clip_unit(k.t0 + k.k0 * dy, k.t1 + k.k1 * dy, k.t2 + k.k2 * dy)
        bad += b
        orow[3 * j] = decode(c0) if linear_in else c0
        orow[3 * j + 1] = decode(c1) if linear_in else c1
        orow[3 * j + 2] = decode(c2) if linear_in else c2
    return bad


row_affine = row_function(span_affine)


@jit
def affine(rows, ybuf, mask, use_mask, linear_in, t, gain, ybar, out):
    k = Affine(f32(t[0]), f32(t[1]), f32(t[2]), f32(gain[0]), f32(gain[1]), f32(gain[2]),
               f32(ybar))
    bad = np.zeros(rows.shape[0], dtype=np.int64)
    for i in nb.prange(rows.shape[0]):
        bad[i] = row_affine(rows[i], mask, i, use_mask, linear_in, k, (ybuf[i], out[i]))
    return bad.sum()


@inline
def span_scale(row, mask, i, use_mask, linear_in, k, orow):
    # U = α·S, α = Y/mean(Y) in linear light, clipped; encoded for sRGB-encoded files.
    # k: (S_0, S_1, S_2, 1/mean Y) in float32.
    t0, t1, t2, inv = k
    w = row.shape[0] // 3
    bad = 0
    for j in range(w):
        if use_mask and not mask[i, j]:
            keep(row, orow, j, linear_in)
            continue
        l0, l1, l2 = linear_pixel(row, j, linear_in)
        al = (f32(0.2126) * l0 + f32(0.7152) * l1 + f32(0.0722) * l2) * inv
        c0, c1, c2, b = clip_unit(al * t0, al * t1, al * t2)
        bad += b
        orow[3 * j] = c0 if linear_in else encode(c0)
        orow[3 * j + 1] = c1 if linear_in else encode(c1)
        orow[3 * j + 2] = c2 if linear_in else encode(c2)
    return bad


row_scale = row_function(span_scale)


@jit
def scale_luminance(rows, mask, use_mask, linear_in, t, ybar, out):
    k = (f32(t[0]), f32(t[1]), f32(t[2]), f32(1.0 / ybar))
    bad = np.zeros(rows.shape[0], dtype=np.int64)
    for i in nb.prange(rows.shape[0]):
        bad[i] = row_scale(rows[i], mask, i, use_mask, linear_in, k, out[i])
    return bad.sum()


class MHist(NamedTuple):
    """The g-weighted m histogram's map from a pixel's logs: ``log g = P_0·log V + q_0`` and
    ``m = P_1·log V + q_1``; g is divided by ``e^{log_g_max}``; ``nbins`` bins of ``width`` from
    ``m_lo``."""
    P: np.ndarray
    q: np.ndarray
    log_g_max: float
    m_lo: float
    width: float
    nbins: int


@inline
def span_mhist(row, mask, i, use_mask, linear_in, k, buf):
    # The g-weighted m histogram: bin k = ⌊(m − m_lo)/width⌋ gets Σ g' and Σ g'·(pos − k − ½),
    # g' = g·e^{−log_g_max}; m and log g in float64 from the float32 logs.  First the bins and
    # weights of the row (a loop LLVM vectorises; g' = 0 outside the mask), then the sums into
    # four interleaved copies of each bin (pixel j in copy j mod 4, the four in one cache line),
    # so that neighbours in one bin do not wait on each other's stores.
    # All in float32 but the sums: the bin position to ≈ 1e-6 of m (bins are 1e-3 wide), g' to
    # ≈ 1e-6 relative, both far below what the centroid correction leaves.
    # k: MHist; buf: (the row's sums, and its bins, weights and offsets).
    a, ks, gs, ds = buf
    P, q = k.P, k.q
    inv = 1.0 / k.width
    w = row.shape[0] // 3
    top = f32(k.nbins - 1)
    p00, p01, p02 = f32(P[0, 0]), f32(P[0, 1]), f32(P[0, 2])
    p10, p11, p12 = f32(P[1, 0] * inv), f32(P[1, 1] * inv), f32(P[1, 2] * inv)
    c0 = f32(q[0] - k.log_g_max)
    c1 = f32((q[1] - k.m_lo) * inv)
    zero = f32(0.0)
    half = f32(0.5)
    for j in range(w):
        g0, g1, g2 = log_pixel(row, j, linear_in)
        g = fexp(p00 * g0 + p01 * g1 + p02 * g2 + c0)
        if use_mask:
            g = g if mask[i, j] else zero
        pos = p10 * g0 + p11 * g1 + p12 * g2 + c1
        bin_ = np.int32(min(max(pos, zero), top))
        ks[j] = bin_
        gs[j] = g
        ds[j] = g * (pos - f32(bin_) - half)
    for j in range(w):
        at = 8 * np.intp(ks[j]) + 2 * (j & 3)
        a[at] += np.float64(gs[j])
        a[at + 1] += np.float64(ds[j])


row_mhist = row_function(span_mhist)


@jit
def mhist(rows, mask, use_mask, linear_in, k, nchunks):
    # k: MHist.  Returns (nchunks, nbins, 4 copies, 2): sum over the chunks and copies.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    acc = np.zeros((nchunks, 8 * k.nbins))
    for ch in nb.prange(nchunks):
        buf = (acc[ch], np.empty(w, dtype=np.int32), np.empty(w, dtype=np.float32),
               np.empty(w, dtype=np.float32))
        for i in range(ch * h // nchunks, (ch + 1) * h // nchunks):
            row_mhist(rows[i], mask, i, use_mask, linear_in, k, buf)
    return acc


@inline
def span_power(row, mask, i, use_mask, linear_in, k, orow):
    # U_n = exp(Σ_k W_nk·log V_k + b_n), clipped at 1 (counted where any channel exceeds it).
    # k: (W, b).
    W, b = k
    w = row.shape[0] // 3
    w00, w01, w02 = f32(W[0, 0]), f32(W[0, 1]), f32(W[0, 2])
    w10, w11, w12 = f32(W[1, 0]), f32(W[1, 1]), f32(W[1, 2])
    w20, w21, w22 = f32(W[2, 0]), f32(W[2, 1]), f32(W[2, 2])
    b0, b1, b2 = f32(b[0]), f32(b[1]), f32(b[2])
    floor = f32(1e-4)
    zero = f32(0.0)
    bad = 0
    for j in range(w):
        if use_mask and not mask[i, j]:
            keep(row, orow, j, linear_in)
            continue
        g0 = flog(max(to_linear(f32(row[3 * j]), linear_in), floor))
        g1 = flog(max(to_linear(f32(row[3 * j + 1]), linear_in), floor))
        g2 = flog(max(to_linear(f32(row[3 * j + 2]), linear_in), floor))
        u0 = w00 * g0 + w01 * g1 + w02 * g2 + b0
        u1 = w10 * g0 + w11 * g1 + w12 * g2 + b1
        u2 = w20 * g0 + w21 * g1 + w22 * g2 + b2
        bad += 1 if max(u0, max(u1, u2)) > zero else 0
        c0 = fexp(min(u0, zero))
        c1 = fexp(min(u1, zero))
        c2 = fexp(min(u2, zero))
        orow[3 * j] = c0 if linear_in else encode(c0)
        orow[3 * j + 1] = c1 if linear_in else encode(c1)
        orow[3 * j + 2] = c2 if linear_in else encode(c2)
    return bad


row_power = row_function(span_power)


@jit
def power_synth(rows, mask, use_mask, linear_in, W, b, out):
    bad = np.zeros(rows.shape[0], dtype=np.int64)
    for i in nb.prange(rows.shape[0]):
        bad[i] = row_power(rows[i], mask, i, use_mask, linear_in, (W, b), out[i])
    return bad.sum()


@jit
def elementwise(x, which, out):
    # The scalar functions over an array, for tests against numpy and colour-science.
    for i in nb.prange(x.shape[0]):
        v = f32(x[i])
        if which == 0:
            out[i] = flog(v)
        elif which == 1:
            out[i] = fexp(v)
        elif which == 2:
            out[i] = encode(v)
        else:
            out[i] = decode(v)


def _elementwise(x, which: int) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=np.float32).ravel()
    out = np.empty_like(x)
    elementwise(x, which, out)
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
