"""Web showroom under load (README §Web showroom and catalogues): preview latency on loopback, and colour pick to
new preview in the browser.

a. A bounded load: C concurrent clients (8, then 32), each sending N preview requests
   (``GET /api/preview.png``, the cups at the page's 400 × 300) one after another; p50 and p95
   latency, throughput and the error count (anything but 200; goal zero).  Two workloads:
   *distinct* — every request a colour never asked before (a reflectance recovered, a frame
   rendered, a PNG encoded: the worst case) — and *palette* — the clients share 8 colours (the
   server's PNG cache and the coalescing of identical requests in flight).  Baselines in the
   same run: one client sending distinct colours one at a time (the serial cost of a new
   colour: throughput ratios against it), and ``GET /api/health`` at the same concurrency (the
   server's HTTP floor), so the ratios travel between machines.
b. In headless Chromium (Debian's /usr/bin/chromium through Playwright): the time from a colour
   pick (a CIELAB field's input event) to the new preview decoded and on screen, from the page's
   own ``performance.now()`` stamps (``window.showroomTimings``), over P picks after one warm-up
   pick; skipped where Chromium or Playwright is missing.
c. The 3-D view (WebGL, <model-viewer> on Chromium's software rasteriser): from navigation
   start to the product's first interactive frame (model loaded, variant applied, two animation
   frames drawn: ``window.showroomViewer.firstFrameMs``), and each variant switch to its repaint
   (``showroomViewer.switches``), for the cups and, where ../shared/data has it, the Sheen Chair;
   skipped where the viewer is not installed (scripts/setup.sh).
d. Photo upload to first preview: a fabric photo (the ClearcoatWicker base colour of
   ../shared/data) uploaded, then a preview-only photo-dress job of the Sheen Chair at 96 × 72
   (the product flow without the physical renders), the wall time of each step; skipped without
   the data.

The server runs in its own process (so the load generator does not share its interpreter),
bound to 127.0.0.1 on a free port, with a fresh data directory, and is stopped at the end; the
run is bounded by its counts and a time limit.

Run: .venv/bin/python benchmarks/bench_server.py [--json FILE] [--requests 8] [--clients 8,32]
[--picks 10] [--no-browser]; writes benchmarks/results/server.json.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from common import CHROMIUM, CHROMIUM_ARGS, HOST, bench_parser, free_port

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
CHAIR = SHARED / "sheen-chair"
WICKER = SHARED / "clearcoat-wicker" / "wicker_basecolor.png"
PREVIEW = {"product": "scene-cups", "part": "cup", "illuminant": "D65", "width": "400",
           "height": "300"}
TIME_LIMIT_S = 600


def serve(port: int, data: str) -> None:
    """The server process: the showroom on the project's scenes, no render workers started."""
    import uvicorn

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    app = create_app(data, ServerOptions(
        scenes_dir=ROOT / "showroom" / "scenes", max_running=1, warm_workers=False,
        gltf_dirs=(CHAIR,) if CHAIR.is_dir() else ()))
    uvicorn.run(app, host=HOST, port=port, log_level="warning")


def start_server(data: str) -> tuple[subprocess.Popen, str]:
    import httpx

    port = free_port()
    proc = subprocess.Popen([sys.executable, __file__, "--serve", str(port), data],
                            cwd=str(ROOT))
    url = f"http://{HOST}:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"the server exited with status {proc.returncode}")
        try:
            if httpx.get(url + "/api/health", timeout=1.0).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.terminate()
    raise SystemExit("the server did not answer within 60 s")


def stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def _in_srgb(lab) -> bool:
    """Whether CIELAB (D65, CIE 1964 10°: the server's ``lab:``) lies inside the sRGB gamut,
    so that a reflectance has it and the server must answer 200."""
    import colour

    obs = "CIE 1964 10 Degree Standard Observer"
    xyz = colour.Lab_to_XYZ(np.asarray(lab, float), colour.CCS_ILLUMINANTS[obs]["D65"])
    rgb = colour.XYZ_to_sRGB(xyz, apply_cctf_encoding=False)
    return bool(np.all(rgb >= 0.0) and np.all(rgb <= 1.0))


