"""Scene model and scene files: the files in scenes/ load, round-trip through TOML, and every
user error names the file, the line and the field."""

from __future__ import annotations

import json
import math
import pickle
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from showroom.errors import InputError
from showroom.model.lights import Camera, Light
from showroom.model.spectrum import Spectrum
from showroom.model.geometry import Transform
from showroom.io.scene_toml import dump_scene, load_scene, scene_to_dict, weave_textures
from showroom.model.materials import uv_affine
from showroom.io.spectrum_syntax import illuminant_spectrum, reflectance_spectrum

import colour
from showroom.io.spectrum_syntax import scene_under
from showroom.io.meshes import load_mesh

SCENES = Path(__file__).resolve().parents[1] / "showroom" / "scenes"
SCENE_FILES = sorted(SCENES.glob("*.toml"))
OHTA = "ColorChecker N Ohta"
CMFS_2 = "CIE 1931 2 Degree Standard Observer"
CMFS_10 = "CIE 1964 10 Degree Standard Observer"


@pytest.fixture(scope="session")
def assets(tmp_path_factory):
    return tmp_path_factory.mktemp("assets")


@pytest.fixture(scope="session")
def scenes(assets):
    return {p.stem: load_scene(p, assets_dir=assets) for p in SCENE_FILES}


# --- the project's scene files ------------------------------------------------------------------


def test_the_three_scene_files_exist():
    assert {"cups", "living-room", "swatch-board"} <= {p.stem for p in SCENE_FILES}


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.stem)
def test_scene_files_load_and_round_trip(scenes, assets, tmp_path, path):
    scene = scenes[path.stem]
    assert scene.objects and scene.lights and scene.path == path
    out = dump_scene(scene, tmp_path / "again.toml")
    again = load_scene(out, assets_dir=assets)
    assert replace(again, path=scene.path, name=scene.name) == scene
    json.dumps(scene_to_dict(scene), allow_nan=False)  # a JSON report needs no NaN
    assert pickle.loads(pickle.dumps(scene)) == scene  # scenes travel to Dask workers
    with pytest.raises(TypeError, match="read-only"):
        scene.materials["x"] = None


def test_cups_are_the_chapter_colorchecker_plastics(scenes):
    cups = scenes["cups"]
    assert sorted(cups.colourways) == ["blue", "green", "red", "yellow"]
    geometry = None
    for name in ("red", "green", "blue", "yellow"):
        s = cups.with_colourway(name)
        m = s.material_of("cup")
        assert m.kind == "plastic" and m.ior == pytest.approx(1.49) and not m.dye.estimated
        ref = colour.SDS_COLOURCHECKERS[OHTA][name]
        np.testing.assert_array_equal(m.dye.wavelengths, ref.wavelengths)
        np.testing.assert_array_equal(m.dye.values, ref.values)
        mesh = s.object("cup").mesh
        assert geometry is None or mesh == geometry  # one geometry for every colour
        geometry = mesh
    assert cups.without("table").object_names() == ["cup"]
    kinds = sorted(l.kind for l in cups.lights)
    assert kinds == ["area", "constant"]


def test_living_room_fabrics_are_woven_and_lit_by_daylight_and_led(scenes):
    room = scenes["living-room"]
    from showroom.io.images import read_image

    names = set(room.object_names())
    assert {"sofa", "cushion-left", "curtain-front", "floor", "back-wall"} <= names
    assert {l.spectrum.name for l in room.lights} >= {"D65", "LED-B3"}
    assert len(load_mesh(room.object("sofa").mesh).faces) <= 50_000
    for m in room.used_materials().values():
        if m.kind != "fabric":
            continue
        assert m.alpha is not None and m.normal is not None and m.alpha.path.is_file()
        assert m.alpha.uv_scale == pytest.approx((12.5, 12.5))
    alpha = room.materials["sofa-twill"].alpha
    a = read_image(alpha.path).float_rgb()[..., 0] * alpha.factor
    assert a.mean() == pytest.approx(1.0, abs=2e-3)  # α has mean 1 (the dye is the mean colour)
    # the sofa's dye was given as CIELAB (D65, 10°): its recovered spectrum shows that colour
    sofa = room.materials["sofa-twill"].dye
    assert sofa.estimated and sofa.source == "lab:32,4,-32"
    with colour.utilities.suppress_warnings(colour_runtime_warnings=True):
        xyz = colour.sd_to_XYZ(sofa.to_sd(), colour.MSDS_CMFS[CMFS_10],
                               colour.SDS_ILLUMINANTS["D65"]) / 100
    lab = colour.XYZ_to_Lab(xyz, colour.CCS_ILLUMINANTS[CMFS_10]["D65"])
    assert colour.delta_E(lab, [32, 4, -32], method="CIE 2000") < 0.3


