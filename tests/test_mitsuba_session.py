"""One loaded Mitsuba scene for a colourway × illuminant grid (``render/mitsuba/session.py``).

The truth for every cell is an independent load of that cell's own scene dict rendered with the
same seed: the grid's pixels must equal it (float32 rounding only), each colourway must show its
own texture (a spectral variant stores upsampling coefficients in a bitmap's ``data``: RGB
written there would still render, wrongly), and after the first cell no kernel is compiled.
Renders are a few dozen pixels at a few samples per pixel.
"""

from __future__ import annotations

import numpy as np

from conftest import shared_file
from showroom.io.spectrum_syntax import scene_under

SIZE, SPP = 24, 4
ILLUMINANTS = ("D65", "A", "FL11")


def _textured_quad(texture: np.ndarray, illuminant: str, *, roughness=None) -> dict:
    """A bitmap-textured diffuse (or rough plastic) square under a constant light and an area
    light of ``illuminant``, seen head-on; the film importance-samples the illuminant."""
    from showroom.render.mitsuba.render import constant_environment_dict, look_at, xyz_film_dict
    from showroom.render.mitsuba.spectra import illuminant_dict

    refl = {"type": "bitmap", "bitmap": texture.astype(np.float32), "raw": False,
            "filter_type": "bilinear", "wrap_mode": "repeat"}
    bsdf = {"type": "diffuse", "reflectance": refl} if roughness is None else {
        "type": "roughplastic", "alpha": roughness, "diffuse_reflectance": refl}
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 3},
        "camera": {"type": "perspective", "fov": 40.0,
                   "to_world": look_at([0, 0, 4], [0, 0, 0], [0, 1, 0]),
                   "film": xyz_film_dict(SIZE, SIZE, importance=illuminant),
                   "sampler": {"type": "multijitter", "sample_count": SPP}},
        "env": constant_environment_dict(illuminant, 0.5),
        "key": {"type": "rectangle", "to_world": look_at([2, 2, 3], [0, 0, 0], [0, 1, 0]),
                "emitter": {"type": "area", "radiance": illuminant_dict(illuminant, 2.0)}},
        "quad": {"type": "rectangle", "bsdf": bsdf},
    }


def _textures():
    rng = np.random.default_rng(7)
    a = np.clip(0.2 + 0.6 * rng.random((16, 16, 3)), 0, 1)
    b = np.clip(a[..., ::-1] * [0.4, 0.9, 0.6], 0, 1)  # another colourway of the same size
    return {"first": a, "second": b}


def test_grid_cells_equal_independent_loads_and_compile_once(llvm):
    from showroom.render.mitsuba.render import render_xyz
    from showroom.render.mitsuba.session import MitsubaSession, jit_timer

    session = MitsubaSession()
    compiled_after_first, means = [], {}
    for k, (cw, tex) in enumerate(_textures().items()):
        for ill in ILLUMINANTS:
            d = _textured_quad(tex, ill)
            prep = session.prepare(d, llvm)
            with jit_timer() as jit:
                grid = render_xyz(prep.scene, SPP, seed=11, progress=False, sensor=prep.sensor)
            if (cw, ill) != ("first", "D65"):
                compiled_after_first.append(jit.compiled)
            alone = render_xyz(d, SPP, seed=11, progress=False, variant=llvm)
            np.testing.assert_allclose(grid, alone, rtol=0, atol=1e-5 * float(alone.max()))
            means[cw, ill] = grid.reshape(-1, 3).mean(axis=0)
    assert session.stats["loads"] == 1 and session.stats["updates"] == 5
    # the second texture, upsampled once for its three lights (or found from an earlier session)
    assert session.stats["upsampled"] + session.stats["upsample_reused"] == 1
    assert compiled_after_first == [0] * 5
    for ill in ILLUMINANTS:  # each colourway rendered its own texture
        assert np.abs(means["first", ill] - means["second", ill]).max() > 0.02


