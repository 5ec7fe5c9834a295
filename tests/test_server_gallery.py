"""The gallery's routes (docs/web.md) through FastAPI's test client: a visitor's colour by name, hex
or numbers, the swatches of a scene's colourways and the cards' thumbnails.  Numbers come from
outside the code under test: CSS Color Module Level 4's ``navy`` (#000080), the project's textile
``madder`` (CIELAB 40, 52, 30, D65, 10°) and colour-science's own colorimetry of the
ColorChecker patches the cups are dyed with."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    app = create_app(tmp_path_factory.mktemp("showroom-gallery"), ServerOptions(
        scenes_dir=ROOT / "showroom" / "scenes", gltf_dirs=(), max_running=1, max_queued=1,
        warm_workers=False))
    with TestClient(app) as c:
        yield c


@pytest.mark.parametrize("text, colour, name", [
    ("navy", "#000080", "navy"),  # CSS Color Module Level 4
    ("Madder", "lab:40,52,30", "madder"),  # the project's textile name
    ("62 -12 10", "lab:62,-12,10", None),
    ("lab:62,-12,10", "lab:62,-12,10", None),
    ("7A3B52", "#7a3b52", None),
    ("blue sky", "colorchecker:blue sky", "blue sky"),
])
def test_a_visitors_colour_by_name_hex_or_numbers(client, text, colour, name):
    r = client.get("/api/colour", params={"text": text})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["colour"] == colour and body["name"] == name
    assert len(body["hex"]) == 7 and len(body["Lab"]) == 3


def test_a_colour_given_as_lab_keeps_its_lab_and_a_hex_its_srgb(client):
    assert client.get("/api/colour", params={"text": "madder"}).json()["Lab"] == [40, 52, 30]
    # #000080 in CIELAB (D65, 2°): colour-science's own conversion
    import colour

    lab = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(np.array([0, 0, 128]) / 255))
    got = client.get("/api/colour", params={"text": "navy"}).json()["Lab"]
    assert np.allclose(got, lab, atol=0.05), (got, lab)


@pytest.mark.parametrize("text", ["not a colour", "original", "lab:50,0", ""])
def test_a_colour_that_is_none_is_one_clear_refusal(client, text):
    r = client.get("/api/colour", params={"text": text})
    assert r.status_code == 422
    detail = r.json()["detail"][0]
    assert detail["loc"] == ["query", "text"] and detail["msg"]


def test_a_photo_that_was_not_uploaded_is_refused(client):
    r = client.get("/api/colour/photo", params={"photo": "photo:" + "0" * 32})
    assert r.status_code == 422 and "upload it again" in r.json()["detail"][0]["msg"]


def test_the_cups_swatches_are_their_dyes(client):
    import colour

    r = client.get("/api/products/scene-cups/swatches")
    assert r.status_code == 200
    swatches = {s["variant"]: s for s in r.json()["swatches"]}
    assert set(swatches) == {"red", "green", "blue", "yellow"}
    patches = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    d65 = colour.SDS_ILLUMINANTS["D65"]
    cmfs = colour.MSDS_CMFS["CIE 1964 10 Degree Standard Observer"]
    for name, sw in swatches.items():
        xyz = colour.sd_to_XYZ(patches[name], cmfs, d65) / 100
        white = colour.sd_to_XYZ(colour.SpectralDistribution(
            {w: 1.0 for w in range(360, 781, 5)}), cmfs, d65) / 100
        lab = colour.XYZ_to_Lab(xyz, colour.XYZ_to_xy(white))
        assert np.allclose(sw["Lab"], lab, atol=0.3), (name, sw["Lab"], lab)


def test_unknown_products_have_no_swatches_or_thumbnails(client):
    assert client.get("/api/products/scene-nothing/swatches").status_code == 404
    assert client.get("/api/products/scene-nothing/thumbnail.png").status_code == 404