def _colours(kind: str, clients: int, requests: int, seed: int) -> list[list[str]]:
    """Each client's colour texts: ``distinct`` never repeats one (a random draw of in-gamut
    integer CIELAB colours), ``palette`` cycles through 8 shared ones."""
    rng = np.random.default_rng(seed)
    n = 8 if kind == "palette" else clients * requests
    seen, texts = set(), []
    while len(texts) < n:
        lab = tuple(int(v) for v in rng.integers([20, -50, -50], [86, 51, 51]))
        if lab not in seen and _in_srgb(lab):
            seen.add(lab)
            texts.append("lab:{},{},{}".format(*lab))
    if kind == "palette":
        return [[texts[(c + k) % 8] for k in range(requests)] for c in range(clients)]
    return [texts[c * requests:(c + 1) * requests] for c in range(clients)]


async def _load(url: str, path: str, param_lists) -> dict:
    import httpx

    latencies, errors, kinds = [], 0, {}
    limits = httpx.Limits(max_connections=len(param_lists), max_keepalive_connections=len(
        param_lists))
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=120.0) as client:

        async def one_client(params_seq):
            nonlocal errors
            for params in params_seq:
                t = time.perf_counter()
                try:
                    r = await client.get(path, params=params)
                    ok = r.status_code == 200 and (path != "/api/preview.png"
                                                   or r.content[:4] == b"\x89PNG")
                    if not ok:
                        kinds[str(r.status_code)] = kinds.get(str(r.status_code), 0) + 1
                except httpx.HTTPError as exc:
                    ok = False
                    kinds[type(exc).__name__] = kinds.get(type(exc).__name__, 0) + 1
                latencies.append(time.perf_counter() - t)
                errors += not ok

        t0 = time.perf_counter()
        await asyncio.gather(*(one_client(p) for p in param_lists))
        wall = time.perf_counter() - t0
    lat = np.array(latencies) * 1000
    return {"requests": int(lat.size), "errors": int(errors), "error_kinds": kinds,
            "p50_ms": round(float(np.percentile(lat, 50)), 1),
            "p95_ms": round(float(np.percentile(lat, 95)), 1),
            "max_ms": round(float(lat.max()), 1),
            "throughput_per_s": round(lat.size / wall, 1), "wall_s": round(wall, 2)}


def load_test(url: str, clients: int, requests: int, seed: int, serial: dict) -> dict:
    out = {"clients": clients, "requests_each": requests}
    out["health_baseline"] = asyncio.run(_load(url, "/api/health",
                                               [[{}] * requests for _ in range(clients)]))
    for kind in ("distinct", "palette"):
        colours = _colours(kind, clients, requests, seed + clients)
        params = [[{**PREVIEW, "colour": c} for c in seq] for seq in colours]
        r = asyncio.run(_load(url, "/api/preview.png", params))
        r["p50_over_health"] = round(r["p50_ms"] / max(out["health_baseline"]["p50_ms"], 1e-3), 1)
        r["throughput_over_serial"] = round(r["throughput_per_s"]
                                            / max(serial["throughput_per_s"], 1e-6), 2)
        out[kind] = r
    return out


def browser_test(url: str, picks: int) -> dict:
    if not CHROMIUM.is_file():
        return {"skipped": "no /usr/bin/chromium"}
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return {"skipped": "Playwright's Python package is not installed"}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(url + "/#product=scene-cups&colour=original&light=D65")
            page.wait_for_selector("body[data-ready=true]", timeout=60_000)
            page.wait_for_function("window.showroomPreviewCount >= 1", timeout=60_000)
            times = []
            for k in range(picks + 1):  # the first pick builds the recolourable scene: warm-up
                count = page.evaluate("window.showroomPreviewCount")
                page.fill("#lab-a", str(-30 + 7 * k))  # fill() fires the input event
                page.wait_for_function(f"window.showroomPreviewCount > {count}",
                                       timeout=60_000)
                times.append(page.evaluate("window.showroomTimings.at(-1)"))
        finally:
            browser.close()
    t = np.array(times[1:])
    return {"picks": int(t.size), "warm_up_ms": round(times[0], 1),
            "median_ms": round(float(np.median(t)), 1),
            "p95_ms": round(float(np.percentile(t, 95)), 1),
            "max_ms": round(float(t.max()), 1), "all_ms": [round(float(v), 1) for v in t]}


