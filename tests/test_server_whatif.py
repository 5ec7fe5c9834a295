"""The light switcher's what-if (``/api/whatif``, docs/whatif.md), through FastAPI's TestClient:
the picked colour's likely CIELAB under the light and its 95 % ΔE00 radius are those of
``showroom.predict_colour`` on the colour's coordinates (carried to XYZ with colour-science), a
tabulated dye's own colour there is colour-science's, and bad input is a 422 naming the field.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fastapi.testclient import TestClient

from showroom.app.server import create_app
from showroom.app.server.options import ServerOptions

ROOT = Path(__file__).resolve().parents[1]
TEN = "CIE 1964 10 Degree Standard Observer"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(tmp_path_factory.mktemp("whatif"), ServerOptions(
        scenes_dir=ROOT / "showroom" / "scenes", gltf_dirs=(), warm_workers=False,
        recovery_workers=0))
    with TestClient(app) as c:
        yield c


def _astm(colour, sd, light: str, observer: str = TEN) -> np.ndarray:
    """XYZ (white Y = 1) of a reflectance by colour-science's ASTM E308 integration."""
    shape = colour.SpectralShape(380, 780, 5)
    with colour.utilities.suppress_warnings(colour_usage_warnings=True,
                                            colour_runtime_warnings=True):
        return np.asarray(colour.sd_to_XYZ(sd, colour.MSDS_CMFS[observer],
                                           colour.SDS_ILLUMINANTS[light], method="ASTM E308",
                                           shape=shape)) / 100


def test_a_lab_colour_under_a_says_its_likely_range(client):
    import colour

    import showroom

    r = client.get("/api/whatif", params={"colour": "lab:50,40,20", "illuminant": "a"})
    assert r.status_code == 200
    w = r.json()
    ones = colour.sd_ones(colour.SpectralShape(380, 780, 5))
    xyz = colour.Lab_to_XYZ([50.0, 40, 20], colour.XYZ_to_xy(_astm(colour, ones, "D65")))
    p = showroom.predict_colour(xyz, "D65", "A", "10")
    assert w["available"] and w["illuminant"] == "A" and w["source"] == "D65"
    np.testing.assert_allclose(w["Lab"], p.lab, atol=0.01)
    assert w["radius_dE00"] == pytest.approx(float(p.radius), abs=0.01)
    assert 0.5 < w["radius_dE00"] < 10
    assert w["text"] == f"under A: likely within ±{float(p.radius):.1f} ΔE00"
    same = client.get("/api/whatif", params={"colour": "lab:50,40,20",
                                             "illuminant": "D65"}).json()
    assert same["text"] == "under D65: the colour as given"


def test_a_tabulated_dye_gives_its_own_colour_beside_the_prediction(client):
    import colour

    w = client.get("/api/whatif", params={"colour": "colorchecker:red",
                                          "illuminant": "FL11"}).json()
    red = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["red"]
    ones = colour.sd_ones(colour.SpectralShape(380, 780, 5))
    lab = colour.XYZ_to_Lab(_astm(colour, red, "FL11"),
                            colour.XYZ_to_xy(_astm(colour, ones, "FL11")))
    np.testing.assert_allclose(w["reflectance_Lab"], lab, atol=0.05)
    d = float(colour.delta_E(lab, w["Lab"], method="CIE 2000"))
    assert w["reflectance_dE00"] == pytest.approx(d, abs=0.05)
    assert w["text"].startswith("under FL11: likely within ±")


def test_the_products_own_colour_has_no_whatif_and_bad_input_is_named(client):
    for colour_text in ("original", "variant:anything"):
        w = client.get("/api/whatif", params={"colour": colour_text,
                                              "illuminant": "A"}).json()
        assert w["available"] is False and "texture" in w["note"]
    r = client.get("/api/whatif", params={"colour": "lab:500,1,1", "illuminant": "A"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "colour"]
    r = client.get("/api/whatif", params={"colour": "lab:50,1,1", "illuminant": "nope"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "illuminant"]
