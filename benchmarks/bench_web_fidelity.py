"""How faithful the page's views are: the WebGL 3-D view (headless Chromium) and the pyrender
preview of the shoe, the sofa and the chair, each against the physical render (Mitsuba,
spectral) from the same camera, in the same colourway and light (D65, A, FL11); the wicker
(a clear-coated test sphere) as a preview only.

The page (``showroom serve``'s own index.html, model-viewer) is opened in headless Chromium (the
Debian package, as tests/test_server_browser.py launches it) with the 3-D view sized and aimed as
the studio camera of the physical render (pipeline/studio.py); its model is requested with
``illuminant=NAME`` (pipeline/texture.glb_under: base colours adapted to the light).  A second
screenshot of the same view with an id model (the fabric emissive red, the shoe's sole green, the
rest black) finds the fabric pixels, and the physical render's region masks come from its primary
rays (render/mitsuba/masks.py).  The preview is the product flow's (``render_scene(...,
backend="pyrender")``), compared from its linear floating-point XYZ before any display encoding.

Every view is compared in CIELAB (D65, CIE 1931 2°) as an observer adapted to the light sees it:
the physical and preview XYZ divided by the Y of a white diffuser at the camera target facing the
key light (validate/scene_white.py), CAT02-adapted from the light's white to D65 (CIE 159:2004);
the screenshot's sRGB with display white as L* 100 (IEC 61966-2-1).  ``region_mean_dE00`` is the
CIEDE2000 of the fabric region's mean colours, ``pixel_mean_dE00`` the mean of the per-pixel
CIEDE2000 (the WebGL view over the pixels both renderers call fabric), ``noise_floor_dE00`` the
physical render's own (two seeds, their difference over √2), ``out_of_gamut_share`` the share of
the physical render's fabric pixels outside the sRGB gamut after adaptation (an RGB view cannot
show them).  ``sole_L`` is the L* of the shoe's white sole, ``grey_L`` that of the stage's
grey-card floor in an unshadowed patch in front of the product (:func:`grey_card`), each in the
physical render and in what the page shows at the same pixels (its sRGB means beside it: the
page draws no floor, so there it shows its own background).  Goals (docs/architecture.md
§Rendering): WebGL ≤ 2.0, preview ≤ 1.0 region mean.
Writes ``benchmarks/results/web_fidelity.json`` (``figures``: one record per product × light ×
view), the same figures as the package's own (``showroom/render/preview/fidelity.json``: what
the page and every preview state, installed with the package) and, with ``--picture``, the
side-by-side pictures (WebGL | preview | physical).

    .venv/bin/python benchmarks/bench_web_fidelity.py --size 240x180 --spp 16 \\
        --picture docs/images/web_fidelity.png

Skips (exit 0, a line saying why) where ../shared/data, Chromium or the viewer is missing; a
missing product or a preview that cannot run here leaves its records out with a note.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qsl, urlencode, urlsplit, urlunsplit

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import CHROMIUM, CHROMIUM_ARGS, HOST, bench_parser, free_port, shared, write_results  # noqa: E402

ILLUMINANTS = ("D65", "A", "FL11")
GOALS = {"webgl": 2.0, "preview": 1.0}  # region mean ΔE00 (docs/architecture.md §Rendering)
GOAL_ILLUMINANTS = {"webgl": ("D65", "A"), "preview": ILLUMINANTS}  # where each goal is set
# Each product: its file in ../shared/data, the variant on show, the part (None: the product
# flow's own choice), the region (``auto``: the product's own; None: the whole part), the name
# its fabric materials start with (the id model), and whether the fabric has a texture (the
# sofa's is a factor only: staged directly, the fabric objects its part); ``webgl`` False where
# the page is not measured (the wicker: a test sphere, no colourway to show on the page).
PRODUCTS = {
    "shoe": {"data": ("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf"),
             "variant": "beach", "part": None, "regions": "auto", "id_prefix": None},
    "sofa": {"data": ("glam-velvet-sofa", "GlamVelvetSofa.glb"), "variant": "Pale Pink",
             "part": None, "regions": None, "id_prefix": "GlamVelvetSofa_fabric"},
    "chair": {"data": ("sheen-chair", "SheenChair.glb"), "variant": "Mango Velvet",
              "part": "fabric Mystere Mango Velvet", "regions": None, "id_prefix": "fabric "},
    "wicker": {"data": ("clearcoat-wicker", "ClearcoatWicker.glb"), "variant": None,
               "part": None, "regions": None, "id_prefix": "ClearcoatWicker", "webgl": False},
}
SOLE_Y = 0.6  # texels outside the knit region brighter than this (linear Y): the white sole
# The grey card: the stage's floor (pipeline/studio.STAGE_FLOOR, ColorChecker neutral 6.5) in
# the lower half of the frame (in front of the product), every ray of the pixel on the floor and
# at least this share of the frame's height from any pixel of the product (out of its shadow
# and of the ambient it hides); fewer than GREY_MIN_PIXELS such pixels: the farthest tenth of
# the lower half's floor.
GREY_MARGIN = 0.1
GREY_MIN_PIXELS = 50


def start_server(data: Path, gltf_dir: Path):
    import uvicorn

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    app = create_app(data, ServerOptions(scenes_dir=None, gltf_dirs=(gltf_dir,)))
    port = free_port()
    srv = uvicorn.Server(uvicorn.Config(app, host=HOST, port=port, log_level="warning"))
    threading.Thread(target=srv.run, daemon=True).start()
    deadline = time.monotonic() + 60
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    if not srv.started:
        raise SystemExit("the server did not start")
    return srv, f"http://{HOST}:{port}"


# --- the product on the stage --------------------------------------------------------------------


@dataclass
class Staged:
    """A product on the studio stage: its scene, the fabric's objects, its region in texture
    space (None: the whole part), that texture's placement, the shoe's sole, and the product
    flow's setup where the fabric has a texture (None: a factor-only fabric)."""
    scene: object
    objects: list
    region: np.ndarray | None
    uv: tuple | None
    sole: np.ndarray | None
    setup: object | None