def test_swatch_board_is_four_weaves_by_four_colourways(scenes):
    board = scenes["swatch-board"]
    swatches = [o for o in board.objects if o.name != "board"]
    assert len(swatches) == 16
    pairs = {tuple(o.name.split("-")) for o in swatches}
    assert pairs == {(w, c) for w in ("plain", "twill", "satin", "rhomb")
                     for c in ("indigo", "madder", "ochre", "sage")}
    for o in swatches:
        assert o.name.split("-")[0] in board.material_of(o).alpha.path.name


def test_with_illuminant_swaps_every_light_and_keeps_brightness(scenes):
    room = scenes["living-room"]
    a = scene_under(room, "A")
    assert [l.intensity for l in a.lights] == [l.intensity for l in room.lights]
    ref = colour.SDS_ILLUMINANTS["A"]
    for light in a.lights:
        s = light.spectrum
        assert s.name == "A" and light.illuminant == "A"
        sel = np.isin(ref.wavelengths, s.wavelengths)
        ratio = s.values / ref.values[sel]
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)  # CIE A's shape, scaled
        # normalised: colour-science's Y of the light itself, relative to equal energy, is 100
        with colour.utilities.suppress_warnings(colour_runtime_warnings=True):
            y = colour.sd_to_XYZ(s.to_sd(), colour.MSDS_CMFS[CMFS_2],
                                 colour.SDS_ILLUMINANTS["E"])[1]
        assert y == pytest.approx(100.0, rel=2e-3)
    small = room.with_size(64, 48).with_spp(4).with_seed(7)
    assert (small.render.width, small.render.height, small.render.spp, small.render.seed) == (
        64, 48, 4, 7)
    assert room.render.width == 320  # the original is untouched


def test_with_dye_and_with_material(scenes):
    board = scenes["swatch-board"]
    red = reflectance_spectrum("colorchecker:red")
    s = board.with_dye("plain-indigo", red)
    assert s.materials["plain-indigo"].dye == red
    assert s.materials["plain-indigo"].alpha == board.materials["plain-indigo"].alpha
    s = board.with_material("plain-indigo", "satin-sage")
    assert s.object("plain-indigo").material == "satin-sage"
    with pytest.raises(InputError, match="unknown material 'nope'"):
        board.with_material("plain-indigo", "nope")


def test_weave_textures_are_generated_deterministically(tmp_path):
    a = weave_textures("twill:3/1", tmp_path / "a", size=32, seed=3)
    b = weave_textures("twill:3/1", tmp_path / "b", size=32, seed=3)
    assert set(a) == {"alpha", "normal", "height", "beta"}
    for role in a:
        assert a[role].read_bytes() == b[role].read_bytes()
    assert weave_textures("twill:3/1", tmp_path / "a", size=32, seed=3) == a  # found, not redone
    with pytest.raises(InputError, match="unknown weave 'tweed'.*plain"):
        weave_textures("tweed", tmp_path / "c")


# --- the model -----------------------------------------------------------------------------------


def test_transform_is_scale_then_rotate_then_translate():
    m = Transform(translate=(1, 2, 3), rotate=(0, 0, 90), scale=2).matrix()
    # (1, 0, 0) → scaled (2, 0, 0) → turned 90° about z (2 → +y) → moved: (1, 4, 3)
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [1, 4, 3, 1], atol=1e-12)
    ry = Transform(rotate=(0, 90, 0)).matrix()
    np.testing.assert_allclose(ry @ [0, 0, 1, 0], [1, 0, 0, 0], atol=1e-12)  # +z → +x
    rx = Transform(rotate=(90, 0, 0)).matrix()
    np.testing.assert_allclose(rx @ [0, 1, 0, 0], [0, 0, 1, 0], atol=1e-12)  # +y → +z
    with pytest.raises(InputError, match="scale must not be zero"):
        Transform(scale=0)


