"""The page's first colour without the pick's GLB, in headless Chromium: on the knit shoe
(../shared/data, skipped where absent) in its Beach colourway, a typed colour is shown by making
the variant ``showroom pick`` in the browser from the material on show and swapping the server's
texture into it (app.js ``makePick``, docs/web.md §Speed): no ``model.glb`` is asked for, and the
view draws what the whole GLB of that colour draws (loaded afterwards as the check), the white
sole and the background unchanged.

Which screen points are knit or sole comes from the shoe's own files (the knit where its three
colourway textures differ by more than 20 codes, the sole where they agree within 4 and are
light), through the viewer's hit test (texture coordinates), as tests/test_web_exhibition.py
finds them.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import shared_file, shoe_colourway_truth

SHOE = "gltf-materialsvariantsshoe"

# Each grid point of the viewer: its share of the width and height, and the texture coordinate
# under it (null off the shoe); then what the viewer drew, RGBA.
LOOK = """async () => {
  const mv = document.getElementById("viewer");
  const r = mv.getBoundingClientRect();
  const hits = [];
  for (let j = 1; j < 24; j++) for (let i = 1; i < 32; i++) {
    const h = mv.positionAndNormalFromPoint(r.left + (r.width * i) / 32, r.top + (r.height * j) / 24);
    hits.push([i / 32, j / 24, h && h.uv ? h.uv.u : null, h && h.uv ? h.uv.v : null]);
  }
  const img = new Image();
  await new Promise((ok, e) => { img.onload = ok; img.onerror = e; img.src = mv.toDataURL("image/png"); });
  const c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  return {hits, w: c.width, h: c.height, data: Array.from(g.getImageData(0, 0, c.width, c.height).data)};
}"""


@pytest.fixture(scope="module")
def masks():
    """The knit and the light sole in texture space, from the shoe's own colourways
    (conftest.shoe_colourway_truth)."""
    return shoe_colourway_truth(shared_file("materials-variants-shoe", "glTF",
                                            "MaterialsVariantsShoe.gltf"))


def _colours(look: dict, mask: np.ndarray | None) -> np.ndarray:
    """The drawn colours (3 × 3 means) at the grid points over ``mask`` (None: the background,
    points with neither the shoe nor a grid neighbour on it)."""
    rgba = np.asarray(look["data"], np.float64).reshape(look["h"], look["w"], 4)
    h, w = (mask.shape if mask is not None else (1, 1))
    on = {(round(fx * 32), round(fy * 24)) for fx, fy, u, _ in look["hits"] if u is not None}
    out = []
    for fx, fy, u, v in look["hits"]:
        if mask is None:
            i, j = round(fx * 32), round(fy * 24)
            if any((i + a, j + b) in on for a in (-1, 0, 1) for b in (-1, 0, 1)):
                continue
        elif u is None or not mask[int((v % 1) * h) % h, int((u % 1) * w) % w]:
            continue
        px = min(max(int(round(fx * look["w"])), 1), look["w"] - 2)
        py = min(max(int(round(fy * look["h"])), 1), look["h"] - 2)
        out.append(rgba[py - 1:py + 2, px - 1:px + 2, :3].reshape(-1, 3).mean(0))
    return np.asarray(out)


@pytest.mark.slow
def test_the_first_colour_is_a_texture_swap_that_draws_what_the_glb_draws(showroom_server,
                                                                         browser, masks):
    from showroom.app.server.viewer import viewer_available

    ok, why = viewer_available()
    if not ok:
        pytest.skip(why)
    page = browser.new_page(viewport={"width": 1000, "height": 760})
    errors, models = [], []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: models.append(r.url) if "model.glb" in r.url else None)
    page.goto(f"{showroom_server}/#product={SHOE}&colour=variant:beach&base=beach")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.evaluate("document.getElementById('stage').scrollIntoView()")  # the viewer loads in sight
    page.wait_for_function("window.showroomViewer.ready", timeout=240_000)
    page.wait_for_timeout(300)
    before = page.evaluate(LOOK)
    glbs, swaps = len(models), page.evaluate("window.showroomViewer.swaps")
    page.fill("#colour-text", "lab:40,52,30")
    page.click("#colour-form button[type=submit]")
    page.mouse.move(2, 2)
    page.wait_for_function(f"window.showroomViewer.swaps > {swaps} && "
                           "document.getElementById('viewer').dataset.texture === 'full'",
                           timeout=240_000)
    page.wait_for_timeout(300)
    swapped = page.evaluate(LOOK)
    assert len(models) == glbs, models[glbs:]  # no GLB for the first colour
    assert page.get_attribute("#viewer", "data-variant") == "showroom pick"
    page.evaluate("loadViewer()")  # the same colour as the whole GLB of its pick
    loads = page.evaluate("window.showroomViewer.loads")
    page.wait_for_function(f"window.showroomViewer.loads >= {loads + 1} && "
                           "window.showroomViewer.ready", timeout=300_000)
    page.wait_for_timeout(300)
    full = page.evaluate(LOOK)
    assert len(models) == glbs + 1 and "colour=lab%3A40%2C52%2C30" in models[-1], models[-1:]
    k0, ks, kf = (_colours(x, masks["knit"]) for x in (before, swapped, full))
    assert len(k0) > 20
    assert float(np.abs(ks - k0).mean()) > 15, (k0.mean(0), ks.mean(0))  # the knit changed
    assert float(np.abs(ks - kf).mean()) < 2.0, (ks.mean(0), kf.mean(0))  # as the GLB draws it
    s0, ss = _colours(before, masks["sole"]), _colours(swapped, masks["sole"])
    assert len(s0) > 5 and float(np.abs(ss - s0).mean()) < 3.0, (s0.mean(0), ss.mean(0))
    b0, bs = _colours(before, None), _colours(swapped, None)
    assert len(b0) > 50 and float(np.abs(bs - b0).max()) < 3.0
    # the product's own colourway again: its own material, not the pick's
    page.click("#variants button[data-colour='variant:beach']")
    page.wait_for_function("document.getElementById('viewer').dataset.variant === 'beach'",
                           timeout=60_000)
    page.wait_for_timeout(300)
    assert float(np.abs(_colours(page.evaluate(LOOK), masks["knit"]) - k0).mean()) < 3.0
    assert not errors, errors
    page.close()
