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

On the velvet sofa, whose fabric's colour is its material's factor, the colour is a factor swap
(app.js ``swapFactors``): the page's values against the product flow's factor stage run here
(``factor_colourway``) and, under A, against the server's GLB; which screen points are velvet
comes from the viewer's own hit test (the material under the point).
"""

from __future__ import annotations

import json
import os
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest

from conftest import shared_file, shoe_colourway_truth
from viewer_reads import view_grid, view_rgba

SHOE = "gltf-materialsvariantsshoe"


def _look(page) -> dict:
    """Each grid point of the viewer (32 × 24): its share of the width and height, and the
    texture coordinate under it (None off the shoe); then what the viewer drew, RGBA."""
    hits = [[fx, fy, u, v] for _, _, fx, fy, u, v, _ in view_grid(page, 32, 24)]
    return {"hits": hits, "rgba": view_rgba(page)}


@pytest.fixture(scope="module")
def masks():
    """The knit and the light sole in texture space, from the shoe's own colourways
    (conftest.shoe_colourway_truth)."""
    return shoe_colourway_truth(shared_file("materials-variants-shoe", "glTF",
                                            "MaterialsVariantsShoe.gltf"))


def _colours(look: dict, mask: np.ndarray | None) -> np.ndarray:
    """The drawn colours (3 × 3 means) at the grid points over ``mask`` (None: the background,
    points with neither the shoe nor a grid neighbour on it)."""
    rgba = np.asarray(look["rgba"], np.float64)
    look_h, look_w = rgba.shape[:2]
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
        px = min(max(int(round(fx * look_w)), 1), look_w - 2)
        py = min(max(int(round(fy * look_h)), 1), look_h - 2)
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
    before = _look(page)
    glbs, swaps = len(models), page.evaluate("window.showroomViewer.swaps")
    page.fill("#colour-text", "lab:40,52,30")
    page.click("#colour-form button[type=submit]")
    page.mouse.move(2, 2)
    page.wait_for_function(f"window.showroomViewer.swaps > {swaps} && "
                           "document.getElementById('viewer').dataset.texture === 'full'",
                           timeout=240_000)
    page.wait_for_timeout(300)
    swapped = _look(page)
    assert len(models) == glbs, models[glbs:]  # no GLB for the first colour
    assert page.get_attribute("#viewer", "data-variant") == "showroom pick"
    page.evaluate("loadViewer()")  # the same colour as the whole GLB of its pick
    loads = page.evaluate("window.showroomViewer.loads")
    page.wait_for_function(f"window.showroomViewer.loads >= {loads + 1} && "
                           "window.showroomViewer.ready", timeout=300_000)
    page.wait_for_timeout(300)
    full = _look(page)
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
    assert float(np.abs(_colours(_look(page), masks["knit"]) - k0).mean()) < 3.0
    assert not errors, errors
    page.close()


# --- a factor part: the sofa's velvet ------------------------------------------------------------

SOFA = "gltf-glamvelvetsofa"
SOFA_COLOUR = "lab:40,52,30"  # madder-like: CIELAB hue 30°, far from every colourway's fabric
SOFA_COLOUR_A = "lab:55,-30,20"
# where the test's screenshots go, to look at (SHOWROOM_TEST_SHOTS; none by default)
SHOTS = Path(os.environ["SHOWROOM_TEST_SHOTS"]) if os.environ.get("SHOWROOM_TEST_SHOTS") else None

def _look_materials(page) -> dict:
    """Each point of a finer grid (96 × 72: the legs are thin): its share of the width and
    height and its material (None off the sofa); then the drawn RGBA, as :func:`_look`."""
    hits = [[fx, fy, name] for _, _, fx, fy, _, _, name in view_grid(page, 96, 72, materials=True)]
    return {"hits": hits, "rgba": view_rgba(page)}


# The variant "showroom pick"'s material values as the viewer holds them (model-viewer's API).
PICK_VALUES = """() => document.getElementById("viewer").model.materials
  .filter((m) => m.name.endsWith(" showroom pick"))
  .map((m) => ({name: m.name, base: m.pbrMetallicRoughness.baseColorFactor,
                sheen: m.sheenColorFactor}))"""


@pytest.fixture(scope="module")
def sofa_server(tmp_path_factory):
    """A showroom server with the velvet sofa alone (its fabric's colour is a factor)."""
    from conftest import served

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    sofa = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    app = create_app(tmp_path_factory.mktemp("showroom-sofa"), ServerOptions(
        scenes_dir=None, gltf_dirs=(sofa.parent,), warm_workers=False))
    with served(app) as url:
        yield url


def _drawn(look: dict, inside) -> np.ndarray:
    """The drawn colours (3 × 3 means) at :func:`_look_materials`' points whose material name passes
    ``inside`` (None: the background, points with neither the sofa nor a point within two
    on it)."""
    rgba = np.asarray(look["rgba"], np.float64)
    look_h, look_w = rgba.shape[:2]
    on = {(round(fx * 96), round(fy * 72)) for fx, fy, name in look["hits"] if name is not None}
    out = []
    for fx, fy, name in look["hits"]:
        if inside is None:
            i, j = round(fx * 96), round(fy * 72)
            if any((i + a, j + b) in on for a in (-2, -1, 0, 1, 2) for b in (-2, -1, 0, 1, 2)):
                continue
        elif name is None or not inside(name):
            continue
        px = min(max(int(round(fx * look_w)), 1), look_w - 2)
        py = min(max(int(round(fy * look_h)), 1), look_h - 2)
        out.append(rgba[py - 1:py + 2, px - 1:px + 2, :3].reshape(-1, 3).mean(0))
    return np.asarray(out)


def _hue(rgb8: np.ndarray) -> float:
    """CIELAB hue angle (degrees, D65) of the mean of sRGB codes (IEC 61966-2-1, CIE 15:2004),
    by colour-science."""
    import colour

    lin = colour.models.eotf_sRGB(np.asarray(rgb8, np.float64).mean(0) / 255)
    lab = colour.XYZ_to_Lab(colour.RGB_to_XYZ(lin, "sRGB"))
    return float(np.degrees(np.arctan2(lab[2], lab[1])) % 360)


def _factor_stage(variant: str | None, colour: str) -> dict:
    """The product flow's factor stage for the sofa's velvet in ``variant`` (as ``showroom
    product --variant V -c NAME=COLOUR`` loads and dresses it): its report's base-colour factor
    and sheen colour (rounded as it writes them)."""
    from showroom.io.targets import parse_target
    from showroom.pipeline.colourways import factor_colourway
    from showroom.pipeline.load import load_product
    from showroom.pipeline.options import ProductOptions

    sofa = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    with tempfile.TemporaryDirectory() as tmp:
        setup = load_product(sofa, Path(tmp), ProductOptions(
            part="GlamVelvetSofa_fabric", regions="auto", variant=variant))
        made = factor_colourway(setup, "madder", parse_target(colour))
    return {"base": made["factor"] + [1.0], "sheen": made["sheen_colour"]}


def _glb_pick(glb: bytes) -> dict:
    """The variant ``showroom pick``'s material of a GLB the server sent (its JSON chunk)."""
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20:20 + n])
    mat = next(m for m in doc["materials"] if m["name"].endswith(" showroom pick"))
    return {"base": mat["pbrMetallicRoughness"]["baseColorFactor"],
            "sheen": mat["extensions"]["KHR_materials_sheen"]["sheenColorFactor"]}


