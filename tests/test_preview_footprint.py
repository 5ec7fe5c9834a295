"""A preview's textures at the picture's mip level (render/preview/footprint.py) and the mip levels
the preview gives the GPU (materials.mip_levels, update.upload_levels): the level from the
geometry's texel footprint, block means that keep a texture's mean, levels that keep a dark
colour's mean where the GPU's own round it up, and a frame drawn from a texture's mip level equal
to one drawn from the whole texture.

Rendering tests skip where pyrender or an off-screen OpenGL context (EGL) is not available.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from showroom.render.preview import configure_environment
from showroom.kernels.reduce import box_downsample
from showroom.render.preview.footprint import MARGIN, mip_level
from showroom.render.preview.materials import mip_levels
from conftest import require_preview

configure_environment()  # EGL before anything imports OpenGL

SCENES = Path(__file__).resolve().parents[1] / "showroom" / "scenes"


def test_the_level_is_the_footprint_less_a_margin_and_halves_exactly():
    # 2048 texels over the texture; 1/256 of it per pixel: 8 texels a pixel, level 3 sampled
    assert mip_level(1 / 256, (2048, 2048)) == 3 - MARGIN
    assert mip_level(1 / 4096, (2048, 2048)) == 0  # half a texel a pixel: magnified
    assert mip_level(None, (2048, 2048)) == 0
    # 4 x sqrt(6 x 10) = 31 texels a pixel would take level 4 - 1, but 6 halves only once
    assert mip_level(4.0, (6, 10)) == 1


def test_block_means_keep_the_mean_over_whole_blocks():
    rng = np.random.default_rng(3)
    v = rng.random((64, 32, 3)) ** 3
    low = box_downsample(v, 1 << 3)
    assert low.shape == (8, 4, 3)
    np.testing.assert_allclose(low.mean(axis=(0, 1)), v.mean(axis=(0, 1)), rtol=1e-12)
    np.testing.assert_allclose(low[1, 2], v[8:16, 16:24].mean(axis=(0, 1)), rtol=1e-12)


def test_mip_levels_keep_a_dark_checker_at_its_mean_not_rounded_up():
    codes = (np.add.outer(np.arange(256), np.arange(256)) % 2 + 5.0)[..., None].repeat(3, -1)
    levels = mip_levels(codes)
    assert [lv.shape[0] for lv in levels] == [128, 64, 32, 16, 8, 4, 2, 1]
    assert all(lv.dtype == np.uint8 for lv in levels)
    # every 2x2 block is 5.5: rounded half up (the GPU) it would be 6 everywhere
    for lv in levels[:4]:
        assert abs(lv.astype(float).mean() - 5.5) < 0.05
    assert mip_levels(np.zeros((96, 64, 3))) == ()  # not powers of two: the GPU's own


def _cup_in(scene, tmp_path: Path, name: str, texels: np.ndarray):
    """``scene`` with the cup in a material of the linear float texture ``texels``."""
    from showroom.io.images import write_image
    from showroom.model.materials import Texture
    from showroom.model.spectrum import Spectrum

    path = tmp_path / f"{name}.exr"
    write_image(path, texels, bit_depth="float", encoding="linear")
    cup = scene.object("cup").material
    new = replace(scene.materials[cup], name=f"cup@{name}",
                  base_colour=Texture(path, "linear", 1.0, (1.0, 0, 0, 0, 1.0, 0)),
                  dye=Spectrum.constant(1.0, name="white"))
    return scene.with_materials(new).with_material("cup", new.name)


def _cup_mean(scene, **kw) -> tuple[np.ndarray, int]:
    from showroom.render.preview import Preview

    with Preview(scene, **kw) as p:
        frame = p.linear()
        mask = p.object_mask("cup")
        side = p._materials[scene.object("cup").material].pr_material.baseColorTexture.source
        return frame[mask].mean(axis=0), int(side.shape[0])


def test_a_texture_at_its_mip_level_draws_as_the_whole_texture(tmp_path):
    require_preview()
    from showroom.io.scene_toml import load_scene

    scene = load_scene(SCENES / "cups.toml").with_size(64, 48)
    rng = np.random.default_rng(7)
    # a dark woven-looking texture: the dark colours are where rounding shows
    texels = np.clip(rng.normal(0.03, 0.02, (1024, 1024, 3)), 0.0, None).astype(np.float32)
    texels[0, 0] = 1.0
    cup = _cup_in(scene, tmp_path, "noise", texels)
    whole, side_whole = _cup_mean(cup, texture_levels=False)
    level, side_level = _cup_mean(cup, texture_levels=True)
    assert side_whole == 1024 and side_level < 1024  # the level was taken
    np.testing.assert_allclose(level, whole, rtol=5e-3)


def test_the_preview_keeps_a_dark_checker_at_its_mean(tmp_path):
    """The mip levels the GPU samples are the preview's own (upload_levels): a checker of codes
    5 and 6 draws half-way between the two flat textures (the GPU's own levels draw it as 6)."""
    require_preview()
    from showroom.io.scene_toml import load_scene

    scene = load_scene(SCENES / "cups.toml").with_size(64, 48)
    n = 1024
    means = []
    for name, codes in (("five", np.full((n, n), 5.0)), ("six", np.full((n, n), 6.0)),
                        ("checker", np.add.outer(np.arange(n), np.arange(n)) % 2 + 5.0)):
        texels = (codes / 255.0)[..., None].repeat(3, -1).astype(np.float32)
        texels[0, 0] = 1.0  # the texture's scale: codes are its values × 255
        means.append(_cup_mean(_cup_in(scene, tmp_path, name, texels),
                               texture_levels=False)[0])
    five, six, checker = means
    half = (checker - five) / (six - five)
    assert np.all(np.abs(half - 0.5) < 0.15), half


def test_a_texture_at_a_level_is_the_block_means_of_its_values(tmp_path):
    # made from the stored codes in one pass: the same numbers as the decoded texture's block
    # means (numpy's, of read_texture's values), and the fitting sample the decoded texture's
    import OpenImageIO as oiio

    from showroom.model.materials import Texture
    from showroom.render.preview.materials import read_texture, texture_at_level

    rng = np.random.default_rng(5)
    codes = rng.integers(0, 256, (256, 512, 3), dtype=np.uint8)
    path = tmp_path / "codes.png"
    buf = oiio.ImageBuf(oiio.ImageSpec(512, 256, 3, "uint8"))
    buf.set_pixels(oiio.ROI(0, 512, 0, 256, 0, 1, 0, 3), codes)
    assert buf.write(str(path))
    for encoding in ("srgb", "linear"):
        tex = Texture(path=path, encoding=encoding)
        full = read_texture(tex)
        for level in (1, 2):
            got, fit = texture_at_level(tex, level)
            np.testing.assert_allclose(got, box_downsample(full, 1 << level), rtol=1e-13,
                                       atol=0)
            flat = full.reshape(-1, 3)
            rows = np.random.default_rng(0).choice(len(flat), 1 << 14, replace=False)
            np.testing.assert_array_equal(fit, flat[rows])
