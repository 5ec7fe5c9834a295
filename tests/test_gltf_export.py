"""glTF export of colourways (KHR_materials_variants): each export is read back three ways, by
load_gltf, by the GLB's own JSON and BIN chunks parsed here with struct/json/numpy, and by
trimesh; colours are checked against colour-science and PNG decoding by Pillow, not the code
under test."""

from __future__ import annotations

import io
import json
import struct
import warnings
from pathlib import Path

import colour
import numpy as np
import pytest

from showroom.app.cli import main
from showroom.errors import InputError
from showroom.io.scene_toml import load_scene
from showroom.io.gltf.read import GltfTexture, load_gltf
from showroom.io.gltf.colourways import ExportColourway, load_colourways, parse_colourways
from showroom.io.gltf.export import build_colourways_glb, colourway_keys, export_colourways
from showroom.io.gltf.write import texture_transform_from_uv
from showroom.io.gltf.container import validate_glb
from showroom.io.meshes import load_mesh

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
D65_10 = colour.CCS_ILLUMINANTS["CIE 1964 10 Degree Standard Observer"]["D65"]


def shared(*parts: str) -> Path:
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not present: ../shared/data/{'/'.join(parts)}")
    return path


# --- independent readers and colours -------------------------------------------------------


def glb_chunks(data: bytes) -> tuple[dict, bytes]:
    """JSON and BIN chunks (glTF 2.0 §4.4), asserting the container's alignment rules."""
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert (magic, version, length) == (b"glTF", 2, len(data)) and length % 4 == 0
    jlen, jkind = struct.unpack_from("<I4s", data, 12)
    assert jkind == b"JSON" and jlen % 4 == 0
    doc = json.loads(data[20:20 + jlen])
    blen, bkind = struct.unpack_from("<I4s", data, 20 + jlen)
    assert bkind == b"BIN\x00" and blen % 4 == 0
    return doc, data[28 + jlen:28 + jlen + blen]


def pack_glb(doc: dict, blob: bytes) -> bytes:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(blob),
                                                                         b"BIN\x00") + blob
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def accessor(doc: dict, blob: bytes, index: int) -> np.ndarray:
    a = doc["accessors"][index]
    v = doc["bufferViews"][a["bufferView"]]
    n = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[a["type"]]
    dtype = {5126: "<f4", 5123: "<u2", 5125: "<u4"}[a["componentType"]]
    assert v.get("byteStride") in (None, np.dtype(dtype).itemsize * n)
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    return np.frombuffer(blob, dtype, a["count"] * n, start).reshape(a["count"], n)


def texture_linear_mean(doc: dict, blob: bytes, texture: int) -> np.ndarray:
    """Mean linear colour of a texture: Pillow decodes the PNG, colour-science the sRGB."""
    from PIL import Image as PILImage

    im = doc["images"][doc["textures"][texture]["source"]]
    v = doc["bufferViews"][im["bufferView"]]
    data = blob[v["byteOffset"]:v["byteOffset"] + v["byteLength"]]
    assert im["mimeType"] == "image/png" and data[:8] == b"\x89PNG\r\n\x1a\n"
    rgb = np.asarray(PILImage.open(io.BytesIO(data)).convert("RGB"), dtype=np.float64) / 255
    return colour.cctf_decoding(rgb, "sRGB").reshape(-1, 3).mean(axis=0)


def lab_linear(lab) -> np.ndarray:
    """CIELAB (D65, 10°) → linear sRGB, CAT02 to the sRGB white (colour-science)."""
    xyz = colour.Lab_to_XYZ(np.asarray(lab, dtype=np.float64), D65_10)
    return colour.XYZ_to_RGB(xyz, "sRGB", illuminant=D65_10,
                             chromatic_adaptation_transform="CAT02", apply_cctf_encoding=False)


def hex_linear(text: str) -> np.ndarray:
    rgb = np.array([int(text[i:i + 2], 16) for i in (1, 3, 5)]) / 255
    return colour.cctf_decoding(rgb, "sRGB")


