"""One texture per colour: the web page's 3-D view and GLB download, ``showroom product``, the
Python API and the 2-D mapping give the same texture for the same product, region, colour and
method.

On the knit shoe of ../shared/data (skipped where absent), in its Beach colourway, its region the
product's own (``--regions auto``), the colour sage (CIELAB 62, −12, 10) by the default method.
The batch runner makes no texture (its colourways are dyes on materials): nothing to compare.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import shared_file

SAGE = "lab:62,-12,10"
PRODUCT_ID = "gltf-materialsvariantsshoe"


@pytest.fixture(scope="module")
def shoe():
    return shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("one-texture-cache")


def _pick_texture_of(glb: bytes, variant: str) -> bytes:
    """The base-colour image bytes of the material ``variant`` maps the shoe's part to."""
    import struct

    length = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20:20 + length])
    names = [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]]
    vi = names.index(variant)
    bin_start = 20 + length + 8
    found = set()
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            for m in prim.get("extensions", {}).get("KHR_materials_variants", {}).get(
                    "mappings", []):
                if vi in m["variants"]:
                    found.add(m["material"])
    picked = [i for i in found if doc["materials"][i]["name"].endswith(variant)]
    assert len(picked) == 1, (found, [doc["materials"][i]["name"] for i in found])
    info = doc["materials"][picked[0]]["pbrMetallicRoughness"]["baseColorTexture"]
    image = doc["images"][doc["textures"][info["index"]]["source"]]
    view = doc["bufferViews"][image["bufferView"]]
    start = bin_start + view.get("byteOffset", 0)
    return glb[start:start + view["byteLength"]]


@pytest.fixture(scope="module")
def flow_texture(shoe, cache, tmp_path_factory):
    """``showroom product`` (preview only, tiny): its sage texture's bytes."""
    from showroom.pipeline.options import ProductOptions
    from showroom.pipeline.product import run_product

    out = tmp_path_factory.mktemp("flow") / "shoe"
    opts = ProductOptions(colourways={"sage": SAGE}, illuminants=["D65"], size=(16, 12), spp=1,
                          variant="beach", regions="auto", preview_only=True, assets=cache)
    res = run_product(shoe, out, opts)
    return (out / res["colourways"]["sage"]["texture"]).read_bytes()


@pytest.mark.slow
def test_page_product_flow_and_api_give_the_same_texture(shoe, cache, flow_texture, tmp_path):
    from fastapi.testclient import TestClient

    import showroom
    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions
    from showroom.io.images import read_image

    app = create_app(tmp_path / "server", ServerOptions(scenes_dir=None,
                                                        gltf_dirs=(shoe.parent.parent,)))
    with TestClient(app) as client:
        details = client.get(f"/api/products/{PRODUCT_ID}").json()
        r = client.get(f"/api/products/{PRODUCT_ID}/model.glb",
                       params={"colour": SAGE, "part": details["default_part"], "base": "beach"})
        assert r.status_code == 200, r.text
        assert "showroom pick" in json.loads(r.headers["X-Showroom-Variants"])
        page = _pick_texture_of(r.content, "showroom pick")
        # the page's GLB download of the pick: the same texture
        r = client.get("/api/export.glb", params={"product": PRODUCT_ID, "colour": SAGE,
                                                  "part": details["default_part"],
                                                  "base": "beach"})
        assert r.status_code == 200, r.text
        assert _pick_texture_of(r.content, "showroom pick") == page
        bad = client.get(f"/api/products/{PRODUCT_ID}/model.glb",
                         params={"colour": SAGE, "base": "nope"})
        assert bad.status_code == 422 and "beach" in bad.text

    api = showroom.colourway_texture(shoe, SAGE, variant="beach", regions="auto", cache=cache)
    assert page == flow_texture == api.png  # byte for byte

    # the 2-D mapping on its own (showroom.recolour) gives the same pixels from the same input
    from showroom.pipeline.load import load_product, shown_texture
    from showroom.pipeline.options import ProductOptions

    # the same region
    setup = load_product(shoe, cache, ProductOptions(variant="beach", mask=api.region))
    image, _ = showroom.recolour(shown_texture(setup), SAGE, mask=setup.region)
    decoded = read_image(_write(tmp_path / "p.png", page))
    assert np.array_equal(decoded.rgb, image.rgb)
    # texels outside the region are the Beach texture's own, inside they changed
    src = shown_texture(setup).rgb
    assert np.array_equal(decoded.rgb[~setup.region], src[~setup.region])
    assert not np.array_equal(decoded.rgb[setup.region], src[setup.region])


def _write(path, data: bytes):
    path.write_bytes(data)
    return path
