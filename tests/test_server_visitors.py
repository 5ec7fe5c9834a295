"""Two visitors on one ``showroom serve``: what one of them picks (a region pointed at, a colour
on it) changes nothing that the next one gets, and the page's first colour can be made from the
GLB it has.

On the knit shoe of ../shared/data (skipped where absent), in its Beach colourway.  Visitor A
points at the knit and dyes it, then points at the white sole and dyes that (``region=`` of
``model.glb``, as the page asks after a click); visitor B, on the same server, then picks a colour
in the product's own region.  B's texture and GLB must be, byte for byte, what a server that
never saw A gives.  The knit and the sole are found from the shoe's own files here (the knit
where its three colourway textures differ by more than 20 codes, the sole where they agree within
4 and are light), not by the server.

The texture route's ``X-Showroom-Material`` names the material of the GLB without a colour
that the page copies to make the variant ``showroom pick`` itself (app.js ``makePick``): that
material must be, but for its name and its base-colour image, the pick's material of the GLB
the server makes for the same colour.
"""

from __future__ import annotations

import io
import json
import struct

import numpy as np
import pytest
from PIL import Image

from conftest import shared_file, shoe_colourway_truth

PRODUCT_ID = "gltf-materialsvariantsshoe"
MADDER = "lab:40,52,30"


@pytest.fixture(scope="module")
def shoe():
    return shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")


@pytest.fixture(scope="module")
def texels(shoe):
    """A texel well inside the knit and one well inside the sole (column, row), from the shoe's
    own colourways (conftest.shoe_colourway_truth)."""
    truth = shoe_colourway_truth(shoe)
    out = {}
    for name in ("knit", "sole"):
        where = np.argwhere(truth[name])
        y, x = where[len(where) // 2]
        out[name] = (int(x), int(y))
    return out


def _app(tmp_path, shoe):
    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    return create_app(tmp_path, ServerOptions(scenes_dir=None, gltf_dirs=(shoe.parent.parent,),
                                              warm_workers=False))


def _ok(client, url: str, **query):
    r = client.get(url, params=query)
    assert r.status_code == 200, (url, query, r.text[:300])
    return r


def _visitor_b(client, part: str) -> tuple[bytes, bytes, bytes]:
    """B's first colour as the page asks for it: the preview, the texture, the GLB."""
    q = {"colour": MADDER, "part": part, "base": "beach"}
    tex = f"/api/products/{PRODUCT_ID}/texture.png"
    preview = _ok(client, tex, preview="true", **q).content
    return preview, _ok(client, tex, **q).content, \
        _ok(client, f"/api/products/{PRODUCT_ID}/model.glb", **q).content


def _clear_process_caches() -> None:
    """The kept textures of this process (:mod:`showroom.app.server.texture_swap`), so that the
    fresh server makes B's texture again rather than finding the first server's."""
    from showroom.app.server import texture_swap

    for store in (texture_swap._TEXTURES, texture_swap._CODES):  # noqa: SLF001 - the test's reset
        store.clear()


@pytest.mark.slow
def test_one_visitors_regions_and_colours_do_not_reach_the_next(shoe, texels, tmp_path):
    from fastapi.testclient import TestClient

    with TestClient(_app(tmp_path / "shared", shoe)) as client:
        part = _ok(client, f"/api/products/{PRODUCT_ID}").json()["default_part"]
        regions = {}
        for name in ("knit", "sole"):  # visitor A: a click, then a colour on that region
            x, y = texels[name]
            answer = _ok(client, f"/api/products/{PRODUCT_ID}/region", x=x, y=y, base="beach",
                         part=part).json()
            regions[name] = answer["number"]
            _ok(client, f"/api/products/{PRODUCT_ID}/model.glb", colour="colorchecker:blue",
                part=part, base="beach", region=answer["number"])
            _ok(client, f"/api/products/{PRODUCT_ID}/texture.png", colour="lab:30,10,-45",
                part=part, base="beach", region=answer["number"])
        assert regions["knit"] != regions["sole"], regions
        shared = _visitor_b(client, part)
    _clear_process_caches()
    with TestClient(_app(tmp_path / "fresh", shoe)) as client:
        fresh = _visitor_b(client, part)
    for what, a, b in zip(("preview", "texture", "GLB"), shared, fresh):
        assert a == b, f"visitor B's {what} differs after visitor A on the same server"
    # and B's colour is on the knit, not the sole A dyed last
    codes = np.asarray(Image.open(io.BytesIO(shared[1])).convert("RGB"), np.int16)
    beach = np.asarray(Image.open(shoe.parent / "diffuseBeach.jpg").convert("RGB"), np.int16)
    (kx, ky), (sx, sy) = texels["knit"], texels["sole"]
    assert np.abs(codes[ky, kx] - beach[ky, kx]).max() > 20
    assert np.abs(codes[sy, sx] - beach[sy, sx]).max() <= 1


def _doc(glb: bytes) -> dict:
    length = struct.unpack_from("<I", glb, 12)[0]
    return json.loads(glb[20:20 + length])


@pytest.mark.slow
def test_the_first_colour_is_a_copy_of_the_material_on_show(shoe, tmp_path):
    from fastapi.testclient import TestClient

    with TestClient(_app(tmp_path, shoe)) as client:
        part = _ok(client, f"/api/products/{PRODUCT_ID}").json()["default_part"]
        plain = _doc(_ok(client, f"/api/products/{PRODUCT_ID}/model.glb").content)
        for base in ("beach", "street", None):
            q = {"colour": MADDER, "part": part, **({"base": base} if base else {})}
            r = _ok(client, f"/api/products/{PRODUCT_ID}/texture.png", preview="true", **q)
            index = int(r.headers["X-Showroom-Material"])
            picked = _doc(_ok(client, f"/api/products/{PRODUCT_ID}/model.glb", **q).content)
            names = [v["name"] for v in picked["extensions"]["KHR_materials_variants"]["variants"]]
            vi = names.index("showroom pick")
            mapped = {m["material"] for mesh in picked["meshes"] for prim in mesh["primitives"]
                      for m in prim["extensions"]["KHR_materials_variants"]["mappings"]
                      if vi in m["variants"]}
            assert len(mapped) == 1, mapped
            pick = json.loads(json.dumps(picked["materials"][mapped.pop()]))
            source = json.loads(json.dumps(plain["materials"][index]))
            assert pick.pop("name") == f"{source.pop('name')} showroom pick"
            # the base-colour slot: the pick's own image, the same sampler and placement
            pt = pick["pbrMetallicRoughness"].pop("baseColorTexture")
            st = source["pbrMetallicRoughness"].pop("baseColorTexture")
            assert picked["textures"][pt.pop("index")]["sampler"] == \
                plain["textures"][st.pop("index")]["sampler"]
            assert pt == st and pick == source, (base, pick, source)
            # the material on show in that variant is the one named
            prim = plain["meshes"][0]["primitives"][0]
            own = [v["name"] for v in plain["extensions"]["KHR_materials_variants"]["variants"]]
            on_show = prim["material"] if base is None else next(
                m["material"] for m in prim["extensions"]["KHR_materials_variants"]["mappings"]
                if own.index(base) in m["variants"])
            assert index == on_show, (base, index, on_show)
