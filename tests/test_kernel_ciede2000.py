"""The fused CIEDE2000 kernel (showroom.kernels.ciede2000) against Sharma, Wu & Dalal (2005)
and colour-science's delta_E_CIE2000 over colour-science's own sRGB → CIELAB."""

from __future__ import annotations

import colour
import numpy as np
import pytest

from showroom.kernels.ciede2000 import delta_E00_codes, delta_E00_pairs

# Sharma, Wu & Dalal (2005), "The CIEDE2000 colour-difference formula: implementation notes,
# supplementary test data, and mathematical observations", Table 1: all 34 pairs.
SHARMA_1 = [
    (50.0, 2.6772, -79.7751), (50.0, 3.1571, -77.2803), (50.0, 2.8361, -74.0200),
    (50.0, -1.3802, -84.2814), (50.0, -1.1848, -84.8006), (50.0, -0.9009, -85.5211),
    (50.0, 0.0, 0.0), (50.0, -1.0, 2.0), (50.0, 2.49, -0.001), (50.0, 2.49, -0.001),
    (50.0, 2.49, -0.001), (50.0, 2.49, -0.001), (50.0, -0.001, 2.49), (50.0, -0.001, 2.49),
    (50.0, -0.001, 2.49), (50.0, 2.5, 0.0), (50.0, 2.5, 0.0), (50.0, 2.5, 0.0), (50.0, 2.5, 0.0),
    (50.0, 2.5, 0.0), (50.0, 2.5, 0.0), (50.0, 2.5, 0.0), (50.0, 2.5, 0.0), (50.0, 2.5, 0.0),
    (60.2574, -34.0099, 36.2677), (63.0109, -31.0961, -5.8663), (61.2901, 3.7196, -5.3901),
    (35.0831, -44.1164, 3.7933), (22.7233, 20.0904, -46.6940), (36.4612, 47.8580, 18.3852),
    (90.8027, -2.0831, 1.4410), (90.9257, -0.5406, -0.9208), (6.7747, -0.2908, -2.4247),
    (2.0776, 0.0795, -1.1350),
]
SHARMA_2 = [
    (50.0, 0.0, -82.7485), (50.0, 0.0, -82.7485), (50.0, 0.0, -82.7485), (50.0, 0.0, -82.7485),
    (50.0, 0.0, -82.7485), (50.0, 0.0, -82.7485), (50.0, -1.0, 2.0), (50.0, 0.0, 0.0),
    (50.0, -2.49, 0.0009), (50.0, -2.49, 0.0010), (50.0, -2.49, 0.0011), (50.0, -2.49, 0.0012),
    (50.0, 0.0009, -2.49), (50.0, 0.0010, -2.49), (50.0, 0.0011, -2.49), (50.0, 0.0, -2.5),
    (73.0, 25.0, -18.0), (61.0, -5.0, 29.0), (56.0, -27.0, -3.0), (58.0, 24.0, 15.0),
    (50.0, 3.1736, 0.5854), (50.0, 3.2972, 0.0), (50.0, 1.8634, 0.5757), (50.0, 3.2592, 0.3350),
    (60.4626, -34.1751, 39.4387), (62.8187, -29.7946, -4.0864), (61.4292, 2.2480, -4.9620),
    (35.0232, -40.0716, 1.5901), (23.0331, 14.9730, -42.5619), (36.2715, 50.5065, 21.2231),
    (91.1528, -1.6435, 0.0447), (88.6381, -0.8985, -0.7239), (5.8714, -0.0985, -2.2286),
    (0.9033, -0.0636, -0.5514),
]
SHARMA_DE = [
    2.0425, 2.8615, 3.4412, 1.0000, 1.0000, 1.0000, 2.3669, 2.3669, 7.1792, 7.1792, 7.2195,
    7.2195, 4.8045, 4.8045, 4.7461, 4.3065, 27.1492, 22.8977, 31.9030, 19.4535, 1.0000, 1.0000,
    1.0000, 1.0000, 1.2644, 1.2630, 1.8731, 1.8645, 2.0373, 1.4146, 1.4441, 1.5381, 0.6377,
    0.9082,
]
# Pair 14 has hue difference exactly 180°, where the last bit of arctan2 (which differs between
# maths libraries) picks between the two branches of eq. 10 and 14: 4.8045 or 4.7461, as
# colour-science's own test notes.
TIE = 13


def _srgb8_to_Lab(codes: np.ndarray) -> np.ndarray:
    # colour-science's own path: IEC 61966-2-1 decoding, the primaries' matrix, its white.
    space = colour.RGB_COLOURSPACES["sRGB"]
    lin = colour.models.eotf_sRGB(codes / 255.0)
    M = np.asarray(space.matrix_RGB_to_XYZ)
    return colour.XYZ_to_Lab(lin @ M.T, colour.XYZ_to_xy(M.sum(axis=1)))


