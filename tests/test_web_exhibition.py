"""The web exhibition as a visitor uses it (docs/web.md), in headless Chromium against a live server:
the page opens on a gallery of products, the knit shoe (../shared/data, skipped where absent) in
3-D at once with its own colourways as swatches; a colour the visitor types dyes the knit and
nothing else; pointing at the knit highlights it; a light switcher states how far the colour may
move; two views side by side turn together.

Each step takes a screenshot and checks it: the product is drawn (not blank), the knit's colour
moves to the swatch's, the sole and the background do not change.  Which screen pixels are knit
or sole comes from the shoe's own files, not from the page: the viewer's hit test gives each
screen point's texture coordinate, and the knit is where the shoe's three colourway textures
differ by more than 20 codes (as tests/test_server_browser_pick.py does).  The swatches' colours
are checked against the same textures averaged over the knit here.

Set ``SHOWROOM_WEB_SHOTS`` to a folder to keep the screenshots there (docs/images/web_*.png are
made so); otherwise they go to pytest's temporary folder.  The viewport is small (1000 × 760) to
keep WebGL on the software rasteriser quick.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import shutil
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from skimage.color import deltaE_ciede2000, rgb2lab

from conftest import shared_file, shoe_colourway_truth
from viewer_reads import view_grid

SHOE = "gltf-materialsvariantsshoe"
VIEWPORT = {"width": 1000, "height": 760}


def _hits(page, view: str) -> list:
    """Screen points of a viewer (40 × 30 grid; client pixels) with the glTF texture coordinate
    under each (None off the shoe) and their shares of its width and height
    (tests/viewer_reads.py)."""
    return [[x, y, u, v, fx, fy] for x, y, fx, fy, u, v, _ in view_grid(page, 40, 30, view=view)]


# What a viewer last drew, as a PNG data URL (decoded here: the page's pixels come back as one
# string, not as a list of a million numbers).
CANVAS = """(id) => document.getElementById(id).toDataURL("image/png")"""

# Each gallery card's thumbnail: its size and the spread of its pixels (a blank one has none).
THUMBS = """() => [...document.querySelectorAll("#products img.thumb")].map((img) => {
  const c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  if (!c.width) return {id: img.closest("button").dataset.id, w: 0, sd: 0};
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let s = 0, q = 0, n = 0;
  for (let i = 0; i < d.length; i += 4) { const v = d[i + 1]; s += v; q += v * v; n += 1; }
  return {id: img.closest("button").dataset.id, w: c.width, sd: Math.sqrt(q / n - (s / n) ** 2)};
})"""



def _webgl_fidelity(file_name: str, light: str) -> float | None:
    """The fidelity benchmark's WebGL fabric-mean ΔE00 for a product file under a light, from
    the repository's results file; None where it was not measured."""
    results = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "web_fidelity.json"
    if not results.is_file():
        return None
    for r in json.loads(results.read_text(encoding="utf-8")).get("figures", []):
        if r.get("file") == file_name and r.get("illuminant") == light and r.get("view") == "webgl":
            return float(r["region_mean_dE00"])
    return None

def _canvas(page, viewer="viewer") -> dict:
    """What a viewer last drew: ``{"w", "h", "rgba"}`` (an (H, W, 4) uint8 array; a transparent
    pixel black, as a 2-D canvas reads it back)."""
    url = page.evaluate(CANVAS, viewer)
    png = base64.b64decode(url.split(",", 1)[1])
    rgba = np.array(Image.open(io.BytesIO(png)).convert("RGBA"), np.uint8)
    rgba[rgba[..., 3] == 0, :3] = 0
    return {"w": rgba.shape[1], "h": rgba.shape[0], "rgba": rgba}


def _at(canvas: dict, points) -> np.ndarray:
    """``(n, 3)`` colours of a viewer's canvas at points (their shares of its width and height;
    the mean of 3 × 3 pixels)."""
    rgba = canvas["rgba"].astype(np.float64)
    out = []
    for _, _, fx, fy in points:
        px = min(max(int(round(fx * canvas["w"])), 1), canvas["w"] - 2)
        py = min(max(int(round(fy * canvas["h"])), 1), canvas["h"] - 2)
        out.append(rgba[py - 1:py + 2, px - 1:px + 2, :3].reshape(-1, 3).mean(0))
    return np.asarray(out)


def _lab(rgb8) -> np.ndarray:
    return rgb2lab(np.asarray(rgb8, np.float64).reshape(-1, 1, 3) / 255.0).reshape(-1, 3)


