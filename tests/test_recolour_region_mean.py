"""What ``showroom recolour`` does around its kernels, made cheap and kept the same: the report's
region mean (``texture.engine.region_mean_linear``, which the ΔE00 against the target is computed from) is
the same numbers as decoding every pixel and averaging, checked against colour-science's
IEC 61966-2-1 decoding, not the project's own; a half EXR reads as exactly its halves."""

from __future__ import annotations

import colour
import numpy as np
import pytest

from showroom.texture.engine import region_mean_linear as region_mean
from showroom.io.images import Image


def _expected(codes_or_values, encoding, mask):
    a = np.asarray(codes_or_values)
    v = a / np.iinfo(a.dtype).max if a.dtype.kind == "u" else a.astype(np.float64)
    lin = colour.cctf_decoding(v, function="sRGB") if encoding == "srgb" else v
    region = np.ones(lin.shape[:2], bool) if mask is None else mask
    return lin[region].mean(axis=0)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
@pytest.mark.parametrize("masked", [False, True])
def test_srgb_codes_by_table_equal_decoding_every_pixel(dtype, masked):
    rng = np.random.default_rng(3)
    top = np.iinfo(dtype).max
    codes = rng.integers(0, top + 1, size=(61, 47, 3), dtype=dtype)
    mask = rng.random((61, 47)) < 0.3 if masked else None
    got = region_mean(Image(codes, "srgb"), mask)
    np.testing.assert_allclose(got, _expected(codes, "srgb", mask), rtol=1e-12, atol=0)


@pytest.mark.parametrize("masked", [False, True])
def test_linear_floats_summed_as_stored(masked):
    rng = np.random.default_rng(4)
    values = (rng.random((53, 71, 3)) * 4 - 1).astype(np.float32)  # out of [0, 1] too: HDR
    mask = rng.random((53, 71)) < 0.5 if masked else None
    got = region_mean(Image(values, "linear", assumed=False), mask)
    want = values.astype(np.float64)[np.ones((53, 71), bool) if mask is None else mask].mean(0)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


def test_float_srgb_decoded_and_empty_mask_is_nan():
    rng = np.random.default_rng(5)
    values = rng.random((9, 11, 3)).astype(np.float32)
    np.testing.assert_allclose(region_mean(Image(values, "srgb"), None),
                               _expected(values, "srgb", None), rtol=1e-6)
    empty = np.zeros((9, 11), bool)
    assert np.isnan(region_mean(Image(values, "linear", assumed=False), empty)).all()
    assert np.isnan(region_mean(Image((values * 255).astype(np.uint8), "srgb"), empty)).all()


def test_half_exr_read_as_its_halves_widened(tmp_path):
    """The command's input: a half EXR reads as float32 holding exactly the stored halves (the
    file written by OpenImageIO directly, not through the project's writer); an infinite half
    is still refused."""
    import OpenImageIO as oiio

    from showroom.errors import InputError
    from showroom.io.images import read_image

    rng = np.random.default_rng(6)
    halves = (rng.random((13, 17, 3)) * 8 - 2).astype(np.float16)
    for name, data in (("ok.exr", halves), ("inf.exr", halves.copy())):
        if name == "inf.exr":
            data[4, 5, 1] = np.inf
        out = oiio.ImageOutput.create(str(tmp_path / name))
        assert out.open(str(tmp_path / name), oiio.ImageSpec(17, 13, 3, "half"))
        assert out.write_image(data)
        out.close()
    back = read_image(tmp_path / "ok.exr")
    assert back.rgb.dtype == np.float32 and back.stored_depth == "half"
    np.testing.assert_array_equal(back.rgb, halves.astype(np.float32))
    with pytest.raises(InputError, match="NaN or infinite values in 1 pixel"):
        read_image(tmp_path / "inf.exr")
