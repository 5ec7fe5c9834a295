"""Picking by pointing (docs/regions.md): the server's region under a texture coordinate of the
knit shoe of ../shared/data (skipped where absent), its highlight, and a colour applied to the
region pointed at only.

The truth comes from the files alone: the knit is where the shoe's three colourway textures
differ by more than 20 codes in some channel (as benchmarks/bench_regions.py takes it), the sole
where all three agree within 4 codes and are light; each point is taken well inside such an
area (every texel of a 9×9 neighbourhood of the same kind).
"""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.ndimage import binary_erosion

from conftest import shared_file

PRODUCT_ID = "gltf-materialsvariantsshoe"
NAVY = "lab:25,2,-25"


@pytest.fixture(scope="module")
def shoe():
    return shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")


def _rgb(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)


def _inner(mask: np.ndarray) -> tuple[int, int]:
    """A texel ``(x, y)`` of ``mask`` whose 9×9 neighbourhood is wholly in it, nearest the
    centroid of those texels."""
    inner = binary_erosion(mask, np.ones((9, 9), bool))
    ys, xs = np.nonzero(inner)
    assert len(xs), "no interior texel"
    i = np.argmin((xs - xs.mean()) ** 2 + (ys - ys.mean()) ** 2)
    return int(xs[i]), int(ys[i])


@pytest.fixture(scope="module")
def truth(shoe):
    folder = shoe.parent
    tex = [_rgb(folder / f"diffuse{n}.jpg") for n in ("Midnight", "Beach", "Street")]
    diff = np.zeros(tex[0].shape[:2], np.int16)
    for i in range(3):
        for j in range(i + 1, 3):
            diff = np.maximum(diff, np.abs(tex[i] - tex[j]).max(-1))
    knit = diff > 20
    sole = (diff <= 4) & (tex[1].min(-1) > 215)
    return {"knit": knit, "sole": sole, "beach": tex[1], "knit_at": _inner(knit),
            "sole_at": _inner(sole)}


@pytest.fixture(scope="module")
def client(shoe, tmp_path_factory):
    from fastapi.testclient import TestClient

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    app = create_app(tmp_path_factory.mktemp("region-pick"),
                     ServerOptions(scenes_dir=None, gltf_dirs=(shoe.parent.parent,)))
    with TestClient(app) as c:
        yield c


def _uv(xy, shape) -> dict:
    x, y = xy
    return {"u": (x + 0.5) / shape[1], "v": (y + 0.5) / shape[0]}


def _at(client, params) -> dict:
    r = client.get(f"/api/products/{PRODUCT_ID}/region", params={"base": "beach", **params})
    assert r.status_code == 200, r.text
    return r.json()


@pytest.mark.slow
def test_a_point_on_the_knit_is_the_knit_and_on_the_sole_is_not_fabric(client, truth):
    shape = truth["knit"].shape
    knit = _at(client, _uv(truth["knit_at"], shape))
    assert knit["texel"] == list(truth["knit_at"])
    assert knit["fabric"] is True and knit["auto"] is True
    assert "Shoe" in knit["label"] and "#" not in knit["label"]
    # the region is the knit: its share of the atlas is the knit's own
    assert knit["share"] == pytest.approx(truth["knit"].mean(), abs=0.03)
    # a texel given as such is the same answer
    assert _at(client, {"x": truth["knit_at"][0], "y": truth["knit_at"][1]})["number"] == \
        knit["number"]
    # the texture repeats (glTF's default REPEAT sampler): u + 1 is the same point
    uv = _uv(truth["knit_at"], shape)
    assert _at(client, {"u": uv["u"] + 1, "v": uv["v"]})["number"] == knit["number"]

    sole = _at(client, _uv(truth["sole_at"], shape))
    assert sole["number"] != knit["number"]
    assert sole["fabric"] is False and not sole.get("auto")

    # the highlight: the knit region stands out (lit, warm), the sole is dimmed
    r = client.get(knit["highlight"])
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    hl = np.asarray(Image.open(io.BytesIO(r.content)).convert("RGB"), float) / 255
    sy, sx = hl.shape[0] / shape[0], hl.shape[1] / shape[1]
    kx, ky = truth["knit_at"]
    px, py = truth["sole_at"]
    at_knit, at_sole = hl[int(ky * sy), int(kx * sx)], hl[int(py * sy), int(px * sx)]
    assert at_knit[0] > 0.5 and at_knit[0] - at_knit[2] > 0.1, at_knit
    assert at_sole.max() < 0.45, at_sole  # the white sole, dimmed

    bad = client.get(f"/api/products/{PRODUCT_ID}/region", params={"base": "beach"})
    assert bad.status_code == 422
    bad = client.get(f"/api/products/{PRODUCT_ID}/region.png",
                     params={"region": 999, "base": "beach"})
    assert bad.status_code == 422 and "no region 999" in bad.text


