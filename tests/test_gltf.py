"""glTF import on the real Khronos/Wayfair models: variants, materials, sheen and geometry as
the file's own JSON (read here without pygltflib) and trimesh's loader give them."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from showroom.errors import InputError
from showroom.io.scene_toml import dump_scene, load_scene
from showroom.io.gltf.to_model import gltf_import, gltf_materials, gltf_objects
from showroom.io.gltf.read import load_gltf
from showroom.io.meshes import load_mesh

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def shared(*parts: str) -> Path:
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not present: ../shared/data/{'/'.join(parts)}")
    return path


@pytest.fixture(scope="module")
def chair():
    return shared("sheen-chair", "SheenChair.glb")


@pytest.fixture(scope="module")
def sofa():
    return shared("glam-velvet-sofa", "GlamVelvetSofa.glb")


def glb_chunks(path: Path) -> tuple[dict, bytes]:
    """The JSON and BIN chunks of a GLB (glTF 2.0 §4.4: 12-byte header, then chunks)."""
    data = path.read_bytes()
    magic, version, _ = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2
    length, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    doc = json.loads(data[20 : 20 + length])
    off = 20 + length
    blen, bkind = struct.unpack_from("<I4s", data, off)
    assert bkind == b"BIN\x00"
    return doc, data[off + 8 : off + 8 + blen]


def test_chair_variants_and_mappings_match_the_json(chair):
    doc, _ = glb_chunks(chair)
    names = [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]]
    asset = load_gltf(chair)
    assert list(asset.variants) == names == ["Mango Velvet", "Peacock Velvet"]
    for part in asset.parts:
        prim = doc["meshes"][part.mesh]["primitives"][part.primitive]
        mappings = prim.get("extensions", {}).get("KHR_materials_variants", {}).get("mappings", [])
        expected = {names[v]: m["material"] for m in mappings for v in m["variants"]}
        assert part.variant_materials == expected
        assert part.material == prim["material"]


def test_chair_materials_and_sheen_match_the_json(chair):
    doc, _ = glb_chunks(chair)
    asset = load_gltf(chair)
    for m, raw in zip(asset.materials, doc["materials"]):
        pbr = raw["pbrMetallicRoughness"]
        assert m.name == raw["name"]
        # (a factor the file leaves out is glTF's default, white)
        assert m.base_colour_factor == tuple(pbr.get("baseColorFactor", [1, 1, 1, 1]))
        assert m.roughness == pbr.get("roughnessFactor", 1.0)
        sheen = raw.get("extensions", {}).get("KHR_materials_sheen")
        if sheen:
            assert m.sheen_colour == tuple(sheen["sheenColorFactor"])
            assert m.sheen_roughness == sheen["sheenRoughnessFactor"]
        else:
            assert m.sheen_colour is None


def test_chair_geometry_matches_trimesh(chair):
    import trimesh
    scene = trimesh.load(chair, force="scene", process=False)
    asset = load_gltf(chair)
    for part in asset.parts:
        geom = scene.geometry[part.name]
        transform, _ = scene.graph[part.name]
        expected = trimesh.transform_points(geom.vertices, transform)
        np.testing.assert_allclose(part.vertices, expected, atol=1e-6)
        np.testing.assert_array_equal(part.faces, geom.faces)
        np.testing.assert_allclose(part.uv, geom.visual.uv, atol=1e-7)  # v flipped, as trimesh
        assert part.trimesh().visual.uv.shape == (len(part.vertices), 2)


def test_peacock_variant_objects_and_materials(chair, tmp_path):
    doc, binary = glb_chunks(chair)
    objects, materials = gltf_import(chair, "Peacock Velvet", group="chair", cache_dir=tmp_path)
    fabric = next(o for o in objects if o.name == "chair/SheenChair_fabric")
    raw = doc["materials"][4]  # the Peacock fabric, mapped to variant 1 in the file
    assert fabric.material == f"chair/{raw['name']}" and fabric.variant == "Peacock Velvet"
    m = materials[fabric.material]
    sheen = raw["extensions"]["KHR_materials_sheen"]
    assert m.kind == "fabric"
    assert m.sheen.colour == tuple(sheen["sheenColorFactor"])
    assert m.sheen.roughness == sheen["sheenRoughnessFactor"]
    assert m.roughness == pytest.approx(raw["pbrMetallicRoughness"]["roughnessFactor"] ** 2)
    assert m.normal.factor == raw["normalTexture"]["scale"]
    # the dye is an estimate whose linear sRGB under D65 is the file's base colour factor
    assert m.dye.estimated
    import colour
    with colour.utilities.suppress_warnings(colour_runtime_warnings=True):
        xyz = colour.sd_to_XYZ(m.dye.to_sd(), colour.MSDS_CMFS[
            "CIE 1931 2 Degree Standard Observer"], colour.SDS_ILLUMINANTS["D65"]) / 100
    rgb = colour.XYZ_to_RGB(xyz, "sRGB")
    np.testing.assert_allclose(rgb, raw["pbrMetallicRoughness"]["baseColorFactor"][:3],
                               atol=0.01)
    # the base-colour texture is the file's image, byte for byte
    tex = raw["pbrMetallicRoughness"]["baseColorTexture"]
    view = doc["bufferViews"][doc["images"][doc["textures"][tex["index"]]["source"]]["bufferView"]]
    start = view.get("byteOffset", 0)
    assert m.base_colour.path.read_bytes() == binary[start : start + view["byteLength"]]
    assert m.base_colour.encoding == "srgb"


def test_texture_transform_lands_where_gltf_puts_it(chair, tmp_path):
    doc, _ = glb_chunks(chair)
    raw = doc["materials"][1]["pbrMetallicRoughness"]["baseColorTexture"]
    t = raw["extensions"]["KHR_texture_transform"]
    materials = gltf_materials(chair, group="chair", cache_dir=tmp_path)
    tex = materials["chair/wood Brown"].base_colour
    ox, oy = t.get("offset", [0, 0])
    sx, sy = t.get("scale", [1, 1])
    r = t.get("rotation", 0.0)
    for u, v in [(0.1, 0.2), (0.7, 0.4), (-1.3, 2.5)]:
        # glTF (KHR_texture_transform README): uv' = T·R·S·uv with v measured downwards,
        # R = [[cos r, sin r], [−sin r, cos r]]; the model measures v upwards (v_gltf = 1 − v).
        g = np.array([u, 1 - v])
        g = np.array([sx * g[0], sy * g[1]])
        g = np.array([np.cos(r) * g[0] + np.sin(r) * g[1], -np.sin(r) * g[0] + np.cos(r) * g[1]])
        g = g + [ox, oy]
        expected = [g[0], 1 - g[1]]
        got = tex.uv_matrix() @ [u, v, 1.0]
        np.testing.assert_allclose(got[:2], expected, atol=1e-12)


def test_sofa_has_five_colourways_as_in_the_json(sofa, tmp_path):
    doc, _ = glb_chunks(sofa)
    names = [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]]
    asset = load_gltf(sofa)
    assert list(asset.variants) == names and len(names) == 5
    assert {"Champagne", "Navy", "Gray", "Black", "Pale Pink"} == set(names)
    for variant in names:
        objects = gltf_objects(sofa, variant, group="sofa", cache_dir=tmp_path)
        fabric = next(o for o in objects if o.name == "sofa/GlamVelvetSofa_fabric")
        index = names.index(variant)
        prim = doc["meshes"][1]["primitives"][0]
        mapping = prim["extensions"]["KHR_materials_variants"]["mappings"]
        expected = next(m["material"] for m in mapping if index in m["variants"])
        assert fabric.material == f"sofa/{doc['materials'][expected]['name']}"
        raw = doc["materials"][expected]
        m = asset.materials[expected]
        assert m.sheen_colour == tuple(raw["extensions"]["KHR_materials_sheen"]["sheenColorFactor"])
        assert m.base_colour_factor == tuple(raw["pbrMetallicRoughness"]["baseColorFactor"])


def test_unknown_variant_lists_the_real_ones(chair, tmp_path):
    with pytest.raises(InputError, match="no variant 'Mango'; variants: Mango Velvet, "
                                         "Peacock Velvet"):
        gltf_objects(chair, "Mango", cache_dir=tmp_path)


SCENE = """\
[assets]
folder = "assets"

