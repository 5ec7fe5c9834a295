"""CIEDE2000 between pairs of 8-bit sRGB colours (docs/architecture.md §Kernels): one loop from
the stored codes of two textures straight to ΔE00, with no CIELAB arrays of the image's size.

Each colour is decoded through the 256-entry IEC 61966-2-1 table of :mod:`.code_tables`, taken to
XYZ by the sRGB primaries' matrix (IEC 61966-2-1 eq. 3, :func:`showroom.colour.spaces.srgb_matrices`)
and to CIELAB relative to that matrix's own white (CIE 15:2004 eq. 8.1–8.3), as
:func:`showroom.colour.spaces.srgb_to_Lab` does; the difference is CIEDE2000 (CIE 142-2001,
kL = kC = kH = 1) in the form of Sharma, Wu and Dalal (2005) eq. 1–22, operation for operation
as colour-science's ``delta_E_CIE2000`` computes it (degrees, the same branches for a zero chroma
and the hue wrap-around), so the two agree to rounding (tests/test_kernel_ciede2000.py: Sharma's
34 pairs and random codes against colour-science).  No ``fastmath``: the branches compare
angles exactly.
"""

from __future__ import annotations

from functools import lru_cache

import numba as nb
import numpy as np

from ..colour.spaces import srgb_matrices
from .code_tables import decode_tables
from .jit import exact_inline, exact_jit, exact_serial

__all__ = ["lab_constants", "delta_E00_codes", "delta_E00_pairs"]

_DEG = 180.0 / np.pi  # numpy's degrees() and deg2rad() factors
_RAD = np.pi / 180.0
_POW25_7 = 25.0**7
_LAB_EPS = (24.0 / 116.0) ** 3  # CIE 15:2004 eq. 8.3's (6/29)³