def dE00(lin_a, lin_b) -> float:
    lab = [colour.XYZ_to_Lab(colour.RGB_to_XYZ(x, "sRGB", apply_cctf_decoding=False))
           for x in (lin_a, lin_b)]
    return float(colour.delta_E(lab[0], lab[1], method="CIE 2000"))


def material_named(doc: dict, name: str) -> int:
    hits = [i for i, m in enumerate(doc["materials"]) if m.get("name") == name]
    assert len(hits) == 1, name
    return hits[0]


def tint(lin) -> np.ndarray:
    lin = np.clip(lin, 0, 1)
    return lin / lin.max()


# Interreflection mapping: the texture's linear mean is the target's before 8-bit quantisation;
# quantising a 512² (or 32²) texture moves it by well under 0.1 ΔE00.
TEXTURE_MEAN_DE00 = 0.2
# colour-science's XYZ_to_RGB uses its rounded sRGB matrix; showroom inverts the RGB→XYZ matrix
# exactly: linear values differ by up to ~1.5e-5 (≈ 0.001 ΔE00).
MATRIX_TOL = 5e-5

# --- a small scene: one weave, tabulated dyes (no spectral recovery), three objects -------------

SCENE = """
[scene]
name = "export-test"
[assets]
folder = "assets"
size = 32
[camera]
position = [0.0, 0.5, 2.0]
target = [0.0, 0.3, 0.0]
[[lights]]
kind = "constant"
[materials.velvet]
kind = "fabric"
dye = "colorchecker:moderate red"
weave = "twill"
uv_scale = [4, 4]
sheen = { strength = 0.3, roughness = 0.4 }
[materials.wall]
kind = "diffuse"
dye = "constant:0.8"
[[objects]]
name = "cushion-a"
material = "velvet"
translate = [-0.3, 0.2, 0.0]
rotate = [0.0, 20.0, 0.0]
mesh = { generator = "cushion", width = 0.4, height = 0.4, thickness = 0.12 }
[[objects]]
name = "cushion-b"
material = "velvet"
translate = [0.3, 0.2, 0.0]
mesh = { generator = "cushion", width = 0.4, height = 0.4, thickness = 0.12 }
[[objects]]
name = "back"
material = "wall"
translate = [0.0, 0.0, -0.5]
mesh = { generator = "wall", width = 2.0, height = 1.5 }
"""

SCENE_COLOURWAYS = """
[[colourways]]
name = "Indigo"
[colourways.materials]
velvet = { target = "lab:32,4,-32", sheen = "#406080" }
wall = "#e8e0d0"

[[colourways]]
name = "Sage cushion"
[colourways.materials]
cushion-b = "lch:58,20,140"
"""


@pytest.fixture(scope="module")
def scene_export(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scene")
    (folder / "room.toml").write_text(SCENE)
    (folder / "colourways.toml").write_text(SCENE_COLOURWAYS)
    out = export_colourways(folder / "room.toml", folder / "colourways.toml",
                            folder / "room.glb")
    return folder, out


def test_scene_variants_and_per_variant_materials(scene_export):
    _, out = scene_export
    doc, _ = glb_chunks(out.read_bytes())
    assert [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]] == [
        "Indigo", "Sage cushion"]
    assert {"KHR_materials_variants", "KHR_materials_sheen"} <= set(doc["extensionsUsed"])
    asset = load_gltf(out)
    assert asset.variants == ("Indigo", "Sage cushion")
    names = {m.index: m.name for m in asset.materials}
    seen = {p.name: (names[p.material], {v: names[m] for v, m in p.variant_materials.items()})
            for p in asset.parts}
    assert seen == {
        "cushion-a": ("velvet", {"Indigo": "velvet (Indigo)", "Sage cushion": "velvet"}),
        "cushion-b": ("velvet", {"Indigo": "velvet (Indigo)",
                                 "Sage cushion": "velvet (Sage cushion)"}),
        "back": ("wall", {"Indigo": "wall (Indigo)", "Sage cushion": "wall"}),
    }


