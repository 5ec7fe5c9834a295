"""A colour on a part whose colour is its material's factor (the velvet sofa of ../shared/data,
skipped where absent) is the same material on the web page, in the page's GLB download and in
``showroom product``'s ``product.glb``: all three come from the product flow's factor stage
(docs/outputs.md §Factor parts), so the same product, part and colour give the same
base-colour factor and sheen colour.

The reference is a real ``showroom product`` run (previews only, 16 × 12) with the colourway
``madder=lab:40,52,30``; its GLB's colourway material is compared, value for value and with every
other field, with the material of the variant ``showroom pick`` of ``model.glb`` and of the
export's variant, each named apart (the page's after the view's own shading step,
``showroom.pipeline.texture.view_glb``, applied to the product flow's GLB as well); and the page's
swap without a GLB (``GET /api/products/{id}/factors``) names the velvet's own material and sets
the product flow's base-colour factor and sheen colour on it (under A: those of the page's GLB
under A).
"""

from __future__ import annotations

import json
import struct

import pytest

from showroom.app.cli import main

from conftest import shared_file

COLOUR = "lab:40,52,30"


def _doc(glb: bytes) -> dict:
    length = struct.unpack_from("<I", glb, 12)[0]
    return json.loads(glb[20:20 + length])


def _variant_material(doc: dict, variant: str) -> dict:
    """The material the variant ``variant`` maps the product's one changed primitive set to
    (named ``… variant`` or, by ``showroom export``, ``… (variant)``), its name left out."""
    names = [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]]
    vi = names.index(variant)
    found = {m["material"] for mesh in doc["meshes"] for prim in mesh["primitives"]
             for m in prim.get("extensions", {}).get("KHR_materials_variants", {}).get(
                 "mappings", []) if vi in m["variants"]
             and doc["materials"][m["material"]]["name"].rstrip(")").endswith(variant)}
    assert len(found) == 1, found
    mat = dict(doc["materials"][found.pop()])
    mat.pop("name")
    return mat


@pytest.mark.slow
def test_the_page_export_and_product_flow_give_one_factor_material(llvm, asset_cache, tmp_path):
    from fastapi.testclient import TestClient

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    sofa = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    out = tmp_path / "product"
    assert main(["product", str(sofa), "-o", str(out), "-c", f"madder={COLOUR}",
                 "--illuminant", "D65", "--size", "16x12", "--preview-only"]) == 0
    from showroom.pipeline.texture import view_glb

    made = (out / "product.glb").read_bytes()
    flow = _variant_material(_doc(made), "madder")
    # the page's GLB is shaded for the view as the physical render shades it (view_glb)
    viewed = _variant_material(_doc(view_glb(made, None)), "madder")
    app = create_app(tmp_path / "server", ServerOptions(scenes_dir=None, gltf_dirs=(sofa.parent,),
                                                        warm_workers=False))
    with TestClient(app) as client:
        pid = next(p["id"] for p in client.get("/api/products").json()["products"]
                   if p["kind"] == "gltf")
        part = client.get(f"/api/products/{pid}").json()["default_part"]
        r = client.get(f"/api/products/{pid}/model.glb", params={"colour": COLOUR, "part": part})
        assert r.status_code == 200, r.text[:300]
        page = _variant_material(_doc(r.content), "showroom pick")
        r = client.get("/api/export.glb", params={"product": pid, "colour": COLOUR, "part": part})
        assert r.status_code == 200, r.text[:300]
        exported = _doc(r.content)
        # the page's swap without a GLB: the fields the pick's material changes, and their values
        factors = client.get(f"/api/products/{pid}/factors",
                             params={"colour": COLOUR, "part": part}).json()
        under_a = client.get(f"/api/products/{pid}/factors",
                             params={"colour": COLOUR, "part": part, "illuminant": "A"}).json()
        r = client.get(f"/api/products/{pid}/model.glb",
                       params={"colour": COLOUR, "part": part, "illuminant": "A"})
        assert r.status_code == 200, r.text[:300]
        page_a = _variant_material(_doc(r.content), "showroom pick")
        refused = client.get(f"/api/products/{pid}/factors",
                             params={"colour": "variant:Navy", "part": part})
        assert refused.status_code == 422, refused.text[:300]
    export_variant = next(v["name"] for v in exported["extensions"]["KHR_materials_variants"]
                          ["variants"] if v["name"] not in
                          ("Champagne", "Navy", "Gray", "Black", "Pale Pink"))
    download = _variant_material(exported, export_variant)
    assert page == viewed, (page, viewed)
    assert download == flow, (download, flow)
    # /factors: the product flow's values, on a copy of the velvet's own material (the file's
    # default, navy), under A as the page's GLB under A holds them
    own = _doc(sofa.read_bytes())["materials"]
    assert own[factors["material"]]["name"] == "GlamVelvetSofa_fabric_navy", factors
    for got, want in ((factors, flow), (under_a, page_a)):
        assert got["set"] == {
            "pbrMetallicRoughness.baseColorFactor": want["pbrMetallicRoughness"]["baseColorFactor"],
            "extensions.KHR_materials_sheen.sheenColorFactor":
                want["extensions"]["KHR_materials_sheen"]["sheenColorFactor"]}, (got, want)
    assert under_a["set"] != factors["set"]
    # the colour asked for: madder's linear sRGB, inside the gamut, as the factor
    factor = flow["pbrMetallicRoughness"]["baseColorFactor"]
    assert factor[3] == 1.0 and factor[0] > 5 * max(factor[1], factor[2]), factor
    # the command line's export of the same colour on the velvet (its material on show, a
    # colourways file): the same base-colour factor and sheen colour as the product flow's
    # (showroom.io.gltf.export moved the sheen as the flow does; the old rule, the source's
    # strength in the target's hue, gave the sheen [0.5, 0.032, 0.035] for [0.5, 0.107, 0.353])
    cw = tmp_path / "madder.toml"
    cw.write_text('[[colourways]]\nname = "madder"\n[colourways.materials]\n'
                  f'GlamVelvetSofa_fabric_navy = "{COLOUR}"\n')
    assert main(["export", str(sofa), "-c", str(cw), "-o", str(tmp_path / "cli.glb")]) == 0
    cli = _variant_material(_doc((tmp_path / "cli.glb").read_bytes()), "madder")
    # (the product flow writes its factors rounded to 6 decimals)
    assert cli["pbrMetallicRoughness"]["baseColorFactor"] == pytest.approx(factor, abs=1e-6)
    sheen, got = flow["extensions"]["KHR_materials_sheen"], cli["extensions"]["KHR_materials_sheen"]
    assert got["sheenColorFactor"] == pytest.approx(sheen["sheenColorFactor"], abs=1e-6), (got,
                                                                                          sheen)
    assert got["sheenRoughnessFactor"] == sheen["sheenRoughnessFactor"]