[camera]
position = [0, 0.8, 2.0]
target = [0, 0.4, 0]

[[lights]]
kind = "area"
position = [1, 2, 2]
target = [0, 0.4, 0]
size = [1, 1]

[materials.cotton]
kind = "fabric"
dye = "colorchecker:blue"

[[objects]]
name = "chair"
mesh = "{chair}"
variant = "{variant}"

[[objects]]
name = "mine"
mesh = "{chair}"
translate = [1, 0, 0]
material = {{ SheenChair_fabric = "cotton" }}

[colourways.peacock]
chair = {{ variant = "Peacock Velvet" }}
"""


def test_a_scene_loads_the_chair_with_a_variant(chair, tmp_path):
    path = tmp_path / "chair.toml"
    path.write_text(SCENE.format(chair=chair.as_posix(), variant="Mango Velvet"))
    scene = load_scene(path)
    assert scene.groups()["chair"] == [f"chair/{n}" for n in
                                       ("SheenChair_fabric", "SheenChair_wood",
                                        "SheenChair_metal", "SheenChair_label")]
    assert scene.object("chair/SheenChair_fabric").material == "chair/fabric Mystere Mango Velvet"
    assert scene.object("mine/SheenChair_fabric").material == "cotton"
    assert scene.object("mine/SheenChair_wood").material == "mine/wood Brown"
    peacock = scene.with_colourway("peacock")
    assert peacock.object("chair/SheenChair_wood").material == "chair/wood Black"
    assert peacock.object("mine/SheenChair_fabric").material == "cotton"  # override kept
    assert scene.with_gltf_variant("chair", None).object("chair/SheenChair_fabric").material \
        == "chair/fabric Mystere Mango Velvet"  # the file's default
    mesh = load_mesh(scene.object("chair/SheenChair_label").mesh)
    np.testing.assert_allclose(mesh.vertices, load_gltf(chair).part(3, 0).vertices)
    # images were extracted under the scene's assets folder
    assert scene.material_of("chair/SheenChair_fabric").base_colour.path.is_relative_to(
        tmp_path / "assets" / "gltf")
    again = load_scene(dump_scene(scene, tmp_path / "again.toml"))
    from dataclasses import replace

    assert replace(again, path=scene.path, name=scene.name) == scene


def test_a_scene_with_an_unknown_variant_names_the_line(chair, tmp_path):
    path = tmp_path / "chair.toml"
    text = SCENE.format(chair=chair.as_posix(), variant="Mango")
    path.write_text(text)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if 'variant = "Mango"' in l)
    with pytest.raises(InputError) as info:
        load_scene(path)
    assert str(info.value) == (f"{path}:{line}: objects[0].variant: unknown variant 'Mango'; "
                               "variants in SheenChair.glb: Mango Velvet, Peacock Velvet")


def test_uris_outside_the_files_folder_are_refused(tmp_path):
    # A glTF from a client must not read files beside or above it through "../" URIs.
    import json as _json

    from showroom.errors import InputError
    from showroom.io.gltf.read import load_gltf

    (tmp_path / "secret.bin").write_bytes(b"\0" * 64)
    sub = tmp_path / "product"
    sub.mkdir()
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": "../secret.bin", "byteLength": 64}],
           "scenes": [{"nodes": []}], "scene": 0}
    (sub / "p.gltf").write_text(_json.dumps(doc))
    with pytest.raises(InputError, match="outside the file's folder"):
        load_gltf(sub / "p.gltf")


# --- PBR textures: metallic-roughness, occlusion (and its TEXCOORD_1), normal scale --------------


def test_shoe_orm_map_is_metallic_roughness_and_occlusion(tmp_path):
    gltf = shared("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    doc = json.loads(gltf.read_text())
    _, materials = gltf_import(gltf, cache_dir=tmp_path)
    for raw in doc["materials"]:
        m = next(v for v in materials.values() if v.name.startswith("MaterialsVariantsShoe/")
                 and v.base_colour.path.name == doc["images"][doc["textures"][
                     raw["pbrMetallicRoughness"]["baseColorTexture"]["index"]]["source"]]["uri"])
        mr_image = doc["images"][doc["textures"][
            raw["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"]]["source"]]["uri"]
        occ_image = doc["images"][doc["textures"][raw["occlusionTexture"]["index"]]["source"]]["uri"]
        assert m.metallic_roughness.path.name == mr_image == "occlusionRougnessMetalness.jpg"
        assert m.occlusion.path.name == occ_image
        assert m.occlusion.factor == raw["occlusionTexture"]["strength"]
        assert m.metallic_roughness.encoding == "linear" and m.occlusion.texcoord == 0
        assert m.normal.factor == raw["normalTexture"]["scale"]
        assert m.brdf == "gltf" and m.metallic == raw["pbrMetallicRoughness"]["metallicFactor"]
        assert m.roughness == raw["pbrMetallicRoughness"]["roughnessFactor"] ** 2


def test_chair_occlusion_uses_its_second_texture_coordinates(chair, tmp_path):
    doc, binary = glb_chunks(chair)
    _, materials = gltf_import(chair, cache_dir=tmp_path)
    for raw in doc["materials"]:
        m = materials[f"SheenChair/{raw['name']}"]
        assert m.occlusion.texcoord == raw["occlusionTexture"]["texCoord"] == 1
        wood = raw["pbrMetallicRoughness"].get("metallicRoughnessTexture")
        assert (m.metallic_roughness is not None) == (wood is not None)
    # TEXCOORD_1 read from the binary chunk here (float32 VEC2), flipped to bottom-left
    asset = load_gltf(chair)
    part = asset.parts[0]
    acc = doc["accessors"][doc["meshes"][part.mesh]["primitives"][part.primitive][
        "attributes"]["TEXCOORD_1"]]
    view = doc["bufferViews"][acc["bufferView"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    uv1 = np.frombuffer(binary, "<f4", acc["count"] * 2, start).reshape(-1, 2)
    np.testing.assert_allclose(part.uv1[:, 0], uv1[:, 0], rtol=0, atol=1e-7)
    np.testing.assert_allclose(part.uv1[:, 1], 1.0 - uv1[:, 1], rtol=0, atol=1e-7)
    np.testing.assert_allclose(part.trimesh().metadata["uv1"], part.uv1)


def test_sofa_normal_map_scale_and_transform_per_variant(sofa, tmp_path):
    doc, _ = glb_chunks(sofa)
    _, materials = gltf_import(sofa, cache_dir=tmp_path)
    for raw in doc["materials"]:
        if "normalTexture" not in raw:
            continue
        m = materials[f"GlamVelvetSofa/{raw['name']}"]
        t = raw["normalTexture"]["extensions"]["KHR_texture_transform"]
        assert m.normal.factor == raw["normalTexture"]["scale"]
        # KHR_texture_transform's T·R·S (its README), in bottom-left coordinates F·M·F
        c, s = np.cos(t["rotation"]), np.sin(t["rotation"])
        sx, sy = t["scale"]
        ox, oy = t.get("offset", (0.0, 0.0))
        mm = np.array([[1, 0, ox], [0, 1, oy], [0, 0, 1]]) @ np.array(
            [[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ np.diag([sx, sy, 1.0])
        f = np.array([[1, 0, 0], [0, -1, 1], [0, 0, 1.0]])
        np.testing.assert_allclose(m.normal.uv_matrix(), f @ mm @ f, atol=1e-12)
        assert m.occlusion.uv_transform == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