def test_scene_base_colours_and_sheen(scene_export):
    folder, out = scene_export
    doc, blob = glb_chunks(out.read_bytes())
    mats = doc["materials"]
    pbr = lambda name: mats[material_named(doc, name)]["pbrMetallicRoughness"]  # noqa: E731
    sheen = lambda name: mats[material_named(doc, name)]["extensions"][  # noqa: E731
        "KHR_materials_sheen"]
    # textureless: the factor is the colour, linear
    assert pbr("wall")["baseColorFactor"] == pytest.approx([0.8, 0.8, 0.8, 1.0], abs=1e-12)
    assert pbr("wall (Indigo)")["baseColorFactor"][:3] == pytest.approx(
        hex_linear("#e8e0d0"), abs=1e-9)
    # the woven default: factor × grey α texture ≈ the dye's colour under D65, 2° (α mean 1)
    scene = load_scene(folder / "room.toml")
    sd = scene.materials["velvet"].dye.to_sd()
    with warnings.catch_warnings():  # colour-science aligns D65's range to the observer's
        warnings.simplefilter("ignore", colour.utilities.ColourRuntimeWarning)
        xyz = colour.sd_to_XYZ(sd, colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"],
                               colour.SDS_ILLUMINANTS["D65"]) / 100
    dye = colour.XYZ_to_RGB(xyz, "sRGB", apply_cctf_encoding=False)
    default = np.asarray(pbr("velvet")["baseColorFactor"][:3]) * texture_linear_mean(
        doc, blob, pbr("velvet")["baseColorTexture"]["index"])
    assert dE00(default, dye) < 0.5
    # recoloured textures: mean = target (interreflection mapping), factor 1
    for name, target in (("velvet (Indigo)", lab_linear([32, 4, -32])),
                         ("velvet (Sage cushion)",
                          lab_linear(colour.LCHab_to_Lab([58, 20, 140])))):
        assert pbr(name)["baseColorFactor"] == [1.0, 1.0, 1.0, 1.0]
        mean = texture_linear_mean(doc, blob, pbr(name)["baseColorTexture"]["index"])
        assert dE00(mean, target) < TEXTURE_MEAN_DE00, name
    # sheen: given (#406080, linear) or the source's strength 0.3 × the target's hue
    assert sheen("velvet")["sheenColorFactor"] == pytest.approx([0.3] * 3)
    assert sheen("velvet (Indigo)")["sheenColorFactor"] == pytest.approx(hex_linear("#406080"))
    sage = lab_linear(colour.LCHab_to_Lab([58, 20, 140]))
    assert sheen("velvet (Sage cushion)")["sheenColorFactor"] == pytest.approx(
        0.3 * tint(sage), abs=MATRIX_TOL)
    assert sheen("velvet (Sage cushion)")["sheenRoughnessFactor"] == pytest.approx(0.4)
    # a material without sheen gets none unless the colourway gives one
    assert "KHR_materials_sheen" not in mats[material_named(doc, "wall (Indigo)")]["extensions"]


def test_scene_texture_placement_is_khr_texture_transform(scene_export):
    _, out = scene_export
    doc, _ = glb_chunks(out.read_bytes())
    info = doc["materials"][material_named(doc, "velvet (Indigo)")]["pbrMetallicRoughness"][
        "baseColorTexture"]
    # uv' = 4·uv (bottom-left origin) is, with v_glTF = 1 − v, u' = 4u, v' = 4v − 3
    tt = info["extensions"]["KHR_texture_transform"]
    assert tt["scale"] == pytest.approx([4, 4]) and tt["offset"] == pytest.approx([0, -3])
    assert tt["rotation"] == pytest.approx(0)


