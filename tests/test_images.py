"""Image I/O through OpenImageIO: depths, alpha, colour metadata, bad files, atomic writes."""

import numpy as np
import pytest

import OpenImageIO as oiio
from showroom.errors import InputError
from showroom.io.images import Image, read_image, read_mask, write_image


def _oiio_write(path, data, fmt, attrs=()):
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(data.shape[1], data.shape[0], data.shape[2], fmt)
    spec.attribute("oiio:UnassociatedAlpha", 1)  # store the test's values as they are
    for k, v in attrs:
        spec.attribute(k, v)
    out.open(str(path), spec)
    out.write_image(data)
    out.close()


@pytest.mark.parametrize(
    "name,depth,dtype", [("a.png", "uint8", np.uint8), ("a.png", "uint16", np.uint16),
                         ("a.tif", "uint16", np.uint16), ("a.tif", "uint8", np.uint8),
                         ("a.exr", "float", np.float32), ("a.exr", "half", np.float32)],
)
def test_round_trip_keeps_depth(tmp_path, rng, name, depth, dtype):
    top = np.iinfo(dtype).max if dtype != np.float32 else None
    data = rng.integers(0, top + 1, (5, 7, 3)).astype(dtype) if top else rng.random((5, 7, 3)).astype(np.float32)
    write_image(tmp_path / name, Image(data, encoding="srgb"), bit_depth=depth)
    back = read_image(tmp_path / name)
    assert back.rgb.dtype == dtype
    if depth == "half":
        np.testing.assert_allclose(back.rgb, data, rtol=1e-3)
    else:
        np.testing.assert_array_equal(back.rgb, data)


def test_sixteen_bit_tiff_is_read_as_sixteen_bit(tmp_path):
    # Pillow reads 16-bit RGB TIFF as 8-bit; OpenImageIO must not.
    data = (np.arange(5 * 7 * 3, dtype=np.uint16).reshape(5, 7, 3) * 601).astype(np.uint16)
    _oiio_write(tmp_path / "x.tif", data, "uint16")
    back = read_image(tmp_path / "x.tif")
    assert back.rgb.dtype == np.uint16
    np.testing.assert_array_equal(back.rgb, data)


def test_alpha_is_carried_through_untouched(tmp_path, rng):
    data = rng.integers(0, 256, (6, 4, 4)).astype(np.uint8)
    _oiio_write(tmp_path / "rgba.png", data, "uint8")
    img = read_image(tmp_path / "rgba.png")
    assert img.rgb.shape == (6, 4, 3) and img.extra.shape == (6, 4, 1)
    new = img.with_rgb(255 - img.rgb)
    write_image(tmp_path / "out.png", new)
    back = read_image(tmp_path / "out.png")
    np.testing.assert_array_equal(back.extra, data[..., 3:])
    np.testing.assert_array_equal(back.rgb, 255 - data[..., :3])


def test_untagged_png_is_assumed_srgb_and_says_so(tmp_path, rng):
    _oiio_write(tmp_path / "u.png", rng.integers(0, 256, (4, 4, 3)).astype(np.uint8), "uint8")
    img = read_image(tmp_path / "u.png")
    assert img.encoding == "srgb" and img.assumed
    assert "assumed" in img.colour_note()


def test_tagged_linear_and_exr_default(tmp_path, rng):
    data = rng.random((4, 4, 3)).astype(np.float32)
    _oiio_write(tmp_path / "l.exr", data, "float")
    img = read_image(tmp_path / "l.exr")
    assert img.encoding == "linear"
    _oiio_write(tmp_path / "l16.png", (data * 65535).astype(np.uint16), "uint16",
                [("oiio:ColorSpace", "lin_rec709_scene")])
    img = read_image(tmp_path / "l16.png")
    assert img.encoding == "linear" and not img.assumed
    np.testing.assert_allclose(img.linear_rgb(), np.floor(data * 65535) / 65535, atol=1e-12)


