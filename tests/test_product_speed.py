"""What a product run no longer pays twice gives the numbers the long way gives
(docs/outputs.md: a product run costs its samples): a colourway texture's pixels decoded for
Mitsuba from the codes in memory equal reading its file back; the recolour's region mean by
table equals decoding the whole texture; the region check on 8-bit codes equals it on floats;
the texture-space region's PNG, kept once per region, is the bytes ``write_mask`` writes.  The
truth in each case is the path the code took before (the file read back, colour-science's
decoding through ``Image.linear_rgb``, the float check), not the shortcut under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from showroom.io.images import Image, read_texture_pixels, write_mask
from showroom.io.png import fast_png


def _read_back(path, encoding):
    """The texture file read back and decoded as Mitsuba's reader did before it took codes."""
    from showroom.colour.encoding import srgb_decode

    data = read_texture_pixels(path)
    if encoding != "srgb":
        return data
    colour = srgb_decode(np.clip(data[..., :3], 0.0, 1.0)).astype(np.float32)
    return np.concatenate([colour, data[..., 3:]], -1) if data.shape[-1] > 3 else colour


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
@pytest.mark.parametrize("encoding", ["srgb", "linear"])
@pytest.mark.parametrize("channels", [3, 4])
def test_remembered_codes_decode_as_the_file_reads(tmp_path, dtype, encoding, channels):
    """Three channels come from the codes in memory; with alpha the file is read (its reader
    associates the colour with the alpha), so both equal the file read back."""
    from showroom.model.materials import Texture
    from showroom.render.mitsuba.materials import (TextureReader, forget_materials,
                                                   remember_texture)

    rng = np.random.default_rng(3)
    codes = rng.integers(0, np.iinfo(dtype).max + 1, size=(67, 45, channels), dtype=dtype)
    path = tmp_path / "texture.png"
    path.write_bytes(fast_png(codes))
    want = _read_back(path, encoding)
    forget_materials()
    remember_texture(path, codes)
    got = TextureReader().pixels(Texture(path, encoding))
    assert got.dtype == np.float32 and np.array_equal(got, want)
    forget_materials()


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_region_mean_by_table_equals_the_decoded_texture(dtype):
    from showroom.texture.engine import region_mean_linear

    rng = np.random.default_rng(5)
    image = Image(rng.integers(0, np.iinfo(dtype).max + 1, size=(300, 200, 3), dtype=dtype))
    region = rng.random((300, 200)) < 0.3
    want = np.asarray(image.linear_rgb())[region].mean(axis=0)
    assert np.array_equal(region_mean_linear(image, region), want)


def test_region_check_on_codes_equals_it_on_floats():
    from showroom.region.measure import region_change

    rng = np.random.default_rng(9)
    original = rng.integers(0, 256, size=(120, 90, 3), dtype=np.uint8)
    region = np.zeros((120, 90), bool)
    region[20:80, 10:70] = True
    new = original.copy()
    new[region] = (new[region] * 0.5).astype(np.uint8)
    new[0, :5] = 255 - new[0, :5]  # a few texels changed outside the region
    want = region_change(original / 255.0, new / 255.0, region)
    got = region_change(original, new, region)
    assert got == want and got.changed_outside == 5


def test_region_png_is_write_mask_s_bytes(tmp_path, monkeypatch):
    from showroom.pipeline.intent import region_png

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    region = np.zeros((64, 48), bool)
    region[5:40, 3:30] = True
    want = write_mask(tmp_path / "mask.png", region).read_bytes()
    assert region_png(region) == want
    assert region_png(region) == want  # from the cache the second time
    assert list((tmp_path / "cache").rglob("*.pickle"))