def test_scene_geometry_preserved(scene_export):
    folder, out = scene_export
    data = out.read_bytes()
    doc, blob = glb_chunks(data)
    scene = load_scene(folder / "room.toml")
    asset = load_gltf(out)
    for obj in scene.objects:
        mesh = load_mesh(obj.mesh)
        world = np.asarray(mesh.vertices) @ obj.matrix()[:3, :3].T + obj.matrix()[:3, 3]
        part = next(p for p in asset.parts if p.name == obj.name)
        assert len(part.vertices) == len(mesh.vertices) and len(part.faces) == len(mesh.faces)
        np.testing.assert_allclose(part.vertices, world, atol=1e-6)
        np.testing.assert_array_equal(part.faces, mesh.faces)
        np.testing.assert_allclose(part.uv, mesh.visual.uv, atol=1e-6)
        prim = doc["meshes"][part.mesh]["primitives"][0]
        pos = accessor(doc, blob, prim["attributes"]["POSITION"])
        acc = doc["accessors"][prim["attributes"]["POSITION"]]
        assert acc["min"] == pos.min(0).tolist() and acc["max"] == pos.max(0).tolist()
    for i, v in enumerate(doc["bufferViews"]):
        assert v["byteOffset"] % 4 == 0, i
    import trimesh

    loaded = trimesh.load(out)
    assert len(loaded.geometry) == len(scene.objects)
    assert sum(len(g.vertices) for g in loaded.geometry.values()) == sum(
        len(load_mesh(o.mesh).vertices) for o in scene.objects)
    assert validate_glb(data) == []


# --- the Khronos sheen chair: existing variants kept, two added ---------------------------------

CHAIR_COLOURWAYS = """
[[colourways]]
name = "Sage Velvet"
[colourways.materials]
"fabric Mystere Mango Velvet" = "lab:58,-16,12"

[[colourways]]
name = "Slate Velvet"
base_variant = "Peacock Velvet"
[colourways.materials]
SheenChair_fabric = { target = "#4a5560", sheen = "#8090a0", sheen_roughness = 0.6 }
"""


@pytest.fixture(scope="module")
def chair_export(tmp_path_factory):
    chair = shared("sheen-chair", "SheenChair.glb")
    folder = tmp_path_factory.mktemp("chair")
    (folder / "cw.toml").write_text(CHAIR_COLOURWAYS)
    return chair, export_colourways(chair, folder / "cw.toml", folder / "chair.glb")


def test_chair_keeps_its_variants_and_adds_two(chair_export):
    chair, out = chair_export
    src, new = load_gltf(chair), load_gltf(out)
    assert new.variants == ("Mango Velvet", "Peacock Velvet", "Sage Velvet", "Slate Velvet")
    assert new.materials[:len(src.materials)] == src.materials  # values and textures as they were
    names = {m.index: m.name for m in new.materials}
    for before, after in zip(src.parts, new.parts):
        assert after.name == before.name and after.material == before.material
        for v, m in before.variant_materials.items():
            assert after.variant_materials[v] == m
        np.testing.assert_array_equal(after.vertices, before.vertices)
        np.testing.assert_array_equal(after.faces, before.faces)
        np.testing.assert_array_equal(after.uv, before.uv)
    fabric = next(p for p in new.parts if p.name == "SheenChair_fabric")
    wood = next(p for p in new.parts if p.name == "SheenChair_wood")
    assert names[fabric.variant_materials["Sage Velvet"]] == \
        "fabric Mystere Mango Velvet (Sage Velvet)"
    assert names[fabric.variant_materials["Slate Velvet"]] == \
        "fabric Mystere Peacock Velvet (Slate Velvet)"
    assert wood.variant_materials["Sage Velvet"] == wood.material  # not named: the default
    assert wood.variant_materials["Slate Velvet"] == src.parts[1].variant_materials[
        "Peacock Velvet"]  # from its base variant