def viewer_test(url: str, products: list[str], switches: int = 6) -> dict:
    from showroom.app.server.viewer import viewer_available

    ok, why = viewer_available()
    if not ok:
        return {"skipped": why}
    if not CHROMIUM.is_file():
        return {"skipped": "no /usr/bin/chromium"}
    from playwright.sync_api import sync_playwright

    out = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            for product in products:
                page = browser.new_page(viewport={"width": 1400, "height": 1000})
                page.goto(f"{url}/#product={product}&colour=original")
                page.wait_for_function("window.showroomViewer && window.showroomViewer.ready",
                                       timeout=300_000)
                sv = page.evaluate("window.showroomViewer")
                names = [v for v in sv["variants"] if v != "showroom pick"]
                page.click("button[data-tab=variants]")
                for k in range(switches):
                    name = names[k % len(names)] if names else None
                    if name is None:
                        break
                    n = page.evaluate("window.showroomViewer.switches.length")
                    page.click(f"#variants button[data-colour='variant:{name}']")
                    page.wait_for_function(f"window.showroomViewer.switches.length > {n}",
                                           timeout=60_000)
                sw = page.evaluate("window.showroomViewer.switches")
                out[product] = {"first_frame_ms": round(sv["firstFrameMs"], 1),
                                "model_load_ms": round(sv["loadMs"][0], 1),
                                "variants": len(names), "switches": len(sw),
                                "switch_median_ms": round(float(np.median(sw)), 1) if sw else None,
                                "switch_max_ms": round(float(np.max(sw)), 1) if sw else None}
                page.close()
        finally:
            browser.close()
    return out


