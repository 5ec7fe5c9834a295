"""``showroom demo``: the main job end to end on generated fabrics (small swatches), in the
session's asset cache (tests/conftest.py), never the user's own."""

import json

import pytest

from showroom.app.cli import main


@pytest.mark.slow
def test_demo_writes_a_complete_report(tmp_path, capsys, asset_cache):
    out = tmp_path / "demo"
    assert main(["demo", "-o", str(out), "--size", "64", "--products", "cushion",
                 "--product-size", "32x24", "--product-spp", "4"]) == 0
    html = (out / "index.html").read_text()
    results = json.loads((out / "results.json").read_text())
    assert set(results["weaves"]) == {"plain", "twill", "satin", "rhomb"}
    # The report opens with the product: its contact sheet, the renders and the routes.
    assert html.index("3-D products") < html.index("2-D fabrics")
    cushion = results["products"]["cushion"]
    from showroom.render.preview import preview_available

    # the preview route exactly where this machine can make a preview (EGL)
    expected = {"recolour", "relight"} | ({"preview"} if preview_available()[0] else set())
    assert {r["route"] for r in cushion["crossval"]} == expected
    assert (out / "product" / "cushion" / "index.html").is_file()
    for weave, entry in results["weaves"].items():
        assert weave in html
        for colourway, by_method in entry["recolour"].items():
            assert set(by_method) >= {"additive", "scaled", "linear", "interreflection"}
            assert all(v["dE00"]["mean"] >= 0 for v in by_method.values())
    # Every image the page shows exists.
    import re

    for src in re.findall(r'src="([^"]+)"', html):
        assert (out / src).is_file(), src
    # A second run replaces its own earlier report.
    assert main(["demo", "-o", str(out), "--size", "64", "--products", "none"]) == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".demo.")]


def test_demo_refuses_a_folder_it_did_not_write(tmp_path, asset_cache):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.txt").write_text("precious")
    assert main(["demo", "-o", str(tmp_path / "mine"), "--size", "64", "--products",
                 "none"]) == 2
    assert (tmp_path / "mine" / "thesis.txt").read_text() == "precious"
