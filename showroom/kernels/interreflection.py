"""The interreflection method's passes on integer sRGB images (docs/architecture.md §Kernels):
per-channel code histograms, the g-weighted histogram of ``m`` and the synthesis of the codes.

:mod:`showroom.texture.fused_interreflection` explains the method and the passes.  8-bit images
take the kernels here (float32 arithmetic; the encoding by :func:`.code_tables.encode_tables`);
16-bit ones the per-pixel kernels of :mod:`.deep` (float64: float32 ``log U`` would move about
1 % of the codes by one).  Rows are flat interleaved arrays, split into one chunk per thread for
the histograms and run in parallel over rows for the synthesis.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import deep
from .code_tables import ShiftedCodes, decode_tables, encode_tables, table_code
from .jit import inline, jit, threads
from .layout import as_rows, keep_outside, mask_args

f32 = np.float32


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


@inline
def synth_pixel(row, orow, j, lv, k, codes):
    # Pixel j's codes into orow (u_n = Σ_k W_nk·lv_k + b_n, k the coefficients of synth in
    # float32); True where U > 1 in a channel.
    w00, w01, w02, w10, w11, w12, w20, w21, w22, b0, b1, b2, fs, last, zero, one = k
    l0 = lv[np.intp(row[3 * j])]
    l1 = lv[np.intp(row[3 * j + 1])]
    l2 = lv[np.intp(row[3 * j + 2])]
    u0 = w00 * l0 + w01 * l1 + w02 * l2 + b0
    u1 = w10 * l0 + w11 * l1 + w12 * l2 + b1
    u2 = w20 * l0 + w21 * l1 + w22 * l2 + b2
    orow[3 * j] = np.uint8(table_code(u0, np.int32(min(max(u0 * fs, zero), last)), codes))
    orow[3 * j + 1] = np.uint8(table_code(u1, np.int32(min(max(u1 * fs, zero), last)), codes))
    orow[3 * j + 2] = np.uint8(table_code(u2, np.int32(min(max(u2 * fs, zero), last)), codes))
    return max(u0, max(u1, u2)) > one


@jit
def synth(rows, mask, use_mask, lv, W, b, codes, out):
    # 8-bit codes: u_n = log U_n − lo = Σ_k W_nk·lv_k + b_n (b already shifted by −lo; b[3] is u
    # at U = 1, above which encode(U) > 1, clipped: mapping.recolour's count); codes: the
    # ShiftedCodes of float32 log U.  The masked and the unmasked loop are written apart around
    # one inlined pixel body: a select on the mask per pixel keeps LLVM from vectorising, and
    # one inlined row function called with use_mask a constant (as the affine kernel of .luma)
    # measured 3–5 % slower unmasked (6.35–6.76 against 6.71–7.08 ms on 1.5 Mpix, one thread,
    # the same process), equal masked.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    k = (f32(W[0, 0]), f32(W[0, 1]), f32(W[0, 2]), f32(W[1, 0]), f32(W[1, 1]), f32(W[1, 2]),
         f32(W[2, 0]), f32(W[2, 1]), f32(W[2, 2]), f32(b[0]), f32(b[1]), f32(b[2]),
         f32(codes.scale), f32(codes.lut.shape[0] - 1), f32(0.0), f32(b[3]))
    clipped = 0
    for i in nb.prange(h):
        row = rows[i]
        orow = out[i]
        rc = 0
        if use_mask:
            mrow = mask[i]
            for j in range(w):
                rc += synth_pixel(row, orow, j, lv, k, codes) & mrow[j]
            keep_outside(row, orow, mrow)
        else:
            for j in range(w):
                rc += synth_pixel(row, orow, j, lv, k, codes)
        clipped += rc
    return clipped


def chunks(rows: np.ndarray) -> int:
    """Chunks of rows for the histograms: one per thread (uint32 counters: < 2³² pixels a
    chunk)."""
    pixels = rows.shape[0] * (rows.shape[1] // 3)
    return max(1, min(rows.shape[0], max(threads(), -(-pixels // 2**31))))


def code_histograms(src: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Counts ``(3, top + 1)`` of each code value per channel over the region (``mask`` or all)."""
    r = as_rows(src)
    m, use = mask_args(src.shape, mask)
    ncodes = int(np.iinfo(src.dtype).max) + 1
    nchunks = chunks(r)
    hist = histograms(r, m, use, ncodes, nchunks)
    return hist.reshape(nchunks * 4, 3, ncodes).sum(axis=0, dtype=np.int64)