def test_sharma_pairs():
    de = delta_E00_pairs(np.array(SHARMA_1), np.array(SHARMA_2))
    expected = np.array(SHARMA_DE)
    keep = np.arange(len(expected)) != TIE
    np.testing.assert_allclose(de[keep], expected[keep], atol=5e-5)
    assert min(abs(de[TIE] - 4.8045), abs(de[TIE] - 4.7461)) < 5e-5
    # swapped: CIEDE2000 is symmetric in its pairs
    swapped = delta_E00_pairs(np.array(SHARMA_2), np.array(SHARMA_1))
    np.testing.assert_allclose(swapped[keep], expected[keep], atol=5e-5)


def test_pairs_match_colour_science_on_random_and_wrapping_hues(rng):
    n = 20_000
    lab1 = rng.random((n, 3)) * [100, 200, 200] - [0, 100, 100]
    lab2 = lab1 + rng.normal(0, 5, (n, 3))
    # hues either side of 0°/360° (b* crosses zero at negative and positive a*), and greys
    h1 = np.deg2rad(rng.choice([-1, 1], n) * rng.random(n) * 3)
    h2 = np.deg2rad(rng.choice([-1, 1], n) * rng.random(n) * 3 + rng.choice([0, 180], n))
    c = rng.random(n) * 40
    wrap1 = np.stack([np.full(n, 50.0), c * np.cos(h1), c * np.sin(h1)], -1)
    wrap2 = np.stack([np.full(n, 55.0), c * np.cos(h2), c * np.sin(h2)], -1)
    grey = np.zeros((4, 3))
    grey[:, 0] = [0, 20, 50, 100]
    a = np.concatenate([lab1, wrap1, grey, grey])
    b = np.concatenate([lab2, wrap2, grey[::-1], grey + [0, 0, 1e-3]])
    ours = delta_E00_pairs(a, b)
    ref = np.asarray(colour.difference.delta_E_CIE2000(a, b))
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-12)


def test_codes_match_colour_science(rng):
    n = 50_000
    a = rng.integers(0, 256, (n, 3), dtype=np.uint8)
    b = a.copy()
    b[: n // 2] = rng.integers(0, 256, (n // 2, 3), dtype=np.uint8)  # far pairs
    near = slice(n // 2, n)
    b[near] = np.clip(a[near].astype(int) + rng.integers(-2, 3, (n - n // 2, 3)), 0, 255)
    edge = np.array([[0, 0, 0], [255, 255, 255], [1, 1, 1], [128, 128, 128], [255, 0, 0],
                     [0, 255, 0], [0, 0, 255], [10, 10, 11]], np.uint8)
    a = np.concatenate([a, edge, edge])
    b = np.concatenate([b, edge[::-1], edge])  # the last 8 pairs are equal: exactly 0
    ours = delta_E00_codes(a, b)
    ref = np.asarray(colour.difference.delta_E_CIE2000(_srgb8_to_Lab(a), _srgb8_to_Lab(b)))
    # CIELAB agrees to an ulp or two (numpy's matrix product and power round differently from a
    # loop's); a grey's a*, b* are that rounding alone, and its hue, which enters T and R_T,
    # with them: grey against a saturated colour measured 1.4e-10 relative, so 1e-9 here
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12)
    nongrey = (a.min(1) != a.max(1)) & (b.min(1) != b.max(1))
    np.testing.assert_allclose(ours[nongrey], ref[nongrey], rtol=1e-10, atol=1e-12)
    assert np.all(ours[-8:] == 0.0)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="uint8"):
        delta_E00_codes(np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        delta_E00_pairs(np.zeros((3, 3)), np.zeros((2, 3)))


def test_codes_of_a_colour_recoloured_several_ways_match_colour_science(rng):
    # a recolouring maps a colour to one colour (each pair found in one pass); here a few
    # colours go to many (a colour seen again with another partner, measured apart), with
    # unchanged texels between them
    n = 30_000
    a = rng.integers(0, 256, (12, 3), dtype=np.uint8)[rng.integers(0, 12, n)]
    b = a.copy()
    moved = rng.random(n) < 0.7
    b[moved] = rng.integers(0, 256, (int(moved.sum()), 3), dtype=np.uint8)
    b[: n // 4] = np.where(moved[: n // 4, None], a[0], b[: n // 4])  # one pair many times
    ours = delta_E00_codes(a, b)
    ref = np.asarray(colour.difference.delta_E_CIE2000(_srgb8_to_Lab(a), _srgb8_to_Lab(b)))
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12)
    assert np.all(ours[~np.any(a != b, axis=1)] == 0.0)
