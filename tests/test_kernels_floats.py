"""The fused float path (half and float images, linear EXR in and out) against the float
reference of every mapping method, and its arithmetic against numpy and colour-science.

The reference is :func:`showroom.texture.mapping.recolour` on the image's encoded float64 values,
decoded back for linear files (what :func:`recolour_image` did for every float image before).
Agreement: ≤ 1e-4 relative per value, with an absolute floor of 1e-7 (a tenth of a 16-bit code
step at black) where the reference is near 0.
"""

import colour
import numpy as np
import pytest

from conftest import shared_file
from showroom.io.targets import parse_target
from showroom.colour.encoding import srgb_decode
from showroom.errors import InputError
from showroom.io.images import Image, read_image, write_image
from showroom.kernels import floats as KF
from showroom.texture.engine import recolour_image
from showroom.texture.mapping import MAPPING_METHODS, recolour

REL, ABS = 1e-4, 1e-7


def assert_close(fast, ref):
    err = np.abs(fast.astype(np.float64) - ref)
    assert np.all(err <= REL * np.abs(ref) + ABS), f"worst {np.max(err / (np.abs(ref) + ABS))}"


def reference(image: Image, target, method, mask=None, **params):
    ref = recolour(image.encoded_rgb(), target, method, mask, **params)
    rgb = ref.rgb if image.encoding == "srgb" else srgb_decode(ref.rgb)
    return ref, rgb.astype(np.float32).astype(np.float64)


@pytest.fixture
def knit(rng):
    """A 72×96 textured linear image with a chromaticity shift that follows the shading, values
    rounded to half precision (as a half EXR is read), a few above 1 and a few at 0."""
    yy, xx = np.mgrid[0:72, 0:96]
    weave = 0.5 + 0.5 * np.sin(xx * 0.9) * np.cos(yy * 0.7)
    g = 0.3 + 0.7 * weave + 0.05 * rng.standard_normal((72, 96))
    m = 0.8 + 0.6 * (1 - weave)
    lin = g[..., None] * np.array([0.55, 0.3, 0.15]) ** m[..., None]
    lin[0, :4] = [1.3, 1.1, 0.9]  # highlights above 1 (kept outside a mask, clipped inside)
    lin[1, :3] = 0.0
    return np.maximum(lin, 0).astype(np.float16).astype(np.float32)


def test_arithmetic_against_numpy_and_colour_science(rng):
    x = np.exp(rng.uniform(-20, 4, 200_000)).astype(np.float32)
    np.testing.assert_allclose(KF.fast_log(x), np.log(x.astype(np.float64)), rtol=0, atol=3e-6)
    # exp: the float32 product y·log2(e) limits it to ≈ 6e-8·|y| relative.
    for span, tol in ((20, 2e-6), (80, 6e-6)):
        y = rng.uniform(-span, span, 200_000).astype(np.float32)
        np.testing.assert_allclose(KF.fast_exp(y), np.exp(y.astype(np.float64)), rtol=tol)
    v = np.concatenate([rng.uniform(0, 1, 100_000), rng.uniform(0, 0.004, 10_000), [0.0, 1.0]])
    v = v.astype(np.float32)
    enc = colour.cctf_encoding(v.astype(np.float64), function="sRGB")
    np.testing.assert_allclose(KF.srgb_encode_fast(v), enc, rtol=3e-6, atol=1e-9)
    dec = colour.cctf_decoding(v.astype(np.float64), function="sRGB")
    np.testing.assert_allclose(KF.srgb_decode_fast(v), dec, rtol=5e-6, atol=1e-10)