def test_chair_recoloured_textures_and_sheen(chair_export):
    chair, out = chair_export
    doc, blob = glb_chunks(out.read_bytes())
    src_doc, _ = glb_chunks(chair.read_bytes())
    sage = doc["materials"][material_named(doc, "fabric Mystere Mango Velvet (Sage Velvet)")]
    slate = doc["materials"][material_named(doc, "fabric Mystere Peacock Velvet (Slate Velvet)")]
    mango = src_doc["materials"][material_named(src_doc, "fabric Mystere Mango Velvet")]
    for mat, target in ((sage, lab_linear([58, -16, 12])), (slate, hex_linear("#4a5560"))):
        info = mat["pbrMetallicRoughness"]["baseColorTexture"]
        assert mat["pbrMetallicRoughness"]["baseColorFactor"] == [1.0, 1.0, 1.0, 1.0]
        assert dE00(texture_linear_mean(doc, blob, info["index"]), target) < TEXTURE_MEAN_DE00
        # placement, roughness and normal map as the source's
        assert info["extensions"] == mango["pbrMetallicRoughness"]["baseColorTexture"][
            "extensions"]
        assert mat["pbrMetallicRoughness"]["roughnessFactor"] == 0.8
        assert mat["normalTexture"] == mango["normalTexture"]
    # derived: Mango's sheen strength (max of [1, 0.329, 0.1]) × the target's hue
    assert sage["extensions"]["KHR_materials_sheen"]["sheenColorFactor"] == pytest.approx(
        1.0 * tint(lab_linear([58, -16, 12])), abs=MATRIX_TOL)
    assert sage["extensions"]["KHR_materials_sheen"]["sheenRoughnessFactor"] == 0.8
    assert slate["extensions"]["KHR_materials_sheen"]["sheenColorFactor"] == pytest.approx(
        hex_linear("#8090a0"))
    assert slate["extensions"]["KHR_materials_sheen"]["sheenRoughnessFactor"] == 0.6
    assert set(src_doc["extensionsUsed"]) <= set(doc["extensionsUsed"])
    assert doc["extensionsRequired"] == src_doc["extensionsRequired"]
    import trimesh

    assert len(trimesh.load(out).geometry) == 4


def test_chair_export_import_export_keeps_everything(chair_export, tmp_path):
    _, out = chair_export
    again = export_colourways(out, [{"name": "Rust", "materials": {
        "fabric Mystere Mango Velvet": "lab:45,30,40"}}], tmp_path / "again.glb")
    first, second = load_gltf(out), load_gltf(again)
    assert second.variants == first.variants + ("Rust",)
    assert second.materials[:len(first.materials)] == first.materials
    for a, b in zip(first.parts, second.parts):
        assert {k: v for k, v in b.variant_materials.items() if k != "Rust"} == \
            dict(a.variant_materials)
    doc, blob = glb_chunks(again.read_bytes())
    rust = doc["materials"][material_named(doc, "fabric Mystere Mango Velvet (Rust)")]
    assert dE00(texture_linear_mean(doc, blob, rust["pbrMetallicRoughness"][
        "baseColorTexture"]["index"]), lab_linear([45, 30, 40])) < TEXTURE_MEAN_DE00


def test_colourway_keys_of_a_glb(chair_export):
    chair, _ = chair_export
    doc, _ = glb_chunks(chair.read_bytes())
    keys = colourway_keys(chair)
    assert keys["materials"] == [m["name"] for m in doc["materials"]]  # all six are used
    assert keys["parts"] == [n["name"] for n in doc["nodes"]]  # one primitive a node
    assert keys["variants"] == ["Mango Velvet", "Peacock Velvet"]


def test_colourway_keys_of_a_scene(scene_export):
    folder, _ = scene_export
    assert colourway_keys(folder / "room.toml") == {
        "materials": ["velvet", "wall"], "parts": ["cushion-a", "cushion-b", "back"],
        "variants": []}


