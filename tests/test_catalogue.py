"""Catalogue files: expansion into jobs, errors located by file, line and field, views, and the
content hashes that decide what a rerun renders.  No rendering here (tests/test_batch.py)."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from showroom.app.batch_catalogue import DEFAULT_VIEW, View, apply_view, load_catalogue, slug
from showroom.errors import InputError

import colour

# Three head-on patches under a constant light; a base-colour texture on the third (its bytes are
# an input of every job that shows it).
SCENE = """
[scene]
name = "patches"

[render]
width = 32
height = 24
spp = 4

[camera]
position = [0.0, 0.0, 1.0]
fov = 22.6

[[lights]]
name = "ambient"
kind = "constant"
illuminant = "D65"
intensity = 0.3

[materials.white]
kind = "diffuse"
dye = "colorchecker:white 9.5"

[materials.red]
kind = "diffuse"
dye = "colorchecker:red"

[materials.printed]
kind = "diffuse"
base_colour = "print.png"

[[objects]]
name = "white"
material = "white"
translate = [-0.1, 0.0, 0.0]
mesh = { generator = "patch", size = 0.08 }

[[objects]]
name = "red"
material = "red"
mesh = { generator = "patch", size = 0.08 }

[[objects]]
name = "print"
material = "printed"
translate = [0.1, 0.0, 0.0]
mesh = { generator = "patch", size = 0.08 }

[colourways.all-red]
white = "red"

[colourways.pale]
red = "white"
"""

CATALOGUE = """
[catalogue]
name = "test"
illuminants = ["D65", "A"]

[render]
spp = 2

[views.side]
azimuth = 30.0

[[products]]
name = "patches"
scene = "patches.toml"
views = ["default", "side"]
colourways = [
    "all-red",
    { name = "teal", base = "pale", dyes = { white = "colorchecker:cyan" } },
]

