"""The server's pictures of a picked colour come from the product flow's stage: on the knit shoe
(../shared/data, skipped where absent) sage over Beach is, in the preview's scene, the very
texture ``showroom.colourway_texture`` makes (byte for byte), on the studio stage the product
flow renders; the sofa's velvet (a factor, no texture) takes the product flow's factor
colourway (its sheen moved to the new hue from its own).  And the page's
WebGL model is lit and shaded as the physical render is (no glTF punctual light, no specular
lobe on cloth)."""

from __future__ import annotations

import json
import struct

import numpy as np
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
def test_a_factor_only_velvet_is_dressed_by_the_product_flows_factor_stage(tmp_path):
    """The velvet (a factor, no texture) in the colour as ``showroom product`` makes a factor
    colourway (docs/outputs.md §Factor parts): drawn in a dye whose colour under D65 is the
    target's, its sheen the navy's own with its hue moved as the base colour's moves and its
    strength kept — not the picked dye with its sheen re-tinted (the preview and the physical
    jobs showed another colour than the 3-D view and product.glb)."""
    import colour

    from showroom.app.server.choices import parse_colour
    from showroom.app.server.pick_view import flow_scene

    sofa = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    cat = _catalogue(sofa.parent, tmp_path)
    prod = cat.get("gltf-glamvelvetsofa")
    part = cat.part(prod.id, None)
    choice = parse_colour("colorchecker:dark skin", prod.variants)
    flow = flow_scene(cat, prod, choice, part)
    assert len(flow.dyed) == 1
    velvet = flow.scene.materials[flow.dyed[0]]
    assert {flow.scene.material_of(flow.scene.object(o)).name for o in flow.objects} == \
        set(flow.dyed)
    assert flow.dye is velvet.dye
    # the target from colour-science: ColorChecker 2005 dark skin (xyY under D50), adapted to
    # D65 (Bradford) as linear sRGB — the base-colour factor the dye is recovered from
    cc = colour.CCS_COLOURCHECKERS["ColorChecker24 - After November 2014"]
    xyz = colour.xyY_to_XYZ(cc.data["dark skin"])
    srgb = colour.RGB_COLOURSPACES["sRGB"]
    want = colour.XYZ_to_RGB(xyz, srgb, illuminant=cc.illuminant,
                             chromatic_adaptation_transform="Bradford")
    sd = colour.SpectralDistribution(dict(zip(velvet.dye.wavelengths, velvet.dye.values)))
    got = colour.XYZ_to_RGB(colour.sd_to_XYZ(sd, illuminant=colour.SDS_ILLUMINANTS["D65"]) / 100,
                            srgb, illuminant=srgb.whitepoint)
    np.testing.assert_allclose(got, want, atol=0.01)
    # the sheen: the navy's (the file's own numbers) moved to the new hue
    navy = next(m for m in _doc(sofa.read_bytes())["materials"]
                if m["name"] == "GlamVelvetSofa_fabric_navy")
    base = np.array(navy["pbrMetallicRoughness"]["baseColorFactor"][:3])
    sheen = np.array(navy["extensions"]["KHR_materials_sheen"]["sheenColorFactor"])
    moved = sheen * (want / want.max()) / (base / base.max())
    np.testing.assert_allclose(velvet.sheen.colour, moved * sheen.max() / moved.max(), atol=0.01)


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