def test_a_change_the_loaded_scene_cannot_take_reloads(llvm):
    from showroom.render.mitsuba.render import render_xyz
    from showroom.render.mitsuba.session import MitsubaSession

    tex = _textures()["first"]
    session = MitsubaSession()
    for d in (_textured_quad(tex, "D65"), _textured_quad(tex, "D65", roughness=0.2),
              _textured_quad(tex, "D65", roughness=0.3), _textured_quad(tex[:8], "D65")):
        prep = session.prepare(d, llvm)
        grid = render_xyz(prep.scene, SPP, seed=3, progress=False, sensor=prep.sensor)
        alone = render_xyz(d, SPP, seed=3, progress=False, variant=llvm)
        np.testing.assert_allclose(grid, alone, rtol=0, atol=1e-5 * float(alone.max()))
    # another BSDF type, a scalar roughness, a texture of another size: each a fresh load
    assert session.stats["loads"] == 4 and session.stats["updates"] == 0
    assert len(session.stats["reload_reasons"]) == 3


def test_shoe_colourways_through_render_mitsuba_equal_independent_renders(llvm, tmp_path,
                                                                           monkeypatch):
    """The real shoe's three variants (base-colour textures of 2048², normal and ORM maps through
    the glTF BRDF) under two lights, with one session, against renders without one."""
    shoe = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    from showroom.pipeline.load import load_render_source
    from showroom.render.backends import render_scene
    from showroom.render.mitsuba.session import MitsubaSession

    scene, _ = load_render_source(shoe, size=(SIZE, SIZE))
    session = MitsubaSession()
    means = {}
    for variant in ("beach", "midnight"):
        sc = scene.with_gltf_variant("MaterialsVariantsShoe", variant)
        for ill in ("D65", "FL11"):
            grid = render_scene(sc, illuminant=ill, spp=SPP, seed=2, progress=False,
                                  variant=llvm, session=session)
            alone = render_scene(sc, illuminant=ill, spp=SPP, seed=2, progress=False,
                                   variant=llvm)
            np.testing.assert_allclose(grid.xyz, alone.xyz, rtol=0,
                                       atol=1e-5 * float(alone.xyz.max()))
            means[variant, ill] = grid.xyz.reshape(-1, 3).mean(axis=0)
            assert grid.extra["load"] == ("loaded" if (variant, ill) == ("beach", "D65")
                                          else "updated")
    assert session.stats["loads"] == 1
    assert np.abs(means["beach", "D65"] - means["midnight", "D65"]).max() > 0.005