def m_histogram(src, P, q, m_lo: float, m_hi: float, nbins: int, mask=None,
                log_g_max: float = 0.0):
    """``(centres, g_sum, g_offset)``: the g-weighted histogram of ``m`` over the region.

    With ``(log g, m) = P·log V + q`` per pixel, bin ``k`` of ``nbins`` over ``[m_lo, m_hi]`` holds
    ``Σ g'`` and ``Σ g'·(m − centre_k)``, ``g' = g·e^{−log_g_max}``; ``m_lo``, ``m_hi`` must bound
    ``m`` and ``log_g_max`` should bound ``log g`` (the caller's coefficient range), so that no
    ``g'`` overflows whatever the ridge.
    """
    r = as_rows(src)
    m, use = mask_args(src.shape, mask)
    top = int(np.iinfo(src.dtype).max)
    _, lv = decode_tables(top)
    width = (m_hi - m_lo) / nbins if m_hi > m_lo else 1.0
    centres = m_lo + (np.arange(nbins) + 0.5) * width
    nchunks = chunks(r)
    if src.dtype == np.uint16:
        # log g' = P_0·lv + q_0 − log_g_max, pos = (P_1·lv + q_1 − m_lo)/width, in float64.
        Pm = np.stack([P[0], P[1] / width])
        qm = np.array([q[0] - log_g_max, (q[1] - m_lo) / width])
        acc = deep.mhist(r, m, use, lv, Pm, qm, int(nbins), nchunks)
    else:
        # g' = Π_n exp(P_0n·lv_n)·e^{q_0 − log_g_max}; pos = Σ_n P_1n·lv_n/width + (q_1 −
        # m_lo)/width.
        gt = np.exp(P[0][:, None] * lv[None, :]
                    + np.array([q[0] - log_g_max, 0.0, 0.0])[:, None])
        pt = P[1][:, None] * lv[None, :] / width
        pt[0] += (q[1] - m_lo) / width
        acc = mhist(r, m, use, gt.ravel(), pt.astype(np.float32).ravel(), int(nbins), nchunks)
    acc = acc.reshape(nchunks, nbins, 2).sum(axis=0)
    return centres, acc[:, 0], acc[:, 1] * width


def synthesise_codes(src, W, b, mask=None):
    """``(out, clipped)``: codes of ``U_n = exp(Σ_k W_nk·log V_k + b_n)`` in ``src``'s dtype.

    ``log V`` is ``log max(decode(code), LOG_FLOOR)``; the code is ``rint(top·encode(U))``
    clipped to [0, top]; ``clipped`` counts region pixels with ``U > 1`` in any channel; outside
    the mask ``out = src``.
    """
    r = as_rows(src)
    m, use = mask_args(src.shape, mask)
    top = int(np.iinfo(src.dtype).max)
    _, lv = decode_tables(top)
    out = np.empty_like(r)
    if src.dtype == np.uint16:
        clipped = deep.synthesise(r, m, use, lv, np.asarray(W, np.float64),
                                  np.asarray(b, np.float64), top, out)
        return out.reshape(src.shape), int(clipped)
    # float32 log U moves ≈ 3e-4 of an 8-bit code (harmless) but ≈ 0.1 of a 16-bit one.
    lut, thr, lo, scale = encode_tables(top)
    # Everything relative to lo, the bottom of the table: u = log U − lo ≥ 0 in the table's range;
    # the last entry of b is u at U = 1, above which a pixel is clipped.
    shifted = np.append(np.asarray(b, np.float64) - lo, -lo)
    codes = ShiftedCodes(lut, (thr - lo).astype(np.float32), scale)
    clipped = synth(r, m, use, lv.astype(np.float32), np.asarray(W, np.float64), shifted, codes,
                    out)
    return out.reshape(src.shape), int(clipped)
