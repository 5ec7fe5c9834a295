"""8-bit images through a table of the colours they hold (docs/architecture.md §Kernels).

Every method whose new pixel depends on the pixel only through its colour (and on region-wide
statistics that are sums over colours) can be computed once per distinct colour: one pass counts
the region's colours into a table over all 2²⁴ keys ``r | g<<8 | b<<16`` (64 MB per chunk of rows,
at most four chunks), the statistics and the new codes are computed per colour (each weighted by
its count), and a second pass looks each pixel's new codes up in the same table.  A 24-Mpix texture
holds thousands to a few million colours (the tiled wicker: 7 499), so the per-colour work is small
beside the two passes.  The passes over a whole (unmasked) image read it as 32-bit words, three for
four pixels, whose bytes are the keys as they lie in memory; the count notes each key the first time
its count leaves 0, so no scan of the tables finds them; and the tables are kept by the process and
cleared only where a call wrote (:class:`CountTables`), since zeroing 2²⁴ counts costs more than the
count itself.

This module owns the count (:func:`counted_colours`, :func:`colour_counts`), the look-up
(:func:`lookup_codes`) and the per-colour kernels of the interreflection method
(:func:`colour_m_histogram`, :func:`synthesise_colour_codes`); the methods that use them are in
:mod:`showroom.texture.fused_interreflection` and :mod:`showroom.texture.fused_linear`.
"""

from __future__ import annotations

import sys
import threading
from contextlib import contextmanager

import numba as nb
import numpy as np

from .code_tables import ShiftedCodes, decode_tables, encode_tables, table_code
from .jit import inline, jit, serial, serial_copy, threads
from .layout import as_rows, mask_args


@inline
def note(c, kl, nk, key):
    # Count one pixel of colour `key`; a key whose count was 0 is new to this chunk and is noted
    # in its key list (the tables come zeroed).  Returns the chunk's key count.
    old = c[key]
    c[key] = old + 1
    if old == 0:
        kl[nk] = key
        return nk + 1
    return nk