def test_export_never_overwrites_its_source(chair_export):
    _, out = chair_export
    before = out.read_bytes()
    with pytest.raises(InputError, match="overwrite an input"):
        export_colourways(out, [{"name": "Y", "materials": {"metal": "#808080"}}], out)
    assert out.read_bytes() == before


def test_sofa_fabric_without_texture_gets_a_linear_factor(tmp_path):
    sofa = shared("glam-velvet-sofa", "GlamVelvetSofa.glb")
    cws = parse_colourways([{"name": "Ochre", "base_variant": "Champagne",
                             "materials": {"GlamVelvetSofa_fabric": "lab:66,10,55"}}])
    result = build_colourways_glb(sofa, cws)
    assert result.variants == ("Champagne", "Navy", "Gray", "Black", "Pale Pink", "Ochre")
    doc, _ = glb_chunks(result.glb)
    mat = doc["materials"][material_named(doc, "GlamVelvetSofa_fabric_champagne (Ochre)")]
    target = lab_linear([66, 10, 55])
    assert mat["pbrMetallicRoughness"]["baseColorFactor"][:3] == pytest.approx(target,
                                                                           abs=MATRIX_TOL)
    assert "baseColorTexture" not in mat["pbrMetallicRoughness"]
    # a factor part's sheen as `showroom product` dresses it (docs/outputs.md §Factor parts):
    # Champagne's own sheen [0.9, 0.7, 0.6] with its hue moved as the base colour's moves (each
    # channel × the target's chromaticity over Champagne's base [0.075, 0.06, 0.04], each over
    # its largest channel), its strength 0.9 kept
    moved = np.array([0.9, 0.7, 0.6]) * tint(target) / tint(np.array([0.075, 0.06, 0.04]))
    assert mat["extensions"]["KHR_materials_sheen"]["sheenColorFactor"] == pytest.approx(
        np.clip(moved * 0.9 / moved.max(), 0, 1), abs=MATRIX_TOL)
    assert mat["extensions"]["KHR_materials_specular"] == {"specularColorFactor": [0, 0, 0]}
    assert validate_glb(result.glb) == []


# --- colourways files, placements, the checks -----------------------------------------------------


def test_colourways_json_and_errors(tmp_path):
    f = tmp_path / "cw.json"
    f.write_text(json.dumps({"colourways": [{"name": "A", "materials": {
        "m": {"target": "#102030", "sheen": [0.1, 0.2, 0.3], "sheen_roughness": 0.5}}}]}))
    (cw,) = load_colourways(f)
    assert isinstance(cw, ExportColourway) and cw.materials["m"].sheen == (0.1, 0.2, 0.3)
    bad = [
        ([{"name": "A", "materials": {"m": "#102030"}}] * 2, "used twice"),
        ([{"name": "A", "materials": {"m": {"colour": "#102030"}}}], "unknown key 'colour'"),
        ([{"name": "A", "materials": {"m": {"sheen": "#102030"}}}], "missing 'target'"),
        ([{"name": "A", "materials": {"m": "lab:120,0,0"}}], "L* must lie in 0-100"),
        ([{"name": "A", "materials": {"m": "spectrum:/etc/passwd"}}], "not accepted"),
        ([{"name": "A", "materials": {}}], "non-empty 'materials'"),
    ]
    for data, message in bad:
        with pytest.raises(InputError, match=message):
            parse_colourways(data, allow_files=False)


def test_texture_transform_inverts_the_importers_placement():
    # the importer maps KHR_texture_transform into the model's coordinates; this maps it back
    for offset, rotation, scale in (((0.2, -0.1), 0.3, (2.0, 3.0)), ((-3.0, 3.0), 0.0, (7, 7)),
                                    ((0.5, 0.25), -1.2, (1.5, 0.5))):
        placement = GltfTexture(0, 0, offset, rotation, scale).model_uv_transform()
        tt = texture_transform_from_uv(placement)
        assert tt["offset"] == pytest.approx(offset, abs=1e-12)
        assert tt["rotation"] == pytest.approx(rotation, abs=1e-12)
        assert tt["scale"] == pytest.approx(scale, abs=1e-12)
    assert texture_transform_from_uv((1, 0, 0, 0, 1, 0)) is None
    with pytest.raises(InputError, match="sheared"):
        texture_transform_from_uv((1, 0.5, 0, 0, 1, 0))


