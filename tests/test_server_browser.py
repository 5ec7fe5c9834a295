"""End to end in headless Chromium: the showroom page against a live server on a loopback port.

Drives Debian's Chromium (/usr/bin/chromium, installed by scripts/setup.sh) through Playwright's
Python package: the session's one browser and one server (tests/conftest.py); Playwright's own
browser download is never used.  Skipped where the browser is missing.  WebGL runs on Chromium's
software rasteriser (SwiftShader through ANGLE); the 3-D view's tests skip where the viewer was not
installed (scripts/setup.sh runs ``npm ci``).  The photo-dress and room tests use ../shared/data's
SheenChair where present (the photo test skips without it).
"""

from __future__ import annotations

import pytest

from conftest import CHROMIUM, SHARED_DATA

CHAIR = SHARED_DATA / "sheen-chair"

if not CHROMIUM.is_file():
    pytest.skip("no system Chromium at /usr/bin/chromium (scripts/setup.sh installs it)",
                allow_module_level=True)


def _preview_ok() -> tuple[bool, str]:
    from showroom.render.preview import preview_available

    return preview_available()


if not _preview_ok()[0]:
    pytest.skip(f"no pyrender/OpenGL for previews: {_preview_ok()[1]}", allow_module_level=True)


# The page at the exhibition's size (tests/test_web_exhibition.py): the 3-D view's canvas is what
# the software rasteriser draws, at every resize too, so the screenshots of the main page are of
# the viewport (a full-page one resizes the page, and the 3-D view draws twice more).
VIEWPORT = {"width": 1000, "height": 760}


@pytest.fixture(scope="module")
def server(showroom_server):
    """The session's showroom server (tests/conftest.py): the bundled scenes and, where
    ../shared/data has them, the knit shoe and the sheen chair."""
    return showroom_server


MEAN_RGB = """() => {
  const img = document.getElementById("preview");
  const c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  const s = [0, 0, 0];
  for (let i = 0; i < d.length; i += 4) { s[0] += d[i]; s[1] += d[i + 1]; s[2] += d[i + 2]; }
  const n = d.length / 4;
  return s.map((v) => v / n);
}"""


def _next_preview(page, count: int) -> int:
    page.wait_for_function(f"window.showroomPreviewCount > {count}", timeout=60_000)
    return page.evaluate("window.showroomPreviewCount")


def test_pick_product_colour_and_light_changes_the_preview(server, browser, tmp_path):
    page = browser.new_page(viewport=VIEWPORT)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    # The cups (the page opens on a glTF product when there is one: its first preview is slower)
    page.goto(server + "/#product=scene-cups")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    count = _next_preview(page, 0)
    # The product: the cups, chosen from the gallery.
    page.click("button.product[data-id=scene-cups]")
    count = _next_preview(page, count)
    assert page.get_attribute("button.product[data-id=scene-cups]", "aria-pressed") == "true"
    red = page.evaluate(MEAN_RGB)
    etag = page.get_attribute("#preview", "data-etag")
    # The colour: ColorChecker blue from the dye library.
    page.click("button[data-tab=dyes]")
    page.click("button.dye[aria-label='blue']")
    count = _next_preview(page, count)
    blue = page.evaluate(MEAN_RGB)
    assert page.get_attribute("#preview", "data-etag") != etag
    assert "colour=colorchecker%3Ablue" in page.get_attribute("#preview", "data-request")
    # The red cup turned blue: the frame's blue rose against its red.
    assert blue[2] - blue[0] > red[2] - red[0] + 2
    assert page.locator("#spectrum-line").get_attribute("points")
    # The light: FL11, shown unadapted so that its colour cast shows.
    page.uncheck("#adapt")
    count = _next_preview(page, count)
    daylight = page.evaluate(MEAN_RGB)
    page.select_option("#illuminant", "FL11")
    count = _next_preview(page, count)
    fl11 = page.evaluate(MEAN_RGB)
    assert "illuminant=FL11" in page.get_attribute("#preview", "data-request")
    assert max(abs(a - b) for a, b in zip(daylight, fl11)) > 1.0
    assert "light=FL11" in page.url and "colour=colorchecker" in page.url
    # beside the light, the what-if of the picked colour under it (/api/whatif)
    page.wait_for_function("document.getElementById('whatif').textContent"
                           ".startsWith('under FL11: likely within ±')", timeout=30_000)
    shot = tmp_path / "showroom.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 10_000
    assert not errors
    page.close()


@pytest.mark.slow
def test_a_render_job_survives_a_reload(server, browser, tmp_path):
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(server + "/#product=scene-cups&colour=colorchecker%3Ared&light=D65&light2=A")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.click("#render-btn")
    page.wait_for_function("location.hash.includes('job=')", timeout=30_000)
    job = page.evaluate("new URLSearchParams(location.hash.slice(1)).get('job')")
    page.reload()
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.wait_for_selector("#verdict p", timeout=90_000)
    assert page.evaluate("new URLSearchParams(location.hash.slice(1)).get('job')") == job
    assert page.locator("#render-2").get_attribute("src").startswith(f"/api/jobs/{job}/files/")
    verdict = page.inner_text("#verdict")
    assert "ΔE00" in verdict and ("Metamerism risk" in verdict or "Colour holds" in verdict)
    page.screenshot(path=str(tmp_path / "render.png"))
    page.close()


