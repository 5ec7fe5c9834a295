"""Colour transfer's passes over a linear float image (docs/architecture.md §Kernels): the angle
keys of the usable pixels, the exact selection of ``R_B`` on them, the two-variable
non-negative separation and the synthesis, region by region.

The method (chapter §6.5.4) and its numpy reference are :mod:`showroom.synthesis.transfer`; the
fused path that calls these, :mod:`showroom.synthesis.transfer_fast`.  The kernels use
:data:`.jit.exact_jit` (no fastmath): α and β must equal numpy's to the bit, and the keys test
every pixel for NaN and infinity.  Matrices of the separation come per region: ``P`` ``(K, 2,
3)``, ``WA`` ``(K, 3, 2)``, ``G`` ``(K, 2, 2)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from .jit import exact_inline, exact_jit, exact_serial, threads
from .layout import keep_pixel

# Bins of the key histogram that narrows the R_B threshold to one bin before a partition.
KEY_BINS = 1 << 16


@exact_inline
def nnls(r, g, b, P, WA, G, k):
    # (α, β) of pixel (r, g, b) in region k by the exact two-variable non-negative least squares
    # of showroom.shading.separate: the unconstrained solution, else the better of the two
    # one-variable ones.
    al = P[k, 0, 0] * r + P[k, 0, 1] * g + P[k, 0, 2] * b
    be = P[k, 1, 0] * r + P[k, 1, 1] * g + P[k, 1, 2] * b
    if al < 0.0 or be < 0.0:
        p = max(WA[k, 0, 0] * r + WA[k, 1, 0] * g + WA[k, 2, 0] * b, 0.0)
        q = max(WA[k, 0, 1] * r + WA[k, 1, 1] * g + WA[k, 2, 1] * b, 0.0)
        if p * p * G[k, 1, 1] >= q * q * G[k, 0, 0]:
            al = p / G[k, 0, 0]
            be = 0.0
        else:
            al = 0.0
            be = q / G[k, 1, 1]
    return al, be


@exact_jit
def keys(rows, mask, use_mask, s0, s1, s2, clip, dark, out):
    # cos of the angle to V_S (unit s) of every usable pixel; 2 marks the unusable ones.
    # Returns the non-finite, usable, clipped and region pixel counts and the key range.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    bad = np.zeros(h, dtype=np.int64)
    usable = np.zeros(h, dtype=np.int64)
    clipped = np.zeros(h, dtype=np.int64)
    region = np.zeros(h, dtype=np.int64)
    lo = np.full(h, 2.0)
    hi = np.full(h, -2.0)
    for i in nb.prange(h):
        row = rows[i]
        rb = 0
        ru = 0
        rc = 0
        rn = 0
        rlo = 2.0
        rhi = -2.0
        for j in range(w):
            r = row[3 * j]
            g = row[3 * j + 1]
            b = row[3 * j + 2]
            inside = (not use_mask) or mask[i, j]
            c = 2.0
            finite = np.isfinite(r) and np.isfinite(g) and np.isfinite(b)
            below = r < clip and g < clip and b < clip
            rn += 1 if inside else 0
            rb += 1 if inside and not finite else 0
            rc += 1 if inside and finite and not below else 0
            if inside and finite and below and max(r, max(g, b)) >= dark:
                c = (r * s0 + g * s1 + b * s2) / np.sqrt(r * r + g * g + b * b)
                ru += 1
                rlo = min(rlo, c)
                rhi = max(rhi, c)
            out[i * w + j] = c
        bad[i] = rb
        usable[i] = ru
        clipped[i] = rc
        region[i] = rn
        lo[i] = rlo
        hi[i] = rhi
    return bad.sum(), usable.sum(), lo.min(), hi.max(), clipped.sum(), region.sum()


@exact_jit
def histogram(key, lo, hi, nbins, nthreads):
    # Per-chunk histograms of the usable keys (the chunks of in_bin, so counts are offsets).
    n = key.shape[0]
    hist = np.zeros((nthreads, nbins), dtype=np.int64)
    scale = nbins / (hi - lo) if hi > lo else 0.0
    chunk = (n + nthreads - 1) // nthreads
    for t in nb.prange(nthreads):
        for p in range(t * chunk, min(n, (t + 1) * chunk)):
            c = key[p]
            if c <= 1.5:
                hist[t, min(max(int((c - lo) * scale), 0), nbins - 1)] += 1
    return hist, scale


@exact_jit
def in_bin(key, lo, scale, nbins, target, counts):
    # The keys that fall in bin `target`, each chunk writing at its offset (one pass).
    n = key.shape[0]
    nthreads = counts.shape[0]
    chunk = (n + nthreads - 1) // nthreads
    offsets = np.zeros(nthreads + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(counts)
    vals = np.empty(offsets[-1], dtype=key.dtype)
    for t in nb.prange(nthreads):
        o = offsets[t]
        for p in range(t * chunk, min(n, (t + 1) * chunk)):
            v = key[p]
            if v <= 1.5 and min(max(int((v - lo) * scale), 0), nbins - 1) == target:
                vals[o] = v
                o += 1
    return vals


@exact_jit
def row_counts(key, h, w, t):
    # Per row: keys below the threshold, and keys equal to it (the ties).
    below = np.zeros(h, dtype=np.int64)
    ties = np.zeros(h, dtype=np.int64)
    for i in nb.prange(h):
        nb_ = 0
        nt = 0
        for j in range(w):
            c = key[i * w + j]
            nb_ += 1 if c < t else 0
            nt += 1 if c == t else 0
        below[i] = nb_
        ties[i] = nt
    return below, ties


@exact_jit
def gather(rows, key, t, allowed, offsets, out):
    # R_B into a compact (M, 3) array, rows in parallel at their offsets (key < t, and the
    # first `allowed[i]` ties of row i in raster order), with Σ v vᵀ per row on the way.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    acc = np.zeros((h, 6))
    for i in nb.prange(h):
        row = rows[i]
        left = allowed[i]
        o = offsets[i]
        a0 = a1 = a2 = a3 = a4 = a5 = 0.0
        for j in range(w):
            c = key[i * w + j]
            take = c < t
            if c == t and left > 0:
                take = True
                left -= 1
            if take:
                r = np.float64(row[3 * j])
                g = np.float64(row[3 * j + 1])
                b = np.float64(row[3 * j + 2])
                out[o, 0] = r
                out[o, 1] = g
                out[o, 2] = b
                o += 1
                a0 += r * r
                a1 += r * g
                a2 += r * b
                a3 += g * g
                a4 += g * b
                a5 += b * b
        acc[i, 0] = a0
        acc[i, 1] = a1
        acc[i, 2] = a2
        acc[i, 3] = a3
        acc[i, 4] = a4
        acc[i, 5] = a5
    return acc.sum(axis=0)


@exact_serial
def brightest(px, P, WA, G):
    # V_BR: the R_B pixel with the largest α (region 0 of P, WA, G).  Only α is needed, so the
    # fallback takes nnls's α alone: through nnls the loop measured 4× slower (2.3 against
    # 9.4 ms on 200 000 random pixels).
    best = -1.0
    where = -1
    for n in range(px.shape[0]):
        r = px[n, 0]
        g = px[n, 1]
        b = px[n, 2]
        al = P[0, 0, 0] * r + P[0, 0, 1] * g + P[0, 0, 2] * b
        be = P[0, 1, 0] * r + P[0, 1, 1] * g + P[0, 1, 2] * b
        if al < 0.0 or be < 0.0:
            p = max(WA[0, 0, 0] * r + WA[0, 1, 0] * g + WA[0, 2, 0] * b, 0.0)
            q = max(WA[0, 0, 1] * r + WA[0, 1, 1] * g + WA[0, 2, 1] * b, 0.0)
            al = p / G[0, 0, 0] if p * p * G[0, 1, 1] >= q * q * G[0, 0, 0] else 0.0
        if al > best:
            best = al
            where = n
    return best, where


class Recolour(NamedTuple):
    """What the synthesis puts in: ``vb2`` the new body colour V_B2' (``(3,)``, or ``(K, 3)`` one
    per region), ``vs2`` the new illuminant colour V_S', ``vb1`` and ``vs1`` the separation's V_B
    (likewise) and V_S, and ``residual``: whether the pixel's residual from ``α·V_B + β·V_S`` is
    added.  Separate arrays: read from one ``(5, 3)`` array the loop ran slower."""
    vb2: np.ndarray
    vs2: np.ndarray
    vb1: np.ndarray
    vs1: np.ndarray
    residual: bool


@exact_jit
def synth(rows, mask, use_mask, nn, c, out, maps, keep_maps):
    # One region: out = clip(α·V_B2' + β·V_S' [+ residual], 0, 1) inside it, the input outside
    # (c: Recolour).  α, β by nnls with nn = (P, WA, G) (a branch there is twice as fast as the
    # branch-free select: most pixels need no fallback); maps = (α, β) maps, written where
    # keep_maps.
    P, WA, G = nn
    vb2, vs2, vb1, vs1, residual = c
    amap, bmap = maps
    h = rows.shape[0]
    w = rows.shape[1] // 3
    clipped = np.zeros(h, dtype=np.int64)
    for i in nb.prange(h):
        row = rows[i]
        orow = out[i]
        rc = 0
        for j in range(w):
            if use_mask and not mask[i, j]:
                keep_pixel(row, orow, j)
                continue
            r = np.float64(row[3 * j])
            g = np.float64(row[3 * j + 1])
            b = np.float64(row[3 * j + 2])
            al, be = nnls(r, g, b, P, WA, G, 0)
            if keep_maps:
                amap[i, j] = al
                bmap[i, j] = be
            x0 = al * vb2[0] + be * vs2[0]
            x1 = al * vb2[1] + be * vs2[1]
            x2 = al * vb2[2] + be * vs2[2]
            if residual:
                x0 += r - al * vb1[0] - be * vs1[0]
                x1 += g - al * vb1[1] - be * vs1[1]
                x2 += b - al * vb1[2] - be * vs1[2]
            lo = min(x0, min(x1, x2))
            hi = max(x0, max(x1, x2))
            rc += 1 if (lo < 0.0 or hi > 1.0) else 0
            orow[3 * j] = min(max(x0, 0.0), 1.0)
            orow[3 * j + 1] = min(max(x1, 0.0), 1.0)
            orow[3 * j + 2] = min(max(x2, 0.0), 1.0)
        clipped[i] = rc
    return clipped.sum()


@exact_jit
def ab_regions(rows, labels, use_labels, P, WA, G, amap, bmap):
    # α, β maps of every region (labels: 0 outside, k + 1 in region k), 0 outside.
    h = rows.shape[0]
    w = rows.shape[1] // 3
    for i in nb.prange(h):
        row = rows[i]
        for j in range(w):
            k = labels[i, j] - 1 if use_labels else 0
            if k < 0:
                amap[i, j] = 0.0
                bmap[i, j] = 0.0
                continue
            r = np.float64(row[3 * j])
            g = np.float64(row[3 * j + 1])
            b = np.float64(row[3 * j + 2])
            amap[i, j], bmap[i, j] = nnls(r, g, b, P, WA, G, k)


@exact_jit
def synth_regions(rows, labels, use_labels, nn, c, out):
    # out = α·V_B2'_k + β·V_S' [+ residual] in region k, unclipped; the input outside (c:
    # Recolour with vb2 and vb1 (K, 3); nn = (P, WA, G)).  Returns per region the pixels outside
    # [0, 1].
    P, WA, G = nn
    vb2, vs2, vb1, vs1, residual = c
    h = rows.shape[0]
    w = rows.shape[1] // 3
    nreg = P.shape[0]
    outside = np.zeros((h, nreg), dtype=np.int64)
    for i in nb.prange(h):
        row = rows[i]
        orow = out[i]
        for j in range(w):
            r = np.float64(row[3 * j])
            g = np.float64(row[3 * j + 1])
            b = np.float64(row[3 * j + 2])
            k = labels[i, j] - 1 if use_labels else 0
            if k < 0:
                orow[3 * j] = r
                orow[3 * j + 1] = g
                orow[3 * j + 2] = b
                continue
            al, be = nnls(r, g, b, P, WA, G, k)
            x0 = al * vb2[k, 0] + be * vs2[0]
            x1 = al * vb2[k, 1] + be * vs2[1]
            x2 = al * vb2[k, 2] + be * vs2[2]
            if residual:
                x0 += r - al * vb1[k, 0] - be * vs1[0]
                x1 += g - al * vb1[k, 1] - be * vs1[1]
                x2 += b - al * vb1[k, 2] - be * vs1[2]
            if min(x0, min(x1, x2)) < 0.0 or max(x0, max(x1, x2)) > 1.0:
                outside[i, k] += 1
            orow[3 * j] = x0
            orow[3 * j + 1] = x1
            orow[3 * j + 2] = x2
    return outside.sum(axis=0)


def body_pixels(rows, key, h: int, w: int, lo: float, hi: float, n_usable: int,
                fraction: float):
    """``R_B`` as a compact ``(M, 3)`` float64 array and its ``Σ v vᵀ`` ``(3, 3)``: the
    ``ceil(fraction·n)`` smallest keys (largest angles), ties taken in raster order, by a
    :data:`KEY_BINS`-bin histogram, one small partition and a gather."""
    nthreads = max(threads(), 1)
    want = max(int(np.ceil(fraction * n_usable)), 1)
    hist, scale = histogram(key, lo, hi, KEY_BINS, nthreads)
    cum = np.cumsum(hist.sum(axis=0))
    target = int(np.searchsorted(cum, want))
    below = int(cum[target - 1]) if target > 0 else 0
    vals = in_bin(key, lo, scale, KEY_BINS, target, np.ascontiguousarray(hist[:, target]))
    t = key.dtype.type(np.partition(vals, want - below - 1)[want - below - 1])
    below_rows, ties = row_counts(key, h, w, t)
    need = want - int(below_rows.sum())
    allowed = np.clip(need - (np.cumsum(ties) - ties), 0, ties)
    offsets = np.concatenate([[0], np.cumsum(below_rows + allowed)])
    rb = np.empty((int(offsets[-1]), 3))
    a = gather(rows, key, t, allowed, offsets, rb)
    return rb, np.array([[a[0], a[1], a[2]], [a[1], a[3], a[4]], [a[2], a[4], a[5]]])