def test_area_light_frame_and_camera_pose():
    d65 = illuminant_spectrum("D65")
    light = Light("l", "area", d65, position=(0, 2, 0), target=(0, 0, 0), size=(2, 1),
                  up=(0, 0, -1))
    m = light.to_world()
    np.testing.assert_allclose(m[:3, 2], [0, -1, 0], atol=1e-12)  # emits towards the target
    corner = m @ [1, 1, 0, 1]
    np.testing.assert_allclose(np.abs(corner[:3] - [0, 2, 0]), [1, 0, 0.5], atol=1e-12)
    assert light.area == 2.0
    with pytest.raises(InputError, match="needs position, target and size"):
        Light("l", "area", d65)
    cam = Camera(position=(0, 1, 5), target=(0, 1, 0), fov=60)
    pose = cam.pose()
    np.testing.assert_allclose(-pose[:3, 2], [0, 0, -1], atol=1e-12)  # looks along −Z
    np.testing.assert_allclose(pose[:3, 0], [1, 0, 0], atol=1e-12)  # +X to the right
    assert np.linalg.det(pose[:3, :3]) == pytest.approx(1.0)  # a rotation, no mirror
    assert np.linalg.det(m[:3, :3]) > 0
    assert cam.fov_y(2.0) == pytest.approx(math.degrees(2 * math.atan(math.tan(math.pi / 6) / 2)))
    with pytest.raises(InputError, match="parallel"):
        Camera(position=(0, 0, 0), target=(0, 1, 0))


def test_uv_affine_scales_rotates_then_offsets():
    m = np.eye(3)
    m[:2] = np.reshape(uv_affine(scale=(2, 3), offset=(0.5, 0), rotation=90), (2, 3))
    # (1, 1) → scaled (2, 3) → turned 90° counter-clockwise (−3, 2) → offset (−2.5, 2)
    np.testing.assert_allclose(m @ [1, 1, 1], [-2.5, 2, 1], atol=1e-12)


def test_spectrum_validates_and_is_immutable():
    wl = np.array([400.0, 500.0, 600.0])
    v = np.array([0.1, 0.2, 0.3])
    s = Spectrum(wl, v, "x")
    v[0] = 9.0
    assert s.values[0] == 0.1  # copied
    with pytest.raises(ValueError):
        s.values[0] = 1.0  # read-only
    assert s(350.0) == 0.1 and s(700.0) == 0.3 and s(450.0) == pytest.approx(0.15)
    for bad, match in (([0.1, np.nan, 0.3], "NaN"), ([0.1, -0.1, 0.3], "negative")):
        with pytest.raises(InputError, match=match):
            Spectrum(wl, bad)
    with pytest.raises(InputError, match="outside 360-830"):
        Spectrum([300, 500, 600], [0.1, 0.2, 0.3])
    with pytest.raises(InputError, match="increase"):
        Spectrum([400, 400, 600], [0.1, 0.2, 0.3])


def test_named_dyes_and_illuminants():
    s = reflectance_spectrum("colorchecker:Neutral-5")
    assert s.name == "neutral 5 (.70 D)" and not s.estimated
    np.testing.assert_array_equal(s.values, colour.SDS_COLOURCHECKERS[OHTA][s.name].values)
    with pytest.raises(InputError, match="no patch 'scarlet'; patches: dark skin"):
        reflectance_spectrum("colorchecker:scarlet")
    with pytest.raises(InputError, match="unknown dye"):
        reflectance_spectrum("velvet")
    assert illuminant_spectrum("fl11").name == "FL11"
    flat = reflectance_spectrum("constant:0.25")
    assert np.all(flat.values == 0.25) and flat.range == (360.0, 830.0)
    # a neutral of reflectance 0.25: Y = 25 under any illuminant (colour-science integrates it)
    for sd in (flat, Spectrum([380.0, 600.0, 780.0], [0.25, 0.25, 0.25])):
        with colour.utilities.suppress_warnings(colour_runtime_warnings=True):
            y = colour.sd_to_XYZ(sd.to_sd(), colour.MSDS_CMFS[CMFS_10],
                                 colour.SDS_ILLUMINANTS["A"])[1]
        assert y == pytest.approx(25.0, rel=1e-3)