def _drawn(canvas: dict) -> tuple[float, float]:
    """The share of the canvas drawn (opaque) and the spread of its drawn pixels."""
    rgba = canvas["rgba"]
    opaque = rgba[..., 3] == 255
    return float(opaque.mean()), float(rgba[..., :3][opaque].std(0).max()) if opaque.any() else 0.0


def _points_on(mask: np.ndarray, hits) -> list:
    h, w = mask.shape
    return [(x, y, fx, fy) for x, y, u, v, fx, fy in hits
            if u is not None and mask[int((v % 1) * h) % h, int((u % 1) * w) % w]]


def _shot(page, tmp_path: Path, name: str, selector: str | None = None) -> Path:
    path = tmp_path / name
    if selector:  # the element where it is (a locator's shot would scroll it under the pointer)
        page.screenshot(path=str(path), clip=page.locator(selector).bounding_box())
    else:
        page.screenshot(path=str(path))
    keep = os.environ.get("SHOWROOM_WEB_SHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(keep) / name)
    assert path.stat().st_size > 5_000, name
    return path


@pytest.fixture(scope="module")
def shoe():
    return shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")


@pytest.fixture(scope="module")
def textures(shoe):
    """The shoe's three colourway textures (sRGB codes), read here with Pillow."""
    return {n: np.asarray(Image.open(shoe.parent / f"diffuse{n}.jpg").convert("RGB"), np.float64)
            for n in ("Midnight", "Beach", "Street")}


@pytest.fixture(scope="module")
def truth(shoe):
    """The knit and the light sole in texture space, from the shoe's own colourways
    (conftest.shoe_colourway_truth)."""
    return shoe_colourway_truth(shoe)


@pytest.fixture(scope="module")
def server(shoe, showroom_server):
    """The session's showroom server and its one Chromium (tests/conftest.py): the bundled scenes,
    the shoe and, where ../shared/data has it, the sheen chair."""
    from showroom.app.server.viewer import viewer_available

    ok, why = viewer_available()
    if not ok:
        pytest.skip(why)
    return showroom_server


@pytest.fixture(scope="module")
def madder_render(shoe, asset_cache, tmp_path_factory):
    """The knit's mean CIELAB in the physical (Mitsuba) render of the shoe dyed madder under D65:
    what the page's 3-D view should show, from the product flow's own report of its render."""
    from showroom.app.cli import main

    out = tmp_path_factory.mktemp("madder") / "run"
    assert main(["product", str(shoe), "--variant", "beach", "-c", "madder=lab:40,52,30",
                 "--illuminant", "D65", "--size", "96x72", "--spp", "8", "-o", str(out)]) == 0
    report = json.loads((out / "results.json").read_text())
    return np.array(report["colourways"]["madder"]["intent"]["visible"]["D65"]["render_Lab"])


def _open(browser, url: str):
    page = browser.new_page(viewport=VIEWPORT)
    errors, models, offsite = [], [], []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: models.append(r.url) if "model.glb" in r.url else None)
    page.on("request", lambda r: offsite.append(r.url)
            if not r.url.startswith((url.split("/#")[0].rstrip("/"), "data:", "blob:")) else None)
    page.goto(url)
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.wait_for_function("window.showroomViewer.ready", timeout=240_000)
    if not url.endswith("/"):  # the stage at the top: the 3-D view and its caption in sight
        page.evaluate("document.getElementById('stage').scrollIntoView()")
    page.wait_for_timeout(300)
    return page, errors, models, offsite


def _reload_done(page, n: int, timeout=300_000) -> None:
    page.wait_for_function(f"window.showroomViewer.loads > {n} && window.showroomViewer.ready",
                           timeout=timeout)
    page.wait_for_timeout(300)


# A 20 × 15 grid over the view cast by <model-viewer>'s own hit test (its scene's hitFromPoint,
# under positionAndNormalFromPoint and materialFromPoint), as the page has it and again with
# three.js's Mesh.raycast on the studio's floor in place of the page's none: at how many points
# the hit is the floor.
FLOOR_HITS = """() => {
  const mv = document.getElementById("viewer");
  const sym = Object.getOwnPropertySymbols(mv).find((s) => s.description === "scene");
  const scene = mv[sym];
  let floor = null;
  scene.traverse((o) => { if (o.userData && o.userData.showroomFloorOf) floor = o; });
  if (!floor) return {points: 0, on_floor: 0, on_floor_cast: 0};
  const r = mv.getBoundingClientRect();
  const count = () => {
    let n = 0;
    for (let j = 1; j < 15; j++) for (let i = 1; i < 20; i++) {
      const hit = scene.hitFromPoint(scene.getNDC(r.left + (r.width * i) / 20,
                                                  r.top + (r.height * j) / 15));
      if (hit && hit.object === floor) n += 1;
    }
    return n;
  };
  const asPage = count();
  const own = floor.raycast;
  delete floor.raycast;  // three.js's Mesh.raycast, the prototype's
  let cast;
  try { cast = count(); } finally { floor.raycast = own; }
  return {points: 14 * 19, on_floor: asPage, on_floor_cast: cast};
}"""