def test_validate_glb_finds_broken_files(scene_export):
    _, out = scene_export
    doc, blob = glb_chunks(out.read_bytes())
    assert validate_glb(pack_glb(doc, blob)) == []
    broken = json.loads(json.dumps(doc))
    broken["bufferViews"][0]["byteOffset"] += 2
    assert any("not a multiple of 4" in p for p in validate_glb(pack_glb(broken, blob)))
    broken = json.loads(json.dumps(doc))
    pos = broken["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    broken["accessors"][pos]["max"] = [v + 1 for v in broken["accessors"][pos]["max"]]
    assert any("min/max differ" in p for p in validate_glb(pack_glb(broken, blob)))
    broken = json.loads(json.dumps(doc))
    broken["extensionsUsed"].remove("KHR_materials_variants")
    assert any("does not list KHR_materials_variants" in p
               for p in validate_glb(pack_glb(broken, blob)))
    broken = json.loads(json.dumps(doc))
    broken["meshes"][0]["primitives"][0]["extensions"]["KHR_materials_variants"]["mappings"][
        0]["variants"].append(7)
    assert any("= 7 is not an index of KHR_materials_variants variants" in p
               for p in validate_glb(pack_glb(broken, blob)))


# --- the command line -----------------------------------------------------------------------------


def test_cli_export_json(scene_export, tmp_path, capsys):
    folder, _ = scene_export
    out = tmp_path / "product.glb"
    assert main(["export", str(folder / "room.toml"), "--colourways",
                 str(folder / "colourways.toml"), "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["variants"] == ["Indigo", "Sage cushion"] and report["output"] == str(out)
    textures = [m["texture"] for c in report["colourways"] for m in c["materials"]
                if m["base_colour"] == "texture"]
    assert len(textures) == 2 and all(t["delta_E00_mean"] < TEXTURE_MEAN_DE00 for t in textures)
    assert load_gltf(out).variants == ("Indigo", "Sage cushion")


def test_cli_bad_input_exits_2_and_writes_nothing(scene_export, tmp_path, capsys):
    folder, glb = scene_export
    source = tmp_path / "source.glb"
    source.write_bytes(glb.read_bytes())
    before = source.read_bytes()
    good = folder / "colourways.toml"
    unknown = tmp_path / "unknown.toml"
    unknown.write_text('[[colourways]]\nname = "X"\n[colourways.materials]\nvelvte = "#102030"\n')
    malformed = tmp_path / "malformed.toml"
    malformed.write_text("[[colourways]\n")
    truncated = tmp_path / "truncated.glb"
    truncated.write_bytes(before[:200])
    out = tmp_path / "out.glb"
    cases = [
        ([str(source), "-c", str(good), "-o", str(source)], "overwrite an input"),
        ([str(source), "-c", str(unknown), "-o", str(out)], "no material or part 'velvte'"),
        ([str(source), "-c", str(malformed), "-o", str(out)], "malformed TOML"),
        ([str(truncated), "-c", str(good), "-o", str(out)], "truncated.glb"),
        ([str(source), "-c", str(good), "-o", str(tmp_path / "out.png")], ".glb"),
        ([str(tmp_path / "missing.toml"), "-c", str(good), "-o", str(out)], "no such scene"),
        ([str(glb), "-c", str(good), "-o", str(out)], "exists already"),  # Indigo is a variant
    ]
    for args, message in cases:
        assert main(["export", *args]) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err, err
    assert source.read_bytes() == before
    assert not out.exists() and not list(tmp_path.glob(".out.*"))
