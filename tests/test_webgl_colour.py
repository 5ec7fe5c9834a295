"""The page's WebGL 3-D view shows the shoe's knit as the physical render does (headless Chromium
against Mitsuba, the same camera and light, benchmarks/bench_webgl_colour.py's measurement at a
small size).  Skipped where Chromium, the viewer, Mitsuba's LLVM variant or the shoe of
../shared/data is missing."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import shared_file

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
# The bound: the knit's mean within 3 ΔE00 of the physical render's, the white sole within 5 L*
# (benchmarks/results/webgl_colour.json has the full-size figures; this test runs at 96×72).
KNIT_DE00 = 3.0
SOLE_L = 5.0

if not CHROMIUM.is_file():
    pytest.skip("no system Chromium at /usr/bin/chromium (scripts/setup.sh installs it)",
                allow_module_level=True)


@pytest.fixture(scope="module")
def bench():
    from showroom.app.server.viewer import viewer_available

    ok, why = viewer_available()
    if not ok:
        pytest.skip(why)
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import bench_webgl_colour
    finally:
        sys.path.pop(0)
    return bench_webgl_colour


@pytest.fixture(scope="module")
def llvm():
    from showroom.render.mitsuba import variants as setup

    setup.configure_libllvm()
    try:
        return setup.select_variant("llvm_ad_spectral")
    except Exception as exc:  # noqa: BLE001 - any failure to start the back-end means skip
        pytest.skip(f"llvm_ad_spectral not available: {exc}")


@pytest.mark.slow
def test_the_pages_knit_matches_the_physical_render(bench, llvm, tmp_path):
    from playwright import sync_api

    from showroom.pipeline.load import load_product, shown_texture
    from showroom.pipeline.options import ProductOptions

    shoe = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    w, h = 96, 72
    setup = load_product(shoe, tmp_path / "cache", ProductOptions(variant="beach", regions="auto"),
                         aspect=w / h)
    lin = np.asarray(shown_texture(setup).linear_rgb(), np.float64)
    sole = ~setup.region & (lin @ np.array([0.2126, 0.7152, 0.0722]) > bench.SOLE_Y)
    phys = bench.physical(setup, sole, None, (w, h), 8, tmp_path / "phys")
    srv, server = bench.start_server(tmp_path / "server", shoe.parent.parent)
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=bench.CHROMIUM_ARGS)
            try:
                page = browser.new_page()
                if not page.evaluate("!!document.createElement('canvas').getContext('webgl2')"):
                    pytest.skip("no WebGL 2 in this Chromium")
                page.close()
                web = bench.page_views(browser, server, None, (w, h), phys["camera"],
                                       bench.id_glb(shoe, setup.region, sole), {}, tmp_path,
                                       "beach")
            finally:
                browser.close()
    finally:
        srv.should_exit = True
    knit_p = bench.lab_of_xyz(phys["xyz"][phys["masks"]["fabric"]].mean(axis=0))
    knit_w = bench.lab_of_codes(web["rgb"], web["masks"]["fabric"])
    sole_p = bench.lab_of_xyz(phys["xyz"][phys["masks"]["sole"]].mean(axis=0))
    sole_w = bench.lab_of_codes(web["rgb"], web["masks"]["sole"])
    assert bench.de00(knit_p, knit_w) <= KNIT_DE00, (knit_p, knit_w)
    assert abs(sole_p[0] - sole_w[0]) <= SOLE_L, (sole_p, sole_w)
