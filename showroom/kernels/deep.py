"""The per-pixel kernels of 16-bit sRGB images (docs/architecture.md §Kernels): the statistics, the
m histogram and the synthesis of the interreflection method, and the ``linear`` method's
synthesis.  :mod:`showroom.texture.fused_interreflection` explains the passes; here is how each is
made fast.

A 16-bit texture has nearly as many colours as pixels, so every pass is per pixel.  What bounds a
pass here is the arithmetic's dependency chains and the table loads, not the memory traffic:

* the sums run in two interleaved sets (even and odd pixels): a floating add waits ~3 cycles for
  the one before it;
* each row is taken in blocks of :data:`BLOCK` pixels: a scalar loop does the table loads and the
  3×3 product, writing ``log U`` (or ``log g`` and the bin position) to a small buffer, and a
  second loop over the buffer, which LLVM vectorises, takes the exponential and the encoding;
* the exponential (:func:`exp_neg`) is computed, not looked up: ``e^y = 2^{k/2}·e^r`` with ``k``
  the nearest half-octave and ``|r| ≤ ln 2/4``, ``e^r`` by its Taylor series to ``r⁸`` in
  Estrin's form (truncation ≤ 4e-13 relative, far below a 16-bit code's 1.5e-5) and ``2^{k/2}``
  from the exponent bits; the table of the 65 536 codes' ``log U`` thresholds it replaces (with
  its 400 000-cell index, 1.3 MB together) missed the cache on nearly every pixel.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .code_tables import decode_tables
from .jit import inline, jit
from .layout import as_rows, keep_outside, mask_args

LN2 = 0.6931471805599453
SQRT2 = 1.4142135623730951
# log of the knee of IEC 61966-2-1 eq. 2 (U ≤ 0.0031308 is encoded linearly).
LOG_KNEE = float(np.log(0.0031308))
# Pixels per block of a row: the buffers (3 × 8 bytes a pixel) stay in the first-level cache.
BLOCK = 512



@inline
def exp_neg(y):
    # e^y for −700 ≤ y ≤ 0 (the callers clamp), relative error ≤ 4e-13.
    k = np.int32(y * (2.0 / LN2) - 0.5)  # y ≤ 0: truncation of t − ½ rounds t to nearest
    r = y - np.float64(k) * (0.5 * LN2)
    r2 = r * r
    r4 = r2 * r2
    p = ((1.0 + r) + r2 * (0.5 + r * (1.0 / 6.0))
         + r4 * ((1.0 / 24.0 + r * (1.0 / 120.0)) + r2 * (1.0 / 720.0 + r * (1.0 / 5040.0)))
         + r4 * r4 * (1.0 / 40320.0))
    scale = np.int64((np.int64(k >> 1) + np.int64(1023)) << np.int64(52)).view(np.float64)
    return p * scale * (SQRT2 if (k & 1) != 0 else 1.0)


@inline
def log_pos(x):
    # log x for a positive normal x, absolute error ≤ 1e-14: x = 2^e·m with m in [√½, √2) from
    # the bits, log m = 2·atanh(t), t = (m − 1)/(m + 1), |t| ≤ 0.172, by its series to t^15
    # (truncation ≤ 6e-15).
    u = np.float64(x).view(np.int64) - np.int64(0x3FE6A09E667F3BCD)
    e = u >> np.int64(52)
    m = np.int64((u & np.int64(0x000FFFFFFFFFFFFF)) + np.int64(0x3FE6A09E667F3BCD)).view(
        np.float64)
    t = (m - 1.0) / (m + 1.0)
    t2 = t * t
    p = 1.0 + t2 * (1.0 / 3.0 + t2 * (0.2 + t2 * (1.0 / 7.0 + t2 * (1.0 / 9.0 + t2 * (
        1.0 / 11.0 + t2 * (1.0 / 13.0 + t2 * (1.0 / 15.0)))))))
    return np.float64(e) * LN2 + 2.0 * t * p


@inline
def encode_code(u, ftop):
    # rint(top·encode(min(e^u, 1))) by IEC 61966-2-1 eq. 2; u = log U.
    u = min(max(u, -700.0), 0.0)
    linear = u <= LOG_KNEE
    e = exp_neg(u if linear else u * (1.0 / 2.4))
    v = 12.92 * e if linear else 1.055 * e - 0.055
    return np.int32(v * ftop + 0.5)


@inline
def encode_block(u, count, orow, base, ftop):
    # orow[base + t] = the code of log U = u[t] for t < count: one loop LLVM vectorises.
    for t in range(count):
        orow[base + t] = np.uint16(encode_code(u[t], ftop))


@inline
def add_codes(row, j, lv, sums, ends):
    # Pixel j into one set of the statistics' sums (Σ lv_n) and into the code range of each
    # channel (lowest 3, highest 3): the nine of them, flat.
    c0 = np.intp(row[3 * j])
    c1 = np.intp(row[3 * j + 1])
    c2 = np.intp(row[3 * j + 2])
    lo0, lo1, lo2, hi0, hi1, hi2 = ends
    return (sums[0] + lv[c0], sums[1] + lv[c1], sums[2] + lv[c2], min(lo0, c0), min(lo1, c1),
            min(lo2, c2), max(hi0, c0), max(hi1, c1), max(hi2, c2))


@jit
def statistics(rows, mask, use_mask, lv):
    # Per row: Σ log V_n (3), the code range of each channel (min 3, max 3) and the pixel count.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    out = np.zeros((h, 10))
    for i in nb.prange(h):
        row = rows[i]
        a0 = a1 = a2 = b0 = b1 = b2 = 0.0
        lo0 = lo1 = lo2 = np.intp(65535)
        hi0 = hi1 = hi2 = np.intp(0)
        n = 0
        j = 0
        while j < w:
            if use_mask and not mask[i, j]:
                j += 1
                continue
            a0, a1, a2, lo0, lo1, lo2, hi0, hi1, hi2 = add_codes(
                row, j, lv, (a0, a1, a2), (lo0, lo1, lo2, hi0, hi1, hi2))
            n += 1
            j += 1
            if use_mask or j == w:
                continue
            # the odd pixel of a pair into the second set of sums
            b0, b1, b2, lo0, lo1, lo2, hi0, hi1, hi2 = add_codes(
                row, j, lv, (b0, b1, b2), (lo0, lo1, lo2, hi0, hi1, hi2))
            n += 1
            j += 1
        o = out[i]
        o[0] = a0 + b0
        o[1] = a1 + b1
        o[2] = a2 + b2
        o[3], o[4], o[5] = lo0, lo1, lo2
        o[6], o[7], o[8] = hi0, hi1, hi2
        o[9] = n
    return out


@jit
def mhist(rows, mask, use_mask, lv, P, q, nbins, nchunks):
    # The g-weighted m histogram: P, q give log g' = P_0·lv + q_0 (≤ 0) and the bin position
    # pos = P_1·lv + q_1 in bins; bin k = ⌊pos⌋ gets Σ g' and Σ g'·(pos − k − ½).
    h = rows.shape[0]
    w = rows.shape[1] // 3
    acc = np.zeros((nchunks, 2 * nbins))
    last = nbins - 1
    p00, p01, p02, p10, p11, p12 = P[0, 0], P[0, 1], P[0, 2], P[1, 0], P[1, 1], P[1, 2]
    q0, q1 = q[0], q[1]
    for ch in nb.prange(nchunks):
        a = acc[ch]
        lg = np.empty(BLOCK)
        pos = np.empty(BLOCK)
        g = np.empty(BLOCK)
        for i in range(ch * h // nchunks, (ch + 1) * h // nchunks):
            row = rows[i]
            for j0 in range(0, w, BLOCK):
                nn = min(BLOCK, w - j0)
                for j in range(nn):
                    at = 3 * (j0 + j)
                    l0 = lv[np.intp(row[at])]
                    l1 = lv[np.intp(row[at + 1])]
                    l2 = lv[np.intp(row[at + 2])]
                    lg[j] = p00 * l0 + p01 * l1 + p02 * l2 + q0
                    pos[j] = p10 * l0 + p11 * l1 + p12 * l2 + q1
                for j in range(nn):
                    g[j] = exp_neg(max(min(lg[j], 0.0), -700.0))
                if use_mask:
                    for j in range(nn):
                        g[j] = g[j] if mask[i, j0 + j] else 0.0
                for j in range(nn):
                    k = min(max(np.intp(pos[j]), 0), last)
                    a[2 * k] += g[j]
                    a[2 * k + 1] += g[j] * (pos[j] - k - 0.5)
    return acc


@jit
def synthesise(rows, mask, use_mask, lv, W, b, top, out):
    # Codes of U_n = exp(Σ_k W_nk·lv_k + b_n), rint(top·encode(U)) clipped to [0, top]; returns
    # the count of region pixels with U > 1 in a channel.  Outside the mask the pixel is kept.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    w00, w01, w02 = W[0, 0], W[0, 1], W[0, 2]
    w10, w11, w12 = W[1, 0], W[1, 1], W[1, 2]
    w20, w21, w22 = W[2, 0], W[2, 1], W[2, 2]
    b0, b1, b2 = b[0], b[1], b[2]
    ftop = np.float64(top)
    clipped = 0
    for i in nb.prange(h):
        row = rows[i]
        orow = out[i]
        u = np.empty(3 * BLOCK)
        rc = 0
        for j0 in range(0, w, BLOCK):
            nn = min(BLOCK, w - j0)
            for j in range(nn):
                at = 3 * (j0 + j)
                l0 = lv[np.intp(row[at])]
                l1 = lv[np.intp(row[at + 1])]
                l2 = lv[np.intp(row[at + 2])]
                u0 = w00 * l0 + w01 * l1 + w02 * l2 + b0
                u1 = w10 * l0 + w11 * l1 + w12 * l2 + b1
                u2 = w20 * l0 + w21 * l1 + w22 * l2 + b2
                u[3 * j] = u0
                u[3 * j + 1] = u1
                u[3 * j + 2] = u2
                bad = max(u0, max(u1, u2)) > 0.0
                if use_mask:
                    bad = bad and mask[i, j0 + j]
                rc += 1 if bad else 0
            encode_block(u, 3 * nn, orow, 3 * j0, ftop)
        if use_mask:
            keep_outside(row, orow, mask[i])
        clipped += rc
    return clipped


@jit
def linear_synthesise(rows, mask, use_mask, lin, wy, b, top, out):
    # The linear mapping U_c = (Y/mean Y)·S_c in logs: u_c = log Y + b_c, b_c = log S_c −
    # log mean(Y), Y = Σ_n wy_n·decode(code_n); codes rint(top·encode(U)) clipped to [0, top];
    # returns the count of region pixels with U > 1 in a channel.  Outside the mask the pixel
    # is kept.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    w0, w1, w2 = wy[0], wy[1], wy[2]
    b0, b1, b2 = b[0], b[1], b[2]
    ftop = np.float64(top)
    clipped = 0
    for i in nb.prange(h):
        row = rows[i]
        orow = out[i]
        y = np.empty(BLOCK)
        u = np.empty(3 * BLOCK)
        rc = 0
        for j0 in range(0, w, BLOCK):
            nn = min(BLOCK, w - j0)
            for j in range(nn):
                at = 3 * (j0 + j)
                y[j] = (w0 * lin[np.intp(row[at])] + w1 * lin[np.intp(row[at + 1])]
                        + w2 * lin[np.intp(row[at + 2])])
            for j in range(nn):
                y[j] = log_pos(max(y[j], 1e-300))  # Y = 0 (black): every code 0
            for j in range(nn):
                u[3 * j] = y[j] + b0
                u[3 * j + 1] = y[j] + b1
                u[3 * j + 2] = y[j] + b2
                bad = y[j] + max(b0, max(b1, b2)) > 0.0
                if use_mask:
                    bad = bad and mask[i, j0 + j]
                rc += 1 if bad else 0
            encode_block(u, 3 * nn, orow, 3 * j0, ftop)
        if use_mask:
            keep_outside(row, orow, mask[i])
        clipped += rc
    return clipped


@jit
def elementwise(u, top, out):
    # encode_code, exp_neg and log_pos (of e^u) over an array, for tests.
    ftop = np.float64(top)
    for t in nb.prange(u.shape[0]):
        out[t, 0] = np.float64(encode_code(u[t], ftop))
        out[t, 1] = exp_neg(max(min(u[t], 0.0), -700.0))
        out[t, 2] = log_pos(np.exp(u[t]))
    return 0


def region_statistics(src: np.ndarray, mask: np.ndarray | None = None):
    """``(n, sum_log, ends)`` of a 16-bit region in one pass: its pixel count, ``Σ log max(decode,
    LOG_FLOOR)`` of each channel ``(3,)`` and each channel's lowest and highest code ``(3, 2)``."""
    m, use = mask_args(src.shape, mask)
    _, lv = decode_tables(65535)
    per_row = statistics(as_rows(src), m, use, lv)
    ends = np.stack([per_row[:, 3:6].min(axis=0), per_row[:, 6:9].max(axis=0)], axis=1)
    return int(per_row[:, 9].sum()), per_row[:, :3].sum(axis=0), ends