@pytest.mark.slow
def test_a_colour_on_the_sofas_velvet_sets_the_factor_stages_values_without_a_glb(
        sofa_server, browser):
    """On the sofa in its Champagne colourway a typed colour is set on the page's own copy of
    the velvet's material (app.js ``swapFactors``): no ``model.glb``, the base-colour factor and
    sheen colour the product flow's factor stage gives for Champagne, the velvet drawn in the
    colour's hue as the whole GLB draws it, the legs, feet and background unchanged; the
    preview asks for the same colourway; under A a further colour sets the factors the server's
    GLB under A holds."""
    from showroom.app.server.viewer import viewer_available

    ok, why = viewer_available()
    if not ok:
        pytest.skip(why)
    page = browser.new_page(viewport={"width": 1000, "height": 760})
    errors, models, previews = [], [], []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: models.append(r.url) if "model.glb" in r.url else
            previews.append(r.url) if "preview.png" in r.url else None)
    page.goto(f"{sofa_server}/#product={SOFA}&colour=variant:Champagne&base=Champagne")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.evaluate("document.getElementById('stage').scrollIntoView()")
    page.wait_for_function("window.showroomViewer.ready", timeout=240_000)
    page.wait_for_timeout(300)
    before = _look_materials(page)
    if SHOTS:
        page.screenshot(path=str(SHOTS / "sofa_before.png"))
    glbs, swaps = len(models), page.evaluate("window.showroomViewer.factorSwaps")
    page.fill("#colour-text", SOFA_COLOUR)
    page.click("#colour-form button[type=submit]")
    page.mouse.move(2, 2)
    page.wait_for_function(f"window.showroomViewer.factorSwaps > {swaps}", timeout=240_000)
    page.wait_for_timeout(300)
    swapped = _look_materials(page)
    if SHOTS:
        page.screenshot(path=str(SHOTS / "sofa_factor_swap.png"))
    assert len(models) == glbs, models[glbs:]  # no GLB for the colour
    assert page.get_attribute("#viewer", "data-texture") == "factors"
    # the values the product flow's factor stage writes for this colour over Champagne
    values = page.evaluate(PICK_VALUES)
    want = _factor_stage("Champagne", SOFA_COLOUR)
    assert len(values) == 1 and "champagne" in values[0]["name"], values
    assert values[0]["base"] == pytest.approx(want["base"], abs=1e-12), (values, want)
    assert values[0]["sheen"] == pytest.approx(want["sheen"], abs=1e-12), (values, want)
    # the preview of the colour asks for the colourway the 3-D view shows
    asked = [u for u in previews if "colour=lab%3A40%2C52%2C30" in u]
    assert asked and all("base=Champagne" in u for u in asked), previews
    # the drawing: the velvet in the colour's hue, the rest unchanged
    fabric = lambda name: "fabric" in name  # noqa: E731
    rest = lambda name: "fabric" not in name  # noqa: E731
    v0, vs = _drawn(before, fabric), _drawn(swapped, fabric)
    assert len(v0) > 40 and len(vs) > 40
    hue = _hue(vs)
    assert abs((hue - 30 + 180) % 360 - 180) < 25, hue  # the target's hue, 30°
    assert abs((_hue(v0) - 30 + 180) % 360 - 180) > 20, _hue(v0)  # Champagne's was not
    r0, rs = _drawn(before, rest), _drawn(swapped, rest)
    assert len(r0) > 5 and float(np.abs(rs - r0).mean()) < 3.0, (r0.mean(0), rs.mean(0))
    b0, bs = _drawn(before, None), _drawn(swapped, None)
    assert len(b0) > 50 and float(np.abs(bs - b0).max()) < 3.0
    page.evaluate("loadViewer()")  # the same colour as the whole GLB of its pick
    loads = page.evaluate("window.showroomViewer.loads")
    page.wait_for_function(f"window.showroomViewer.loads >= {loads + 1} && "
                           "window.showroomViewer.ready", timeout=300_000)
    page.wait_for_timeout(300)
    full = _look_materials(page)
    assert "colour=lab%3A40%2C52%2C30" in models[-1], models[-1:]
    vf = _drawn(full, fabric)
    assert len(vf) == len(vs) and float(np.abs(vs - vf).mean()) < 2.0, (vs.mean(0), vf.mean(0))
    # under A: the light's GLB, then a further colour by its factors adapted to A
    page.click("#light-switch button[data-light='A']")
    page.wait_for_function(f"window.showroomViewer.loads >= {loads + 2} && "
                           "window.showroomViewer.ready", timeout=300_000)
    glbs, swaps = len(models), page.evaluate("window.showroomViewer.factorSwaps")
    page.fill("#colour-text", SOFA_COLOUR_A)
    page.click("#colour-form button[type=submit]")
    page.wait_for_function(f"window.showroomViewer.factorSwaps > {swaps}", timeout=240_000)
    assert len(models) == glbs, models[glbs:]
    got = page.evaluate(PICK_VALUES)
    r = page.request.get(f"{sofa_server}/api/products/{SOFA}/model.glb",
                         params={"colour": SOFA_COLOUR_A, "part": page.evaluate("state.part"),
                                 "base": "Champagne", "illuminant": "A"})
    assert r.ok, r.text()[:300]
    glb = _glb_pick(r.body())
    assert got[0]["base"] == pytest.approx(glb["base"], abs=1e-12), (got, glb)
    assert got[0]["sheen"] == pytest.approx(glb["sheen"], abs=1e-12), (got, glb)
    d65 = _factor_stage("Champagne", SOFA_COLOUR_A)
    assert got[0]["base"] != pytest.approx(d65["base"], abs=1e-3)  # adapted, not D65's
    assert not errors, errors
    page.close()
