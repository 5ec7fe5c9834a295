"""The server's pictures of a picked colour come from the product flow's stage: on the knit shoe
(../shared/data, skipped where absent) sage over Beach is, in the preview's scene, the very
texture ``showroom.colourway_texture`` makes (byte for byte), on the studio stage the product
flow renders; the sofa's velvet (a factor, no texture) takes the dye itself.  And the page's
WebGL model is lit and shaded as the physical render is (no glTF punctual light, no specular
lobe on cloth)."""

from __future__ import annotations

import json
import struct

import pytest

from conftest import shared_file

SAGE = "lab:62,-12,10"


def _catalogue(folder, tmp_path):
    from showroom.app.server.catalogue import Catalogue

    return Catalogue(scenes_dir=None, gltf_dirs=(folder,), cache_dir=tmp_path / "cache")


@pytest.mark.slow
def test_the_previews_picked_texture_is_the_product_flows(tmp_path):
    import showroom
    from showroom.app.server.choices import parse_colour
    from showroom.app.server.pick_view import flow_scene
    from showroom.pipeline.studio import STAGE_FLOOR

    shoe = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    cat = _catalogue(shoe.parent.parent, tmp_path)
    prod = cat.get("gltf-materialsvariantsshoe")
    part = cat.part(prod.id, None)
    flow = flow_scene(cat, prod, parse_colour(SAGE, prod.variants), part, "beach")
    assert flow.dyed == ()
    textured = {flow.scene.material_of(flow.scene.object(o)).base_colour.path
                for o in flow.objects}
    assert len(textured) == 1
    api = showroom.colourway_texture(shoe, SAGE, variant="beach", regions="auto",
                                     cache=tmp_path / "api")
    assert next(iter(textured)).read_bytes() == api.png
    assert any(o.name.endswith(STAGE_FLOOR) for o in flow.scene.objects)  # the flow's stage
    # the studio's soft key (an area light), not the catalogue's own directional one
    assert "area" in {light.kind for light in flow.scene.lights}


@pytest.mark.slow
def test_a_factor_only_velvet_takes_the_dye(tmp_path):
    from showroom.app.server.choices import parse_colour
    from showroom.app.server.pick_view import flow_scene

    sofa = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    cat = _catalogue(sofa.parent, tmp_path)
    prod = cat.get("gltf-glamvelvetsofa")
    part = cat.part(prod.id, None)
    choice = parse_colour("colorchecker:dark skin", prod.variants)
    flow = flow_scene(cat, prod, choice, part)
    assert flow.dyed
    for name in flow.dyed:
        assert flow.scene.materials[name].dye is choice.dye


def _doc(data: bytes) -> dict:
    n = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20:20 + n])


def test_the_webgl_model_is_lit_and_shaded_as_the_physical_render():
    from showroom.pipeline.texture import physical_shading

    doc = {"extensionsUsed": ["KHR_lights_punctual", "KHR_materials_sheen"],
           "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional"}]}},
           "nodes": [{"name": "key", "extensions": {"KHR_lights_punctual": {"light": 0}}},
                     {"name": "mesh", "mesh": 0}],
           "materials": [{"name": "velvet", "extensions": {
               "KHR_materials_sheen": {"sheenColorFactor": [1, 0.9, 0.9]},
               "KHR_materials_specular": {"specularColorFactor": [1, 0.9, 0.9]}}},
               {"name": "plastic"}]}
    physical_shading(doc)
    assert "extensions" not in doc and "extensions" not in doc["nodes"][0]
    assert doc["extensionsUsed"] == ["KHR_materials_sheen"]
    velvet, plastic = doc["materials"]
    assert velvet["extensions"]["KHR_materials_specular"] == {"specularFactor": 0.0}
    assert "extensions" not in plastic


def test_a_products_fidelity_comes_from_the_results_file(tmp_path):
    from types import SimpleNamespace

    from showroom.app.server.fidelity import product_fidelity, webgl_note

    results = tmp_path / "web_fidelity.json"
    results.write_text(json.dumps({"figures": [
        {"product": "sheen-chair", "file": "SheenChair.glb", "illuminant": "A",
         "view": "webgl", "region_mean_dE00": 0.83, "pixel_mean_dE00": 3.73},
        {"product": "sheen-chair", "file": "SheenChair.glb", "illuminant": "D65",
         "view": "preview", "region_mean_dE00": 0.36},
        {"product": "glam-velvet-sofa", "file": "GlamVelvetSofa.glb", "illuminant": "A",
         "view": "webgl", "region_mean_dE00": 0.97}]}))
    chair = SimpleNamespace(path=tmp_path / "x" / "SheenChair.glb")
    fid = product_fidelity(chair, results)
    assert fid["views"]["webgl"]["A"]["region_mean_dE00"] == 0.83
    assert fid["views"]["webgl"]["A"]["text"] == "within 0.8 ΔE00 of the physical render"
    assert fid["views"]["preview"] == {"D65": {"region_mean_dE00": 0.36, "pixel_mean_dE00": None,
                                               "colour": None, "text": "within 0.4 ΔE00 of "
                                               "the physical render"}}
    assert "within 0.8 dE00" in webgl_note(chair, "A", results)
    assert "not measured" in webgl_note(chair, "FL11", results)
    assert product_fidelity(SimpleNamespace(path=tmp_path / "cup.toml"), results) is None
    assert product_fidelity(chair, tmp_path / "absent.json") is None