@lru_cache(maxsize=1)
def lab_constants() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(decode, M, white)``: each 8-bit code's linear value, linear sRGB → XYZ and the XYZ of
    the sRGB white (RGB 1, 1, 1), read-only."""
    lin, _ = decode_tables(255)
    M, _ = srgb_matrices()
    white = M.sum(axis=1)
    for a in (M, white):
        a.flags.writeable = False
    return lin, M, white


@exact_inline
def _f(t):
    # CIE 15:2004 eq. 8.3: the cube root above (6/29)³, the linear segment below.
    if t > _LAB_EPS:
        return t ** (1.0 / 3.0)
    return (841.0 / 108.0) * t + 16.0 / 116.0


@exact_inline
def _lab(c0, c1, c2, lut, M, white):
    r = lut[c0]
    g = lut[c1]
    b = lut[c2]
    fx = _f((M[0, 0] * r + M[0, 1] * g + M[0, 2] * b) / white[0])
    fy = _f((M[1, 0] * r + M[1, 1] * g + M[1, 2] * b) / white[1])
    fz = _f((M[2, 0] * r + M[2, 1] * g + M[2, 2] * b) / white[2])
    return 116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)


@exact_inline
def _hue(a, b):
    # h' in degrees, [0, 360); 0 where a' = b = 0 (Sharma et al. eq. 4).
    if a == 0.0 and b == 0.0:
        return 0.0
    return (np.arctan2(b, a) * _DEG) % 360.0


@exact_inline
def _de00(L1, a1, b1, L2, a2, b2):
    # CIEDE2000, Sharma, Wu and Dalal (2005) eq. 1–22; kL = kC = kH = 1.
    C1 = np.hypot(a1, b1)
    C2 = np.hypot(a2, b2)
    Cb7 = ((C1 + C2) / 2.0) ** 7
    G = 0.5 * (1.0 - np.sqrt(Cb7 / (Cb7 + _POW25_7)))
    ap1 = (1.0 + G) * a1
    ap2 = (1.0 + G) * a2
    Cp1 = np.hypot(ap1, b1)
    Cp2 = np.hypot(ap2, b2)
    hp1 = _hue(ap1, b1)
    hp2 = _hue(ap2, b2)
    dL = L2 - L1
    dC = Cp2 - Cp1
    dh = hp2 - hp1
    CC = Cp1 * Cp2
    if CC == 0.0:  # eq. 10
        dh = 0.0
    elif dh > 180.0:
        dh -= 360.0
    elif dh < -180.0:
        dh += 360.0
    dH = 2.0 * np.sqrt(CC) * np.sin(dh / 2.0 * _RAD)
    Lb = (L1 + L2) / 2.0
    Cb = (Cp1 + Cp2) / 2.0
    hs = hp1 + hp2
    if CC == 0.0:  # eq. 14
        hb = hs
    elif abs(hp1 - hp2) <= 180.0:
        hb = hs / 2.0
    elif hs < 360.0:
        hb = (hs + 360.0) / 2.0
    else:
        hb = (hs - 360.0) / 2.0
    T = (1.0 - 0.17 * np.cos((hb - 30.0) * _RAD) + 0.24 * np.cos((2.0 * hb) * _RAD)
         + 0.32 * np.cos((3.0 * hb + 6.0) * _RAD) - 0.20 * np.cos((4.0 * hb - 63.0) * _RAD))
    dtheta = 30.0 * np.exp(-(((hb - 275.0) / 25.0) ** 2))
    Cb7p = Cb**7
    RC = 2.0 * np.sqrt(Cb7p / (Cb7p + _POW25_7))
    Lb2 = (Lb - 50.0) ** 2
    SL = 1.0 + (0.015 * Lb2) / np.sqrt(20.0 + Lb2)
    SC = 1.0 + 0.045 * Cb
    SH = 1.0 + 0.015 * Cb * T
    RT = -np.sin((2.0 * dtheta) * _RAD) * RC
    tl = dL / SL
    tc = dC / SC
    th = dH / SH
    return np.sqrt(tl * tl + tc * tc + th * th + RT * tc * th)


@exact_jit
def _codes_kernel(a, b, lut, M, white, out):
    # out[i] = ΔE00 between code triples a[i] and b[i]; 0 where they are equal.
    for i in nb.prange(a.shape[0]):
        if a[i, 0] == b[i, 0] and a[i, 1] == b[i, 1] and a[i, 2] == b[i, 2]:
            out[i] = 0.0
            continue
        L1, a1, b1 = _lab(a[i, 0], a[i, 1], a[i, 2], lut, M, white)
        L2, a2, b2 = _lab(b[i, 0], b[i, 1], b[i, 2], lut, M, white)
        out[i] = _de00(L1, a1, b1, L2, a2, b2)


@exact_serial
def _pairs_kernel(lab1, lab2, out):
    # out[i] = ΔE00 between CIELAB rows lab1[i] and lab2[i]; serial: a rendered region's pixels
    # (10⁴–10⁵) take milliseconds, and a caller in any thread is safe (kernels.jit.serial_copy)
    for i in range(lab1.shape[0]):
        out[i] = _de00(lab1[i, 0], lab1[i, 1], lab1[i, 2], lab2[i, 0], lab2[i, 1], lab2[i, 2])


@exact_serial
def _first_pairs(a, b, keys, slots, shift, pairs, pair_of):
    # One pass over the texels: pair_of[i] = the index in ``pairs`` of texel i's (a, b) colours,
    # -1 where they are equal, -2 where a[i]'s colour was first seen with another b (left to
    # the caller).  ``keys``/``slots`` (-1 at first; 2^(32 - shift) entries): a hash table,
    # open addressing with linear probing (Knuth's multiplicative hash, TAOCP vol. 3 §6.4), of
    # each a colour and the pair first seen with it.  Returns the number of pairs, or -1 where
    # the table would be more than half full (the caller retries with a larger one).
    size = keys.shape[0]
    n = 0
    for i in range(a.shape[0]):
        a0, a1, a2 = a[i, 0], a[i, 1], a[i, 2]
        b0, b1, b2 = b[i, 0], b[i, 1], b[i, 2]
        if a0 == b0 and a1 == b1 and a2 == b2:
            pair_of[i] = -1
            continue
        ka = (np.int64(a0) << 16) | (np.int64(a1) << 8) | np.int64(a2)
        h = ((ka * 2654435761) & 0xFFFFFFFF) >> shift
        s = -1
        while True:
            k = keys[h]
            if k == ka:
                s = slots[h]
                break
            if k < 0:
                if 2 * (n + 1) > size:
                    return -1
                keys[h] = ka
                slots[h] = n
                break
            h = (h + 1) & (size - 1)
        if s < 0:
            pairs[n, 0], pairs[n, 1], pairs[n, 2] = a0, a1, a2
            pairs[n, 3], pairs[n, 4], pairs[n, 5] = b0, b1, b2
            pair_of[i] = n
            n += 1
        elif pairs[s, 3] == b0 and pairs[s, 4] == b1 and pairs[s, 5] == b2:
            pair_of[i] = s
        else:
            pair_of[i] = -2
    return n


@exact_serial
def _spread(de, pair_of, out):
    # out[i] = de[pair_of[i]] where texel i is one of the pairs (unchanged texels stay 0).
    for i in range(pair_of.shape[0]):
        if pair_of[i] >= 0:
            out[i] = de[pair_of[i]]


def _distinct_de00(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """ΔE00 of each row pair of ``(N, 3)`` uint8 ``a``, ``b``, computed once per distinct pair
    (``np.unique`` of the two colours packed into 48 bits, the result spread back)."""
    ka = a.astype(np.int64)
    kb = b.astype(np.int64)
    keys = ((ka[:, 0] << 40) | (ka[:, 1] << 32) | (ka[:, 2] << 24) | (kb[:, 0] << 16)
            | (kb[:, 1] << 8) | kb[:, 2])
    distinct, inverse = np.unique(keys, return_inverse=True)
    shifts = np.array([40, 32, 24, 16, 8, 0])
    codes = ((distinct[:, None] >> shifts) & 0xFF).astype(np.uint8)
    lut, M, white = lab_constants()
    de = np.empty(distinct.size)
    _codes_kernel(np.ascontiguousarray(codes[:, :3]), np.ascontiguousarray(codes[:, 3:]), lut,
                  M, white, de)
    return de[inverse.reshape(-1)]


def delta_E00_codes(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """CIEDE2000 between 8-bit sRGB colours ``a`` and ``b`` (``(N, 3)`` uint8, D65, 2°): the
    ΔE00 of their CIELAB values as :func:`showroom.colour.spaces.srgb_to_Lab` gives them;
    exactly 0 where they are equal.

    The changed pairs are computed once per distinct pair, and found in one pass over the
    texels (a hash table of each first colour and the pair it first came in): a recoloured
    texture holds few distinct pairs (the shoe's knit recoloured: 14.6 thousand among 1.4
    million changed texels), and a recolouring maps each colour of its region to one colour,
    so the table finds them all (0.05 s for the shoe's 2048² atlas, where ``np.unique`` of the
    packed pairs took 0.45 s: its sort).  A colour that comes with several others (texels
    recoloured apart) has its pairs made distinct by ``np.unique``, as every pair was before."""
    a = np.ascontiguousarray(a)
    b = np.ascontiguousarray(b)
    if a.dtype != np.uint8 or b.dtype != np.uint8 or a.shape != b.shape or a.ndim != 2 \
            or a.shape[1] != 3:
        raise ValueError(f"a {a.dtype}{a.shape} and b {b.dtype}{b.shape} must be (N, 3) uint8")
    out = np.zeros(a.shape[0])
    if a.shape[0] == 0:
        return out
    pairs = np.empty((a.shape[0], 6), np.uint8)
    pair_of = np.empty(a.shape[0], np.int32 if a.shape[0] < 2**31 else np.int64)
    bits, n = 16, -1
    while n < 0:  # a table of 2^bits colours, made larger where they are more
        keys = np.full(1 << bits, -1, np.int64)
        n = _first_pairs(a, b, keys, np.empty(1 << bits, np.int64), 32 - bits, pairs, pair_of)
        bits += 2
    if n:
        lut, M, white = lab_constants()
        de = np.empty(n)
        _codes_kernel(np.ascontiguousarray(pairs[:n, :3]), np.ascontiguousarray(pairs[:n, 3:]),
                      lut, M, white, de)
        _spread(de, pair_of, out)
    rest = np.flatnonzero(pair_of == -2)
    if rest.size:
        out[rest] = _distinct_de00(a[rest], b[rest])
    return out


def delta_E00_pairs(lab1: np.ndarray, lab2: np.ndarray) -> np.ndarray:
    """CIEDE2000 between CIELAB rows ``(N, 3)`` (kL = kC = kH = 1), as colour-science's
    ``delta_E_CIE2000`` computes it (module docstring) without its array temporaries: the
    region ΔE of the cross-validation routes (:func:`showroom.validate.crossval_product.
    region_delta_e`), one loop in the calling thread."""
    lab1 = np.ascontiguousarray(lab1, np.float64)
    lab2 = np.ascontiguousarray(lab2, np.float64)
    if lab1.shape != lab2.shape or lab1.ndim != 2 or lab1.shape[1] != 3:
        raise ValueError(f"lab1 {lab1.shape} and lab2 {lab2.shape} must be (N, 3)")
    out = np.empty(lab1.shape[0])
    _pairs_kernel(lab1, lab2, out)
    return out
