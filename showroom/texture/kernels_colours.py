"""Recolouring an 8-bit image through a table of the colours it holds.

Every method whose new pixel depends on the pixel only through its colour (and on region-wide
statistics that are sums over colours) can be computed once per distinct colour: one pass counts
the region's colours into a table over all 2²⁴ keys ``r | g<<8 | b<<16`` (64 MB per chunk of rows,
at most four chunks), the statistics and the new codes are computed per colour (each weighted by
its count), and a second pass looks each pixel's new codes up in the same table.  A 24-Mpix texture
holds thousands to a few million colours (the tiled wicker: 7 499), so the per-colour work is small
beside the two passes.  The passes over a whole (unmasked) image read it as 32-bit words, three for
four pixels, whose bytes are the keys as they lie in memory; the count notes each key the first time
its count leaves 0, so no scan of the tables finds them; and the tables are kept by the process and
cleared only where a call wrote (:class:`_Tables`), since zeroing 2²⁴ counts costs more than the
count itself.  Two methods take this path from :data:`COLOUR_TABLE_MIN_PIXELS`:

* ``interreflection`` (:func:`recolour_interreflection_colours`): the code histograms, the
  constant test, the m histogram and the new codes of
  :mod:`showroom.texture.kernels_interreflection`, per colour;
* ``linear`` (:func:`recolour_linear_colours`): ``U = α·S``, ``α = Y/mean(Y)``
  (:func:`showroom.texture.mapping.map_linear`), the float reference's float64 arithmetic per
  colour, so its codes are ``rint(255·encode(U))`` as the reference's (equal up to float rounding
  at a threshold).
"""

from __future__ import annotations

import sys
import threading
import types
from contextlib import contextmanager

import numpy as np

from ..colour.targets import ColourTarget
from ..colour.encoding import srgb_encode
from ..shading import (
    Y_LINEAR_SRGB,
    interreflection_matrix,
    require_luminance,
    solve_body_with_ridge,
)
from .kernels import _mask_args, _rows, parallel_jit
from .kernels_interreflection import (
    COLOUR_TABLE_MIN_PIXELS,
    _decode_tables,
    _encode_tables,
    _resolve_target,
    _threads,
    body_from_m_histogram,
    coefficient_range,
    histogram_statistics,
    m_bins,
)
from .mapping import RIDGE, MappingResult, require_pixels, require_texture

__all__ = [
    "COLOUR_TABLE_MIN_PIXELS",
    "colour_counts",
    "counted_colours",
    "recolour_interreflection_colours",
    "recolour_linear_colours",
]

_KERNELS: dict[str, object] = {}