@pytest.mark.parametrize("method", list(MAPPING_METHODS))
@pytest.mark.parametrize("encoding", ["linear", "srgb"])
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("target", ["lab:45,25,-30", "mean", "lab:60,90,-90"])
def test_fused_float_path_matches_the_reference(knit, method, encoding, masked, target):
    rgb = knit if encoding == "linear" else colour.cctf_encoding(
        np.clip(knit, 0, 1).astype(np.float64), function="sRGB").astype(np.float32)
    image = Image(rgb, encoding=encoding, assumed=False)
    mask = (knit[..., 1] > 0.12) if masked else None
    tgt = parse_target(target)
    out, report = recolour_image(image, tgt, method, mask)
    ref, ref_rgb = reference(image, tgt, method, mask)
    assert report["fast_path"] and out.rgb.dtype == np.float32 and out.encoding == encoding
    assert_close(out.rgb, ref_rgb)
    # Values within float32 rounding of 0 or 1 may count as clipped in one path only.
    assert abs(report["clipped_pixels"] - ref.clipped_pixels) <= max(5, ref.clipped_pixels // 500)
    assert report["region_pixels"] == ref.region_pixels
    assert report["target_srgb"] == pytest.approx(ref.report()["target_srgb"], abs=2e-6)
    assert report["target_in_srgb_gamut"] == ref.target_in_gamut
    if mask is not None and encoding == "linear":  # outside: the stored values (≥ 0) as they were
        np.testing.assert_array_equal(out.rgb[~mask], rgb[~mask])


def test_scaled_parameters_and_ridge_are_passed_through(knit):
    image = Image(knit, encoding="linear", assumed=False)
    tgt = parse_target("lab:55,-20,10")
    for method, params in (("scaled", {"sigma": [0.05, 0.07, 0.09]}),
                           ("interreflection", {"ridge": 0.3})):
        out, report = recolour_image(image, tgt, method, **params)
        _, ref_rgb = reference(image, tgt, method, **params)
        assert report["fast_path"]
        assert_close(out.rgb, ref_rgb)


def test_ridge_is_raised_like_the_reference(rng):
    # Pixels with m < 0 make a deep target unreachable at the default ridge.
    g = rng.uniform(0.3, 1.2, (60, 80))
    m = np.where(rng.random((60, 80)) < 0.15, rng.uniform(-1.5, -0.5, (60, 80)),
                 rng.uniform(0.8, 1.3, (60, 80)))
    V = np.clip(g[..., None] * np.array([0.55, 0.35, 0.3]) ** m[..., None], 1e-3, 1)
    image = Image(V.astype(np.float32), encoding="linear", assumed=False)
    tgt = parse_target("srgb:0.1,0.05,0.38")
    out, report = recolour_image(image, tgt, "interreflection")
    assert report["fast_path"] and any("ridge raised" in n for n in report["notes"])
    _, ref_rgb = reference(image, tgt, "interreflection")
    assert_close(out.rgb, ref_rgb)


def test_refusals_are_the_references():
    flat = Image(np.full((16, 16, 3), 0.2, np.float32), encoding="linear", assumed=False)
    for method in MAPPING_METHODS:
        with pytest.raises(InputError, match="constant"):
            recolour_image(flat, parse_target("lab:50,0,0"), method)
        with pytest.raises(InputError, match="constant"):
            recolour(flat.encoded_rgb(), parse_target("lab:50,0,0"), method)
        with pytest.raises(InputError, match="selects no pixels"):
            recolour_image(flat, parse_target("lab:50,0,0"), method, np.zeros((16, 16), bool))


def test_input_is_not_modified(knit):
    before = knit.copy()
    recolour_image(Image(knit, encoding="linear"), parse_target("#3a6e9a"), "interreflection")
    np.testing.assert_array_equal(knit, before)


def test_recolour_command_on_a_linear_exr(knit, tmp_path, capsys):
    # End to end: a half EXR in, a half EXR out, through the fused path, equal to the reference.
    import json

    from showroom.app.cli import main

    src = tmp_path / "knit.exr"
    write_image(src, Image(knit, encoding="linear", assumed=False), bit_depth="half")
    out = tmp_path / "navy.exr"
    assert main(["recolour", str(src), "-t", "lab:30,10,-35", "-o", str(out), "--json"]) == 0
    json.loads(capsys.readouterr().out)
    got = read_image(out)
    assert got.encoding == "linear" and got.metadata["oiio:format"] == "half"
    _, ref_rgb = reference(read_image(src), parse_target("lab:30,10,-35"), "interreflection")
    # half precision on writing: 2⁻¹¹ relative
    np.testing.assert_allclose(got.rgb, ref_rgb, rtol=2**-10, atol=1e-7)


def test_real_knit_as_a_linear_image_matches_the_reference():
    path = shared_file("materials-variants-shoe", "glTF", "diffuseBeach.jpg")
    enc = read_image(str(path)).rgb[768:1024, 1024:1280] / 255.0
    lin = srgb_decode(enc).astype(np.float16).astype(np.float32)
    image = Image(lin, encoding="linear", assumed=False)
    # A near-grey knit: the ridge-limited m spans tens of units, the hard case for the binning.
    for method in MAPPING_METHODS:
        for target in ("lab:45,25,-30", "mean"):
            out, report = recolour_image(image, parse_target(target), method)
            _, ref_rgb = reference(image, parse_target(target), method)
            assert report["fast_path"]
            assert_close(out.rgb, ref_rgb)


@pytest.mark.parametrize("method", list(MAPPING_METHODS))
def test_strided_odd_shaped_and_one_pixel_images(knit, method):
    # A non-contiguous view with an odd width (each pass takes its rows apart), and a single
    # pixel, which has no texture and is refused as the reference refuses it.
    view = knit[1::2, 1::5]
    assert not view.flags.c_contiguous and view.shape[1] % 2 == 1
    image = Image(view, encoding="linear", assumed=False)
    tgt = parse_target("lab:50,-15,25")
    out, report = recolour_image(image, tgt, method, view[..., 0] > 0.1)
    _, ref_rgb = reference(image, tgt, method, view[..., 0] > 0.1)
    assert report["fast_path"]
    assert_close(out.rgb, ref_rgb)
    one = Image(np.ascontiguousarray(knit[5:6, 7:8]), encoding="linear", assumed=False)
    with pytest.raises(InputError, match="constant"):
        recolour_image(one, tgt, method)
    with pytest.raises(InputError, match="constant"):
        recolour(one.encoded_rgb(), tgt, method)