@jit
def count_masked(rows, mask, counts, keylists, nkeys):
    # 8-bit: counts of each colour (key r | g<<8 | b<<16) over the mask, one table of 2²⁴ per
    # chunk of rows, and each chunk's keys in the order first seen.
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
                    nk = note(c, kl, nk, np.intp(row[3 * j]) | (np.intp(row[3 * j + 1]) << 8)
                              | (np.intp(row[3 * j + 2]) << 16))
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
                nk = note(c, kl, nk, key)
        if ch == nchunks - 1:
            for p in range(4 * groups, flat.shape[0] // 3):
                nk = note(c, kl, nk, np.intp(flat[3 * p]) | (np.intp(flat[3 * p + 1]) << 8)
                          | (np.intp(flat[3 * p + 2]) << 16))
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


def _colour_mhist(keys, cnt, gt, pt, nbins, nchunks):
    # The g-weighted m histogram of kernels.interreflection.mhist over the distinct colours, each
    # weighted by its count; pos in float64.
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


def _colour_synth(keys, cnt, lv, W, b, codes, table, nchunks):
    # kernels.interreflection.synth's codes for each distinct colour, packed r | g<<8 | b<<16
    # into table[key]; returns the region's clipped pixel count (each colour weighted by its
    # count); codes: the ShiftedCodes of float64 log U.
    k_all = keys.shape[0]
    fs = codes.scale
    last = np.float64(codes.lut.shape[0] - 1)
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
            k0 = np.intp(table_code(u0, np.intp(min(max(u0 * fs, 0.0), last)), codes))
            k1 = np.intp(table_code(u1, np.intp(min(max(u1 * fs, 0.0), last)), codes))
            k2 = np.intp(table_code(u2, np.intp(min(max(u2 * fs, 0.0), last)), codes))
            table[key] = np.uint32(k0 | (k1 << 8) | (k2 << 16))
        bad[ch] = rc
    return bad.sum()


colour_mhist = jit(_colour_mhist)
colour_synth = jit(_colour_synth)
colour_mhist_serial = serial_copy(_colour_mhist)
colour_synth_serial = serial_copy(_colour_synth)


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


@serial
def scatter_codes(flat, where, which, packed):
    # flat: an 8-bit RGB image's bytes; the texel at flat index where[i] takes the packed codes
    # packed[which[i]] (r | g<<8 | b<<16): a region's texels only, the others untouched.
    for i in range(where.shape[0]):
        o = 3 * np.intp(where[i])
        v = packed[which[i]]
        flat[o] = np.uint8(v & 255)
        flat[o + 1] = np.uint8((v >> 8) & 255)
        flat[o + 2] = np.uint8(v >> 16)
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


class CountTables:
    """The count tables of one call, zero where they were not written.

    One 64 MB table of counts per chunk (at most four; uint32: < 2³² pixels a chunk) and each
    chunk's keys in the order first seen.  Zeroing 2²⁴ counts a chunk costs more than counting a
    24-Mpix image's colours, so a process keeps one set (:func:`borrow_tables`) and, after a
    call, zeroes only the entries the call wrote: the keys it found.  About 64 MB a chunk stay
    allocated once an 8-bit image large enough for this path has been recoloured.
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


_POOL: list[CountTables] = []
_POOL_LOCK = threading.Lock()


@contextmanager
def borrow_tables(nchunks: int):
    """A zeroed :class:`CountTables` of ``nchunks``: the process's kept set where it is free (a
    concurrent call gets a new one), cleared and kept again after use."""
    with _POOL_LOCK:
        tables = next((t for t in _POOL if t.counts.shape[0] == nchunks), None)
        if tables is not None:
            _POOL.remove(tables)
    if tables is None:
        tables = CountTables(nchunks)
    try:
        yield tables
    finally:
        tables.clear()
        with _POOL_LOCK:
            if not _POOL:
                _POOL.append(tables)


def as_words(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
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
    r = as_rows(src)
    if src.dtype != np.uint8:
        raise ValueError("colour_counts takes an 8-bit image!")
    m, use = mask_args(src.shape, mask)
    nchunks = max(1, min(r.shape[0], threads(), 4))
    with borrow_tables(nchunks) as t:
        words = None if use else as_words(r)
        if words is None:
            if not use:
                m = np.ones(src.shape[:2], dtype=np.bool_)
            count_masked(r, m, t.counts, t.keylists, t.nkeys)
        else:
            count_words(*words, t.counts, t.keylists, t.nkeys)
        keys, cnt = merge_colours(t.counts, t.keylists, t.nkeys)
        yield keys, cnt, t.counts[0]


def colour_counts(src: np.ndarray, mask: np.ndarray | None = None):
    """``(keys, counts)`` of an 8-bit image: the colours present in the region as keys
    ``r | g<<8 | b<<16``, ascending, and how many pixels have each."""
    with counted_colours(src, mask) as (keys, cnt, _):
        order = np.argsort(keys)
        return keys[order], cnt[order]


def key_codes(keys: np.ndarray) -> np.ndarray:
    """``(3, K)``: the red, green and blue codes of colour keys ``r | g<<8 | b<<16``."""
    return np.stack([keys & 255, (keys >> 8) & 255, keys >> 16])


def lookup_codes(src, mask, table) -> np.ndarray:
    """Each region pixel's new codes from ``table`` (packed as its key), the pixel outside."""
    r = as_rows(src)
    m, use = mask_args(src.shape, mask)
    out = np.empty_like(r)
    words = None if use else as_words(r)
    if words is None:
        lookup_masked(r, m if use else np.ones(src.shape[:2], dtype=np.bool_), table, out)
    else:
        out_words = as_words(out)
        assert out_words is not None  # out is laid out as r is
        lookup_words(*words, table, *out_words)
    return out.reshape(src.shape)


def _colour_chunks(keys: np.ndarray) -> int:
    # Threads only for many colours (see jit.serial_copy): one per 65 536 colours.
    return max(1, min(threads(), len(keys) // 65536))


def colour_m_histogram(keys, cnt, gt, pt, nbins: int) -> np.ndarray:
    """``(nbins, 2)``: the g-weighted m histogram over colours ``keys`` with pixel counts ``cnt``;
    ``gt``, ``pt`` ``(3, 256)``: each channel code's factor of g and share of the bin position
    (as for :func:`showroom.kernels.interreflection.mhist`), in float64."""
    nchunks = _colour_chunks(keys)
    kernel = colour_mhist if nchunks > 1 else colour_mhist_serial
    acc = kernel(keys, cnt, np.ravel(gt), np.ravel(pt), nbins, nchunks)
    return acc.reshape(nchunks, nbins, 2).sum(axis=0)


def synthesise_colour_codes(keys, cnt, W, b, table) -> int:
    """The codes of ``U_n = exp(Σ_k W_nk·log V_k + b_n)`` for each colour in ``keys`` (float64,
    as :func:`showroom.kernels.interreflection.synthesise_codes`), written packed into
    ``table[key]``; returns the region's pixels with ``U > 1`` in a channel (counts ``cnt``)."""
    _, lv = decode_tables(255)
    lut, thr, lo, scale = encode_tables(255)
    shifted = np.append(np.asarray(b, np.float64) - lo, -lo)  # u = log U − lo
    nchunks = _colour_chunks(keys)
    kernel = colour_synth if nchunks > 1 else colour_synth_serial
    return int(kernel(keys, cnt, lv, np.asarray(W, np.float64), shifted,
                      ShiftedCodes(lut, thr - lo, scale), table, nchunks))
