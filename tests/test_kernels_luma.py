"""The fused integer kernels against the float reference of the mapping methods."""

import numpy as np
import pytest

from showroom.io.targets import parse_target
from showroom.io.images import Image
from showroom.texture.engine import recolour_image
from showroom.texture.mapping import recolour
from showroom.kernels.luma import luma_moments


@pytest.fixture
def photo(rng):
    y = rng.normal(120, 35, (120, 160, 1))
    chroma = rng.normal([1.2, 0.9, 0.7], 0.05, (120, 160, 3))
    return np.clip(y * chroma, 0, 255).astype(np.uint8)


def test_moments_match_numpy(photo):
    y = photo.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    mean, std, n = luma_moments(photo)
    assert n == y.size
    assert mean == pytest.approx(y.mean(), rel=1e-6)
    assert std == pytest.approx(y.std(), rel=1e-5)
    mask = photo[..., 0] > 128
    mean, std, n = luma_moments(photo, mask)
    assert n == mask.sum() and mean == pytest.approx(y[mask].mean(), rel=1e-6)


@pytest.mark.parametrize("method,params", [("additive", {}), ("scaled", {}),
                                           ("scaled", {"sigma": np.array([0.05, 0.08, 0.1])})])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
@pytest.mark.parametrize("masked", [False, True])
def test_fast_path_matches_float_reference(photo, method, params, dtype, masked):
    src = photo.astype(dtype) * (257 if dtype == np.uint16 else 1)
    top = np.iinfo(dtype).max
    mask = (photo[..., 1] > 90) if masked else None
    target = parse_target("lab:45,25,-30")
    out, report = recolour_image(Image(src), target, method, mask, **params)
    assert report["fast_path"]
    ref = recolour(src / top, target, method, mask, **params)
    ref_int = np.rint(ref.rgb * top).astype(np.int64)
    diff = np.abs(out.rgb.astype(np.int64) - ref_int)
    assert diff.max() <= 1
    # float32 arithmetic in the kernel: ties at 16 bits round differently a little more often.
    assert (diff == 0).mean() > (0.999 if dtype == np.uint8 else 0.99)
    # Pixels within float32 rounding of the range's ends may count as clipped in one path only.
    assert abs(report["clipped_pixels"] - ref.clipped_pixels) <= max(5, ref.clipped_pixels // 50)
    if mask is not None:
        np.testing.assert_array_equal(out.rgb[~mask], src[~mask])


def test_float_images_take_the_fused_float_path(photo):
    # (tests/test_kernels_floats.py checks that path against the reference)
    img = Image((photo / 255).astype(np.float32), encoding="srgb")
    out, report = recolour_image(img, parse_target("#808040"), "additive")
    assert report["fast_path"] and out.rgb.dtype == np.float32


def test_linear_integer_files_take_the_reference_path(photo):
    img = Image(photo, encoding="linear")
    out, report = recolour_image(img, parse_target("#808040"), "additive")
    assert not report["fast_path"] and out.rgb.dtype == np.uint8