def _compile():
    """The per-colour numba kernels (compiled on first use, cached on disk by numba)."""
    if _KERNELS:
        return _KERNELS
    import numba as nb

    jit = parallel_jit()

    @jit
    def count_masked(rows, mask, counts, keylists, nkeys):
        # 8-bit: counts of each colour (key r | g<<8 | b<<16) over the mask, one table of 2²⁴ per
        # chunk of rows, and each chunk's keys in the order first seen (a key is new where its
        # count was 0: the tables come zeroed).
        h = rows.shape[0]
        w = rows.shape[1] // 3
        nchunks = counts.shape[0]
        for ch in nb.prange(nchunks):
            c = counts[ch]
            kl = keylists[ch]
            nk = 0
            for i in range(ch * h // nchunks, (ch + 1) * h // nchunks):
                row = rows[i]
                for j in range(w):
                    if mask[i, j]:
                        key = (np.intp(row[3 * j]) | (np.intp(row[3 * j + 1]) << 8)
                               | (np.intp(row[3 * j + 2]) << 16))
                        old = c[key]
                        c[key] = old + 1
                        if old == 0:
                            kl[nk] = key
                            nk += 1
            nkeys[ch] = nk
        return 0

    @jit
    def count_words(flat, words, counts, keylists, nkeys):
        # The same over a whole image read as little-endian 32-bit words: three words hold four
        # pixels, whose keys are their bytes as they lie in memory (a third of the loads of a
        # byte a channel); the last chunk takes the 0–3 pixels past the whole words.
        nchunks = counts.shape[0]
        groups = words.shape[0] // 3
        for ch in nb.prange(nchunks):
            c = counts[ch]
            kl = keylists[ch]
            nk = 0
            for g in range(ch * groups // nchunks, (ch + 1) * groups // nchunks):
                a = np.intp(words[3 * g])
                b = np.intp(words[3 * g + 1])
                d = np.intp(words[3 * g + 2])
                for key in (a & 0xFFFFFF, (a >> 24) | ((b & 0xFFFF) << 8),
                            (b >> 16) | ((d & 0xFF) << 16), d >> 8):
                    old = c[key]
                    c[key] = old + 1
                    if old == 0:
                        kl[nk] = key
                        nk += 1
            if ch == nchunks - 1:
                for p in range(4 * groups, flat.shape[0] // 3):
                    key = (np.intp(flat[3 * p]) | (np.intp(flat[3 * p + 1]) << 8)
                           | (np.intp(flat[3 * p + 2]) << 16))
                    old = c[key]
                    c[key] = old + 1
                    if old == 0:
                        kl[nk] = key
                        nk += 1
            nkeys[ch] = nk
        return 0

    @jit
    def merge_colours(counts, keylists, nkeys):
        # The region's keys (the first chunk's, then each later chunk's not seen before) with
        # their counts summed over the chunks.
        nch = counts.shape[0]
        keys = np.empty(nkeys.sum(), dtype=np.int64)
        cnt = np.empty(nkeys.sum(), dtype=np.int64)
        at = 0
        for ch in range(nch):
            kl = keylists[ch]
            for t in range(nkeys[ch]):
                key = kl[t]
                seen = False
                for e in range(ch):
                    seen = seen or counts[e, key] != 0
                if seen:
                    continue
                s = 0
                for e in range(ch, nch):
                    s += counts[e, key]
                keys[at] = key
                cnt[at] = s
                at += 1
        return keys[:at], cnt[:at]

    def colour_mhist(keys, cnt, gt, pt, nbins, nchunks):
        # The g-weighted m histogram of mhist over the distinct colours, each weighted by its
        # count; pos in float64.
        k_all = keys.shape[0]
        acc = np.zeros((nchunks, 2 * nbins), dtype=np.float64)
        last = nbins - 1
        for ch in nb.prange(nchunks):
            a = acc[ch]
            for t in range(ch * k_all // nchunks, (ch + 1) * k_all // nchunks):
                key = keys[t]
                c0 = key & 255
                c1 = 256 + ((key >> 8) & 255)
                c2 = 512 + (key >> 16)
                g = gt[c0] * gt[c1] * gt[c2] * np.float64(cnt[t])
                pos = pt[c0] + pt[c1] + pt[c2]
                k = min(max(np.intp(pos), 0), last)
                a[2 * k] += g
                a[2 * k + 1] += g * (pos - k - 0.5)
        return acc

    def colour_synth(keys, cnt, lv, W, b, lut, scale, thr, table, nchunks):
        # synth's codes for each distinct colour, packed r | g<<8 | b<<16 into table[key];
        # returns the region's clipped pixel count (each colour weighted by its count).
        k_all = keys.shape[0]
        fs = scale
        last = np.float64(lut.shape[0] - 1)
        one = b[3]
        bad = np.zeros(nchunks, dtype=np.int64)
        for ch in nb.prange(nchunks):
            rc = 0
            for t in range(ch * k_all // nchunks, (ch + 1) * k_all // nchunks):
                key = keys[t]
                l0 = lv[key & 255]
                l1 = lv[(key >> 8) & 255]
                l2 = lv[key >> 16]
                u0 = W[0, 0] * l0 + W[0, 1] * l1 + W[0, 2] * l2 + b[0]
                u1 = W[1, 0] * l0 + W[1, 1] * l1 + W[1, 2] * l2 + b[1]
                u2 = W[2, 0] * l0 + W[2, 1] * l1 + W[2, 2] * l2 + b[2]
                if max(u0, max(u1, u2)) > one:
                    rc += cnt[t]
                k0 = np.intp(lut[np.intp(min(max(u0 * fs, 0.0), last))])
                k1 = np.intp(lut[np.intp(min(max(u1 * fs, 0.0), last))])
                k2 = np.intp(lut[np.intp(min(max(u2 * fs, 0.0), last))])
                k0 += 1 if u0 >= thr[k0 + 1] else 0
                k1 += 1 if u1 >= thr[k1 + 1] else 0
                k2 += 1 if u2 >= thr[k2 + 1] else 0
                table[key] = np.uint32(k0 | (k1 << 8) | (k2 << 16))
            bad[ch] = rc
        return bad.sum()

    @jit
    def lookup_masked(rows, mask, table, out):
        # out = the packed codes of each pixel's colour inside the mask, the pixel outside it.
        h = rows.shape[0]
        w = rows.shape[1] // 3
        for i in nb.prange(h):
            row = rows[i]
            orow = out[i]
            mrow = mask[i]
            for j in range(w):
                if mrow[j]:
                    v = table[np.intp(row[3 * j]) | (np.intp(row[3 * j + 1]) << 8)
                              | (np.intp(row[3 * j + 2]) << 16)]
                    orow[3 * j] = np.uint8(v & 255)
                    orow[3 * j + 1] = np.uint8((v >> 8) & 255)
                    orow[3 * j + 2] = np.uint8(v >> 16)
                else:
                    orow[3 * j] = row[3 * j]
                    orow[3 * j + 1] = row[3 * j + 1]
                    orow[3 * j + 2] = row[3 * j + 2]
        return 0

    @jit
    def lookup_words(flat, words, table, out_flat, out_words):
        # The whole image as 32-bit words (see count_words): four pixels' new codes packed into
        # three output words, in blocks of 8 192 words for the threads.
        groups = words.shape[0] // 3
        block = 8192
        for blk in nb.prange((groups + block - 1) // block):
            for g in range(blk * block, min(groups, (blk + 1) * block)):
                a = np.intp(words[3 * g])
                b = np.intp(words[3 * g + 1])
                d = np.intp(words[3 * g + 2])
                v0 = np.intp(table[a & 0xFFFFFF])
                v1 = np.intp(table[(a >> 24) | ((b & 0xFFFF) << 8)])
                v2 = np.intp(table[(b >> 16) | ((d & 0xFF) << 16)])
                v3 = np.intp(table[d >> 8])
                out_words[3 * g] = np.uint32((v0 | (v1 << 24)) & 0xFFFFFFFF)
                out_words[3 * g + 1] = np.uint32(((v1 >> 8) | (v2 << 16)) & 0xFFFFFFFF)
                out_words[3 * g + 2] = np.uint32(((v2 >> 16) | (v3 << 8)) & 0xFFFFFFFF)
        for p in range(4 * groups, flat.shape[0] // 3):
            v = table[np.intp(flat[3 * p]) | (np.intp(flat[3 * p + 1]) << 8)
                      | (np.intp(flat[3 * p + 2]) << 16)]
            out_flat[3 * p] = np.uint8(v & 255)
            out_flat[3 * p + 1] = np.uint8((v >> 8) & 255)
            out_flat[3 * p + 2] = np.uint8(v >> 16)
        return 0

    def serial(f):
        # The per-colour kernels also as plain loops, for few colours: entering a parallel
        # region waits for every worker thread, up to a scheduler time slice (~20 ms measured)
        # on a machine whose cores are busy, far more than the work.
        g = types.FunctionType(f.__code__, f.__globals__, f.__name__ + "_serial", f.__defaults__,
                               f.__closure__)
        g.__qualname__ = f.__qualname__ + "_serial"
        return nb.njit(fastmath=True, cache=True, error_model="numpy")(g)

    _KERNELS.update(
        count_masked=count_masked, count_words=count_words, merge_colours=merge_colours,
        colour_mhist=jit(colour_mhist), colour_synth=jit(colour_synth),
        colour_mhist_serial=serial(colour_mhist), colour_synth_serial=serial(colour_synth),
        lookup_masked=lookup_masked, lookup_words=lookup_words,
    )
    return _KERNELS


class _Tables:
    """The count tables of one call, zero where they were not written.

    One 64 MB table of counts per chunk (at most four; uint32: < 2³² pixels a chunk) and each
    chunk's keys in the order first seen.  Zeroing 2²⁴ counts a chunk costs more than counting a
    24-Mpix image's colours, so a process keeps one set (:func:`_borrow`) and, after a call,
    zeroes only the entries the call wrote: the keys it found.  About 64 MB a chunk stay
    allocated once an 8-bit image from :data:`COLOUR_TABLE_MIN_PIXELS` has been recoloured.
    """

    def __init__(self, nchunks: int):
        # numpy asks the kernel for huge pages on arrays this large; np.empty's key lists are
        # committed only where written.
        self.counts = np.zeros((nchunks, 1 << 24), dtype=np.uint32)
        self.keylists = np.empty((nchunks, 1 << 24), dtype=np.int32)
        self.nkeys = np.zeros(nchunks, dtype=np.int64)

    def clear(self) -> None:
        for ch in range(self.counts.shape[0]):
            written = self.keylists[ch, : self.nkeys[ch]]
            self.counts[ch, written] = 0
            self.counts[0, written] = 0  # the first table carries the new codes too
        self.nkeys[:] = 0


_POOL: list[_Tables] = []
_POOL_LOCK = threading.Lock()


@contextmanager
def _borrow(nchunks: int):
    """A zeroed :class:`_Tables` of ``nchunks``: the process's kept set where it is free (a
    concurrent call gets a new one), cleared and kept again after use."""
    with _POOL_LOCK:
        tables = next((t for t in _POOL if t.counts.shape[0] == nchunks), None)
        if tables is not None:
            _POOL.remove(tables)
    if tables is None:
        tables = _Tables(nchunks)
    try:
        yield tables
    finally:
        tables.clear()
        with _POOL_LOCK:
            if not _POOL:
                _POOL.append(tables)


def _words(rows: np.ndarray):
    """``(flat, words)``: the image's bytes and its first ``12·⌊N/4⌋`` bytes as little-endian
    uint32 words, or ``None`` where the bytes are not 4-byte aligned or the machine is big-endian."""
    flat = rows.reshape(-1)
    whole = flat.shape[0] // 12 * 12
    if flat.ctypes.data % 4 or sys.byteorder != "little":
        return None
    return flat, flat[:whole].view(np.uint32)


@contextmanager
def counted_colours(src: np.ndarray, mask: np.ndarray | None = None):
    """``(keys, counts, table)`` of an 8-bit image, for the length of a ``with`` block: the
    colours present in the region as keys ``r | g<<8 | b<<16`` (in the order first seen), how
    many pixels have each, and a dense table over all 2²⁴ keys that is free for a value per key
    in ``keys`` (the recolour functions write the new codes there); it is cleared on exit."""
    rows = _rows(src)
    if src.dtype != np.uint8:
        raise ValueError("colour_counts takes an 8-bit image!")
    m, use = _mask_args(src.shape, mask)
    k = _compile()
    nchunks = max(1, min(rows.shape[0], _threads(), 4))
    with _borrow(nchunks) as t:
        words = None if use else _words(rows)
        if words is None:
            if not use:
                m = np.ones(src.shape[:2], dtype=np.bool_)
            k["count_masked"](rows, m, t.counts, t.keylists, t.nkeys)
        else:
            k["count_words"](*words, t.counts, t.keylists, t.nkeys)
        keys, cnt = k["merge_colours"](t.counts, t.keylists, t.nkeys)
        yield keys, cnt, t.counts[0]


def colour_counts(src: np.ndarray, mask: np.ndarray | None = None):
    """``(keys, counts)`` of an 8-bit image: the colours present in the region as keys
    ``r | g<<8 | b<<16``, ascending, and how many pixels have each."""
    with counted_colours(src, mask) as (keys, cnt, _):
        order = np.argsort(keys)
        return keys[order], cnt[order]


def _key_codes(keys: np.ndarray) -> np.ndarray:
    return np.stack([keys & 255, (keys >> 8) & 255, keys >> 16])  # (3, K)


def _lookup(src, mask, table) -> np.ndarray:
    """Each region pixel's new codes from ``table`` (packed as its key), the pixel outside."""
    rows = _rows(src)
    m, use = _mask_args(src.shape, mask)
    out = np.empty_like(rows)
    k = _compile()
    words = None if use else _words(rows)
    if words is None:
        k["lookup_masked"](rows, m if use else np.ones(src.shape[:2], dtype=np.bool_), table, out)
    else:
        k["lookup_words"](*words, table, *_words(out))
    return out.reshape(src.shape)


def recolour_interreflection_colours(src, target: ColourTarget, mask=None,
                                     ridge: float = RIDGE) -> MappingResult:
    """8-bit images: every step but the count and the final lookup on the distinct colours.

    One pass counts the region's colours into a table over all 2²⁴ keys; the code histograms,
    the constant test, the m histogram and the new codes are then computed once per distinct
    colour (a 24-Mpix texture holds thousands to a few million), and a second pass looks each
    pixel's new colour up in the same table.  The arithmetic per colour is the three-pass path's
    in float64, so the codes are those of :func:`synthesise_codes` on the same body colour.
    """
    with counted_colours(src, mask) as (keys, cnt, table):
        return _interreflection(src, mask, target, ridge, keys, cnt, table)


def _interreflection(src, mask, target, ridge, keys, cnt, table) -> MappingResult:
    n = int(cnt.sum())
    require_pixels(n)
    codes = _key_codes(keys)
    weights = cnt.astype(np.float64)  # exact: counts < 2⁵³
    hist = np.stack([np.rint(np.bincount(c, weights=weights, minlength=256)).astype(np.int64)
                     for c in codes])
    _, mean_lv, mean_enc, mean_lin = histogram_statistics(hist)
    lin, lv = _decode_tables(255)
    y = Y_LINEAR_SRGB @ lin[codes]  # linear luminance of each colour
    mean_y = weights @ y / n
    require_texture(np.sqrt(weights @ (y - mean_y) ** 2 / n))  # mapping's test, exactly
    t_enc, t_lin, in_gamut, notes = _resolve_target(target, mean_enc, mean_lin)
    k = _compile()
    nchunks = max(1, min(_threads(), len(keys) // 65536))
    which = "" if nchunks > 1 else "_serial"

    def solve(r):
        P, q = interreflection_matrix(np.exp(mean_lv), r)
        lo, hi = coefficient_range(hist, P, q)
        nbins = m_bins(lo[1], hi[1])
        width = (hi[1] - lo[1]) / nbins if hi[1] > lo[1] else 1.0
        gt = np.exp(P[0][:, None] * lv[None, :] + np.array([q[0] - hi[0], 0.0, 0.0])[:, None])
        pt = P[1][:, None] * lv[None, :] / width
        pt[0] += (q[1] - lo[1]) / width
        acc = k["colour_mhist" + which](keys, cnt, gt.ravel(), pt.ravel(), nbins, nchunks)
        acc = acc.reshape(nchunks, nbins, 2).sum(axis=0)
        centres = lo[1] + (np.arange(nbins) + 0.5) * width
        return P, q, body_from_m_histogram(centres, acc[:, 0], acc[:, 1] * width, n, t_lin,
                                           hi[0])

    P, q, body = solve_body_with_ridge(solve, ridge, notes)
    ls = np.log(np.maximum(body, np.finfo(np.float64).tiny))  # as interreflection_synthesise
    W = P[0][None, :] + ls[:, None] * P[1][None, :]
    b = q[0] + ls * q[1]
    lut, thr, lo, scale = _encode_tables(255)
    shifted = np.append(b - lo, -lo)  # as synthesise_codes: u = log U − lo
    clipped = k["colour_synth" + which](keys, cnt, lv, W, shifted, lut, scale, thr - lo, table,
                                        nchunks)
    return MappingResult(_lookup(src, mask, table), "interreflection", int(clipped), n, t_enc,
                         in_gamut, notes)


def recolour_linear_colours(src: np.ndarray, target: ColourTarget,
                            mask: np.ndarray | None = None) -> MappingResult:
    """The ``linear`` mapping of an 8-bit sRGB image ``(H, W, 3)`` (``mask`` or all): the body
    term with β = 0 in linear light, ``U = α·S``, ``α = Y/mean(Y)`` (the chapter's eq. 6.10 with
    β = 0; :func:`showroom.texture.mapping.map_linear`), computed once per distinct colour.

    Same result as :func:`showroom.texture.mapping.recolour` with ``method="linear"`` followed by
    ``rint(255·v)``: equal codes up to float rounding at a threshold, the same clipped count and
    target colour.
    """
    if src.dtype != np.uint8:
        raise ValueError("recolour_linear_colours takes an 8-bit image!")
    with counted_colours(src, mask) as (keys, cnt, table):
        return _linear(src, mask, target, keys, cnt, table)


def _linear(src, mask, target, keys, cnt, table) -> MappingResult:
    n = int(cnt.sum())
    require_pixels(n)
    codes = _key_codes(keys)
    weights = cnt.astype(np.float64)
    lin, _ = _decode_tables(255)
    colours = lin[codes].T  # (K, 3) linear RGB of each colour
    y = colours @ Y_LINEAR_SRGB
    mean_y = weights @ y / n
    require_texture(np.sqrt(weights @ (y - mean_y) ** 2 / n))  # mapping's test, exactly
    require_luminance(mean_y)
    mean_enc = weights @ (codes.T / 255.0) / n
    mean_lin = weights @ colours / n
    t_enc, t_lin, in_gamut, notes = _resolve_target(target, mean_enc, mean_lin)
    u = (y / mean_y)[:, None] * np.asarray(t_lin, dtype=np.float64)[None, :]
    clipped = int(weights[(u > 1.0).any(axis=1)].sum())
    new = np.rint(np.clip(srgb_encode(u), 0.0, 1.0) * 255.0).astype(np.uint32)
    table[keys] = new[:, 0] | (new[:, 1] << 8) | (new[:, 2] << 16)
    out = _lookup(src, mask, table)
    return MappingResult(out, "linear", clipped, n, t_enc, in_gamut, notes)