[[products]]
name = "again"
scene = "patches.toml"
illuminants = ["FL11"]
"""


def _write(folder, scene=SCENE, catalogue=CATALOGUE):
    from showroom.io.images import write_image

    write_image(folder / "print.png", np.full((4, 4, 3), 0.5))
    (folder / "patches.toml").write_text(scene)
    (folder / "cat.toml").write_text(catalogue)
    return folder / "cat.toml"


@pytest.fixture
def cat(tmp_path):
    return _write(tmp_path)


def _digests(path):
    return {j.id: j.digest for j in load_catalogue(path).jobs}


def test_expansion_order_names_and_output_paths(cat):
    c = load_catalogue(cat)
    # 2 colourways × 2 views × 2 illuminants, then the second product: the scene's colourways
    # (all-red, pale) × the default view × its own illuminant.
    assert [j.id for j in c.jobs] == [
        "patches/all-red/default/D65", "patches/all-red/default/A",
        "patches/all-red/side/D65", "patches/all-red/side/A",
        "patches/teal/default/D65", "patches/teal/default/A",
        "patches/teal/side/D65", "patches/teal/side/A",
        "again/all-red/default/FL11", "again/pale/default/FL11",
    ]
    assert c.illuminants == ("D65", "A", "FL11") and c.products == ("patches", "again")
    j = c.job("patches/teal/side/A")
    assert j.stem == "renders/patches/teal/side/A"
    assert j.scene.render.spp == 2 and j.scene.render.width == 32  # catalogue over scene
    assert all(light.illuminant == "A" for light in j.scene.lights)
    # teal: the 'pale' colourway (red patch → white material), then white's dye → cyan.
    assert j.scene.object("red").material == "white"
    cyan = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["cyan"]
    np.testing.assert_allclose(j.scene.materials["white"].dye(550.0), cyan[550], atol=1e-12)
    # The illuminant's chromaticity, CIE 1931 2°: colour-science's tabulated white points.
    for name in ("D65", "A"):
        ref = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"][name]
        np.testing.assert_allclose(c.job(f"patches/teal/side/{name}").white_xy, ref, atol=2e-4)
    assert len({j.digest for j in c.jobs}) == len(c.jobs)


def test_views_rotate_about_the_target():
    from showroom.model.lights import Camera, Light
    from showroom.model.materials import Material
    from showroom.model.geometry import Object
    from showroom.model.scene import Scene
    from showroom.model.spectrum import Spectrum
    from showroom.model.geometry import GeneratedMesh

    scene = Scene(objects=(Object("p", GeneratedMesh("patch", {"size": 0.1}), "m"),),
                  materials={"m": Material("m", "diffuse", Spectrum.constant(0.5))},
                  lights=(Light("l", "constant", Spectrum.constant(1.0)),),
                  camera=Camera((0.0, 0.0, 2.0)))
    assert apply_view(scene, View(DEFAULT_VIEW)) is scene
    # Right-handed about +Y: +Z turns towards +X; elevation lifts towards +Y; distance scales.
    np.testing.assert_allclose(apply_view(scene, View("a", azimuth=90.0)).camera.position,
                               (2.0, 0.0, 0.0), atol=1e-12)
    s30 = apply_view(scene, View("e", elevation=30.0, distance=0.5)).camera.position
    np.testing.assert_allclose(s30, (0.0, math.sin(math.radians(30)), math.cos(math.radians(30))),
                               atol=1e-12)
    moved = apply_view(scene, View("t", target=(0.0, 0.0, 1.0), fov=20.0)).camera
    assert moved.target == (0.0, 0.0, 1.0) and moved.position == (0.0, 0.0, 2.0)
    assert moved.fov == 20.0
    with pytest.raises(InputError, match="up"):
        apply_view(scene, View("top", elevation=90.0))


def test_slug():
    assert slug("Mango Velvet") == "Mango-Velvet" and slug("LED-B3") == "LED-B3"
    assert slug("spd/shop light.csv") == "spd-shop-light.csv" and slug("///") == "x"


# --- what a change re-renders --------------------------------------------------------------------


def test_a_changed_catalogue_colourway_changes_only_its_jobs(cat):
    before = _digests(cat)
    cat.write_text(CATALOGUE.replace("colorchecker:cyan", "colorchecker:green"))
    after = _digests(cat)
    changed = sorted(k for k in before if before[k] != after[k])
    assert changed == sorted(k for k in before if k.startswith("patches/teal/"))


def test_a_changed_scene_colourway_changes_only_its_jobs(cat):
    before = _digests(cat)
    (cat.parent / "patches.toml").write_text(SCENE.replace('[colourways.all-red]\nwhite = "red"',
                                                           '[colourways.all-red]\nwhite = "white"'))
    after = _digests(cat)
    changed = sorted(k for k in before if before[k] != after[k])
    assert changed == sorted(k for k in before if "/all-red/" in k)


def test_a_changed_texture_changes_the_jobs_that_show_it(cat):
    from showroom.io.images import write_image

    before = load_catalogue(cat)
    assert "print.png" in before.jobs[0].inputs["files"]
    write_image(cat.parent / "print.png", np.full((4, 4, 3), 0.6))
    after = _digests(cat)
    assert all(after[j.id] != j.digest for j in before.jobs)  # every job shows the print


def test_render_settings_and_illuminant_files_are_inputs(cat):
    base = _digests(cat)
    cat.write_text(CATALOGUE.replace("spp = 2", "spp = 3"))
    assert all(v != base[k] for k, v in _digests(cat).items())
    # An SPD file: its values are hashed, its name is not what matters.
    (cat.parent / "shop.csv").write_text("".join(f"{w},{1 + w / 1000}\n"
                                                 for w in range(380, 781, 10)))
    text = CATALOGUE.replace('illuminants = ["FL11"]', 'illuminants = ["shop.csv"]')
    cat.write_text(text)
    one = _digests(cat)
    (cat.parent / "shop.csv").write_text("".join(f"{w},{2 - w / 1000}\n"
                                                 for w in range(380, 781, 10)))
    two = _digests(cat)
    assert sorted(k for k in one if one[k] != two[k]) == ["again/all-red/default/shop.csv",
                                                          "again/pale/default/shop.csv"]


def test_hashes_follow_content_not_location(cat, tmp_path_factory):
    other = tmp_path_factory.mktemp("moved")
    for name in ("cat.toml", "patches.toml", "print.png"):
        shutil.copy(cat.parent / name, other / name)
    assert _digests(other / "cat.toml") == _digests(cat)


# --- errors: file, line, field -------------------------------------------------------------------


@pytest.mark.parametrize("old, new, message", [
    ('"all-red",', '"purple",', r"cat\.toml:\d+: products\[0\]\.colourways: unknown colourway "
                               r"'purple'; the scene's colourways: default, all-red, pale"),
    ('illuminants = ["D65", "A"]', 'illuminants = ["D65", "Z9"]',
     r"cat\.toml:4: catalogue\.illuminants: unknown illuminant 'Z9'"),
    ('views = ["default", "side"]', 'views = ["default", "top"]',
     r"cat\.toml:\d+: products\[0\]\.views: unknown view 'top'; defined: default, side"),
    ("[render]\nspp = 2", "[render]\nsp = 2",
     r"cat\.toml:7: render\.sp: unknown key; did you mean 'spp'\?"),
    ('dyes = { white = "colorchecker:cyan" }', 'dyes = { white = "colorchecker:nope" }',
     r"cat\.toml:\d+: products\[0\]\.colourways\.dyes\.white: .*nope"),
    ('scene = "patches.toml"\nviews', 'scene = "missing.toml"\nviews',
     r"cat\.toml:14: products\[0\]\.scene: no such scene file 'missing.toml'"),
    ('name = "again"', 'name = "patches"',
     r"cat\.toml:\d+: products\[1\]\.name: product 'patches' is listed twice"),
    ("[catalogue]", "[catalog]", r"cat\.toml:2: catalog: unknown key; did you mean 'catalogue'"),
])
def test_errors_name_file_line_and_field(cat, old, new, message):
    assert old in CATALOGUE
    cat.write_text(CATALOGUE.replace(old, new, 1))
    with pytest.raises(InputError, match=message):
        load_catalogue(cat)


def test_an_error_in_a_products_scene_names_the_scene_file(cat):
    red = 'kind = "diffuse"\ndye = "colorchecker:red"'
    (cat.parent / "patches.toml").write_text(SCENE.replace(red, red.replace("diffuse", "velvet")))
    with pytest.raises(InputError, match=r"patches\.toml:\d+: materials\.red\.kind: unknown "
                                         r"material kind 'velvet'"):
        load_catalogue(cat)


def test_malformed_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[catalogue]\nname = \n")
    with pytest.raises(InputError, match=r"bad\.toml:2: malformed TOML"):
        load_catalogue(bad)
    with pytest.raises(InputError, match="no such catalogue file"):
        load_catalogue(tmp_path / "none.toml")


# --- glTF products ------------------------------------------------------------------------------


def test_a_gltf_product_takes_its_variants_as_colourways(tmp_path):
    from conftest import shared_file

    chair = shared_file("sheen-chair", "SheenChair.glb")
    cat = tmp_path / "chairs.toml"
    cat.write_text(f'[catalogue]\nilluminants = ["D65"]\nassets = "assets"\n'
                   f'[[products]]\nname = "chair"\ngltf = "{chair.as_posix()}"\n')
    c = load_catalogue(cat)
    assert [j.colourway for j in c.jobs] == ["Mango Velvet", "Peacock Velvet"]
    assert [j.gltf_variants for j in c.jobs] == [{"chair": "Mango Velvet"},
                                                 {"chair": "Peacock Velvet"}]
    assert c.jobs[0].digest != c.jobs[1].digest
    files = c.jobs[0].inputs["files"]
    assert any(k.endswith("SheenChair.glb") for k in files)
    assert any(k.endswith(".png") or k.endswith(".jpg") for k in files)  # its textures
    # The camera frames the chair: every vertex inside the frame, the projected extent centred
    # and filling the frame tightly along one axis (pinhole projection computed here).
    import math

    from showroom.io.gltf.read import load_gltf

    v = np.concatenate([p.vertices for p in load_gltf(chair).parts])
    cam, r = c.jobs[0].scene.camera, c.jobs[0].scene.render
    pos, tgt = np.asarray(cam.position), np.asarray(cam.target)
    fwd = (tgt - pos) / np.linalg.norm(tgt - pos)
    right = np.cross(fwd, cam.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    rel = v - pos
    depth = rel @ fwd
    tx, ty = (rel @ right) / depth, (rel @ up) / depth
    half_y = math.tan(math.radians(cam.fov_y(r.width / r.height) / 2))
    half_x = half_y * r.width / r.height
    assert np.abs(tx).max() <= half_x and np.abs(ty).max() <= half_y
    assert max(np.abs(tx).max() / half_x, np.abs(ty).max() / half_y) > 0.85
    assert abs(tx.max() + tx.min()) < 0.02 * half_x and abs(ty.max() + ty.min()) < 0.02 * half_y


def test_short_name_is_the_name_within_its_group():
    # glTF objects come in as GROUP/name (scene.gltf.gltf_import's group): users give the name.
    from showroom.pipeline.studio import STAGE_FLOOR, short_name

    assert short_name("sofa/cushion") == "cushion"
    assert short_name("sofa/arm/left") == "arm/left"  # only the group is taken off
    assert short_name("cup") == "cup"
    assert short_name(f"sheen-chair/{STAGE_FLOOR}") == STAGE_FLOOR