def stage(product: dict, path: Path, cache: Path, aspect: float) -> Staged:
    """The product as the product flow stages it; a factor-only fabric (the sofa) staged the
    same way (pipeline/studio.studio_stage), its fabric objects found by material name."""
    from showroom.pipeline.load import load_product, shown_texture
    from showroom.pipeline.options import ProductOptions

    if product["part"] is None and product["regions"] is None:  # the sofa: no textured part
        from showroom.io.gltf.to_model import gltf_import
        from showroom.pipeline.load import slug
        from showroom.pipeline.studio import studio_stage

        name = slug(path.stem)
        objects, materials = gltf_import(path, product["variant"], group=name,
                                         cache_dir=cache / "gltf")
        scene = studio_stage(objects, materials, name, cache, aspect=aspect)
        fabric = [o.name for o in objects if o.material.split("/", 1)[-1].startswith(
            product["id_prefix"])]
        return Staged(scene, fabric, None, None, None, None)
    setup = load_product(path, cache, ProductOptions(variant=product["variant"],
                                                     part=product["part"],
                                                     regions=product["regions"]),
                         aspect=aspect)
    sole = None
    if setup.region is not None:
        lin = np.asarray(shown_texture(setup).linear_rgb(), np.float64)
        sole = ~setup.region & (lin @ np.array([0.2126, 0.7152, 0.0722]) > SOLE_Y)
    return Staged(setup.scene, list(setup.objects), setup.region, setup.texture.uv_transform,
                  sole, setup)


# --- the physical render and the preview ---------------------------------------------------------


