"""The 8-bit colour-table path of the ``linear`` mapping against the float reference.

The reference is :func:`showroom.texture.mapping.recolour` (float64 numpy on the decoded image)
followed by ``rint(255·v)``; the luminance and the sRGB curves of the check come from
colour-science.
"""

import colour
import numpy as np
import pytest

from conftest import shared_file
from showroom.io.targets import parse_target
from showroom.errors import InputError
from showroom.io.images import Image, read_image
from showroom.texture import fused_interreflection as K
from showroom.texture.engine import recolour_image
from showroom.texture.fused_linear import recolour_linear_colours
from showroom.texture.mapping import recolour


def reference(src, target, mask=None):
    result = recolour(src / 255.0, parse_target(target), "linear", mask)
    return np.rint(result.rgb * 255).astype(np.uint8), result


@pytest.fixture
def texture(rng):
    yy, xx = np.mgrid[0:90, 0:130]
    shade = 0.3 + 0.6 * (0.5 + 0.5 * np.sin(xx * 0.8) * np.cos(yy * 0.6))
    lin = np.clip(shade[..., None] * np.array([0.5, 0.3, 0.15]), 0, 1)
    enc = colour.cctf_encoding(lin, function="sRGB") + 0.01 * rng.standard_normal((90, 130, 3))
    return np.clip(np.rint(enc * 255), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("target", ["lab:45,25,-30", "mean", "#f0e040", "lab:90,0,0"])
@pytest.mark.parametrize("masked", [False, True])
def test_codes_match_the_float_reference(texture, target, masked):
    mask = None
    if masked:
        mask = np.zeros(texture.shape[:2], bool)
        mask[10:70, 20:100] = True
    want, ref = reference(texture, target, mask)
    got = recolour_linear_colours(texture, parse_target(target), mask)
    diff = np.abs(got.rgb.astype(int) - want)
    assert diff.max() <= 1 and np.count_nonzero(diff) <= 1e-3 * diff.size
    assert got.clipped_pixels == ref.clipped_pixels and got.region_pixels == ref.region_pixels
    np.testing.assert_allclose(got.target_encoded, ref.target_encoded, atol=1e-12)
    if mask is not None:
        assert np.array_equal(got.rgb[~mask], texture[~mask])


def test_result_is_alpha_times_the_target_by_colour_science(texture):
    """``U = (Y/mean Y)·S`` with Y from colour-science's sRGB matrix, independent of the code."""
    target = parse_target("lab:50,10,20")
    got = recolour_linear_colours(texture, target).rgb
    lin = colour.cctf_decoding(texture / 255.0, function="sRGB")
    y = colour.RGB_to_XYZ(lin, "sRGB")[..., 1]
    s = colour.cctf_decoding(colour.cctf_encoding(target.linear_srgb(), function="sRGB"),
                             function="sRGB")
    u = (y / y.mean())[..., None] * s
    want = np.rint(np.clip(colour.cctf_encoding(u, function="sRGB"), 0, 1) * 255)
    assert np.abs(got.astype(int) - want).max() <= 1


def test_engine_routes_large_8bit_images_and_reports_the_fast_path(texture, monkeypatch):
    monkeypatch.setattr(K, "COLOUR_TABLE_MIN_PIXELS", 0)
    out, report = recolour_image(Image(texture, "srgb"), parse_target("lab:45,25,-30"), "linear")
    assert report["fast_path"] is True
    want, _ = reference(texture, "lab:45,25,-30")
    assert np.abs(out.rgb.astype(int) - want).max() <= 1
    monkeypatch.setattr(K, "COLOUR_TABLE_MIN_PIXELS", 1 << 62)
    # Below the table's size the fused kernel of kernels.linear (tests/test_kernels_linear.py).
    called = []
    monkeypatch.setattr("showroom.texture.engine.recolour_linear_colours",
                        lambda *a: called.append(a))
    out, report = recolour_image(Image(texture, "srgb"), parse_target("lab:45,25,-30"), "linear")
    assert report["fast_path"] is True and not called
    assert np.abs(out.rgb.astype(int) - want).max() <= 1


def test_constant_image_and_empty_mask_are_input_errors():
    flat = np.full((8, 8, 3), 120, np.uint8)
    with pytest.raises(InputError, match="constant"):
        recolour_linear_colours(flat, parse_target("#808080"))
    img = np.arange(192, dtype=np.uint8).reshape(8, 8, 3)
    with pytest.raises(InputError, match="no pixels"):
        recolour_linear_colours(img, parse_target("#808080"), np.zeros((8, 8), bool))


def test_real_knit_matches_the_float_reference():
    path = shared_file("materials-variants-shoe", "glTF", "diffuseBeach.jpg")
    src = read_image(path).rgb[:512, :512]
    want, ref = reference(src, "lab:35,10,-35")
    got = recolour_linear_colours(src, parse_target("lab:35,10,-35"))
    diff = np.abs(got.rgb.astype(int) - want)
    assert diff.max() <= 1 and got.clipped_pixels == ref.clipped_pixels