def photo_test(url: str) -> dict:
    import httpx

    if not (WICKER.is_file() and (CHAIR / "SheenChair.glb").is_file()):
        return {"skipped": "../shared/data (clearcoat-wicker, sheen-chair) not present"}
    t0 = time.perf_counter()
    with WICKER.open("rb") as f:
        r = httpx.post(url + "/api/uploads/photo", files={"file": (WICKER.name, f)}, timeout=60)
    r.raise_for_status()
    upload_s = time.perf_counter() - t0
    body = {"product": "gltf-sheenchair", "part": "SheenChair_fabric", "photo": r.json()["id"],
            "colourways": {"sage": "#6f8f72"}, "illuminants": ["D65"], "width": 96,
            "height": 72, "spp": 4, "preview_only": True}
    t1 = time.perf_counter()
    job = httpx.post(url + "/api/dress/jobs", json=body, timeout=60)
    job.raise_for_status()
    job_id = job.json()["id"]
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        state = httpx.get(f"{url}/api/jobs/{job_id}", timeout=10).json()
        if state["state"] in ("done", "failed", "cancelled"):
            break
        time.sleep(0.2)
    done_s = time.perf_counter() - t1
    return {"photo": WICKER.name, "upload_s": round(upload_s, 3), "state": state["state"],
            "error": state.get("error"), "first_preview_s": round(done_s, 2),
            "size": [96, 72], "note": "preview-only job: a fresh worker starts, the product loads, "
            "the photo is recoloured and the preview rendered"}


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--requests", type=int, default=8, help="requests per client (default 8)")
    ap.add_argument("--clients", default="8,32", help="concurrencies (default 8,32)")
    ap.add_argument("--picks", type=int, default=10, help="colour picks in the browser")
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument("--seed", type=int, default=6)
    ap.add_argument("--serve", nargs=2, metavar=("PORT", "DATA"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        serve(int(args.serve[0]), args.serve[1])
        return 0
    signal.alarm(TIME_LIMIT_S)  # the run stops by itself, whatever happens
    results = {"host": HOST, "cpus": os.cpu_count(), "preview": PREVIEW}
    with tempfile.TemporaryDirectory(prefix="showroom-bench-") as data:
        proc, url = start_server(data)
        try:
            import httpx

            # One request first: the scene loads and the preview is built (not timed).
            t = time.perf_counter()
            httpx.get(url + "/api/preview.png", params={**PREVIEW, "colour": "lab:50,0,0"},
                      timeout=120).raise_for_status()
            results["first_preview_s"] = round(time.perf_counter() - t, 2)
            # Baseline in the same run: one client, distinct colours, one request at a time.
            serial = asyncio.run(_load(url, "/api/preview.png", [[
                {**PREVIEW, "colour": c} for c in _colours("distinct", 1, args.requests,
                                                           args.seed)[0]]]))
            results["serial_distinct"] = serial
            print(f"  1 client  x {args.requests}: preview distinct p50 {serial['p50_ms']:.1f} ms "
                  f"p95 {serial['p95_ms']:.1f} ms, {serial['throughput_per_s']:.1f}/s, errors "
                  f"{serial['errors']} (the serial baseline)")
            results["load"] = []
            for c in (int(v) for v in args.clients.split(",")):
                r = load_test(url, c, args.requests, args.seed, serial)
                results["load"].append(r)
                h = r["health_baseline"]
                print(f"{c:3d} clients x {args.requests}: health p50 {h['p50_ms']:.1f} ms "
                      f"p95 {h['p95_ms']:.1f} ms ({h['errors']} errors)")
                for kind in ("distinct", "palette"):
                    v = r[kind]
                    print(f"    preview {kind:8s}: p50 {v['p50_ms']:7.1f} ms  p95 "
                          f"{v['p95_ms']:7.1f} ms  max {v['max_ms']:7.1f} ms  "
                          f"{v['throughput_per_s']:5.1f}/s  errors {v['errors']}"
                          f"{' ' + str(v['error_kinds']) if v['errors'] else ''}  "
                          f"(p50 {v['p50_over_health']}x health; "
                          f"{v['throughput_over_serial']}x serial throughput)")
            if not args.no_browser:
                b = browser_test(url, args.picks)
                results["browser"] = b
                if "skipped" in b:
                    print(f"browser: skipped ({b['skipped']})")
                else:
                    print(f"browser, colour pick -> new preview on screen ({b['picks']} picks): "
                          f"median {b['median_ms']:.0f} ms, p95 {b['p95_ms']:.0f} ms, max "
                          f"{b['max_ms']:.0f} ms (warm-up pick {b['warm_up_ms']:.0f} ms)")
                products = ["scene-cups"] + (["gltf-sheenchair"] if CHAIR.is_dir() else [])
                v = viewer_test(url, products)
                results["viewer"] = v
                if "skipped" in v:
                    print(f"3-D view: skipped ({v['skipped']})")
                for name, f in v.items() if "skipped" not in v else ():
                    print(f"3-D view {name}: first interactive frame {f['first_frame_ms']:.0f} ms "
                          f"after navigation (model load {f['model_load_ms']:.0f} ms); variant "
                          f"switch -> repaint median {f['switch_median_ms']} ms, max "
                          f"{f['switch_max_ms']} ms over {f['switches']}")
            ph = photo_test(url)
            results["photo"] = ph
            if "skipped" in ph:
                print(f"photo upload: skipped ({ph['skipped']})")
            else:
                print(f"photo upload {ph['upload_s'] * 1000:.0f} ms; -> first preview "
                      f"{ph['first_preview_s']:.1f} s ({ph['state']})")
        finally:
            stop_server(proc)
    signal.alarm(0)
    errors = results["serial_distinct"]["errors"] + sum(
        r[k]["errors"] for r in results["load"] for k in ("distinct", "palette"))
    print(f"errors in all: {errors} (goal 0)")
    results["errors_in_all"] = errors
    from common import write_results

    write_results("server", results, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