@pytest.mark.slow
def test_the_page_opens_on_the_gallery_and_the_shoe_in_3d(server, browser, textures, truth,
                                                          tmp_path):
    import json

    page, errors, models, offsite = _open(browser, server + "/")
    products = json.loads(urllib.request.urlopen(server + "/api/products").read())["products"]
    cards = page.locator("#products button.product")
    assert cards.count() == len(products) >= 4
    titles = page.locator("#products button.product strong").all_inner_texts()
    assert titles == [p["title"] for p in products]
    # it opens on a real product: the glTF with colourways of its own, drawn
    assert page.get_attribute(f"button.product[data-id={SHOE}]", "aria-pressed") == "true"
    assert page.inner_text("#product-title") == "MaterialsVariantsShoe"
    share, spread = _drawn(_canvas(page))
    assert share > 0.05 and spread > 8, (share, spread)
    # the studio's floor is drawn but nobody points at it: <model-viewer>'s hit test meets it
    # nowhere in the view; with the mesh's own ray test back it meets it below and around the
    # shoe (so the check can fail)
    floor = page.evaluate(FLOOR_HITS)
    assert floor["on_floor"] == 0 and floor["on_floor_cast"] >= 0.2 * floor["points"], floor
    # every card gets its thumbnail, each a picture (not blank)
    page.wait_for_function(f"window.showroomThumbs >= {len(products)}", timeout=300_000)
    thumbs = page.evaluate(THUMBS)
    assert all(t["w"] == 240 and t["sd"] > 4 for t in thumbs), thumbs
    # the shoe's own colourways as swatches, each the colour of its knit (the textures' mean in
    # linear light over the knit, computed here from the files)
    page.wait_for_function("document.querySelectorAll('#variants button[title]').length >= 3",
                           timeout=120_000)
    knit = truth["knit_all"]
    for name, tex in textures.items():
        lin = np.where(tex / 255 <= 0.04045, tex / 255 / 12.92, ((tex / 255 + 0.055) / 1.055) ** 2.4)
        mean = lin[knit].mean(0)
        enc = np.where(mean <= 0.0031308, 12.92 * mean, 1.055 * mean ** (1 / 2.4) - 0.055)
        chip = page.evaluate(f"""getComputedStyle(document.querySelector(
            "#variants button[data-colour='variant:{name.lower()}'] .chip")).backgroundColor""")
        rgb = [float(v) for v in chip[chip.index("(") + 1:chip.index(")")].split(",")[:3]]
        d = float(deltaE_ciede2000(_lab(rgb), _lab(enc * 255))[0])
        assert d < 1.5, (name, chip, enc * 255, d)
    # a photo of a fabric: its colour (the mean in linear light, computed here) joins the swatches
    stripes = np.zeros((64, 64, 3), np.uint8)
    stripes[:, 0::2] = (200, 100, 50)
    stripes[:, 1::2] = (100, 50, 25)
    photo = tmp_path / "stripes.png"
    Image.fromarray(stripes).save(photo)
    lin = np.where(stripes / 255 <= 0.04045, stripes / 255 / 12.92,
                   ((stripes / 255 + 0.055) / 1.055) ** 2.4).reshape(-1, 3).mean(0)
    enc = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
    expected = "#" + "".join(f"{int(round(v * 255)):02x}" for v in enc)
    page.set_input_files("#fabric-photo-file", str(photo))
    page.click("#fabric-photo-form button[type=submit]")
    page.wait_for_function("document.querySelectorAll('#my-colours button').length >= 1",
                           timeout=60_000)
    assert page.get_attribute("#my-colours button", "data-colour") == expected
    assert page.inner_text("#colour-key") == expected
    parts = page.locator("#part option").all_inner_texts()
    assert parts and all("/" not in p for p in parts), parts  # readable part names
    _shot(page, tmp_path, "web_gallery.png")
    assert page.locator("a[href='/room']").count() and page.locator("a[href='/dress']").count()
    assert not offsite, offsite  # everything from this server: nothing from a CDN
    assert not errors, errors
    page.close()