def _candidate(number, kind, mask, share, fabric=True):
    from showroom.region.combine import Candidate

    return Candidate(number=number, label=f"part · {kind}", kind=kind, parts=("part",),
                     material="m", image=0, mask=mask, share=share, lab=(50.0, 0.0, 0.0),
                     fabric=fabric, why="test")


def test_the_texel_under_a_point_and_the_candidate_it_answers():
    from showroom.app.server.region_pick import region_answer, region_at, texel_of
    from showroom.region.combine import ProductRegions

    # glTF texture coordinates: origin at the image's top left, u across, v down, repeated
    assert texel_of(0.0, 0.0, (4, 8)) == (0, 0)
    assert texel_of(0.99, 0.99, (4, 8)) == (7, 3)
    assert texel_of(1.26, -0.26, (4, 8)) == (2, 2)  # 0.26 * 8 = 2.08; 0.74 * 4 = 2.96
    whole = np.ones((4, 8), bool)
    left = np.zeros((4, 8), bool)
    left[:, :4] = True
    corner = np.zeros((4, 8), bool)
    corner[:2, :2] = True
    padding = np.zeros((4, 8), bool)
    cands = (_candidate(1, "part", whole, 1.0), _candidate(2, "texture", left, 0.5),
             _candidate(3, "texture", corner, 0.125, fabric=False))
    regions = ProductRegions(path=Path("p.glb"), candidates=cands, auto=(2,), reason="test")
    # the automatic choice first, then the smallest texture region, then the whole part
    assert region_at(regions, 0, 0, 0).number == 2
    assert region_at(regions, 0, 6, 0).number == 1
    assert region_at(regions, 1, 0, 0) is None  # another image
    no_auto = ProductRegions(path=Path("p.glb"), candidates=cands, auto=(), reason="")
    assert region_at(no_auto, 0, 0, 0).number == 3
    assert region_at(no_auto, 0, 3, 3).number == 2
    answer = region_answer(no_auto, region_at(no_auto, 0, 0, 0), (0, 0), 0)
    assert answer["fabric"] is False and answer["auto"] is False and "not fabric" in \
        answer["reason"]
    empty = ProductRegions(path=Path("p.glb"), candidates=(_candidate(1, "texture", padding,
                                                                      0.0),), auto=(), reason="")
    assert region_answer(empty, region_at(empty, 0, 0, 0), (0, 0), 0)["number"] is None


def _pick_texture(glb: bytes, variant: str) -> np.ndarray:
    """The base-colour texels of the material ``variant`` maps the shoe's part to."""
    length = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20:20 + length])
    names = [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]]
    vi = names.index(variant)
    found = {m["material"] for mesh in doc["meshes"] for prim in mesh["primitives"]
             for m in prim.get("extensions", {}).get("KHR_materials_variants", {}).get(
                 "mappings", []) if vi in m["variants"]}
    picked = [i for i in found if doc["materials"][i]["name"].endswith(variant)]
    assert len(picked) == 1
    info = doc["materials"][picked[0]]["pbrMetallicRoughness"]["baseColorTexture"]
    image = doc["images"][doc["textures"][info["index"]]["source"]]
    view = doc["bufferViews"][image["bufferView"]]
    start = 20 + length + 8 + view.get("byteOffset", 0)
    return _rgb(io.BytesIO(glb[start:start + view["byteLength"]]))


@pytest.mark.slow
def test_the_colour_goes_to_the_region_pointed_at_only(client, truth):
    shape = truth["knit"].shape
    sole = _at(client, _uv(truth["sole_at"], shape))
    details = client.get(f"/api/products/{PRODUCT_ID}").json()
    r = client.get(f"/api/products/{PRODUCT_ID}/model.glb",
                   params={"colour": NAVY, "part": details["default_part"], "base": "beach",
                           "region": sole["number"]})
    assert r.status_code == 200, r.text
    tex = _pick_texture(r.content, "showroom pick")
    changed = np.abs(tex - truth["beach"]).max(-1) > 8
    # the sole turned navy-ish at the point pointed at; the knit stayed the Beach knit
    px, py = truth["sole_at"]
    assert changed[py, px] and tex[py, px, 2] > tex[py, px, 0]
    knit = binary_erosion(truth["knit"], np.ones((5, 5), bool))
    assert changed[knit].mean() < 0.01, changed[knit].mean()
