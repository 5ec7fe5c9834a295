"""The page's WebGL 3-D view against the physical render: CIELAB means of the fabric (the shoe's
knit, the sheen chair's velvet) and the shoe's white sole, from the same camera, the same
colourway and the same light (D65); ``--product shoe|chair``.

The page (``showroom serve``'s own index.html, model-viewer) is opened in headless Chromium (the
Debian package, as tests/test_server_browser.py launches it) with the 3-D view sized and aimed as
the studio camera of the physical render (pipeline/studio.py); a second screenshot of the same view
with an id model (the atlas's regions as emissive red and green on black) finds the knit and the
sole pixels there, and the physical render's region masks come from its primary rays
(render/mitsuba/masks.py).  Both are compared in CIELAB with the white of the stage as L* 100:
the render's XYZ divided by the Y of a white diffuser at the camera target facing the key light
(validate/scene_white.py), the screenshot's sRGB with display white as L* 100 (IEC 61966-2-1,
D65).  Writes ``benchmarks/results/webgl_colour.json``.

    .venv/bin/python benchmarks/bench_webgl_colour.py --size 240x180 --spp 16 --view page
    # the page as it was (model-viewer's own neutral light and tone mapping):
    .venv/bin/python benchmarks/bench_webgl_colour.py --size 240x180 --spp 16 --view before \
        --env '{"environment-image": "neutral", "tone-mapping": "neutral"}'

Each ``--view`` is one record of the results file's ``runs`` (a rerun replaces its own).

Skips (exit 0, a line saying why) where the shoe (../shared/data), Chromium or the viewer is
missing.
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import shared, write_results  # noqa: E402

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]
# Each product: its file in ../shared/data, its catalogue id on the page, the variant on show,
# the part, the region (``auto``: the product's own; None: the whole part) and the colours (None:
# the variant itself).  The shoe's own Beach, and sage on it; the chair's own Mango velvet.
PRODUCTS = {
    "shoe": {"data": ("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf"),
             "id": "gltf-materialsvariantsshoe", "variant": "beach", "part": None,
             "regions": "auto", "colours": {"beach": None, "sage": "lab:62,-12,10"}},
    "chair": {"data": ("sheen-chair", "SheenChair.glb"), "id": "gltf-sheenchair",
              "variant": "Mango Velvet", "part": "fabric Mystere Mango Velvet", "regions": None,
              "id_prefix": "fabric ", "colours": {"mango": None}},
}
PRODUCT_ID = PRODUCTS["shoe"]["id"]
COLOURS = PRODUCTS["shoe"]["colours"]
SOLE_Y = 0.6  # texels outside the knit region brighter than this (linear Y): the white sole


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(data: Path, gltf_dir: Path):
    import uvicorn

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    app = create_app(data, ServerOptions(scenes_dir=None, gltf_dirs=(gltf_dir,)))
    port = free_port()
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    threading.Thread(target=srv.run, daemon=True).start()
    deadline = time.monotonic() + 60
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    if not srv.started:
        raise SystemExit("the server did not start")
    return srv, f"http://127.0.0.1:{port}"


# --- the physical side ---------------------------------------------------------------------------


def physical(setup, sole: np.ndarray | None, colour: str | None, size, spp: int,
             folder: Path) -> dict:
    """The product flow's physical render of the colourway under D65 (the setup's own texture
    for None) and the region means there."""
    from showroom.io.spectrum_syntax import scene_under
    from showroom.io.targets import parse_target
    from showroom.pipeline.colourways import recolour_textures, scene_for
    from showroom.render.backends import render_scene
    from showroom.render.mitsuba.masks import coverage, primary_hits, region_coverage
    from showroom.validate.scene_white import scene_light

    setup.scene = setup.scene.with_render(width=size[0], height=size[1], spp=spp, seed=1)
    if colour is None:
        scene = scene_for(setup, None, "original")
    else:
        info = recolour_textures(setup, {"pick": parse_target(colour)}, "interreflection",
                                 folder)["pick"]
        scene = scene_for(setup, info["_path"], "pick", None, info)
    scene = scene_under(scene, "D65")
    t = time.perf_counter()
    xyz = np.asarray(render_scene(scene, progress=False).xyz, np.float64)
    seconds = time.perf_counter() - t
    hits = primary_hits(scene, size, k=3)
    uv = setup.texture.uv_transform
    part = coverage(hits, setup.objects) if setup.region is None else \
        region_coverage(hits, setup.objects, setup.region, uv)
    masks = {"fabric": part >= 1 - 1e-9,
             "sole": (region_coverage(hits, setup.objects, sole, uv) if sole is not None
                      else np.zeros_like(part)) >= 1 - 1e-9,
             "floor": coverage(hits, [o.name for o in scene.objects
                                      if o.name.endswith("studio-floor")]) >= 1 - 1e-9}
    white = scene_light(scene)
    return {"xyz": xyz / white.white_Y, "masks": masks, "white_Y": white.white_Y,
            "seconds": seconds, "camera": scene.camera}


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
  return {orbit: mv.getCameraOrbit().toString(), fov: mv.getFieldOfView(),
          toneMapping: mv.toneMapping, exposure: mv.exposure,
          env: mv.environmentImage || null};
}"""