def physical(staged: Staged, illuminant: str, size, spp: int, preview: bool = True) -> dict:
    """The physical render of the product in its own colourway under ``illuminant`` (two
    seeds), its region masks, and the product flow's preview of the same scene; XYZ over the
    stage white's Y."""
    from showroom.io.spectrum_syntax import scene_under
    from showroom.render.backends import render_scene
    from showroom.render.mitsuba.masks import coverage, primary_hits, region_coverage
    from showroom.validate.scene_white import scene_light

    scene = staged.scene.with_render(width=size[0], height=size[1], spp=spp, seed=1)
    scene = scene_under(scene, illuminant)
    t = time.perf_counter()
    r = render_scene(scene, progress=False, more_seeds=(2,))
    seconds = time.perf_counter() - t
    hits = primary_hits(scene, size, k=3)
    part = coverage(hits, staged.objects) if staged.region is None else \
        region_coverage(hits, staged.objects, staged.region, staged.uv)
    sole = (region_coverage(hits, staged.objects, staged.sole, staged.uv)
            if staged.sole is not None else np.zeros_like(part))
    masks = {"fabric": part >= 1 - 1e-9, "sole": sole >= 1 - 1e-9, "grey": grey_card(hits)}
    white = scene_light(scene)
    out = {"xyz": np.asarray(r.xyz, np.float64) / white.white_Y,
           "xyz2": np.asarray(r.extra["more_xyz"][0], np.float64) / white.white_Y,
           "masks": masks, "white_xy": white.white_xy, "seconds": seconds,
           "camera": scene.camera, "preview": None}
    if preview:
        try:
            p = render_scene(scene, backend="pyrender", progress=False)
        except Exception as exc:  # noqa: BLE001 - no OpenGL here: the preview's records left out
            out["preview_note"] = f"no preview: {exc}"
        else:
            out["preview"] = np.asarray(p.xyz, np.float64) / white.white_Y
    return out