def test_written_file_records_its_encoding(tmp_path, rng):
    data = rng.random((4, 4, 3))
    write_image(tmp_path / "w.png", Image(data, encoding="srgb"), bit_depth="uint8")
    assert not read_image(tmp_path / "w.png").assumed
    write_image(tmp_path / "w.exr", Image(data.astype(np.float32), encoding="linear"))
    assert read_image(tmp_path / "w.exr").encoding == "linear"
    # TIFF carries no colour-space attribute; the encoding travels in its description.
    write_image(tmp_path / "w.tif", Image(data, encoding="linear"), bit_depth="uint16")
    back = read_image(tmp_path / "w.tif")
    assert back.encoding == "linear" and not back.assumed


@pytest.mark.parametrize("case", ["missing", "empty", "garbage", "truncated", "grey", "folder"])
def test_bad_files_raise_one_line_naming_the_file(tmp_path, rng, case):
    p = tmp_path / "bad.png"
    if case == "empty":
        p.write_bytes(b"")
    elif case == "garbage":
        p.write_bytes(b"this is not an image at all" * 10)
    elif case == "truncated":
        _oiio_write(p, rng.integers(0, 256, (64, 64, 3)).astype(np.uint8), "uint8")
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    elif case == "grey":
        _oiio_write(p, rng.integers(0, 256, (8, 8, 1)).astype(np.uint8), "uint8")
    elif case == "folder":
        p.mkdir()
    with pytest.raises(InputError) as err:
        read_image(p)
    assert str(p) in str(err.value) and "\n" not in str(err.value)


def test_nan_in_exr_is_refused(tmp_path):
    data = np.full((4, 4, 3), 0.5, np.float32)
    data[1, 2, 0] = np.nan
    data[3, 3, 1] = np.inf
    _oiio_write(tmp_path / "n.exr", data, "float")
    with pytest.raises(InputError, match="NaN or infinite values in 2 pixel"):
        read_image(tmp_path / "n.exr")


def test_failed_write_leaves_nothing(tmp_path, rng):
    with pytest.raises(InputError):
        write_image(tmp_path / "x.bmpx", rng.random((4, 4, 3)))
    assert list(tmp_path.iterdir()) == []


def test_write_counts_clipped_pixels(tmp_path):
    data = np.full((2, 3, 3), 0.5)
    data[0, 0, 0] = 1.2
    data[1, 2, 2] = -0.1
    assert write_image(tmp_path / "c.png", data, bit_depth="uint8") == 2


def test_mask_reading_and_size_check(tmp_path):
    m = np.zeros((6, 8, 1), np.uint8)
    m[2:4, 3:6] = 255
    _oiio_write(tmp_path / "m.png", m, "uint8")
    mask = read_mask(tmp_path / "m.png", (6, 8))
    assert mask.sum() == 6 and mask[2, 3] and not mask[0, 0]
    with pytest.raises(InputError, match="mask is 8x6 but the image is 9x6"):
        read_mask(tmp_path / "m.png", (6, 9))
    _oiio_write(tmp_path / "z.png", np.zeros((6, 8, 1), np.uint8), "uint8")
    with pytest.raises(InputError, match="selects no pixels"):
        read_mask(tmp_path / "z.png")


def test_a_quick_png_holds_the_same_pixels_deflated_without_row_filters(tmp_path):
    # a smooth picture, as a render is: libpng's default row filters (ISO/IEC 15948 §9) predict
    # it well, so the unfiltered level-1 file is the larger one, and both decode to the same codes
    y, x = np.mgrid[0:96, 0:128]
    img = np.stack([x / 127.0, y / 95.0, (x + y) / 222.0], axis=-1)
    write_image(tmp_path / "default.png", img)
    write_image(tmp_path / "quick.png", img, quick=True)
    a, b = read_image(tmp_path / "default.png"), read_image(tmp_path / "quick.png")
    assert np.array_equal(np.asarray(a.rgb), np.asarray(b.rgb))
    assert (tmp_path / "quick.png").stat().st_size > (tmp_path / "default.png").stat().st_size
