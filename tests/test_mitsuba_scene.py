"""Scene model → Mitsuba: the translation (plain data, meshes, materials, lights, uv placement),
the back-end registry, and small renders whose colours come from outside the code: colour-science
(``colour.sd_to_XYZ`` of a reflectance under an illuminant, the illuminants' white points),
Lambert's cosine law, and Mitsuba's own sampler.

Render tests are tiny (tens of pixels, 4-144 spp), marked slow, and skip where the LLVM variant
is not available.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from showroom.errors import InputError
from showroom.render import backends
from showroom.render.backends import render_scene
from showroom.render.mitsuba.backend import render_mitsuba
from showroom.render.mitsuba import variants as setup
from showroom.render.mitsuba.materials import PRODUCT_PLUGIN, uv_to_mitsuba
from showroom.render.mitsuba.scene import multijitter_count, translate_scene
from showroom.io.scene_toml import load_scene
from showroom.model.lights import Camera, Light, Render
from showroom.model.geometry import GeneratedMesh, Object, Transform
from showroom.model.materials import Material, Texture, uv_affine
from showroom.model.scene import Scene
from showroom.model.spectrum import Spectrum
from showroom.io.spectrum_syntax import illuminant_spectrum

import colour
from showroom.io.spectrum_syntax import scene_under
from showroom.io.meshes import load_mesh

ROOT = Path(__file__).resolve().parents[1]
SCENE_FILES = sorted((ROOT / "showroom" / "scenes").glob("*.toml"))
SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
OHTA = "ColorChecker N Ohta"
CIE_2 = "CIE 1931 2 Degree Standard Observer"


@pytest.fixture(autouse=True)
def mesh_cache(tmp_path_factory, monkeypatch):
    """PLY files go to a folder of the test session, not the user's cache."""
    monkeypatch.setenv("SHOWROOM_MESH_CACHE", str(tmp_path_factory.getbasetemp() / "meshes"))


@pytest.fixture(scope="module")
def scenes():
    return {p.stem: load_scene(p) for p in SCENE_FILES}


@pytest.fixture(scope="module")
def llvm():
    setup.configure_libllvm()  # before anything starts Dr.Jit's LLVM back-end
    import mitsuba  # noqa: F401 - a hard dependency: a broken install fails here
    try:
        return setup.select_variant("llvm_ad_spectral")
    except InputError as exc:
        pytest.skip(f"llvm_ad_spectral not available: {exc}")


def _reference_XYZ(sd, illuminant):
    """colour-science's tristimulus values of a reflectance, white Y = 1 (CIE 15:2004 7.1-7.3)."""
    ill = colour.SDS_ILLUMINANTS[illuminant]
    cmfs = colour.MSDS_CMFS[CIE_2]
    return colour.sd_to_XYZ(sd, cmfs, ill) / 100.0


def _white_xy(illuminant):
    return colour.CCS_ILLUMINANTS[CIE_2][illuminant]


def _lab(xyz, illuminant):
    wp = colour.XYZ_to_xy(_reference_XYZ(colour.sd_ones(), illuminant))
    return colour.XYZ_to_Lab(xyz, wp)


# --- scenes built through the model ---------------------------------------------------------------

PATCH_SIZE, PATCH_PITCH = 0.1, 0.125
VIEW = 0.4  # metres across the image at the patches


def patch_scene(materials, lights=None, *, width=48, height=36, spp=16) -> Scene:
    """Flat head-on patches (the ``patch`` generator, facing +Z) in a grid, one per material, seen
    by a perspective camera 1 m away whose image is VIEW metres wide; a constant light of
    radiance 1/π (a white diffuser at Y = 1) unless ``lights`` are given."""
    columns = min(3, len(materials))
    objects = []
    for i, m in enumerate(materials):
        r, c = divmod(i, columns)
        x = (c - (columns - 1) / 2) * PATCH_PITCH
        y = ((math.ceil(len(materials) / columns) - 1) / 2 - r) * PATCH_PITCH
        objects.append(Object(f"patch{i}", GeneratedMesh("patch", {"size": PATCH_SIZE}), m.name,
                              Transform(translate=(x, y, 0.0))))
    if lights is None:
        lights = [Light("ambient", "constant", illuminant_spectrum("D65"), 1 / math.pi)]
    fov = 2 * math.degrees(math.atan(VIEW / 2))
    return Scene(tuple(objects), {m.name: m for m in materials}, tuple(lights),
                 Camera((0.0, 0.0, 1.0), fov=fov, fov_axis="x"), Render(width, height, spp))


