"""The fused ``linear`` kernel (8- and 16-bit sRGB) against the float reference and colour-science.

The reference is :func:`showroom.texture.mapping.recolour` (float64 numpy on the decoded image)
followed by ``rint(top·v)``; the luminance and the sRGB curves of the independent check come from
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
from showroom.texture.fused_linear import recolour_linear
from showroom.texture.mapping import recolour

# In the gamut; its mean target; bright (most pixels clip); outside the gamut on both sides
# (linear ≈ (−0.22, 0.46, −0.03): clipped to a target with two channels at 0); and past 1.
TARGETS = ["lab:45,25,-30", "mean", "lab:90,0,0", "lab:60,-120,80", "lab:50,90,-100"]


def top_of(src):
    return int(np.iinfo(src.dtype).max)


def reference(src, target, mask=None):
    top = top_of(src)
    result = recolour(src / float(top), parse_target(target), "linear", mask)
    return np.rint(result.rgb * top).astype(np.int64), result


def assert_matches(src, target, mask=None):
    want, ref = reference(src, target, mask)
    got = recolour_linear(src, parse_target(target), mask)
    assert got.rgb.dtype == src.dtype and got.rgb.shape == src.shape
    diff = np.abs(got.rgb.astype(np.int64) - want)
    assert diff.max() <= 1 and np.count_nonzero(diff) <= 1e-3 * diff.size
    assert got.clipped_pixels == ref.clipped_pixels and got.region_pixels == ref.region_pixels
    assert got.target_in_gamut == ref.target_in_gamut and got.notes == ref.notes
    np.testing.assert_allclose(got.target_encoded, ref.target_encoded, atol=1e-12)
    if mask is not None:
        assert np.array_equal(got.rgb[~mask], src[~mask])
    return got, ref


def texture(rng, shape, dtype):
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    shade = 0.3 + 0.6 * (0.5 + 0.5 * np.sin(xx * 0.8) * np.cos(yy * 0.6))
    lin = np.clip(shade[..., None] * np.array([0.5, 0.3, 0.15]), 0, 1)
    enc = colour.cctf_encoding(lin, function="sRGB") + 0.01 * rng.standard_normal((h, w, 3))
    top = np.iinfo(dtype).max
    return np.clip(np.rint(enc * top), 0, top).astype(dtype)


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_codes_match_the_float_reference(rng, dtype, masked, target):
    src = texture(rng, (90, 130), dtype)
    mask = None
    if masked:
        mask = rng.random(src.shape[:2]) < 0.6
    got, ref = assert_matches(src, target, mask)
    if target == "lab:60,-120,80":
        assert not got.target_in_gamut
    if target == "lab:90,0,0":
        assert 0 < ref.clipped_pixels < ref.region_pixels


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_noise_over_the_whole_code_range(rng, dtype):
    """Every code, black pixels included, in a bright target that clips about half the pixels."""
    top = np.iinfo(dtype).max
    src = rng.integers(0, top + 1, (211, 173, 3)).astype(dtype)
    src[:5] = 0
    for target in ("#f0e040", "lab:30,0,0"):
        got, ref = assert_matches(src, target)
    assert np.all(got.rgb[:5] == 0)


@pytest.mark.parametrize("shape", [(1, 7), (7, 1), (3, 5), (2, 2), (17, 1023)])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_odd_shapes(rng, shape, dtype):
    src = rng.integers(0, np.iinfo(dtype).max + 1, (*shape, 3)).astype(dtype)
    assert_matches(src, "lab:45,25,-30")
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    assert_matches(src, "mean", (yy + xx) % 2 == 0)  # a checkerboard: ≥ 2 pixels on each


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_non_contiguous_input_is_left_alone(rng, dtype):
    base = texture(rng, (120, 150), dtype)
    src = base[::2, 1::3][:, ::-1]
    assert not src.flags.c_contiguous
    before = base.copy()
    assert_matches(src, "lab:45,25,-30")
    assert_matches(src.transpose(1, 0, 2), "lab:60,-120,80")
    assert np.array_equal(base, before)


def reference_error(src, target, mask=None):
    with pytest.raises(InputError) as info:
        reference(src, target, mask)
    return str(info.value)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_input_errors_are_the_references(dtype):
    target = parse_target("#808080")
    one = np.full((1, 1, 3), 40, dtype)  # a single pixel: σ_Y = 0
    flat = np.full((9, 7, 3), 120, dtype)
    black = np.zeros((9, 7, 3), dtype)
    for src in (one, flat, black):
        with pytest.raises(InputError, match="constant") as info:
            recolour_linear(src, target)
        assert str(info.value) == reference_error(src, "#808080")
    img = np.zeros((8, 8, 3), dtype)
    img[:, 4:] = 200
    inside = np.zeros((8, 8), bool)
    inside[:, :4] = True  # only the black half: constant (and black) inside the mask
    with pytest.raises(InputError, match="constant") as info:
        recolour_linear(img, target, inside)
    assert str(info.value) == reference_error(img, "#808080", inside)
    # An empty mask: the fused paths' own message (the reference's, "black", is about Y of no
    # pixels).
    with pytest.raises(InputError, match="the mask selects no pixels"):
        recolour_linear(img, target, np.zeros((8, 8), bool))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_result_is_alpha_times_the_target_by_colour_science(rng, dtype):
    """``U = (Y/mean Y)·S`` with Y from colour-science's sRGB matrix, independent of the code."""
    src = texture(rng, (90, 130), dtype)
    top = np.iinfo(dtype).max
    target = parse_target("lab:50,10,20")
    got = recolour_linear(src, target).rgb
    lin = colour.cctf_decoding(src / float(top), function="sRGB")
    y = colour.RGB_to_XYZ(lin, "sRGB")[..., 1]
    s = colour.cctf_decoding(colour.cctf_encoding(target.linear_srgb(), function="sRGB"),
                             function="sRGB")
    u = (y / y.mean())[..., None] * s
    want = np.rint(np.clip(colour.cctf_encoding(u, function="sRGB"), 0, 1) * top)
    assert np.abs(got.astype(np.int64) - want).max() <= 1


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_engine_routes_integer_images_and_reports_the_fast_path(rng, dtype, monkeypatch):
    src = texture(rng, (90, 130), dtype)
    monkeypatch.setattr(K, "COLOUR_TABLE_MIN_PIXELS", 0)  # 8-bit would take the colour table
    called = []
    monkeypatch.setattr("showroom.texture.engine.recolour_linear",
                        lambda *a: called.append(a))
    if dtype == np.uint8:
        out, report = recolour_image(Image(src, "srgb"), parse_target("lab:45,25,-30"), "linear")
        assert report["fast_path"] is True and not called
    monkeypatch.undo()
    mask = rng.random(src.shape[:2]) < 0.5
    out, report = recolour_image(Image(src, "srgb"), parse_target("lab:45,25,-30"), "linear",
                                 mask)
    assert report["fast_path"] is True and out.rgb.dtype == dtype
    want, ref = reference(src, "lab:45,25,-30", mask)
    assert np.abs(out.rgb.astype(np.int64) - want).max() <= 1
    assert report["clipped_pixels"] == ref.clipped_pixels


def test_real_knit_at_16_bits_matches_the_float_reference():
    path = shared_file("materials-variants-shoe", "glTF", "diffuseBeach.jpg")
    src8 = read_image(path).rgb[:384, :384]
    assert_matches(src8, "lab:35,10,-35")
    assert_matches((src8.astype(np.uint16) * 257), "lab:80,10,-35")
