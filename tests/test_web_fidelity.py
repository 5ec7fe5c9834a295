"""The page's WebGL 3-D view shows the fabric as the physical render does (headless Chromium
against Mitsuba, the same camera, colourway and light; benchmarks/bench_web_fidelity.py's
measurement at a small size): the shoe's part-metallic knit under D65 (what the page's own BRDF,
glTF Appendix B's, is for: tests/test_webgl_brdf.py checks it against the formula), and the
sheen chair's velvet under A, where the page's model carries textures adapted to A (the
session's one Chromium and showroom server, tests/conftest.py).  Skipped where Chromium, the
viewer, Mitsuba's LLVM variant or the product of ../shared/data is missing."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from conftest import CHROMIUM, shared_file

ROOT = Path(__file__).resolve().parents[1]
# The bounds: the fabric's mean within the goal, 2.0 ΔE00 of the physical render's, the shoe's
# part-metallic knit within 1.0 (three.js's own BRDF, its multiple-scattering energy, put it
# 2.2 away; the page shades with glTF Appendix B's, common.js), the shoe's white sole within
# 2.5 L* (benchmarks/results/web_fidelity.json has the full-size figures; this runs at 96×72,
# 8 spp).  The page lights the product by the studio's emitters with the preview's traced
# visibility (app/server/view_visibility.py): its sole measured 1.27 L* light at this size
# (0.50 at 240×180), where without the visibility it was 4.6–5.01 (2.77), the bound then 5.5.
# The stage's grey-card floor in an unshadowed patch in front of the product (the physical
# render's primary rays meet only the floor there: bench_web_fidelity.grey_card) within 1.5 L*
# of the physical render's: the page draws the floor (common.js placeFloor); without it the
# page showed its CSS background there, L* 50.1 against the physical 62.5.
FABRIC_DE00 = {"shoe": 1.0, "chair": 2.0}
SOLE_L = 2.5
GREY_L = 1.5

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
        import bench_web_fidelity
    finally:
        sys.path.pop(0)
    return bench_web_fidelity


@pytest.mark.slow
@pytest.mark.parametrize("key,illuminant", [("shoe", "D65"), ("chair", "A")])
def test_the_pages_fabric_matches_the_physical_render(bench, llvm, showroom_server, browser,
                                                      tmp_path, key, illuminant):
    from showroom.colour.encoding import srgb_decode

    product = bench.PRODUCTS[key]
    path = shared_file(*product["data"])
    w, h = 96, 72
    staged = bench.stage(product, path, tmp_path / "cache", w / h)
    phys = bench.physical(staged, illuminant, (w, h), 8, preview=False)
    page = browser.new_page()
    if not page.evaluate("!!document.createElement('canvas').getContext('webgl2')"):
        pytest.skip("no WebGL 2 in this Chromium")
    page.close()
    web = bench.page_views(browser, showroom_server, None, (w, h), phys["camera"],
                           bench.id_glb(path, staged.region, staged.sole, product["id_prefix"]),
                           {}, tmp_path, key, product, illuminant)
    rec = bench.compare(phys, srgb_decode(web["rgb"] / 255.0), web["masks"]["fabric"])
    # the model on show carries the traced visibility (app/server/view_visibility.py)
    assert (web["state"]["shading"] or {}).get("traced", 0) >= 1, web["state"]
    print(f"{key} {illuminant}: fabric {rec['region_mean_dE00']:.2f} dE00")
    assert rec["region_mean_dE00"] <= FABRIC_DE00[key], rec
    if key == "shoe":
        sm, wm = phys["masks"]["sole"], web["masks"]["sole"]
        sole_p = bench.lab_of_xyz(phys["xyz"][sm].mean(axis=0), phys["white_xy"])
        sole_w = bench.lab_of_codes(web["rgb"], wm)
        print(f"sole L* physical {sole_p[0]:.2f}, page {sole_w[0]:.2f}")
        assert abs(sole_p[0] - sole_w[0]) <= SOLE_L, (sole_p, sole_w)
    gm = phys["masks"]["grey"]
    assert gm.sum() >= 50, gm.sum()  # the floor's patch in front of the product
    grey_p = bench.lab_of_xyz(phys["xyz"][gm].mean(axis=0), phys["white_xy"])
    grey_w = bench.lab_of_codes(web["rgb"], gm)
    print(f"grey card L* physical {grey_p[0]:.2f}, page {grey_w[0]:.2f}")
    assert abs(grey_p[0] - grey_w[0]) <= GREY_L, (grey_p, grey_w)