@pytest.mark.slow
def test_pointing_highlights_the_knit_and_a_typed_colour_dyes_it_only(server, browser, truth,
                                                                      madder_render, tmp_path):
    page, errors, models, _ = _open(browser, f"{server}/#product={SHOE}&colour=variant:beach"
                                             "&base=beach")
    hits = _hits(page, "viewer")
    knit, sole = _points_on(truth["knit"], hits), _points_on(truth["sole"], hits)
    # the background: points with no part of the shoe under them or their grid neighbours
    on = {(round(fx * 40), round(fy * 30)) for _, _, u, _, fx, fy in hits if u is not None}
    background = [(x, y, fx, fy) for x, y, u, _, fx, fy in hits if u is None and not any(
        (round(fx * 40) + i, round(fy * 30) + j) in on for i in (-1, 0, 1) for j in (-1, 0, 1))]
    assert len(knit) > 20 and len(sole) > 5 and len(background) > 50, \
        (len(knit), len(sole), len(background))
    before = _canvas(page)
    _shot(page, tmp_path, "web_colour_before.png", "#viewer-figure")

    # pointing at the knit: highlighted (towards yellow, the rest dimmed) and named
    x, y = knit[len(knit) // 2][:2]
    page.mouse.move(x - 3, y - 3)
    page.mouse.move(x, y)
    page.wait_for_function("window.showroomRegion.hovered !== null", timeout=120_000)
    answer = page.evaluate("window.showroomRegion.hover")
    assert answer["fabric"] is True and answer["auto"] is True, answer
    assert "fabric" in page.inner_text("#hover-info")
    page.wait_for_timeout(300)
    during = _canvas(page)
    _shot(page, tmp_path, "web_hover.png", "#viewer-figure")
    k0, kh = _at(before, knit), _at(during, knit)
    yellow = lambda c: (c[:, 0] + c[:, 1]) / 2 - c[:, 2]  # noqa: E731
    assert float(np.mean(yellow(kh) - yellow(k0))) > 25, (k0.mean(0), kh.mean(0))
    assert float(_at(during, sole).mean()) < float(_at(before, sole).mean()) - 30  # dimmed
    # the pointer leaves: the product as it was
    page.mouse.move(2, 2)
    page.wait_for_function("window.showroomRegion.hovered === null", timeout=30_000)
    page.wait_for_timeout(300)
    assert float(np.abs(_at(_canvas(page), knit) - k0).mean()) < 3.0

    # a colour typed by its name: the project's textile madder, CIELAB 40, 52, 30 (the first
    # colour: its texture swapped into the GLB on show, app.js makePick)
    page.fill("#colour-text", "madder")
    page.click("#colour-form button[type=submit]")
    page.mouse.move(2, 2)
    page.wait_for_function("window.showroomViewer.swaps >= 1 && "
                           "document.getElementById('viewer').dataset.texture === 'full'",
                           timeout=300_000)
    page.wait_for_timeout(300)
    assert page.get_attribute("#viewer", "data-colour") == "lab:40,52,30"
    assert page.locator("#my-colours button[data-colour='lab:40,52,30']").count() == 1
    after = _canvas(page)
    _shot(page, tmp_path, "web_colour_after.png", "#viewer-figure")
    target = np.array([40.0, 52.0, 30.0])
    k0, k1 = _lab(_at(before, knit)), _lab(_at(after, knit))
    # the knit went from Beach's pink-grey to the madder's red: its hue to the target's and its
    # chroma up, each measured on the drawn pixels
    hue = lambda lab: np.degrees(np.arctan2(lab[..., 2], lab[..., 1]))  # noqa: E731
    chroma = lambda lab: np.hypot(lab[..., 1], lab[..., 2])  # noqa: E731
    m0, m1 = k0.mean(0), k1.mean(0)
    assert abs(hue(m1) - hue(target)) < 15, (m0, m1)
    assert chroma(m1) > chroma(m0) + 20, (m0, m1)
    d0 = float(np.mean(deltaE_ciede2000(k0, np.broadcast_to(target, k0.shape))))
    d1 = float(np.mean(deltaE_ciede2000(k1, np.broadcast_to(target, k1.shape))))
    # and its colour is what the physical render of the same colourway shows (the knit lit by
    # the studio is darker than the dye's own CIELAB: compared with the target alone, the page
    # would be asked to show the dye unlit); another camera and 8 spp, so a view's tolerance
    # (measured 0.4 when written)
    seen = madder_render
    d_render = float(deltaE_ciede2000(m1, seen))
    assert d_render < 3.0, (m1, seen, d_render)
    # nothing outside the knit changed: the white sole and the background
    s0, s1 = _at(before, sole), _at(after, sole)
    assert float(np.abs(s1 - s0).mean()) < 3.0, (s0.mean(0), s1.mean(0))
    b0, b1 = _at(before, background), _at(after, background)
    assert float(np.abs(b1 - b0).max()) < 3.0
    print(f"knit L*a*b* {np.round(m0, 1)} -> {np.round(m1, 1)}, mean dE00 to the target "
          f"{d0:.1f} -> {d1:.1f}, to the physical render's knit {np.round(seen, 1)} "
          f"{d_render:.1f}; sole change {np.abs(s1 - s0).mean():.2f} codes, background "
          f"{np.abs(b1 - b0).max():.2f}")

    # a second colour on the same variant and region: only the pick's texture comes
    # (texture.png), no new GLB, and the view draws what the full GLB of that colour draws
    # (progressive: the texture at a quarter of its side first, the full one held back here
    # until that first picture is measured: the knit's mean on screen is the full texture's)
    loads, glbs = page.evaluate("window.showroomViewer.loads"), len(models)
    held = []
    full_texture = re.compile(r".*/texture\.png\?(?!.*preview=).*")
    page.route(full_texture, held.append)
    page.fill("#colour-text", "navy")
    page.click("#colour-form button[type=submit]")
    page.mouse.move(2, 2)
    page.wait_for_function("window.showroomViewer.swaps >= 2", timeout=120_000)
    page.wait_for_timeout(300)
    preview = _canvas(page)
    assert page.evaluate("document.getElementById('viewer').dataset.texture") == "preview"
    assert "quarter" in page.inner_text("#viewer-status")
    for route in held:
        route.continue_()
    page.unroute(full_texture)
    page.wait_for_function("document.getElementById('viewer').dataset.texture === 'full'",
                           timeout=120_000)
    page.wait_for_timeout(300)
    assert page.evaluate("window.showroomViewer.loads") == loads and len(models) == glbs
    swapped = _canvas(page)
    kp, kw = _lab(_at(preview, knit)).mean(0), _lab(_at(swapped, knit)).mean(0)
    preview_dE = float(deltaE_ciede2000(kp, kw))
    assert preview_dE < 1.0, (kp, kw)
    assert float(np.abs(_at(preview, sole) - s0).mean()) < 3.0
    _shot(page, tmp_path, "web_colour_swapped.png", "#viewer-figure")
    page.evaluate("loadViewer()")  # the same colour as a whole new GLB
    _reload_done(page, loads)
    assert len(models) == glbs + 1 and "colour=%23000080" in models[-1], models[-1:]
    full = _canvas(page)
    ks, kf = _at(swapped, knit), _at(full, knit)
    assert float(np.abs(ks - kf).mean()) < 2.0, (ks.mean(0), kf.mean(0))
    assert float(np.abs(_at(swapped, sole) - s0).mean()) < 3.0
    assert float(np.mean(_lab(kf)[:, 2])) < float(np.mean(k1[:, 2])) - 20  # navy: bluer
    print(f"swap {page.evaluate('window.showroomViewer.swapMs')} ms; knit swapped vs full GLB "
          f"{np.abs(ks - kf).mean():.2f} codes; the preview's knit mean {preview_dE:.2f} ΔE00 "
          "from the full texture's")
    assert not errors, errors
    page.close()


def _orbit(page, viewer: str) -> list[float]:
    return page.evaluate(f"""(() => {{ const o = document.getElementById("{viewer}")
        .getCameraOrbit(); return [o.theta, o.phi, o.radius]; }})()""")


@pytest.mark.slow
def test_the_light_switcher_and_two_views_side_by_side(server, browser, truth, tmp_path):
    """The light switcher: under A the server adapts the base-colour textures to the light
    (``model.glb?illuminant=``), and the knit's drawn colour moves by about what the what-if
    beside the switch says (its radius a generous bound); then two views side by side, two
    lights and two colourways, turned together."""
    page, errors, models, _ = _open(browser, f"{server}/#product={SHOE}&colour=lab%3A40%2C52%2C30"
                                             "&base=beach")
    assert [b.get_attribute("data-light") for b in page.locator("#light-switch button").all()] \
        == ["D65", "A", "FL11", "LED-B3"]
    assert page.get_attribute("#light-switch button[data-light=D65]", "aria-pressed") == "true"
    lit = _points_on(truth["knit"], _hits(page, "viewer"))
    d65 = _lab(_at(_canvas(page), lit)).mean(0)
    # the light: A; the page says how far the colour may move, and asks for the model under A
    n = page.evaluate("window.showroomViewer.loads")
    page.click("#light-switch button[data-light=A]")
    page.wait_for_function("document.getElementById('whatif').textContent"
                           ".startsWith('under A: likely within ±')", timeout=60_000)
    _reload_done(page, n)
    assert "illuminant=A" in models[-1], models
    # the knit's drawn colour under A: moved, by no more than the what-if's radius (+ 5)
    radius = float(page.inner_text("#whatif").split("±")[1].split()[0])
    under_a = _lab(_at(_canvas(page), lit)).mean(0)
    _shot(page, tmp_path, "web_light_a.png", "#viewer-figure")
    moved = float(deltaE_ciede2000(d65[None], under_a[None])[0])
    assert 0.3 < moved < radius + 5.0, (d65, under_a, radius)
    print(f"knit drawn under D65 {np.round(d65, 1)}, under A {np.round(under_a, 1)}: "
          f"{moved:.2f} dE00 (what-if radius {radius})")
    assert page.get_attribute("#light-switch button[data-light=A]", "aria-pressed") == "true"
    assert page.input_value("#illuminant") == "A" and "light=A" in page.url
    assert "ΔE00" in page.inner_text("#viewer-label")
    # the 3-D view's measured distance from the physical render under A, as the fidelity
    # benchmark wrote it (benchmarks/results/web_fidelity.json), stated beside the view
    measured = _webgl_fidelity("MaterialsVariantsShoe.gltf", "A")
    if measured is not None:
        page.wait_for_function("document.getElementById('viewer-label').textContent"
                               ".includes('of the physical render')", timeout=30_000)
        assert f"within {measured:.1f} ΔE00 of the physical render" \
            in page.inner_text("#viewer-label")
    # two lights side by side: the second view under FL11, turned with the first
    page.select_option("#compare-mode", "light")
    page.select_option("#compare-light", "FL11")
    page.wait_for_function("window.showroomCompare.ready && "
                           "window.showroomCompare.src.includes('illuminant=FL11')",
                           timeout=300_000)
    assert page.is_visible("#viewer-b")
    share, spread = _drawn(_canvas(page, "viewer-b"))
    assert share > 0.05 and spread > 8, (share, spread)
    box = page.locator("#viewer").bounding_box()
    cx, cy = box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 60, cy + 10, steps=6)
    page.mouse.up()
    page.mouse.move(2, 2)  # off the view: no region highlighted in the pictures
    page.wait_for_function("window.showroomRegion.hovered === null", timeout=30_000)
    page.wait_for_timeout(500)
    a, b = _orbit(page, "viewer"), _orbit(page, "viewer-b")
    assert abs(a[0] - b[0]) < 1e-3 and abs(a[1] - b[1]) < 1e-3, (a, b)
    assert page.evaluate("window.showroomCompare.synced") >= 1
    labels = page.inner_text("#viewer-b-label")
    assert "under FL11" in labels and "ΔE00" in labels, labels
    _shot(page, tmp_path, "web_compare_lights.png", "#stage")
    # two colourways side by side: the pick and the shoe's own Midnight, under the one light
    page.select_option("#compare-mode", "colour")
    page.select_option("#compare-colour", "variant:midnight")
    page.wait_for_function("document.getElementById('viewer-b').dataset.variant === 'midnight'",
                           timeout=300_000)
    # the variant is set when its model is asked for; its hit test answers once it is drawn
    # (seconds on the software rasteriser of a loaded machine)
    end = time.monotonic() + 120
    while True:
        page.wait_for_timeout(300)
        knit = _points_on(truth["knit"], _hits(page, "viewer-b"))
        if len(knit) > 20 or time.monotonic() > end:
            break
    assert len(knit) > 20
    blue = _at(_canvas(page, "viewer-b"), knit).mean(0)
    assert blue[2] > blue[0] + 20, blue  # Midnight's blue knit
    _shot(page, tmp_path, "web_compare_colourways.png", "#stage")
    assert not errors, errors
    page.close()
