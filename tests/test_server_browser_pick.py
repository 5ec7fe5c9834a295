"""Picking by pointing in headless Chromium: a click on the knit shoe's knit (../shared/data,
skipped where absent) selects the knit region, highlights it in the 3-D view, and then the picked
colour is applied to that region only (``region=`` of the model request).

The browser is the session's one (tests/conftest.py); the server, of the shoe alone, its own.  The
point is chosen from the files alone: the viewer's own hit test gives each screen point's texture
coordinate, and the point clicked is one whose texel lies well inside the knit, where the shoe's
three colourway textures differ by more than 20 codes in some channel.
"""

from __future__ import annotations


import numpy as np
import pytest

from conftest import served, shared_file, shoe_colourway_truth
from viewer_reads import view_grid, view_rgba

PRODUCT_ID = "gltf-materialsvariantsshoe"
# The exhibition's page size (tests/test_web_exhibition.py): the 3-D view's canvas is what the
# software rasteriser draws; the screenshots are of the viewport (a full-page one resizes the
# page, and the view draws again).
VIEWPORT = {"width": 1000, "height": 760}

def _hits(page) -> list:
    """Screen points of the viewer on the shoe (32 × 24 grid; client pixels, then shares of the
    view's width and height) and the glTF texture coordinate under each."""
    return [(x, y, u, v, fx, fy) for x, y, fx, fy, u, v, _ in view_grid(page, 32, 24)
            if u is not None]


def _yellow(page) -> float:
    """The share of the viewer's drawn (opaque) pixels in the highlight's yellow."""
    d = view_rgba(page).astype(np.float64)
    drawn = d[..., 3] >= 255
    yellow = drawn & (d[..., 0] > 120) & (d[..., 1] > 90) & (d[..., 2] < 0.6 * d[..., 1])
    return float(yellow.sum()) / max(int(drawn.sum()), 1)


def _pixel_at(page, fx: float, fy: float) -> list[float]:
    """The viewer's drawn colour at a point (its shares of the width and height): the mean of
    a 5×5 patch of its canvas."""
    d = view_rgba(page).astype(np.float64)
    h, w = d.shape[:2]
    px, py = int(np.floor(fx * w + 0.5)), int(np.floor(fy * h + 0.5))
    return [float(c) for c in d[py - 2:py + 3, px - 2:px + 3, :3].reshape(-1, 3).mean(0)]


@pytest.fixture(scope="module")
def shoe():
    return shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")


@pytest.fixture(scope="module")
def truth(shoe):
    """The knit and the light sole in texture space, from the shoe's own colourways
    (conftest.shoe_colourway_truth)."""
    return shoe_colourway_truth(shoe)


def _points_on(mask: np.ndarray, hits) -> list:
    h, w = mask.shape
    return [(x, y, fx, fy) for x, y, u, v, fx, fy in hits
            if mask[int((v % 1) * h) % h, int((u % 1) * w) % w]]


@pytest.fixture(scope="module")
def server(shoe, tmp_path_factory):
    """A server of the shoe alone, not the session's (tests/conftest.py): the knit and the sole
    this test dyes stayed in the session's server, and the exhibition's next colour on the knit
    then drew nothing new (tests/test_web_exhibition.py).  No render jobs here: no warmed
    workers."""
    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions
    from showroom.app.server.viewer import viewer_available

    ok, why = viewer_available()
    if not ok:
        pytest.skip(why)
    app = create_app(tmp_path_factory.mktemp("showroom-pick"), ServerOptions(
        scenes_dir=None, gltf_dirs=(shoe.parent.parent,), max_running=1, max_queued=2,
        warm_workers=False))
    with served(app) as url:
        yield url


@pytest.mark.slow
def test_a_click_on_the_knit_highlights_it_then_dyes_it_only(server, browser, truth, tmp_path):
    page = browser.new_page(viewport=VIEWPORT)
    errors, models = [], []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: models.append(r.url) if "model.glb" in r.url else None)
    page.goto(f"{server}/#product={PRODUCT_ID}&colour=variant:beach&base=beach")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.wait_for_function("window.showroomViewer.ready", timeout=240_000)
    page.locator("#viewer").scroll_into_view_if_needed()
    page.wait_for_timeout(500)
    before = _yellow(page)
    hits = _hits(page)
    on_knit = _points_on(truth["knit"], hits)
    assert on_knit, f"no point of the view on the knit ({len(hits)} points on the shoe)"
    x, y, _, _ = on_knit[len(on_knit) // 2]
    page.mouse.click(x, y)
    page.wait_for_function("window.showroomRegion.highlighted", timeout=120_000)
    answer = page.evaluate("window.showroomRegion.answer")
    assert answer["fabric"] is True and answer["auto"] is True, answer
    page.wait_for_timeout(300)
    page.screenshot(path=str(tmp_path / "highlight.png"))
    page.locator("#viewer").screenshot(path=str(tmp_path / "highlight-viewer.png"))
    after = _yellow(page)
    assert after > before + 0.05, (before, after)
    assert f"Region {answer['number']}" in page.inner_text("#region-info")
    assert f"region={answer['number']}" in page.evaluate("location.hash")

    # a colour picked now dyes that region: its texture (the first colour, swapped into the
    # GLB on show: app.js makePick) or its model comes with region=N
    page.on("request", lambda r: models.append(r.url) if "texture.png" in r.url else None)
    n_loads, n_swaps = page.evaluate("[window.showroomViewer.loads, window.showroomViewer.swaps]")
    page.click("button[data-tab=dyes]")
    page.click("button.dye[aria-label='blue']")
    page.wait_for_function(f"(window.showroomViewer.loads > {n_loads} || "
                           f"window.showroomViewer.swaps > {n_swaps}) && "
                           "window.showroomViewer.ready", timeout=300_000)
    assert any(f"region={answer['number']}" in u and "colour=" in u for u in models), models
    page.locator("#viewer").screenshot(path=str(tmp_path / "dyed-viewer.png"))
    assert _yellow(page) < before + 0.02  # the highlight is gone with the colour

    # a click on the white sole: not fabric; the colour already picked moves to it
    page.wait_for_timeout(300)
    on_sole = _points_on(truth["sole"], _hits(page))
    assert on_sole, "no point of the view on the sole"
    sx, sy, sfx, sfy = on_sole[len(on_sole) // 2]
    white = _pixel_at(page, sfx, sfy)
    n_loads = page.evaluate("window.showroomViewer.loads")
    page.mouse.click(sx, sy)
    page.wait_for_function("window.showroomRegion.picks >= 2 && "
                           "window.showroomRegion.highlighted", timeout=120_000)
    sole = page.evaluate("window.showroomRegion.answer")
    assert sole["fabric"] is False and sole["number"] != answer["number"], sole
    assert "not fabric" in page.inner_text("#region-info")
    page.locator("#viewer").screenshot(path=str(tmp_path / "sole-highlight.png"))
    page.wait_for_function(f"window.showroomViewer.loads > {n_loads} && "
                           "window.showroomViewer.ready", timeout=300_000)
    assert any(f"region={sole['number']}" in u for u in models), models
    page.wait_for_timeout(300)
    page.locator("#viewer").screenshot(path=str(tmp_path / "sole-dyed.png"))
    dyed = _pixel_at(page, sfx, sfy)
    # the shaded white sole (neutral, light) turned blue
    assert min(white) > 100 and max(white) - min(white) < 12, white
    assert dyed[2] > dyed[0] + 30 and dyed[2] > dyed[1] + 20, (white, dyed)
    assert not errors, errors
    page.close()