LOAD_ID = """async (url) => {
  const mv = document.getElementById("viewer");
  const done = new Promise((r) => mv.addEventListener("load", r, {once: true}));
  mv.src = url;
  await done;
  await new Promise((r) => setTimeout(r, 1500));
  await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
}"""


def page_views(browser, server: str, colour: str | None, size, camera, idbytes: bytes,
               env: dict, folder: Path, tag: str, product: dict = PRODUCTS["shoe"]) -> dict:
    from urllib.parse import quote

    from showroom.io.images import read_image

    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.route("**/bench-id.glb", lambda route: route.fulfill(
        status=200, body=idbytes, headers={"content-type": "model/gltf-binary"}))
    variant = quote(product["variant"])
    hash_ = f"product={product['id']}&colour=" + (f"variant:{variant}" if colour is None
                                                  else f"{colour}&base={variant}")
    t = time.perf_counter()
    page.goto(f"{server}/#{hash_}")
    page.wait_for_selector("body[data-ready=true]", timeout=120_000)
    page.wait_for_function("window.showroomViewer.ready", timeout=300_000)
    if colour is None:
        page.wait_for_function("(v) => document.getElementById('viewer').variantName === v",
                               arg=product["variant"], timeout=60_000)
    load_s = time.perf_counter() - t
    state = page.evaluate(AIM, [orbit(camera), size[0], size[1], env])
    shot = folder / f"webgl_{tag}.png"
    page.locator("#viewer").screenshot(path=str(shot))
    page.evaluate(LOAD_ID, f"{server}/bench-id.glb")
    ids = folder / f"webgl_{tag}_id.png"
    page.locator("#viewer").screenshot(path=str(ids))
    page.close()
    rgb = read_image(shot).rgb[..., :3].astype(np.int32)
    lab = read_image(ids).rgb[..., :3].astype(np.int32)
    r, g, b = lab[..., 0], lab[..., 1], lab[..., 2]
    masks = {"fabric": (r - b > 100) & (g - b < 40), "sole": (g - b > 100) & (r - b < 40)}
    return {"rgb": rgb, "masks": {k: _erode(m) for k, m in masks.items()}, "state": state,
            "load_s": load_s, "shot": shot}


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


def lab_of_xyz(xyz_mean) -> np.ndarray:
    from showroom.colour.cie import whitepoint_xy
    from showroom.colour.spaces import XYZ_to_Lab

    return np.asarray(XYZ_to_Lab(np.asarray(xyz_mean, np.float64), whitepoint_xy("D65", 2)))


def lab_of_codes(rgb8: np.ndarray, mask: np.ndarray) -> np.ndarray:
    from showroom.colour.encoding import srgb_decode
    from showroom.colour.spaces import linear_srgb_to_XYZ

    lin = srgb_decode(rgb8[mask].astype(np.float64) / 255.0)
    return lab_of_xyz(linear_srgb_to_XYZ(lin.mean(axis=0)))


def describe(lab) -> dict:
    L, a, b = (float(v) for v in lab)
    return {"L": round(L, 2), "a": round(a, 2), "b": round(b, 2),
            "C": round(math.hypot(a, b), 2), "h": round(math.degrees(math.atan2(b, a)) % 360, 1)}


def de00(a, b) -> float:
    from showroom.colour.difference import delta_E

    return round(float(delta_E(np.asarray(a), np.asarray(b), "CIE 2000")), 2)


def side_by_side(phys_xyz, webgl_png: Path, out: Path) -> None:
    from showroom.colour.encoding import srgb_encode
    from showroom.colour.spaces import XYZ_to_linear_srgb
    from showroom.io.images import read_image, write_image

    left = np.clip(srgb_encode(np.clip(XYZ_to_linear_srgb(phys_xyz), 0, 1)), 0, 1)
    right = read_image(webgl_png).rgb[..., :3].astype(np.float64) / 255
    h = min(left.shape[0], right.shape[0])
    pic = np.concatenate([left[:h], np.ones((h, 4, 3)), right[:h, :left.shape[1]]], axis=1)
    write_image(out, pic.astype(np.float32), bit_depth="uint8", encoding="srgb")