def test_product_grid_cells_equal_independent_renders(llvm, tmp_path, monkeypatch):
    """``showroom product``'s renders (one session for the grid) against a render of one cell's
    scene alone, same seed and its samples in the same two halves (the product takes every
    picture in halves, their difference its noise floor): the EXR the product wrote is that
    render."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    import OpenImageIO as oiio

    from showroom.pipeline.load import cache_root, load_product
    from showroom.pipeline.colourways import scene_for
    from showroom.pipeline.product import run_product
    from showroom.render.backends import render_scene

    import showroom.pipeline.product as product
    from showroom.pipeline.options import ProductOptions

    # the physical renders are under test: the previews (another renderer) are left out
    monkeypatch.setattr(product, "_preview_available", lambda: (False, "not under test"))
    out = tmp_path / "out"
    res = run_product("cushion", out, ProductOptions(
        colourways=["navy=lab:25,2,-25", "sage=#8fa382"], illuminants=["D65", "A"],
        size=(32, 24), spp=4), progress=False)
    setup = load_product("cushion", cache_root(), aspect=32 / 24)
    setup.scene = setup.scene.with_render(width=32, height=24, spp=4, seed=0)
    for cw in ("navy", "sage"):
        scene = scene_for(setup, out / "textures" / f"{cw}.png", cw)
        r = render_scene(scene_under(scene, "A"), progress=False, variant=llvm, halves=True)
        got = oiio.ImageBuf(str(out / f"{cw}_A.exr")).get_pixels(oiio.FLOAT)  # X, Y, Z
        np.testing.assert_allclose(np.asarray(got, np.float64), r.xyz, rtol=0,
                                   atol=1e-5 * float(r.xyz.max()))
    assert len(res["renders"]) == 4


def test_render_illuminant_list_equals_one_render_per_command(llvm, tmp_path, capsys):
    """``showroom render --illuminant D65,A`` (one loaded scene, A's spectrum written into it)
    writes for A what ``--illuminant A`` alone writes."""
    import OpenImageIO as oiio

    from showroom.app.cli import main
    from showroom.io.bundled import scenes_dir

    cups = scenes_dir() / "cups.toml"
    common = ["--size", "20x16", "--spp", "4", "--variant", llvm]
    assert main(["render", str(cups), "--illuminant", "D65,A", "-o", str(tmp_path / "grid"),
                 *common]) == 0
    assert main(["render", str(cups), "--illuminant", "A", "-o", str(tmp_path / "alone"),
                 *common]) == 0
    capsys.readouterr()
    read = lambda p: oiio.ImageBuf(str(p)).get_pixels(oiio.FLOAT)  # noqa: E731
    grid, alone = read(tmp_path / "grid_A.exr"), read(tmp_path / "alone.exr")
    np.testing.assert_allclose(grid, alone, rtol=0, atol=1e-5 * float(alone.max()))
    assert np.abs(read(tmp_path / "grid_D65.exr").mean((0, 1)) - alone.mean((0, 1))).max() > 0.01


def test_a_colourway_upsamples_only_its_changed_texels(llvm):
    """A new colourway of a bitmap changes its region's texels only: the session upsamples those
    alone (a small bitmap of their distinct colours) into a copy of the loaded data, and the
    data equals what Mitsuba makes of the whole new bitmap (its upsampling is texel by texel),
    bit for bit, for distinct and for repeated colours; a bitmap that changes nearly everywhere
    is upsampled whole."""
    import mitsuba as mi

    from showroom.render.mitsuba.render import load_dict_fresh
    from showroom.render.mitsuba.session import MitsubaSession, forget_upsampled

    rng = np.random.default_rng(11)
    base = rng.random((64, 48, 3))
    region = np.zeros((64, 48), bool)
    region[10:30, 5:40] = True  # 700 of 3072 texels
    new = base.copy()
    new[region] = np.clip(new[region] * [0.3, 0.5, 0.9], 0, 1)
    forget_upsampled()
    session = MitsubaSession()
    session.prepare(_textured_quad(base, "D65"), llvm)
    prep = session.prepare(_textured_quad(new, "D65"), llvm)
    assert prep.how == "updated"
    assert session.stats["texels_upsampled"] == int(region.sum())
    got = np.array(mi.traverse(prep.scene)["quad.bsdf.reflectance.data"])
    whole = _textured_quad(new, "D65")["quad"]["bsdf"]["reflectance"]
    want = np.array(mi.traverse(load_dict_fresh(whole, mi))["data"])
    assert got.shape == want.shape and np.array_equal(got, want)
    # a region of a few colours (as 8-bit codes give): each colour upsampled once, the same data
    palette = rng.random((5, 3))
    quantised = base.copy()
    quantised[region] = palette[rng.integers(0, 5, int(region.sum()))]
    prep = session.prepare(_textured_quad(quantised, "D65"), llvm)
    got = np.array(mi.traverse(prep.scene)["quad.bsdf.reflectance.data"])
    whole = _textured_quad(quantised, "D65")["quad"]["bsdf"]["reflectance"]
    assert np.array_equal(got, np.array(mi.traverse(load_dict_fresh(whole, mi))["data"]))
    # changed everywhere: the whole bitmap upsampled
    before = session.stats["texels_upsampled"]
    session.prepare(_textured_quad(1.0 - base, "D65"), llvm)
    assert session.stats["texels_upsampled"] == before
    session.close()