# --- the 3-D view (WebGL) ------------------------------------------------------------------------


def _viewer_installed() -> tuple[bool, str]:
    from showroom.app.server.viewer import viewer_available

    return viewer_available()


needs_viewer = pytest.mark.skipif(not _viewer_installed()[0], reason=_viewer_installed()[1])

# The viewer's own canvas, read through <model-viewer>'s toDataURL (what it last drew): the mean
# colour and spread of its drawn (opaque) pixels, and the shares of clearly blue and clearly red
# ones (the background is transparent).
CANVAS_STATS = """async () => {
  const mv = document.getElementById("viewer");
  const url = mv.toDataURL("image/png");
  const img = new Image();
  await new Promise((r, e) => { img.onload = r; img.onerror = e; img.src = url; });
  const c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  const s = [0, 0, 0], q = [0, 0, 0];
  let n = 0, bluer = 0, redder = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i + 3] < 255) continue;
    for (let k = 0; k < 3; k++) { s[k] += d[i + k]; q[k] += d[i + k] * d[i + k]; }
    if (d[i + 2] > d[i] + 30) bluer += 1;
    if (d[i] > d[i + 2] + 30) redder += 1;
    n += 1;
  }
  n = Math.max(n, 1);
  const mean = s.map((v) => v / n);
  const sd = q.map((v, k) => Math.sqrt(Math.max(0, v / n - mean[k] * mean[k])));
  return {mean, sd, bluer: bluer / n, redder: redder / n, drawn: n / (d.length / 4),
          width: c.width, height: c.height};
}"""


def _open_viewer(browser, server, product: str):
    page = browser.new_page(viewport=VIEWPORT)
    errors, models, offsite = [], [], []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: models.append(r.url) if "model.glb" in r.url else None)
    page.on("request", lambda r: offsite.append(r.url)
            if not r.url.startswith((server, "data:", "blob:")) else None)
    page.goto(f"{server}/#product={product}")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.wait_for_function("window.showroomViewer.ready", timeout=240_000)
    return page, errors, models, offsite


@needs_viewer
def test_the_3d_view_loads_the_product_and_switches_variants_in_the_browser(server, browser,
                                                                           tmp_path):
    page, errors, models, offsite = _open_viewer(browser, server, "scene-cups")
    sv = page.evaluate("window.showroomViewer")
    assert sv["loads"] == 1 and sv["firstFrameMs"] > 0
    assert {"red", "green", "blue", "yellow"} <= set(sv["variants"])
    red = page.evaluate(CANVAS_STATS)
    assert red["width"] > 100 and red["height"] > 100
    assert red["drawn"] > 0.05 and max(red["sd"]) > 8, red  # not blank: the cup and the table
    assert red["redder"] > 0.002, red
    # The product's own variant "blue": switched in the browser, no request for a model.
    n_models = len(models)
    page.click("button[data-tab=variants]")
    page.click("#variants button[data-colour='variant:blue']")
    page.wait_for_function("window.showroomViewer.switches.length >= 1", timeout=60_000)
    assert page.get_attribute("#viewer", "data-variant") == "blue"
    blue = page.evaluate(CANVAS_STATS)
    assert len(models) == n_models
    # The red cup turned blue: its red pixels went and as many blue ones came.
    assert blue["redder"] < 0.25 * red["redder"], (red, blue)
    assert blue["bluer"] > red["bluer"] + 0.5 * red["redder"], (red, blue)
    page.screenshot(path=str(tmp_path / "viewer.png"))
    assert not offsite, offsite  # everything from this server: nothing from a CDN
    assert not errors
    page.close()


@needs_viewer
def test_a_new_colour_reaches_the_3d_view_as_recoloured_textures(server, browser):
    page, errors, models, _ = _open_viewer(browser, server, "scene-cups")
    red = page.evaluate(CANVAS_STATS)
    page.click("button[data-tab=dyes]")
    page.click("button.dye[aria-label='blue']")
    page.wait_for_function("window.showroomViewer.loads >= 2 && window.showroomViewer.ready",
                           timeout=240_000)
    assert page.get_attribute("#viewer", "data-variant") == "showroom pick"
    assert any("colour=colorchecker%3Ablue" in u for u in models)
    blue = page.evaluate(CANVAS_STATS)
    assert blue["redder"] < 0.25 * red["redder"], (red, blue)
    assert blue["bluer"] > red["bluer"] + 0.5 * red["redder"], (red, blue)
    assert not errors
    page.close()