def grey_card(hits) -> np.ndarray:
    """``(H, W)`` bool: the unshadowed patch of the stage's grey-card floor in front of the
    product (:data:`GREY_MARGIN`), from the physical render's primary rays."""
    from scipy.ndimage import distance_transform_edt

    from showroom.pipeline.studio import STAGE_FLOOR

    floor_ids = [i for i, n in enumerate(hits.names) if n.rsplit("/", 1)[-1] == STAGE_FLOOR]
    on_floor = np.isin(hits.shape, floor_ids)
    product = (~on_floor & (hits.shape >= 0)).any(axis=-1)
    floor: np.ndarray = np.asarray(on_floor.all(axis=-1))
    h = floor.shape[0]
    floor[: h // 2] = False  # in front of the product: below the camera's target
    if not product.any() or not floor.any():
        return floor
    dist = distance_transform_edt(~product)
    patch = floor & (dist >= GREY_MARGIN * h)
    if patch.sum() < GREY_MIN_PIXELS:
        patch = floor & (dist >= np.percentile(dist[floor], 90))
    return patch


def adapted_linear(xyz, white_xy) -> np.ndarray:
    """XYZ relative to a light's white (Y = 1) → linear sRGB as seen adapted to it (CAT02 to
    D65), unclipped."""
    from showroom.colour.spaces import XYZ_to_linear_srgb

    return XYZ_to_linear_srgb(np.asarray(xyz, np.float64), white_xy)


# --- the page side -------------------------------------------------------------------------------


def id_glb(gltf: Path, region: np.ndarray | None, sole: np.ndarray | None,
           part_material: str | None = None) -> bytes:
    """The product with every material black, the region of its atlas emissive red and the sole
    emissive green (the shoe), or the part's materials (``part_material``: a name its fabric
    materials start with) red: where each lies in the page's view."""
    from showroom.io.gltf.container import declare_extensions, glb_from_file
    from showroom.io.images import write_image

    glb = glb_from_file(gltf)
    tex = None
    if region is not None:
        label = np.zeros((*region.shape, 3), np.float32)
        label[region, 0] = 1.0
        if sole is not None:
            label[sole, 1] = 1.0
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "id.png"
            write_image(f, label, bit_depth="uint8", encoding="srgb")
            image = glb.add_image(f.read_bytes(), "image/png", "id")
        tex = glb.add_texture(image, None, "id")
    for m in glb.doc["materials"]:
        m["pbrMetallicRoughness"] = {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0,
                                     "roughnessFactor": 1.0}
        for key in ("normalTexture", "occlusionTexture", "emissiveTexture", "extensions"):
            m.pop(key, None)
        if tex is not None:
            m["emissiveTexture"] = {"index": tex}
            m["emissiveFactor"] = [1.0, 1.0, 1.0]
        else:
            ours = part_material is not None and m.get("name", "").startswith(part_material)
            m["emissiveFactor"] = [1.0, 0.0, 0.0] if ours else [0.0, 0.0, 0.0]
    declare_extensions(glb.doc)
    return glb.to_bytes()


def orbit(camera) -> dict:
    """model-viewer's camera-orbit, camera-target and field-of-view of a studio camera."""
    p, t = np.asarray(camera.position, float), np.asarray(camera.target, float)
    d = p - t
    r = float(np.linalg.norm(d))
    theta = math.degrees(math.atan2(d[0], d[2]))
    phi = math.degrees(math.acos(d[1] / r))
    return {"orbit": f"{theta:.4f}deg {phi:.4f}deg {r:.5f}m",
            "target": f"{t[0]:.5f}m {t[1]:.5f}m {t[2]:.5f}m", "fov": f"{camera.fov:.4f}deg"}


AIM = """async ([o, w, h, env]) => {
  const mv = document.getElementById("viewer");
  if (w > 0) { mv.style.width = w + "px"; mv.style.height = h + "px"; }
  mv.setAttribute("interaction-prompt", "none");
  for (const [k, v] of Object.entries(env)) {
    if (v === null) mv.removeAttribute(k); else mv.setAttribute(k, v);
  }
  mv.cameraOrbit = o.orbit; mv.cameraTarget = o.target; mv.fieldOfView = o.fov;
  mv.jumpCameraToGoal();
  await new Promise((r) => setTimeout(r, Object.keys(env).length ? 5000 : 1500));
  await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
  return {orbit: mv.getCameraOrbit().toString(), target: mv.getCameraTarget().toString(),
          fov: mv.getFieldOfView(),
          toneMapping: mv.toneMapping, exposure: mv.exposure,
          env: mv.environmentImage || null,
          shading: (window.showroomShading && window.showroomShading.viewer) || null};
}"""

LOAD_ID = """async (url) => {
  const mv = document.getElementById("viewer");
  const done = new Promise((r) => mv.addEventListener("load", r, {once: true}));
  mv.src = url;
  await done;
  await new Promise((r) => setTimeout(r, 1500));
  await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
}"""


def _with_illuminant(url: str, illuminant: str) -> str:
    parts = urlsplit(url)
    query = [(k, v) for k, v in parse_qsl(parts.query) if k != "illuminant"]
    return urlunsplit(parts._replace(query=urlencode(query + [("illuminant", illuminant)])))


def page_views(browser, server: str, colour: str | None, size, camera, idbytes: bytes,
               env: dict, folder: Path, tag: str, product: dict = PRODUCTS["shoe"],
               illuminant: str = "D65") -> dict:
    """Screenshots of the page's 3-D view aimed as ``camera``: the product in its variant (or
    ``colour`` picked over it) with the model requested under ``illuminant``, then the id
    model; the fabric and sole masks from the latter."""
    from urllib.parse import quote

    from showroom.io.images import read_image

    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.route("**/bench-id.glb", lambda route: route.fulfill(
        status=200, body=idbytes, headers={"content-type": "model/gltf-binary"}))
    page.route("**/model.glb*", lambda route: route.continue_(
        url=_with_illuminant(route.request.url, illuminant)))
    pid = product.get("id") or _page_id(product)
    variant = quote(product["variant"])
    hash_ = f"product={pid}&colour=" + (f"variant:{variant}" if colour is None
                                        else f"{colour}&base={variant}")
    t = time.perf_counter()
    page.goto(f"{server}/#{hash_}")
    page.wait_for_selector("body[data-ready=true]", timeout=120_000)
    page.wait_for_function("window.showroomViewer.ready", timeout=300_000)
    if colour is None:
        page.wait_for_function("(v) => document.getElementById('viewer').variantName === v",
                               arg=product["variant"], timeout=60_000)
    load_s = time.perf_counter() - t
    asked = orbit(camera)
    state = page.evaluate(AIM, [asked, size[0], size[1], env])
    shot = folder / f"webgl_{tag}.png"
    page.locator("#viewer").screenshot(path=str(shot))
    page.evaluate(LOAD_ID, f"{server}/bench-id.glb")
    ids = folder / f"webgl_{tag}_id.png"
    page.locator("#viewer").screenshot(path=str(ids))
    page.close()
    # the element's screenshot may be a pixel larger than asked (layout rounding): cropped
    rgb = read_image(shot).rgb[:size[1], :size[0], :3].astype(np.int32)
    lab = read_image(ids).rgb[:size[1], :size[0], :3].astype(np.int32)
    r, g, b = lab[..., 0], lab[..., 1], lab[..., 2]
    masks = {"fabric": (r - b > 100) & (g - b < 40), "sole": (g - b > 100) & (r - b < 40)}
    return {"rgb": rgb, "masks": {k: _erode(m) for k, m in masks.items()}, "state": state,
            "asked": asked, "load_s": load_s, "shot": shot}


def _page_id(product: dict) -> str:
    """The catalogue's id of a glTF product (app/server/catalogue.py: ``gltf-`` and the file's
    stem in lower case, other characters as hyphens)."""
    import re

    stem = Path(product["data"][-1]).stem
    return "gltf-" + (re.sub(r"[^a-z0-9]+", "-", stem.lower()).strip("-") or "product")


def _erode(m: np.ndarray) -> np.ndarray:
    """Pixels whose four neighbours are in the mask too (no edge pixel mixes in another)."""
    out = m.copy()
    out[1:] &= m[:-1]
    out[:-1] &= m[1:]
    out[:, 1:] &= m[:, :-1]
    out[:, :-1] &= m[:, 1:]
    out[0] = out[-1] = False
    out[:, 0] = out[:, -1] = False
    return out


# --- CIELAB --------------------------------------------------------------------------------------


def lab_of_linear(lin) -> np.ndarray:
    """Linear sRGB (D65-adapted) → CIELAB, D65 white (L* 100 at RGB 1)."""
    from showroom.colour.cie import whitepoint_xy
    from showroom.colour.spaces import XYZ_to_Lab, linear_srgb_to_XYZ

    return np.asarray(XYZ_to_Lab(linear_srgb_to_XYZ(np.asarray(lin, np.float64)),
                                 whitepoint_xy("D65", 2)))


def lab_of_xyz(xyz_mean, white_xy=None) -> np.ndarray:
    """XYZ (white Y = 1) → CIELAB as seen adapted to ``white_xy`` (None: D65)."""
    from showroom.colour.cie import whitepoint_xy

    return lab_of_linear(adapted_linear(xyz_mean, whitepoint_xy("D65", 2) if white_xy is None
                                        else white_xy))


def lab_of_codes(rgb8: np.ndarray, mask: np.ndarray) -> np.ndarray:
    from showroom.colour.encoding import srgb_decode

    return lab_of_linear(srgb_decode(rgb8[mask].astype(np.float64) / 255.0).mean(axis=0))


def describe(lab) -> dict:
    L, a, b = (float(v) for v in lab)
    return {"L": round(L, 2), "a": round(a, 2), "b": round(b, 2),
            "C": round(math.hypot(a, b), 2), "h": round(math.degrees(math.atan2(b, a)) % 360, 1)}


def de00(a, b) -> float:
    from showroom.colour.difference import delta_E

    return round(float(delta_E(np.asarray(a), np.asarray(b), "CIE 2000")), 2)


def _pixel_de00(lab_a: np.ndarray, lab_b: np.ndarray) -> tuple[float, float]:
    from showroom.colour.difference import delta_E

    d = np.asarray(delta_E(lab_a, lab_b, "CIE 2000"))
    return round(float(d.mean()), 2), round(float(np.percentile(d, 95)), 2)


def compare(phys: dict, view_lin: np.ndarray, view_mask: np.ndarray) -> dict:
    """One view's figures against the physical render: fabric-region means, per pixel over
    the pixels both call fabric (``view_lin``: the view's D65-adapted linear sRGB)."""
    pm = phys["masks"]["fabric"]
    if not pm.any() or not view_mask.any():
        return {"region_mean_dE00": None,
                "note": f"no whole fabric pixel (physical {int(pm.sum())}, view "
                        f"{int(view_mask.sum())})"}
    p_lin = adapted_linear(phys["xyz"], phys["white_xy"])
    lp = lab_of_linear(p_lin[pm].mean(axis=0))
    lv = lab_of_linear(view_lin[view_mask].mean(axis=0))
    both = pm & view_mask
    rec = {"region_mean_dE00": de00(lp, lv), "physical_Lab": describe(lp),
           "view_Lab": describe(lv), "pixels": [int(pm.sum()), int(view_mask.sum())]}
    if both.any():
        rec["pixel_mean_dE00"], rec["pixel_p95_dE00"] = _pixel_de00(
            lab_of_linear(p_lin[both]), lab_of_linear(view_lin[both]))
        rec["pixels_compared"] = int(both.sum())
    return rec


def physical_figures(phys: dict) -> dict:
    """The physical render's own: its noise floor (two seeds) and out-of-gamut share."""
    pm = phys["masks"]["fabric"]
    if not pm.any():
        return {}
    a = adapted_linear(phys["xyz"][pm], phys["white_xy"])
    b = adapted_linear(phys["xyz2"][pm], phys["white_xy"])
    mean, _ = _pixel_de00(lab_of_linear(a), lab_of_linear(b))
    tol = 1e-4
    out = ((a < -tol) | (a > 1 + tol)).any(axis=-1)
    return {"noise_floor_dE00": round(mean / math.sqrt(2), 2),
            "out_of_gamut_share": round(float(out.mean()), 4)}


# --- pictures ------------------------------------------------------------------------------------


def _display(lin: np.ndarray) -> np.ndarray:
    from showroom.colour.encoding import srgb_encode

    return np.clip(srgb_encode(np.clip(lin, 0, 1)), 0, 1)


def side_by_side(webgl_png: Path | None, preview_lin, phys_lin, out: Path) -> None:
    """One row: WebGL | preview | physical (a missing view as mid grey)."""
    from showroom.io.images import read_image, write_image

    h, w = phys_lin.shape[:2]
    grey = np.full((h, w, 3), 0.5)
    web = read_image(webgl_png).rgb[:h, :w, :3].astype(np.float64) / 255 \
        if webgl_png is not None else grey
    prev = _display(preview_lin) if preview_lin is not None else grey
    gap = np.ones((h, 4, 3))
    pic = np.concatenate([web, gap, prev, gap, _display(phys_lin)], axis=1)
    write_image(out, pic.astype(np.float32), bit_depth="uint8", encoding="srgb")


def stack_pictures(paths, out: Path) -> None:
    """The side-by-side pictures one above the other (the README's figure)."""
    from showroom.io.images import read_image, write_image

    rows = [read_image(p).rgb[..., :3].astype(np.float64) / 255 for p in paths]
    w = min(r.shape[1] for r in rows)
    gap = np.ones((4, w, 3))
    pic = np.concatenate([x for r in rows for x in (r[:, :w], gap)][:-1], axis=0)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_image(out, pic.astype(np.float32), bit_depth="uint8", encoding="srgb")


# --- the run -------------------------------------------------------------------------------------


def _records(key: str, product: dict, ill: str, phys: dict, web: dict | None,
             size, spp: int) -> list[dict]:
    from showroom.colour.encoding import srgb_decode

    colour = (f"its own {product['variant']} colourway" if product["variant"] else
              "its own colours")
    base = {"product": product["data"][0], "key": key, "file": product["data"][-1],
            "illuminant": ill, "colour": colour, "size": list(size),
            "spp": spp, **physical_figures(phys)}
    out = []
    if web is not None:
        lin = srgb_decode(web["rgb"].astype(np.float64) / 255.0)
        rec = {**base, "view": "webgl", **compare(phys, lin, web["masks"]["fabric"]),
               "page_load_seconds": round(web["load_s"], 1), "page_state": web["state"],
               "camera_asked": web["asked"]}
        sm, wm = phys["masks"]["sole"], web["masks"]["sole"]
        if sm.any() and wm.any():
            rec["sole_L"] = {"physical": round(float(lab_of_xyz(
                phys["xyz"][sm].mean(axis=0), phys["white_xy"])[0]), 2),
                "webgl": round(float(lab_of_codes(web["rgb"], wm)[0]), 2)}
        gm = phys["masks"]["grey"]
        if gm.any():  # the grey-card floor: the physical render's, and what the page shows there
            rec["grey_L"] = {"physical": round(float(lab_of_xyz(
                phys["xyz"][gm].mean(axis=0), phys["white_xy"])[0]), 2),
                "webgl": round(float(lab_of_codes(web["rgb"], gm)[0]), 2),
                "webgl_srgb": [round(float(v), 1) for v in web["rgb"][gm].mean(axis=0)],
                "pixels": int(gm.sum())}
        out.append(rec)
    if phys["preview"] is not None:
        lin = adapted_linear(phys["preview"], phys["white_xy"])
        out.append({**base, "view": "preview",
                    **compare(phys, lin, phys["masks"]["fabric"]),
                    "compared": "linear floating-point XYZ before display encoding"})
    for r in out:
        if ill not in GOAL_ILLUMINANTS[r["view"]]:
            continue
        goal = GOALS[r["view"]]
        r["goal_dE00"] = goal
        if r.get("region_mean_dE00") is not None:
            r["within_goal"] = bool(r["region_mean_dE00"] <= goal)
    for r in out:
        print(key, ill, r["view"], json.dumps({k: r.get(k) for k in (
            "region_mean_dE00", "pixel_mean_dE00", "noise_floor_dE00", "out_of_gamut_share",
            "physical_Lab", "view_Lab", "sole_L", "grey_L")}))
    return out


def _results_figures() -> list[dict]:
    """The records of benchmarks/results/web_fidelity.json (empty where it is absent)."""
    from common import RESULTS

    try:
        figures = json.loads((RESULTS / "web_fidelity.json").read_text())["figures"]
    except (OSError, ValueError, KeyError):
        return []
    return [r for r in figures if isinstance(r, dict)]


def merged(kept: list[dict], records: list[dict]) -> list[dict]:
    """The results file's records with this run's in their places (same product, light and
    view), the others kept as they are, this run's new ones after them."""
    def key(r: dict) -> tuple:
        return r.get("product"), r.get("illuminant"), r.get("view")

    fresh = {key(r): r for r in records}
    out = [fresh.pop(key(r), r) for r in kept]
    return out + [r for r in records if key(r) in fresh]


# What ships with the package (docs/architecture.md §Rendering): the fields the page and the
# preview state, read through importlib.resources (render/preview/colour.measured_fidelity).
PACKAGE_FIELDS = ("product", "key", "file", "illuminant", "view", "colour", "region_mean_dE00",
                  "pixel_mean_dE00", "noise_floor_dE00", "out_of_gamut_share", "size", "spp")


def write_package_figures(records: list[dict]) -> Path:
    """The figures the package states (showroom/render/preview/fidelity.json), from this run's
    records: the same numbers as the results file, with its date and commit."""
    from common import RESULTS

    from showroom.render.preview.colour import FIDELITY_RESOURCE

    doc = json.loads((RESULTS / "web_fidelity.json").read_text())
    out = ROOT / "showroom" / "render" / "preview" / FIDELITY_RESOURCE
    figures = [{k: r[k] for k in PACKAGE_FIELDS if k in r} for r in records
               if r.get("region_mean_dE00") is not None]
    body = {"source": "benchmarks/bench_web_fidelity.py (benchmarks/results/web_fidelity.json)",
            "date": doc.get("date"), "commit": doc.get("commit"), "figures": figures}
    out.write_text(json.dumps(body, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    print(f"package figures: {out.relative_to(ROOT)}")
    return out


def main(argv=None) -> int:
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--size", default="240x180")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--product", action="append", choices=sorted(PRODUCTS),
                    help="one product (repeatable; default all four)")
    ap.add_argument("--illuminant", action="append", choices=ILLUMINANTS,
                    help="one light (repeatable; default D65, A and FL11)")
    ap.add_argument("--merge", action="store_true", help="keep the results file's records of "
                    "the products and lights not measured in this run")
    ap.add_argument("--no-write", action="store_true", help="print only (no results file, no "
                    "package figures): for trying a change")
    ap.add_argument("--no-webgl", action="store_true", help="the preview only (no Chromium)")
    ap.add_argument("--no-preview", action="store_true", help="the WebGL view only (no preview "
                    "records; with --picture the preview is still rendered for the picture)")
    ap.add_argument("--out", default=None, help="folder for the pictures (default a temporary)")
    ap.add_argument("--picture", default=None, help="also write the side-by-side pictures "
                    "(WebGL | preview | physical; one row a product and light) to this PNG")
    args = ap.parse_args(argv)
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    keys = args.product or list(PRODUCTS)
    ills = args.illuminant or list(ILLUMINANTS)
    if shared() is None:
        print("skip: ../shared/data is not here")
        return 0
    webgl = not args.no_webgl
    if webgl and not CHROMIUM.is_file():
        print("skip: no Chromium at /usr/bin/chromium (--no-webgl for the preview alone)")
        return 0
    from showroom.app.server.viewer import viewer_available
    from showroom.io.images import write_image

    ok, why = viewer_available()
    if webgl and not ok:
        print(f"skip: {why}")
        return 0
    from showroom.render.mitsuba.variants import configure_libllvm

    configure_libllvm()
    w, h = (int(v) for v in args.size.lower().split("x"))
    folder = Path(args.out or tempfile.mkdtemp(prefix="bench-web-fidelity-"))
    folder.mkdir(parents=True, exist_ok=True)
    records: list[dict] = []
    rows: list[Path] = []
    notes: list[str] = []
    for key in keys:
        product = PRODUCTS[key]
        path = shared(*product["data"])
        if path is None:
            notes.append(f"{key}: ../shared/data/{'/'.join(product['data'])} is not here")
            continue
        staged = stage(product, path, folder / "cache", w / h)
        page = webgl and product.get("webgl", True)
        idbytes = id_glb(path, staged.region, staged.sole, product["id_prefix"]) if page \
            else b""
        srv = server = None
        if page:
            srv, server = start_server(folder / f"server-{key}", path.parent
                                       if key != "shoe" else path.parent.parent)
        try:
            for ill in ills:
                phys = physical(staged, ill, (w, h), args.spp,
                                preview=not args.no_preview or bool(args.picture))
                shown = phys["preview"]
                if args.no_preview:  # rendered for the picture only
                    phys["preview"] = None
                if "preview_note" in phys:
                    notes.append(f"{key} {ill}: {phys['preview_note']}")
                web = None
                if page:
                    from playwright import sync_api

                    with sync_api.sync_playwright() as p:
                        browser = p.chromium.launch(executable_path=str(CHROMIUM),
                                                    args=CHROMIUM_ARGS)
                        try:
                            web = page_views(browser, server, None, (w, h), phys["camera"],
                                             idbytes, {}, folder, f"{key}_{ill}", product, ill)
                        finally:
                            browser.close()
                records += _records(key, product, ill, phys, web, (w, h), args.spp)
                grey = _display(adapted_linear(phys["xyz"], phys["white_xy"]))
                grey[phys["masks"]["grey"]] = (1.0, 0.0, 1.0)  # the grey-card patch, magenta
                write_image(folder / f"grey_{key}_{ill}.png", grey.astype(np.float32),
                            bit_depth="uint8", encoding="srgb")
                row = folder / f"side_{key}_{ill}.png"
                side_by_side(web["shot"] if web else None,
                             None if shown is None else adapted_linear(
                                 shown, phys["white_xy"]),
                             adapted_linear(phys["xyz"], phys["white_xy"]), row)
                if ill in ("D65", "A"):  # the picture: the two lights of the WebGL goal
                    rows.append(row)
        finally:
            if srv is not None:
                srv.should_exit = True
    if args.merge:
        records = merged(_results_figures(), records)
    if args.no_write:
        print("not written (--no-write)")
    else:
        write_results("web_fidelity", records)  # type: ignore[arg-type]  # figures: a list
        write_package_figures(records)
    if notes:
        print("notes:", *notes, sep="\n  ")
    if args.picture and rows:
        stack_pictures(rows, Path(args.picture))
    print(f"pictures: {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