def test_a_kept_map_figure_draws_the_bytes_of_a_new_one(tmp_path, monkeypatch):
    """The ΔE maps of a run are drawn on a kept figure with new pixels: each PNG is the bytes a
    figure made for it alone writes."""
    from collections import OrderedDict

    from showroom.validate import compare

    rng = np.random.default_rng(2)
    mask = rng.random((48, 64)) < 0.7
    maps = [rng.random((48, 64)) * 6.0, rng.random((48, 64)) * 2.0, rng.random((48, 64)) * 7.0]
    alone = []
    for i, m in enumerate(maps):
        monkeypatch.setattr(compare, "_FIGURES", OrderedDict())  # a new figure for each
        alone.append(compare.write_delta_e_map(tmp_path / f"alone{i}.png", m, mask,
                                               vmax=5.0).read_bytes())
    monkeypatch.setattr(compare, "_FIGURES", OrderedDict())
    for i, m in enumerate(maps + maps):
        got = compare.write_delta_e_map(tmp_path / f"kept{i}.png", m, mask, vmax=5.0)
        assert got.read_bytes() == alone[i % 3]


def test_a_written_colourway_texture_reads_as_its_file(tmp_path):
    """ColourwayTexture.write tells the preview's and Mitsuba's readers the codes it wrote: what
    they then give equals what they give for a copy of the file they have not seen."""
    from showroom.io.targets import parse_target
    from showroom.model.materials import Texture
    from showroom.pipeline.texture import colourway_texture
    from showroom.render.mitsuba.materials import TextureReader
    from showroom.render.preview.materials import read_texture

    rng = np.random.default_rng(4)
    image = Image(rng.integers(0, 256, size=(40, 52, 3), dtype=np.uint8))
    made = colourway_texture(image, rng.random((40, 52)) < 0.5, parse_target("#6f8f72"), None)
    assert made.codes is not None
    written = made.write(tmp_path / "written.png")
    copy = tmp_path / "copy.png"
    copy.write_bytes(written.read_bytes())
    assert np.array_equal(read_texture(Texture(written, "srgb")),
                          read_texture(Texture(copy, "srgb")))
    assert np.array_equal(TextureReader().pixels(Texture(written, "srgb")),
                          TextureReader().pixels(Texture(copy, "srgb")))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_an_srgb_base_colour_goes_to_mitsuba_as_decoded_without_a_clipped_copy(tmp_path, dtype):
    """The bitmap Mitsuba is given of an sRGB base-colour texture is the file read back,
    decoded and clipped to [0, 1] as before (the decoding lands there already), and the decoded
    pixels themselves, not a copy of a 2048² map's 50 MB; a linear float texture over 1 is still
    clipped."""
    from showroom.model.materials import Material, Texture
    from showroom.model.spectrum import Spectrum
    from showroom.render.mitsuba.materials import (TextureReader, forget_materials,
                                                   reflectance_dict)

    white = Spectrum([380.0, 780.0], [1.0, 1.0], name="white")
    rng = np.random.default_rng(5)
    codes = rng.integers(0, np.iinfo(dtype).max + 1, size=(40, 52, 3), dtype=dtype)
    path = tmp_path / "base.png"
    path.write_bytes(fast_png(codes))
    forget_materials()
    reader = TextureReader()
    tex = Texture(path, "srgb")
    got = reflectance_dict(Material("knit", "fabric", white, base_colour=tex), reader, [])
    want = np.clip(_read_back(path, "srgb"), 0.0, 1.0)
    assert got["type"] == "bitmap" and np.array_equal(got["bitmap"], want)
    assert np.shares_memory(got["bitmap"], reader.pixels(tex))

    import OpenImageIO as oiio

    hdr = tmp_path / "base.exr"
    bright = (rng.random((8, 9, 3)) * 2.0).astype(np.float32)  # half the texels over 1
    out = oiio.ImageOutput.create(str(hdr))
    out.open(str(hdr), oiio.ImageSpec(9, 8, 3, "float"))
    out.write_image(bright)
    out.close()
    got = reflectance_dict(Material("hdr", "fabric", white,
                                    base_colour=Texture(hdr, "linear")), reader, [])
    assert np.array_equal(got["bitmap"], np.clip(bright, 0.0, 1.0))
    forget_materials()