def test_the_page_says_which_views_are_colorimetric(server, browser):
    from showroom.render.preview.colour import MEASURED_ERROR

    page = browser.new_page()
    page.goto(server + "/")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    legend = page.inner_text("#views-legend")
    assert "Colorimetric" in legend and "physical render" in legend
    assert "For looking" in legend and "WebGL" in legend
    assert "ΔE00 of the physical render" in page.inner_text("#viewer-figure figcaption")
    # The preview's measured error is stated, from the project's own measurement.
    assert f"mean ΔE00 {MEASURED_ERROR['exact']['mean_dE00']}" in page.inner_text(
        "#preview-error")
    from showroom.render.preview.colour import product_error_text

    assert product_error_text() in page.inner_text("#preview-error")  # per product and light
    page.close()


# --- photo dressing and the room -----------------------------------------------------------------


needs_chair = pytest.mark.skipif(not (CHAIR / "SheenChair.glb").is_file(),
                                 reason="real data not present: ../shared/data/sheen-chair")


@pytest.mark.slow
@needs_chair
def test_dress_the_chair_with_a_photo_end_to_end(server, browser, tmp_path):
    import numpy as np

    from showroom.io.images import write_image

    # A warm brown photo with a diagonal twill-like stripe.
    yy, xx = np.mgrid[0:64, 0:64]
    stripes = 0.5 + 0.2 * np.sin((xx + yy) * 0.8)
    photo = np.clip(stripes[..., None] * np.array([0.75, 0.5, 0.35]), 0, 1)
    path = tmp_path / "my fabric.png"
    write_image(path, photo, bit_depth="uint8", encoding="srgb")
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(server + "/dress")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.select_option("#dress-product", "gltf-sheenchair")
    page.wait_for_function("document.getElementById('dress-part').options.length > 1")
    page.select_option("#dress-part", "SheenChair_fabric")
    page.set_input_files("#photo-file", str(path))
    page.click("#photo-form button[type=submit]")
    page.wait_for_function("document.getElementById('photo-status').textContent"
                           ".startsWith('uploaded')", timeout=60_000)
    for row in page.locator(".cw-row").all()[1:]:  # one colourway: sage
        row.locator(".cw-name").fill("")
    page.select_option("#dress-size", "48x36")
    page.select_option("#dress-spp", "4")
    page.click("#dress-btn")
    page.wait_for_selector("body[data-dressed]", timeout=300_000)
    # The physical render of the sage colourway: green where the photo was warm brown.
    stats = page.evaluate("""async () => {
      const img = document.querySelector("#dress-renders img");
      await img.decode();
      const c = document.createElement("canvas");
      c.width = img.naturalWidth; c.height = img.naturalHeight;
      const g = c.getContext("2d"); g.drawImage(img, 0, 0);
      const d = g.getImageData(0, 0, c.width, c.height).data;
      let greener = 0;
      for (let i = 0; i < d.length; i += 4) if (d[i + 1] > d[i] + 8) greener += 1;
      return {w: c.width, h: c.height, greener: greener / (d.length / 4)};
    }""")
    assert (stats["w"], stats["h"]) == (48, 36)
    assert stats["greener"] > 0.05, stats
    # The physical picture came first, refined pass by pass, before the contact sheet.
    physical = page.evaluate("""async () => {
      const img = document.querySelector("#dress-physical img");
      await img.decode();
      return {stamps: window.showroomPhysical, w: img.naturalWidth,
              final: document.getElementById("dress-physical").dataset.final || null,
              caption: document.querySelector("#dress-physical figcaption").textContent,
              dressedMs: window.showroomDress.firstPreviewMs};
    }""")
    assert physical["w"] == 48 and physical["final"] == "true", physical
    shown = physical["stamps"]["shown"]
    assert len(shown) >= 2 and shown[-1]["spp"] > shown[0]["spp"], shown
    assert physical["stamps"]["finalMs"] < physical["dressedMs"], physical
    assert "ΔE00" in physical["caption"] and "no denoiser" in page.inner_text("#dress-physical")
    assert page.locator("#dress-errors tbody tr").count() >= 1
    assert "preview" in page.inner_text("#dress-errors")
    assert page.get_attribute("#contact-sheet", "href").endswith("/product/index.html")
    page.screenshot(path=str(tmp_path / "dress.png"), full_page=True)
    page.close()


@pytest.mark.slow
def test_the_room_page_renders_the_room_with_its_products(server, browser, tmp_path):
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(server + "/room")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    assert page.input_value("#room") == "scene-room"  # the fitted interior
    page.select_option("#room-size", "96x72")
    page.select_option("#room-spp", "8")
    for cb in page.locator("#room-lights input").all():  # one light: D65
        if cb.get_attribute("value") != "D65":
            cb.uncheck()
    page.click("#room-render")
    page.wait_for_selector("body[data-rendered]", timeout=300_000)
    size = page.evaluate("""async () => {
      const img = document.querySelector("#room-renders img");
      await img.decode();
      return [img.naturalWidth, img.naturalHeight];
    }""")
    assert size == [96, 72]
    if CHAIR.is_dir():
        assert "SheenChair" in page.inner_text("#room-notes")
    page.screenshot(path=str(tmp_path / "room.png"), full_page=True)
    page.close()
