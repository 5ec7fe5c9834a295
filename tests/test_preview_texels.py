"""The preview's texel kernels (showroom.kernels.texels) against the numpy expressions they
replace, written out here: the matrix map, the dither's rounding, the mip pyramid's block
means and the colour-matching sums, bit for bit; and the preview's mip levels of a texture against a pyramid made here of
numpy's reshaped means and its own seeded noise."""

from __future__ import annotations

import numpy as np
import pytest

from showroom.kernels.texels import dither_codes, halve, matrix_map, weighted_sums
from showroom.render.preview.materials import mip_levels


def _texels(shape, seed=3):
    return np.random.default_rng(seed).random(shape)


def test_matrix_map_is_the_product_summed_in_order_and_clipped_at_zero():
    t = _texels((37, 21, 3))
    t.flags.writeable = False  # a cached level is read-only
    f = np.array([0.9, 1.1, 0.7])
    m = np.array([[0.8, 0.1, -0.3], [0.05, 0.9, 0.02], [-0.2, 0.04, 1.1]])
    a = t * f
    expected = np.maximum(a[..., 0, None] * m[0] + a[..., 1, None] * m[1]
                          + a[..., 2, None] * m[2], 0.0)
    got = matrix_map(t, f, m)
    np.testing.assert_array_equal(got, expected)
    assert (expected == 0).any()  # the clip did act
    np.testing.assert_allclose(got, np.maximum(a @ m, 0.0), rtol=1e-14, atol=1e-15)  # BLAS's
    np.testing.assert_array_equal(matrix_map(t, 0.5, m), matrix_map(t, [0.5] * 3, m))


def test_dither_codes_round_the_dithered_codes_as_numpy_does():
    codes = _texels((33, 17, 3)) * 270.0 - 7.0  # beyond both ends too
    noise = _texels(codes.shape, 5) - 0.5
    expected = np.rint(np.clip(codes + noise, 0.0, 255.0)).astype(np.uint8)
    np.testing.assert_array_equal(dither_codes(codes, noise), expected)
    half = np.array([[[0.5, 1.5, 2.5]]])  # ties to even, as np.rint
    np.testing.assert_array_equal(dither_codes(half, np.zeros_like(half)), [[[0, 2, 2]]])
    with pytest.raises(ValueError, match="differ"):
        dither_codes(codes, noise[:-1])


@pytest.mark.parametrize("shape", [(16, 16, 3), (8, 32, 3), (32, 4, 3), (1, 8, 3)])
def test_halve_is_numpys_reshaped_mean(shape):
    level = _texels(shape) * 255.0
    h, w = shape[:2]
    fh, fw = (2 if h > 1 else 1), (2 if w > 1 else 1)
    expected = level.reshape(h // fh, fh, w // fw, fw, 3).mean(axis=(1, 3))
    np.testing.assert_array_equal(halve(level), expected)


def test_mip_levels_are_the_dithered_pyramid_of_block_means():
    codes = _texels((32, 64, 3)) * 255.0
    expected, level = [], codes
    while max(level.shape[:2]) > 1:
        h, w = level.shape[:2]
        fh, fw = (2 if h > 1 else 1), (2 if w > 1 else 1)
        level = level.reshape(h // fh, fh, w // fw, fw, 3).mean(axis=(1, 3))
        noise = np.random.default_rng(len(expected) + 1).random(level.shape) - 0.5
        expected.append(np.rint(np.clip(level + noise, 0.0, 255.0)).astype(np.uint8))
    for _ in range(2):  # the second time from the kept noise
        got = mip_levels(codes)
        assert [g.shape for g in got] == [e.shape for e in expected]
        for g, e in zip(got, expected):
            np.testing.assert_array_equal(g, e)
    assert mip_levels(codes[:, :48]) == ()  # not a power of two: the GPU's own levels


def test_weighted_sums_are_the_products_summed_in_order():
    rows = _texels((50, 471))
    weights = _texels((471, 3), 7) - 0.2
    in_order = np.cumsum(rows[:, :, None] * weights[None], axis=1)[:, -1]  # sequential sums
    np.testing.assert_array_equal(weighted_sums(rows, weights), in_order)
    np.testing.assert_allclose(weighted_sums(rows, weights), rows @ weights, rtol=1e-12)
    with pytest.raises(ValueError, match="multiply"):
        weighted_sums(rows, weights[:-1])


def test_the_texel_table_equals_colour_matching_of_each_texel_spectrum_times_the_dye():
    """texel_lut sums each texel spectrum against XYZ_1nm's weights of the dye at each
    wavelength (weighted_sums); the reference is XYZ_1nm of the spectra times the dye, as
    texel_xyz_lut computes it, taken to the light's relative RGB albedo and divided by the
    dye's own here."""
    from showroom.colour.spaces import XYZ_to_linear_srgb
    from showroom.io.spectrum_syntax import illuminant_spectrum, reflectance_spectrum
    from showroom.render.preview.colour import (albedo_rgb, illuminant_rgb, texel_lut,
                                                texel_xyz_lut)

    light = illuminant_spectrum("A")
    dye = reflectance_spectrum("lab:45,25,-30")
    got = texel_lut(dye, light)
    if got is None:
        pytest.skip("no Mitsuba here: the texel spectra are its sRGB model's")
    white = illuminant_rgb(light)
    ref = XYZ_to_linear_srgb(texel_xyz_lut(dye, light)) / white
    dye_albedo, _ = albedo_rgb(dye, light, white=white)
    np.testing.assert_allclose(got, np.maximum(ref / dye_albedo, 0.0), rtol=1e-12, atol=1e-13)