# --- errors: one line naming the file, the line and the field ------------------------------------

BASE = """\
[camera]
position = [0, 0, 1]

[[lights]]
kind = "constant"
illuminant = "D65"

[materials.cotton]
kind = "diffuse"
dye = "colorchecker:red"

[materials.wool]
kind = "fabric"
dye = "constant:0.5"

[[objects]]
name = "a"
mesh = { generator = "patch" }
material = "cotton"

[[objects]]
name = "b"
mesh = { generator = "patch", size = 2 }
material = "wool"
"""


def line_of(text: str, needle: str) -> int:
    return next(i for i, l in enumerate(text.splitlines(), 1) if needle in l)


def failure(tmp_path, text: str) -> tuple[Path, str]:
    path = tmp_path / "scene.toml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_scene(path, assets_dir=tmp_path / "assets")
    message = str(info.value)
    assert "\n" not in message
    return path, message


def test_base_scene_loads(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(BASE)
    s = load_scene(path, assets_dir=tmp_path / "assets")
    assert s.object_names() == ["a", "b"] and s.material_of("b").kind == "fabric"


@pytest.mark.parametrize("old, new, needle, field, match", [
    ('material = "wool"', 'material = "wool"\n\n[[objects]]\nname = "c"\n'
     'mesh = { generator = "patch" }\nmaterial = "velvet"', 'material = "velvet"',
     "objects[2].material", r"unknown material 'velvet'; defined: cotton, wool$"),
    ('material = "wool"', 'materail = "wool"', "materail", "objects[1].materail",
     r"unknown key; did you mean 'material'\?"),
    ('[[objects]]\nname = "b"\nmesh = { generator = "patch", size = 2 }\n',
     '[[objects]]  # b\nname = "b"\n', "# b",
     "objects[1]", r"missing required field 'mesh'"),  # located at the table's header
    ('illuminant = "D65"', 'illuminant = "D66"', "D66", "lights[0].illuminant",
     r"unknown illuminant 'D66'; choose one of: A, .*D65.*FL11.*LED-B3"),
    ('mesh = { generator = "patch", size = 2 }', 'mesh = "nothere.ply"', "nothere",
     "objects[1].mesh", r"no such mesh file 'nothere.ply'"),
    ('dye = "constant:0.5"', 'dye = "constant:0.5"\nalpha = "alpha.png"', "alpha.png",
     "materials.wool.alpha", r"no such texture 'alpha.png'"),
    ('dye = "constant:0.5"', "dye = { wavelengths = [400, 500, 600], values = [0.1, nan, 0.3] }",
     "0.1, nan", "materials.wool.dye", r"NaN"),
    ('dye = "constant:0.5"', "dye = { wavelengths = [300, 500, 600], values = [0.1, 0.2, 0.3] }",
     "300", "materials.wool.dye", r"300-600 nm lie outside 360-830 nm"),
    ('size = 2 }', 'sise = 2 }', "sise", "objects[1].mesh.sise",
     r"unknown key; did you mean 'size'\?"),
    ('size = 2 }', 'size = -2 }', "size = -2", "objects[1].mesh", r"positive"),
    ('generator = "patch", size = 2', 'generator = "sofaa"', "sofaa",
     "objects[1].mesh.generator", r"choose one of: cup, .*sofa"),
    ('illuminant = "D65"', 'illuminant = "D65"\nposition = [0, 1, 0]', "position = [0, 1, 0]",
     "lights[0].position", r"not used by a constant light"),
    ("position = [0, 0, 1]", "position = [0, 0]", "position", "camera.position",
     r"expected 3 numbers"),
    ('kind = "fabric"', 'kind = "velvet"', "velvet", "materials.wool.kind",
     r"unknown material kind 'velvet'; choose one of: fabric, plastic, diffuse"),
    ('kind = "fabric"', 'kind = "fabric"\nroughness = 1.5', "roughness", "materials.wool.roughness",
     r"must lie in 0-1, got 1.5"),
])
def test_errors_name_file_line_and_field(tmp_path, old, new, needle, field, match):
    assert old in BASE
    text = BASE.replace(old, new, 1)
    path, message = failure(tmp_path, text)
    prefix = f"{path}:{line_of(text, needle)}: {field}: "
    assert message.startswith(prefix), message
    assert re.search(match, message[len(prefix):]), message


def test_malformed_toml_names_the_line(tmp_path):
    text = BASE.replace('kind = "diffuse"', 'kind = "diffuse', 1)
    path, message = failure(tmp_path, text)
    line = line_of(text, 'kind = "diffuse')
    assert message.startswith(f"{path}:{line}: malformed TOML"), message


def test_unknown_top_level_table_is_a_typo(tmp_path):
    text = BASE + "\n[camra]\nfov = 30\n"
    path, message = failure(tmp_path, text)
    assert message.startswith(f"{path}:{line_of(text, '[camra]')}: camra: unknown key; "
                              "did you mean 'camera'?")


def test_textured_material_on_a_mesh_without_uvs(tmp_path):
    import trimesh
    from showroom.io.images import write_image

    trimesh.creation.box().export(tmp_path / "box.ply")  # no texture coordinates
    write_image(tmp_path / "alpha.png", np.full((4, 4, 3), 0.5), bit_depth="uint8",
                encoding="linear")
    text = BASE.replace('dye = "constant:0.5"', 'dye = "constant:0.5"\nalpha = "alpha.png"')
    text = text.replace('mesh = { generator = "patch", size = 2 }', 'mesh = "box.ply"')
    path, message = failure(tmp_path, text)
    line = line_of(text, 'material = "wool"')
    prefix = f"{path}:{line}: objects[1].material: "
    assert message.startswith(prefix), message
    assert "has textures (alpha) but mesh 'box.ply' has no texture coordinates" in message
    # the same material on a generated mesh (which has UVs) is fine
    ok = BASE.replace('dye = "constant:0.5"', 'dye = "constant:0.5"\nalpha = "alpha.png"')
    (tmp_path / "ok.toml").write_text(ok)
    assert load_scene(tmp_path / "ok.toml").material_of("b").alpha.factor == 1.0


def test_spectrum_files_resolve_beside_the_scene_and_their_errors_are_located(tmp_path):
    (tmp_path / "dyes").mkdir()
    (tmp_path / "dyes" / "red.csv").write_text("nm,R\n400,0.05\n500,0.06\n600,0.4\n700,0.5\n")
    text = BASE.replace('dye = "constant:0.5"', 'dye = "dyes/red.csv"')
    path = tmp_path / "scene.toml"
    path.write_text(text)
    dye = load_scene(path, assets_dir=tmp_path / "a").materials["wool"].dye
    assert dye(600.0) == 0.4 and dye.source == "file:dyes/red.csv"
    (tmp_path / "dyes" / "red.csv").write_text("nm,R\n400,0.05\n500,nan\n600,0.4\n")
    path, message = failure(tmp_path, text)
    assert message.startswith(f"{path}:{line_of(text, 'red.csv')}: materials.wool.dye: ")
    assert "red.csv" in message and "NaN" in message


def test_a_scene_needs_objects_lights_camera(tmp_path):
    text = BASE.split("[[lights]]")[0] + BASE.split('illuminant = "D65"\n')[1]
    path, message = failure(tmp_path, text)
    assert message.startswith(f"{path}: missing required field 'lights'")


def test_bundled_scenes_generate_their_assets_in_the_user_cache(tmp_path, monkeypatch):
    """A bundled scene's weave maps go to $XDG_CACHE_HOME/showroom/assets, never into the
    package's own folder (read-only in many installs)."""
    from showroom.io.bundled import bundled_scene
    from showroom.io.scene_toml import load_scene

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    package = Path(__file__).resolve().parents[1] / "showroom"
    before = {p for p in package.rglob("*") if "__pycache__" not in p.parts}
    scene = load_scene(bundled_scene("swatch-board"))
    textures = [m.alpha.path for m in scene.materials.values() if m.alpha is not None]
    assert textures and all(Path(t).is_relative_to(tmp_path / "showroom" / "assets")
                            for t in textures)
    assert {p for p in package.rglob("*") if "__pycache__" not in p.parts} == before