def stack_pictures(paths, out: Path) -> None:
    """The side-by-side pictures one above the other (the README's figure)."""
    from showroom.io.images import read_image, write_image

    rows = [read_image(p).rgb[..., :3].astype(np.float64) / 255 for p in paths]
    w = min(r.shape[1] for r in rows)
    gap = np.ones((4, w, 3))
    pic = np.concatenate([x for r in rows for x in (r[:, :w], gap)][:-1], axis=0)
    write_image(out, pic.astype(np.float32), bit_depth="uint8", encoding="srgb")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--product", default="shoe", choices=sorted(PRODUCTS))
    ap.add_argument("--view", default="page", help="a label for this configuration")
    ap.add_argument("--env", default="{}", help="model-viewer attributes as JSON "
                    "(null removes one), e.g. '{\"tone-mapping\": \"linear\"}'")
    ap.add_argument("--out", default=None, help="folder for the pictures (default a temporary)")
    ap.add_argument("--picture", default=None, help="also write the side-by-side pictures "
                    "(physical left, page right; one row a colour) to this PNG")
    args = ap.parse_args(argv)
    product = PRODUCTS[args.product]
    shoe = shared(*product["data"])
    if shoe is None:
        print(f"skip: ../shared/data/{'/'.join(product['data'])} is not here")
        return 0
    if not CHROMIUM.is_file():
        print("skip: no Chromium at /usr/bin/chromium")
        return 0
    from showroom.app.server.viewer import viewer_available

    ok, why = viewer_available()
    if not ok:
        print(f"skip: {why}")
        return 0
    from playwright import sync_api

    from showroom.pipeline.load import load_product, shown_texture
    from showroom.pipeline.options import ProductOptions

    w, h = (int(v) for v in args.size.lower().split("x"))
    folder = Path(args.out or tempfile.mkdtemp(prefix="bench-webgl-"))
    folder.mkdir(parents=True, exist_ok=True)
    cache = folder / "cache"
    setup = load_product(shoe, cache, ProductOptions(variant=product["variant"],
                                                     part=product["part"],
                                                     regions=product["regions"]), aspect=w / h)
    sole = None
    if setup.region is not None:
        lin = np.asarray(shown_texture(setup).linear_rgb(), np.float64)
        sole = ~setup.region & (lin @ np.array([0.2126, 0.7152, 0.0722]) > SOLE_Y)
    idbytes = id_glb(shoe, setup.region, sole, product.get("id_prefix"))
    env = json.loads(args.env)
    srv, server = start_server(folder / "server", shared(product["data"][0]))
    figures = {"product": product["data"][0], "illuminant": "D65", "view": args.view,
               "size": [w, h], "spp": args.spp, "page_attributes": env,
               "white": "L* 100: the stage white (a white diffuser at the camera target facing "
                        "the key light) in the render, display white on the page",
               "colours": {}}
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            for name, colour in product["colours"].items():
                phys = physical(setup, sole, colour, (w, h), args.spp, folder / name)
                web = page_views(browser, server, colour, (w, h), phys["camera"], idbytes, env,
                                 folder, name, product)
                rec: dict = {"colour": colour or f"its own {product['variant']} colourway",
                             "physical_seconds": round(phys["seconds"], 1),
                             "page_load_seconds": round(web["load_s"], 1),
                             "page_state": web["state"]}
                for region in ("fabric", "sole"):
                    pm, wm = phys["masks"][region], web["masks"][region]
                    if not pm.any() or not wm.any():
                        rec[region] = {"note": f"no whole pixel (physical {int(pm.sum())}, "
                                               f"page {int(wm.sum())})"}
                        continue
                    lp = lab_of_xyz(phys["xyz"][pm].mean(axis=0))
                    lw = lab_of_codes(web["rgb"], wm)
                    rec[region] = {"physical": describe(lp), "webgl": describe(lw),
                                   "mean_dE00": de00(lp, lw), "pixels": [int(pm.sum()),
                                                                         int(wm.sum())]}
                if colour is not None:
                    from showroom.io.targets import parse_target

                    t = parse_target(colour).Lab
                    rec["target"] = describe(t)
                    if "webgl" in rec["fabric"]:
                        rec["fabric"]["webgl_vs_target_dE00"] = de00(
                            [rec["fabric"]["webgl"][k] for k in "Lab"], t)
                if phys["masks"]["floor"].any():
                    rec["floor_physical"] = describe(lab_of_xyz(
                        phys["xyz"][phys["masks"]["floor"]].mean(axis=0)))
                side_by_side(phys["xyz"], web["shot"], folder / f"side_{name}.png")
                figures["colours"][name] = rec
                print(name, json.dumps({k: rec[k] for k in ("fabric", "sole")}))
            browser.close()
    finally:
        srv.should_exit = True
    previous = {}
    path = ROOT / "benchmarks" / "results" / "webgl_colour.json"
    if path.is_file():
        previous = json.loads(path.read_text()).get("figures", {})
    runs = {(r["product"], r["view"]): r for r in previous.get("runs", [])} \
        if isinstance(previous, dict) else {}
    runs[(figures["product"], args.view)] = figures
    write_results("webgl_colour", {"runs": list(runs.values())})
    if args.picture:
        stack_pictures([folder / f"side_{n}.png" for n in product["colours"]],
                       Path(args.picture))
    print(f"pictures: {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
