"""The fast PNG writer of colourway textures (showroom.io.png): every code comes back as it was
through two decoders that are not the writer (OpenImageIO's libpng, as the project reads
textures, and Pillow), the file says sRGB as OpenImageIO's own writer does, and the bytes do
not depend on the number of threads that deflated them."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from PIL import Image as PILImage

from showroom.io import png
from showroom.io.images import read_image


@pytest.mark.parametrize("shape,dtype", [((7, 5, 3), np.uint8), ((9, 4, 3), np.uint16),
                                         ((6, 6, 4), np.uint8), ((1, 1, 3), np.uint8)])
def test_codes_come_back_through_other_decoders(tmp_path, shape, dtype):
    codes = (np.random.default_rng(3).random(shape) * np.iinfo(dtype).max).astype(dtype)
    f = tmp_path / "t.png"
    f.write_bytes(png.fast_png(codes))
    img = read_image(f)
    back = img.rgb if img.extra is None else np.concatenate([img.rgb, img.extra], -1)
    assert back.dtype == dtype and np.array_equal(back, codes)
    assert img.encoding == "srgb" and not img.assumed
    if dtype == np.uint8:
        assert np.array_equal(np.asarray(PILImage.open(f)), codes)


def test_bands_give_one_stream_whatever_the_threads(monkeypatch):
    codes = (np.random.default_rng(4).random((300, 200, 3)) * 255).astype(np.uint8)
    monkeypatch.setattr(png, "BAND_BYTES", 4096)  # many bands
    monkeypatch.setattr(png.os, "cpu_count", lambda: 1)
    one = png.fast_png(codes)
    monkeypatch.setattr(png.os, "cpu_count", lambda: 8)
    assert png.fast_png(codes) == one
    idat = one[one.index(b"IDAT") + 4:one.index(b"IEND") - 8]
    raw = zlib.decompress(idat)  # one zlib stream, its Adler-32 checked by zlib
    assert len(raw) == 300 * (1 + 200 * 3)


def test_refuses_what_it_cannot_hold():
    with pytest.raises(ValueError):
        png.fast_png(np.zeros((4, 4, 3), np.float32))