def patch_means(xyz, n, half=3):
    """Mean XYZ of a (2·half)² pixel block at each patch's centre (the layout of
    :func:`patch_scene`)."""
    columns = min(3, n)
    h, w = xyz.shape[:2]
    scale = w / VIEW
    out = []
    for i in range(n):
        r, c = divmod(i, columns)
        x = (c - (columns - 1) / 2) * PATCH_PITCH
        y = ((math.ceil(n / columns) - 1) / 2 - r) * PATCH_PITCH
        px, py = int(round(w / 2 + x * scale)), int(round(h / 2 - y * scale))
        out.append(xyz[py - half:py + half, px - half:px + half].reshape(-1, 3).mean(0))
    return np.array(out)


def _cc(name):
    return Spectrum.from_sd(colour.SDS_COLOURCHECKERS[OHTA][name], name=name)


def _write_grey_png(path, grey):
    import OpenImageIO as oiio

    a = np.repeat(np.asarray(grey, np.float64)[..., None], 3, -1)
    data = np.round(np.clip(a, 0, 1) * 65535).astype(np.uint16)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(data.shape[1], data.shape[0], 3, "uint16"))
    out.write_image(data)
    out.close()
    return path


# --- the translation (no render) ------------------------------------------------------------------


def test_importing_the_backends_and_the_command_imports_no_renderer():
    import subprocess
    import sys

    code = (
        "import sys, showroom.render.backends, showroom.render.mitsuba.scene, "
        "showroom.app.cmd_render, showroom.app.cli\n"
        "showroom.app.cli.build_parser()\n"
        "print(','.join(m for m in ('mitsuba', 'drjit', 'colour', 'trimesh') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == ""


def test_uv_placement_becomes_mitsubas_top_left_to_uv():
    # Scale (2, 3), offset (0.25, 0.5) in bottom-left coordinates.  By hand: Mitsuba's (0.1, 0.2)
    # is the model's (0.1, 0.8) → M: (0.2 + 0.25, 2.4 + 0.5) = (0.45, 2.9) → Mitsuba (0.45, -1.9).
    m = uv_to_mitsuba(uv_affine((2.0, 3.0), (0.25, 0.5)))
    np.testing.assert_allclose(m @ [0.1, 0.2, 1.0], [0.45, -1.9, 1.0], atol=1e-12)
    np.testing.assert_array_equal(uv_to_mitsuba((1, 0, 0, 0, 1, 0)), np.eye(3))


def test_multijitter_count_is_what_mitsubas_sampler_takes(llvm):
    import mitsuba as mi

    mi.set_log_level(mi.LogLevel.Error)  # the sampler warns when it rounds
    try:
        for n in (1, 2, 3, 5, 7, 8, 16, 32, 48, 64, 100, 128, 200, 1000):
            sampler = mi.load_dict({"type": "multijitter", "sample_count": n})
            assert multijitter_count(n) == sampler.sample_count(), n
    finally:
        mi.set_log_level(mi.LogLevel.Warn)


def test_cups_translate_to_roughplastic_and_a_rectangle_light(scenes):
    cups = scenes["cups"]
    d = translate_scene(cups).scene_dict
    pickle.loads(pickle.dumps(d))  # plain data: no Mitsuba object inside
    bsdfs = [v for k, v in d.items() if k.startswith("material_")]
    plastic = next(b for b in bsdfs if b["type"] == "roughplastic")
    assert plastic["distribution"] == "ggx"
    assert plastic["alpha"] == pytest.approx(0.06) and plastic["int_ior"] == pytest.approx(1.49)
    # The body is the red patch's reflectance as a native spectrum, values as Ohta tabulated.
    red = colour.SDS_COLOURCHECKERS[OHTA]["red"]
    refl = plastic["diffuse_reflectance"]
    assert refl["type"] == "regular"
    grid = np.linspace(refl["wavelength_min"], refl["wavelength_max"],
                       len(refl["values"].split(",")))
    values = np.array([float(v) for v in refl["values"].split(",")])
    np.testing.assert_allclose(np.interp(red.wavelengths, grid, values), red.values, atol=1e-6)
    key, ambient = d["light_00"], d["light_01"]
    assert key["type"] == "rectangle" and key["emitter"]["type"] == "area"
    np.testing.assert_allclose(key["to_world"], cups.lights[0].to_world())
    # Radiance = intensity × the normalised D65: at 560 nm D65 is 100 of its 560-nm value.
    em = key["emitter"]["radiance"]
    grid = np.linspace(em["wavelength_min"], em["wavelength_max"], len(em["values"].split(",")))
    at = np.interp(560.0, grid, np.array([float(v) for v in em["values"].split(",")]))
    assert at == pytest.approx(8.0 * cups.lights[0].spectrum(560.0), rel=1e-6)
    assert ambient["type"] == "constant"
    assert d["camera"]["sampler"] == {"type": "multijitter", "sample_count": 64}
    assert d["integrator"] == {"type": "path", "max_depth": 8}


def test_living_room_fabrics_are_sheen_normal_mapped_and_two_sided(scenes):
    room = scenes["living-room"]
    tr = translate_scene(room, size=(32, 24), spp=4)
    d = tr.scene_dict
    by_name = {name: d[f"material_{k:03d}"] for k, name in enumerate(room.used_materials())}
    sofa = by_name["sofa-twill"]
    assert sofa["type"] == "normalmap"
    layer = sofa["bsdf"]
    # The Charlie sheen layer over a Lambertian body: weight max(C) = strength 0.05 × the β map,
    # the sheen colour a spectrum, the body the dye texture.
    assert layer["type"] == "showroom_sheen"
    weight = layer["sheen_weight"]["bitmap"]
    assert weight.max() <= 0.05 + 1e-6 and weight.max() > 0.01
    assert layer["sheen_colour"]["type"] == PRODUCT_PLUGIN  # spectrum × the β map
    assert layer["sheen_roughness"] == room.materials["sofa-twill"].sheen.roughness
    inner = layer["base"]
    assert inner["type"] == "diffuse"
    inner = {"base_color": inner["reflectance"]}
    assert inner["base_color"]["type"] == "showroom_dye"
    assert by_name["curtain-rhomb"]["type"] == "twosided"
    assert by_name["curtain-rhomb"]["bsdf"]["bsdf"]["type"] == "diffuse"
    assert by_name["wall"] == {"type": "diffuse", "reflectance": by_name["wall"]["reflectance"]}
    # The α map arrives as α (the 16-bit PNG holds α/2: factor 2), mean about 1.
    alpha = inner["base_color"]["alpha"]["bitmap"]
    assert 0.9 < float(alpha.mean()) < 1.1 and alpha.max() > 1.0
    np.testing.assert_allclose(inner["base_color"]["alpha"]["to_uv"],
                               np.diag([12.5, 12.5, 1.0]) + [[0, 0, 0], [0, 0, -11.5], [0, 0, 0]])
    # The madder satin reaches R = 1 in the red: its α·R is clamped wavelength by wavelength.
    satin = by_name["cushion-satin"]["bsdf"]["base"]["reflectance"]
    assert satin["type"] == PRODUCT_PLUGIN and satin["max_value"] == 1.0
    assert any("cushion-satin" in n and "clamped" in n for n in tr.notes)
    # Three identical cushions share one mesh file.
    files = [v["filename"] for k, v in d.items() if k.startswith("shape_")]
    assert len(files) == len(room.objects)
    assert len(set(files)) == len(tr.meshes) < len(files)


def _read_ply_vertices(path: Path) -> np.ndarray:
    """The vertex records of a binary little-endian PLY of float properties (PLY format,
    Turk 1994), read without the code under test."""
    raw = path.read_bytes()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    lines = raw[:end].decode("ascii").splitlines()
    assert "format binary_little_endian 1.0" in lines
    count = next(int(l.split()[2]) for l in lines if l.startswith("element vertex"))
    names, in_vertex = [], False
    for line in lines:
        if line.startswith("element"):
            in_vertex = line.startswith("element vertex")
        elif line.startswith("property float") and in_vertex:
            names.append(line.split()[2])
    return np.frombuffer(raw, dtype=[(n, "<f4") for n in names], count=count, offset=end)


def test_mesh_files_are_content_named_top_left_and_reused(scenes, tmp_path):
    cups = scenes["cups"]
    first = translate_scene(cups, mesh_cache=tmp_path)
    cup_ply = next(p for p in first.meshes if p.name.startswith("cup-"))
    stamp = cup_ply.stat().st_mtime_ns
    again = translate_scene(cups, mesh_cache=tmp_path)
    assert again.meshes == first.meshes and cup_ply.stat().st_mtime_ns == stamp
    mesh = load_mesh(cups.object("cup").mesh)
    vertex = _read_ply_vertices(cup_ply)
    np.testing.assert_allclose(np.stack([vertex[k] for k in "xyz"], -1), mesh.vertices,
                               atol=1e-6)
    # Mitsuba reads a PLY's u, v as top-left coordinates: v is written as 1 - v.
    np.testing.assert_allclose(vertex["u"], mesh.visual.uv[:, 0], atol=1e-6)
    np.testing.assert_allclose(vertex["v"], 1.0 - mesh.visual.uv[:, 1], atol=1e-6)
    # A different mesh gets a different name.
    obj = replace(cups.object("cup"), mesh=GeneratedMesh("cup", {"height": 0.1}))
    other = translate_scene(replace(cups, objects=(obj, cups.object("table"))),
                            mesh_cache=tmp_path)
    assert next(p for p in other.meshes if p.name.startswith("cup-")) != cup_ply


def test_base_colour_texture_is_upsampled_and_says_so(tmp_path):
    _write_grey_png(tmp_path / "base.png", np.full((4, 4), 0.5))
    tex = Texture(tmp_path / "base.png", "srgb")
    alone = Material("print", "diffuse", Spectrum.constant(1.0), base_colour=tex)
    dyed = Material("dyed", "diffuse", _cc("yellow"), base_colour=tex)
    tr = translate_scene(patch_scene([alone, dyed]))
    d = tr.scene_dict
    a, b = d["material_000"]["reflectance"], d["material_001"]["reflectance"]
    assert a["type"] == "bitmap" and a["raw"] is False  # white dye: the bitmap alone
    # sRGB-decoded on reading: code 0.5 is linear 0.2140 (IEC 61966-2-1, by colour-science).
    np.testing.assert_allclose(a["bitmap"], colour.cctf_decoding(0.5, "sRGB"), atol=1e-4)
    assert b["type"] == PRODUCT_PLUGIN and b["b"]["type"] == "bitmap"
    assert sum("upsampled" in n for n in tr.notes) == 2


def test_backend_registry_dispatches_and_lists_choices(monkeypatch):
    assert backends.validate_backend("mitsuba") is render_mitsuba
    with pytest.raises(InputError, match="choose one of: mitsuba, pyrender"):
        backends.validate_backend("povray")
    seen = {}

    def fake(scene, options, **extra):
        seen.update(vars(options), **extra)
        return "rendered"

    monkeypatch.setitem(backends.RENDER_BACKENDS, "fake", fake)
    assert backends.render_scene("scene", backend="fake", spp=4, size=(8, 6),
                                 mesh_cache="x") == "rendered"
    assert seen["spp"] == 4 and seen["size"] == (8, 6) and seen["illuminant"] is None
    assert seen["mesh_cache"] == "x" and seen["progress"] is True
    # A back-end whose module registers it on import.
    monkeypatch.setitem(backends.BACKEND_MODULES, "ghost", "showroom.render.no_such_module")
    with pytest.raises(InputError, match="'ghost' is not available"):
        backends.validate_backend("ghost")
    with pytest.raises(ValueError):
        backends.register_backend("", fake)


# --- renders --------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.stem)
def test_every_scene_renders_without_nan(llvm, scenes, path):
    scene = scenes[path.stem]
    res = backends.render_scene(scene, size=(48, 36), spp=8, progress=False)
    assert res.xyz.shape == (36, 48, 3) and res.xyz.dtype == np.float32
    assert np.isfinite(res.xyz).all() and (res.xyz >= 0).all()
    assert res.xyz[..., 1].mean() > 0.01  # something is lit
    assert res.variant == "llvm_ad_spectral" and res.spp == 8
    assert set(res.timings) >= {"build", "load", "render", "convert"}


@pytest.mark.slow
@pytest.mark.parametrize("illuminant", ["D65", "A", "FL11"])
def test_flat_patches_through_the_model_match_colour_science(llvm, illuminant):
    names = ["dark skin", "red", "yellow", "blue", "neutral 5 (.70 D)", "white 9.5 (.05 D)"]
    mats = [Material(f"m{i}", "diffuse", _cc(n)) for i, n in enumerate(names)]
    scene = patch_scene(mats, spp=144)
    res = backends.render_scene(scene, illuminant=illuminant, progress=False)
    got = patch_means(res.xyz, len(mats))
    ref = np.array([_reference_XYZ(colour.SDS_COLOURCHECKERS[OHTA][n], illuminant)
                    for n in names])
    de = colour.delta_E(_lab(got, illuminant), _lab(ref, illuminant), method="CIE 2000")
    assert de.max() <= 0.5, dict(zip(names, de.round(3)))
    # The absolute scale: a constant light of radiance 1/π puts the white at its reference Y.
    assert got[-1, 1] == pytest.approx(ref[-1, 1], rel=0.01)


@pytest.mark.slow
def test_constant_and_directional_light_scales(llvm):
    grey = Material("grey", "diffuse", Spectrum.constant(0.5))
    white = Material("white", "diffuse", Spectrum.constant(1.0))
    d65 = illuminant_spectrum("D65")
    # A diffuser of reflectance 0.5 under a constant radiance L has Y = 0.5·π·L (the light seen
    # directly behind it, π·L); a white one facing a directional light of irradiance E has Y = E,
    # and at 60° from it E·cos 60° (Lambert).
    amb = backends.render_scene(patch_scene([grey], [Light("a", "constant", d65, 0.25)],
                                            spp=16), progress=False)
    assert patch_means(amb.xyz, 1)[0, 1] == pytest.approx(0.5 * math.pi * 0.25, rel=0.01)
    assert amb.xyz[0, 0, 1] == pytest.approx(math.pi * 0.25, rel=0.01)
    for angle in (0.0, 60.0):
        t = math.radians(angle)
        sun = Light("sun", "directional", d65, 2.0, direction=(-math.sin(t), 0.0, -math.cos(t)))
        res = backends.render_scene(patch_scene([white], [sun], spp=16), progress=False)
        assert patch_means(res.xyz, 1)[0, 1] == pytest.approx(2.0 * math.cos(t), rel=0.01)


@pytest.mark.slow
def test_alpha_map_darkens_where_it_says_and_uv_placement_moves_it(llvm, tmp_path):
    # α map, row 0 at the top: the top half 0.25, the bottom half 1 (stored as α/2, factor 2).
    grey = np.full((8, 8), 0.5)
    grey[:4] = 0.125
    path = _write_grey_png(tmp_path / "alpha.png", grey)
    dye = _cc("neutral 8 (.23 D)")

    def render(uv):
        m = Material("cloth", "fabric", dye, alpha=Texture(path, "linear", 2.0, uv))
        res = backends.render_scene(patch_scene([m], width=40, height=40, spp=16),
                                    progress=False)
        y = res.xyz[..., 1]
        c, q = 20, 5  # the patch spans 10 pixels around the centre: 5 above, 5 below
        return y[c - q + 1:c - 1, c - 3:c + 3].mean(), y[c + 1:c + q - 1, c - 3:c + 3].mean()

    top, bottom = render(uv_affine())
    assert top / bottom == pytest.approx(0.25, rel=0.03)
    # And the bottom half reaches the dye's own Y: α = 1 there.
    assert bottom == pytest.approx(_reference_XYZ(colour.SDS_COLOURCHECKERS[OHTA]
                                                  ["neutral 8 (.23 D)"], "D65")[1], rel=0.02)
    # Offset by half a tile in v (bottom-left coordinates): the halves swap.
    top, bottom = render(uv_affine(offset=(0.0, 0.5)))
    assert bottom / top == pytest.approx(0.25, rel=0.03)


@pytest.mark.slow
def test_alpha_times_reflectance_is_clamped_wavelength_by_wavelength(llvm, tmp_path):
    # A dye that reflects everything beyond 600 nm and 0.3 below, under a uniform α = 1.5.
    wl = np.arange(360.0, 831.0, 5.0)
    r = np.where(wl >= 600, 1.0, 0.3)
    dye = Spectrum(wl, r, name="step")
    path = _write_grey_png(tmp_path / "alpha.png", np.full((4, 4), 0.75))  # α = 1.5
    mats = [Material("w", "fabric", dye, alpha=Texture(path, "linear", 2.0))]
    scene = patch_scene(mats, spp=64)
    expect = {  # colour-science: the clamped reflectances written out
        "wavelength": np.minimum(1.5 * r, 1.0),  # 0.45 below 600 nm, 1 above
        "alpha": r * min(1.5, 1.0 / r.max()),  # α clamped to 1: the dye itself
    }
    for how, refl in expect.items():
        res = render_scene(scene, progress=False, alpha_clamp=how)
        got = patch_means(res.xyz, 1)
        sd = colour.SpectralDistribution(dict(zip(wl, refl)))
        ref = _reference_XYZ(sd, "D65")
        assert colour.delta_E(_lab(got, "D65"), _lab(ref, "D65"), method="CIE 2000") < 0.5, how


@pytest.mark.slow
def test_normal_map_tilts_the_shading_normal_right_and_up(llvm, tmp_path):
    import OpenImageIO as oiio

    # A constant tangent-space normal tilted 30° towards +X (image right) or +Y (image up),
    # encoded n·0.5 + 0.5 (glTF); a directional light 30° to one side or the other: Lambert gives
    # Y ∝ cos 0° = 1 on the near side and cos 60° = 0.5 on the far side.
    s, c = math.sin(math.radians(30)), math.cos(math.radians(30))
    d65 = illuminant_spectrum("D65")
    for axis in (0, 1):
        n = np.array([0.0, 0.0, c])
        n[axis] = s
        data = np.tile(np.round((0.5 * n + 0.5) * 255).astype(np.uint8), (4, 4, 1))
        path = tmp_path / f"normal{axis}.png"
        out = oiio.ImageOutput.create(str(path))
        out.open(str(path), oiio.ImageSpec(4, 4, 3, "uint8"))
        out.write_image(data)
        out.close()
        m = Material("m", "diffuse", Spectrum.constant(0.5), normal=Texture(path))
        ys = []
        for sign in (1.0, -1.0):
            towards = np.array([0.0, 0.0, c])
            towards[axis] = sign * s
            sun = Light("sun", "directional", d65, 1.0, direction=tuple(-towards))
            res = backends.render_scene(patch_scene([m], [sun], spp=16),
                                        progress=False)
            ys.append(patch_means(res.xyz, 1)[0, 1])
        assert ys[0] == pytest.approx(0.5, rel=0.02)  # R·E·cos 0°
        assert ys[1] / ys[0] == pytest.approx(0.5, rel=0.03), axis


@pytest.mark.slow
def test_plastic_cup_highlight_is_the_illuminant_and_body_the_dye(llvm, scenes):
    # The cups scene head-on, a small light below the camera where the tapered wall mirrors it.
    cups = scene_under(scenes["cups"].without("table"), "A")
    tilt = math.atan((0.04 - 0.028) / 0.09)  # the wall's slope (cups.toml: radii and height)
    key = replace(cups.lights[0], position=(0.0, 0.045 - 0.34 * math.tan(2 * tilt), 0.34),
                  target=(0.0, 0.045, 0.0), size=(0.04, 0.04), intensity=60.0)
    scene = replace(cups, lights=(key, cups.lights[1])).with_camera(
        position=(0.0, 0.045, 0.34), target=(0.0, 0.045, 0.0), fov=20.0)
    res = backends.render_scene(scene, size=(64, 64), spp=64, progress=False)
    # The cup's pixels: lit by a head-on directional light alone, over a black background.
    sun = Light("sun", "directional", key.spectrum, 1.0, direction=(0.0, 0.0, -1.0))
    mask = backends.render_scene(replace(scene, lights=(sun,)), size=(64, 64), spp=4,
                                 progress=False).xyz[..., 1] > 0
    xyz = res.xyz[mask].astype(np.float64)
    xy = xyz[:, :2] / xyz.sum(-1, keepdims=True)
    white = np.asarray(_white_xy("A"))
    dye = colour.XYZ_to_xy(_reference_XYZ(colour.SDS_COLOURCHECKERS[OHTA]["red"], "A"))
    order = np.argsort(xyz[:, 1])
    highlight = xy[order[-5:]].mean(0)
    body = np.median(xy[order[len(order) // 4: 3 * len(order) // 4]], 0)
    far = np.linalg.norm(dye - white)
    assert xyz[order[-1], 1] > 5 * np.median(xyz[:, 1])  # there is a highlight
    assert np.linalg.norm(highlight - white) < 0.15 * far
    # The body: the dye's hue (direction from the white) and most of its saturation (the clear
    # coat adds a little white everywhere).
    angle = np.degrees(np.arctan2(*(body - white)[::-1]) - np.arctan2(*(dye - white)[::-1]))
    assert abs(angle) < 2.0
    assert 0.75 < np.linalg.norm(body - white) / far <= 1.01


def _gltf_scene(tmp_path, glb: Path, group: str, variant: str) -> Scene:
    text = f"""
[scene]
name = "{group}"
[render]
width = 48
height = 36
spp = 8
[camera]
position = [0.0, 1.0, 3.0]
target = [0.0, 0.45, 0.0]
fov = 45.0
[[lights]]
kind = "directional"
direction = [-0.3, -1.0, -0.6]
intensity = 2.0
[[lights]]
kind = "constant"
intensity = 0.1
[materials.unused]
kind = "diffuse"
dye = "constant:0.5"
[[objects]]
name = "{group}"
mesh = "{glb.as_posix()}"
variant = "{variant}"
"""
    path = tmp_path / f"{group}.toml"
    path.write_text(text)
    return load_scene(path, assets_dir=tmp_path / "assets")


def _variant_colours(scene: Scene, group: str, part: str, variants) -> list[np.ndarray]:
    """Mean XYZ of the part's pixels (found by rendering it alone under the sun only) in each
    variant."""
    sun = tuple(l for l in scene.lights if l.kind == "directional")
    out, mask = [], None
    for v in variants:
        s = scene.with_gltf_variant(group, v)
        if mask is None:
            mask = backends.render_scene(replace(s.only(part), lights=sun), spp=4,
                                         progress=False).xyz[..., 1] > 0
            assert mask.sum() > 50
        out.append(backends.render_scene(s, progress=False).xyz[mask].mean(0))
    return out


@pytest.mark.slow
def test_sheen_chair_variants_differ_in_the_fabric(llvm, tmp_path):
    glb = SHARED_DATA / "sheen-chair" / "SheenChair.glb"
    if not glb.is_file():
        pytest.skip("real data not present: ../shared/data/sheen-chair/SheenChair.glb")
    scene = _gltf_scene(tmp_path, glb, "chair", "Mango Velvet")
    a, b = _variant_colours(scene, "chair", "chair/SheenChair_fabric",
                            ("Mango Velvet", "Peacock Velvet"))
    assert colour.delta_E(_lab(a, "D65"), _lab(b, "D65"), method="CIE 2000") > 10


@pytest.mark.slow
def test_velvet_sofa_variants_differ_in_the_fabric(llvm, tmp_path):
    glb = SHARED_DATA / "glam-velvet-sofa" / "GlamVelvetSofa.glb"
    if not glb.is_file():
        pytest.skip("real data not present: ../shared/data/glam-velvet-sofa/GlamVelvetSofa.glb")
    scene = _gltf_scene(tmp_path, glb, "sofa", "Champagne")
    champagne, pink = _variant_colours(scene, "sofa", "sofa/GlamVelvetSofa_fabric",
                                       ("Champagne", "Pale Pink"))
    assert colour.delta_E(_lab(champagne, "D65"), _lab(pink, "D65"), method="CIE 2000") > 10
    # Pale pink is the lighter and the redder (its base colour, glTF linear (0.76, 0.53, 0.54),
    # against champagne's (0.075, 0.06, 0.04)).
    lab_c, lab_p = _lab(champagne, "D65"), _lab(pink, "D65")
    assert lab_p[0] > lab_c[0] + 20 and lab_p[1] > lab_c[1] + 5
