"""The web exhibition's waits (docs/server.md): a new colour on the 3-D product, cold and warm,
and the physical picture on demand, for the knit shoe and the velvet sofa of ../shared/data
(each skipped when absent).

a. **A new colour on the 3-D view** (``GET /api/products/{id}/model.glb?colour=…``, what the
   page fetches when a visitor picks a colour): a real ``showroom serve`` process on a free
   loopback port, serving the product's folder alone (``--gltf DIR``), a fresh data directory.
   Timed from the moment the process is asked to start:

   * ``listening_s``: ``GET /api/health`` first answers;
   * ``details_s``: the product's listing and details (``GET /api/products``, ``GET
     /api/products/{id}``: what the page asks before the 3-D view);
   * ``first_colour_cold_s``: the first new colour asked the moment the server answers, as the
     page asks for it on the GLB it has (``first_colour_cold_path``: where the server names the
     material the page copies to make the pick, ``X-Showroom-Material``, the progressive swap's
     preview, ``texture.png?preview=true``, and ``first_colour_cold_full_s`` to the full
     texture after it; where ``texture.png`` answers that the part's colour is a factor (422),
     the factor swap's values after that answer, ``texture.png+factors``; else the pick's whole
     GLB, ``model.glb``), from that request to the
     answer received (the visitor who arrives first; the server's warm-up,
     :mod:`showroom.app.server.warmup`, may still be under way), and
     ``first_colour_from_start_s`` the same from the process start;
   * ``ready_s``: the health endpoint's ``warmup`` says ``ready``;
   * ``first_colour_ready_s``: the first new colour after that;
   * ``colour_warm_glb_s``: the median of :data:`WARM_COLOURS` further new colours as whole
     GLBs (never asked before: no answer is cached), ``colour_warm_glb_max_s`` their slowest;
   * ``colour_warm_s``: what the page waits for a further new colour to appear (its path,
     ``colour_warm_path``): where the product's pick is a texture (the shoe's knit), the median
     of :data:`TEXTURE_COLOURS` as ``GET /api/products/{id}/texture.png?preview=true`` (the
     progressive swap's first picture, which the page swaps into the GLB it has), and
     ``colour_warm_full_s`` to the full texture after it (``texture.png``, ``texture_bytes``
     its size); where the part's colour is a factor (the sofa's velvet) the median of
     :data:`TEXTURE_COLOURS` as ``GET /api/products/{id}/factors`` (the values the page sets on
     the GLB it has, ``factors``); else the whole GLB's figure.  ``colour_warm_max_s`` the
     slowest.

   Two starts per product: *cache empty* (``$XDG_CACHE_HOME`` a new folder: no region found
   before, the first start after installing; the numba kernels' own cache is in the
   package's ``__pycache__``) and *cache kept* (the same folder again: every later start).
   ``first_colour_cold_s`` of the record is the cache-kept start's; the cache-empty figures
   carry the ``empty_`` prefix.  Baselines in the same process: ``health_s`` (the median round
   trip of ``GET /api/health``, the server's HTTP floor), ``glb_read_s`` (reading the received
   GLB's bytes back from a file) and ``texture_copy_s`` (a numpy copy of the product's base-colour
   texture, decoded): ``warm_over_health`` and ``warm_over_texture_copy`` are the ratios.
   With ``--page``, the same as the page in headless Chromium (Playwright, the viewer on
   the software rasteriser) on the cache-kept server after its warm-up: ``page_colour_first_s``
   a new colour from the shoe's own Beach colourway (the pick made in the page and its texture
   swapped in, from the colour typed to the preview drawn; ``page_colour_first_full_s`` to the
   full texture's), ``page_colour_glb_s`` that colour as the pick's whole GLB (the page's
   ``loadViewer()``, to the model drawn), ``page_colour_warm_s`` the median of
   :data:`PAGE_COLOURS` further colours
   (the preview swapped, to its repaint), ``page_texture_fetch_s`` of that the preview's
   request, ``page_colour_full_s`` to the full texture's repaint; on the sofa the same from its
   Champagne colourway by the factor swap (the values set, to the repaint;
   ``page_texture_fetch_s`` the ``factors`` request).
c. **The swap's stages** (in this process, after the server runs): ``stage_setup_s`` the
   product loaded as the pick loads it (its region from the on-disk cache), ``stage_kept_region_s``
   the region's work kept (:mod:`showroom.app.server.texture_swap`), and the medians over
   :data:`TEXTURE_COLOURS` of ``stage_swap_s`` (a colour's new codes), ``stage_preview_png_s``,
   ``stage_png_s`` (the full texture's PNG) and ``stage_texture_before_s`` (the texture made from
   nothing, as before the kept work; ``stage_same_bytes``: the same PNG bytes).
b. **The physical picture on demand**: ``physical_first_s``, ``physical_final_s`` and
   ``physical_floor_dE00`` from :func:`web_physical.measure_physical` (the page's dress job at its
   96 × 72, time to its first and final physical picture and the final one's noise floor).

The machine these numbers come from is shared with other work unless said otherwise: times are
upper bounds, the ratios travel better.

Run: .venv/bin/python benchmarks/bench_web.py [--products shoe,sofa] [--no-physical]
[--no-empty] [--page] [--keep] [--json FILE]; writes benchmarks/results/web.json (``--keep``: the figures
measured now over the file's records, each record's other figures and the other products kept,
``updated`` naming what this run measured).
"""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import CHROMIUM, CHROMIUM_ARGS, HOST, bench_parser, free_port, shared, write_results  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
# name → (folder of ../shared/data, the product's folder under it, its base-colour texture)
PRODUCTS = {
    "shoe": ("materials-variants-shoe", "glTF", "diffuseBeach.jpg"),
    "sofa": ("glam-velvet-sofa", "", None),
}
FIRST_COLOUR = "lab:45,25,-30"
READY_COLOUR = "lab:60,-20,15"
# further new colours (CIELAB inside sRGB), none asked before in a run
WARM_COLOURS = ("lab:35,10,-35", "lab:70,5,40", "lab:50,-30,-5", "lab:40,45,20",
                "lab:65,-10,-25", "lab:55,15,5", "lab:30,-5,10")
# the texture path's own new colours (asked after the GLBs', none asked before)
TEXTURE_COLOURS = ("lab:45,-15,25", "lab:60,30,-10", "lab:38,20,-40", "lab:72,-8,30",
                   "lab:52,40,35", "lab:42,-25,-20", "lab:66,12,18")
PAGE_FIRST = "lab:47,30,25"
PAGE_COLOURS = ("lab:48,-20,15", "lab:58,25,-20", "lab:36,10,-30")
START_TIMEOUT_S = 120.0
READY_TIMEOUT_S = 900.0


class Server:
    """``showroom serve`` in a process of its own, its log in a file."""

    def __init__(self, gltf_dir: Path, data: Path, cache_home: Path, log: Path) -> None:
        self.port = free_port()
        self.url = f"http://{HOST}:{self.port}"
        env = dict(os.environ, XDG_CACHE_HOME=str(cache_home))
        self.log = log
        self.t0 = time.perf_counter()
        self._log = log.open("w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "showroom", "serve", "--host", HOST, "--port", str(self.port),
             "--data", str(data), "--gltf", str(gltf_dir)],
            cwd=str(ROOT), env=env, stdout=self._log, stderr=subprocess.STDOUT)

    def since_start(self) -> float:
        return time.perf_counter() - self.t0

    def wait_listening(self, client) -> float:
        import httpx

        while self.since_start() < START_TIMEOUT_S:
            if self.proc.poll() is not None:
                raise SystemExit(f"the server exited with status {self.proc.returncode}; "
                                 f"its log: {self.log.read_text()[-2000:]}")
            try:
                if client.get(self.url + "/api/health", timeout=2.0).status_code == 200:
                    return self.since_start()
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        raise SystemExit(f"the server did not answer within {START_TIMEOUT_S:.0f} s")

    def wait_ready(self, client) -> dict:
        while self.since_start() < READY_TIMEOUT_S:
            warm = client.get(self.url + "/api/health", timeout=30.0).json().get("warmup", {})
            if warm.get("state") in ("ready", "off"):
                return warm
            time.sleep(0.2)
        raise SystemExit(f"the warm-up did not end within {READY_TIMEOUT_S:.0f} s")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()


def _colour(client, url: str, pid: str, part: str, colour: str) -> tuple[float, bytes]:
    t = time.perf_counter()
    r = client.get(f"{url}/api/products/{pid}/model.glb",
                   params={"colour": colour, "part": part}, timeout=600.0)
    took = time.perf_counter() - t
    if r.status_code != 200:
        raise SystemExit(f"model.glb {colour}: {r.status_code} {r.text[:300]}")
    if "showroom pick" not in json.loads(r.headers.get("X-Showroom-Variants", "[]")):
        raise SystemExit(f"model.glb {colour}: the picked colour is not in the GLB")
    return took, r.content


def _factors(client, url: str, pid: str, part: str, colour: str) -> float:
    """A new colour on a factor part as the page asks for it once it knows the part is one
    (``GET /api/products/{id}/factors``): the seconds to the answer."""
    t = time.perf_counter()
    r = client.get(f"{url}/api/products/{pid}/factors", params={"colour": colour, "part": part},
                   timeout=600.0)
    took = time.perf_counter() - t
    if r.status_code != 200 or not r.json().get("set"):
        raise SystemExit(f"factors {colour}: {r.status_code} {r.text[:300]}")
    return took


def _texture(client, url: str, pid: str, part: str, colour: str
             ) -> tuple[float, float, bytes | None, bool]:
    """A new colour as the page asks for it once it has the GLB of a pick: the progressive
    swap's preview, then the texture itself (docs/web.md §Speed): ``(to the preview, to the
    texture, the texture, whether a preview came)``; the texture None where the server says the
    pick is more than a texture."""
    t = time.perf_counter()
    query = {"colour": colour, "part": part}
    first = client.get(f"{url}/api/products/{pid}/texture.png",
                       params={**query, "preview": "true"}, timeout=600.0)
    shown = time.perf_counter() - t
    if first.status_code == 422:
        return shown, shown, None, False
    if first.status_code != 200 or first.headers.get("X-Showroom-Cache") != "miss":
        raise SystemExit(f"texture.png {colour}: {first.status_code} "
                         f"{first.headers.get('X-Showroom-Cache')} {first.text[:300]}")
    preview = first.headers.get("X-Showroom-Preview") == "1"
    r = client.get(f"{url}/api/products/{pid}/texture.png", params=query,
                   timeout=600.0) if preview else first
    if r.status_code != 200:
        raise SystemExit(f"texture.png {colour}: {r.status_code} {r.text[:300]}")
    return shown, time.perf_counter() - t, r.content, preview


def _first(client, url: str, pid: str, part: str, colour: str) -> tuple[float, float, str]:
    """The first new colour as the page asks for it on the GLB without a pick (docs/web.md
    §Speed): the progressive swap's preview, then the texture, where the server names the
    material the page copies to make the pick (``X-Showroom-Material``); else the pick's whole
    GLB.  ``(to the first picture, to the full colour, the path)``."""
    t = time.perf_counter()
    query = {"colour": colour, "part": part}
    first = client.get(f"{url}/api/products/{pid}/texture.png",
                       params={**query, "preview": "true"}, timeout=600.0)
    shown = time.perf_counter() - t
    if first.status_code == 200 and "X-Showroom-Material" in first.headers:
        if first.headers.get("X-Showroom-Preview") == "1":
            r = client.get(f"{url}/api/products/{pid}/texture.png", params=query,
                           timeout=600.0)
            if r.status_code != 200:
                raise SystemExit(f"texture.png {colour}: {r.status_code} {r.text[:300]}")
        return shown, time.perf_counter() - t, "texture.png?preview=true"
    if first.status_code not in (200, 422):
        raise SystemExit(f"texture.png {colour}: {first.status_code} {first.text[:300]}")
    if first.status_code == 422 and "factor" in first.text:  # as the page: the factor swap
        _factors(client, url, pid, part, colour)
        took = time.perf_counter() - t
        return took, took, "texture.png+factors"
    t = time.perf_counter()
    took, _ = _colour(client, url, pid, part, colour)
    return took, took, "model.glb"


def _product(client, url: str) -> tuple[str, str]:
    items = [p for p in client.get(url + "/api/products", timeout=600.0).json()["products"]
             if p["kind"] == "gltf"]
    if len(items) != 1:
        raise SystemExit(f"expected one glTF product, the server lists {len(items)}")
    pid = items[0]["id"]
    return pid, client.get(f"{url}/api/products/{pid}", timeout=600.0).json()["default_part"]


def one_start(gltf_dir: Path, cache_home: Path, work: Path, label: str,
              page: bool = False) -> dict:
    """One server start (module docstring, a): its times and the last GLB received."""
    import httpx

    server = Server(gltf_dir, work / f"data-{label}", cache_home, work / f"serve-{label}.log")
    try:
        with httpx.Client() as client:
            listening = server.wait_listening(client)
            t = time.perf_counter()
            pid, part = _product(client, server.url)
            details = time.perf_counter() - t
            cold, cold_full, cold_path = _first(client, server.url, pid, part, FIRST_COLOUR)
            cold_from_start = server.since_start()
            warm = server.wait_ready(client)
            ready = server.since_start()
            first_ready, _ = _colour(client, server.url, pid, part, READY_COLOUR)
            warm_times, glb = [], b""
            for c in WARM_COLOURS:
                took, glb = _colour(client, server.url, pid, part, c)
                warm_times.append(took)
            texture_times, full_times, texture, preview = [], [], None, False
            for c in TEXTURE_COLOURS:
                took, full, texture, preview = _texture(client, server.url, pid, part, c)
                if texture is None:
                    break
                texture_times.append(took)
                full_times.append(full)
            factor_times = [] if texture is not None else [
                _factors(client, server.url, pid, part, c) for c in TEXTURE_COLOURS]
            browser = page_colours(server.url, pid, factor_times != []) if page else {}
            health = []
            for _ in range(10):
                t = time.perf_counter()
                client.get(server.url + "/api/health", timeout=30.0)
                health.append(time.perf_counter() - t)
    finally:
        server.stop()
    log = [line for line in server.log.read_text(errors="replace").splitlines()
           if line.startswith("showroom: warm-up") or "ready for visitors" in line]
    return {"product_id": pid, "listening_s": listening, "details_s": details,
            "first_colour_cold_s": cold, "first_colour_cold_path": cold_path,
            "first_colour_cold_full_s": cold_full,
            "first_colour_from_start_s": cold_from_start, "ready_s": ready,
            "warmup_s": warm.get("seconds"), "warmup_steps": warm.get("total"),
            "warmup_failed": warm.get("failed"), "first_colour_ready_s": first_ready,
            "colour_warm_glb_s": statistics.median(warm_times),
            "colour_warm_glb_max_s": max(warm_times), "colour_warm_glb_all_s": warm_times,
            **_warm(warm_times, texture_times, full_times, texture, preview, factor_times),
            "health_s": statistics.median(health),
            "glb_bytes": len(glb), "warmup_log": log, "_glb": glb, **browser}


def page_colours(url: str, pid: str, factors: bool = False) -> dict:
    """The page's own waits for a new colour (module docstring, ``--page``): the shoe's from
    its Beach colourway by texture swaps, or with ``factors`` the sofa's from its Champagne
    colourway by factor swaps."""
    from playwright.sync_api import sync_playwright

    def colour(page, text: str, counter: str) -> None:
        n = page.evaluate(f"window.showroomViewer.{counter}")
        page.fill("#colour-text", text)
        page.click("#colour-form button[type=submit]")
        page.wait_for_function(f"window.showroomViewer.{counter} > {n} && "
                               "window.showroomViewer.ready", timeout=600_000)
        page.wait_for_function("document.getElementById('viewer').dataset.texture "
                               f"=== '{shown}'", timeout=600_000)

    shown, start = ("factors", "variant:Champagne&base=Champagne") if factors else \
        ("full", "variant:beach&base=beach")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 760})
            page.goto(f"{url}/#product={pid}&colour={start}")
            page.evaluate("document.getElementById('stage').scrollIntoView()")
            page.wait_for_function("window.showroomViewer.ready", timeout=600_000)
            colour(page, PAGE_FIRST, "swaps")
            first = page.evaluate("window.showroomViewer")
            n = first["loads"]
            page.evaluate("loadViewer()")  # the same colour as the pick's whole GLB
            page.wait_for_function(f"window.showroomViewer.loads > {n} && "
                                   "window.showroomViewer.ready", timeout=600_000)
            for c in PAGE_COLOURS:
                colour(page, c, "swaps")
            sv = page.evaluate("window.showroomViewer")
        finally:
            browser.close()
    swaps = [v / 1000 for v in sv["swapMs"][1:]]
    full = sv.get("swapFullMs") or []
    return {"page_colour_first_s": first["swapMs"][0] / 1000,
            **({"page_colour_first_full_s": first["swapFullMs"][0] / 1000}
               if first.get("swapFullMs") else {}),
            "page_colour_glb_s": sv["loadMs"][-1] / 1000,
            "page_colour_warm_s": statistics.median(swaps), "page_colour_warm_all_s": swaps,
            "page_texture_fetch_s": statistics.median(v / 1000 for v in sv["swapFetchMs"][1:]),
            **({"page_colour_full_s": statistics.median(v / 1000 for v in full[1:])}
               if len(full) > 1 else {})}


def _warm(glb_times: list[float], texture_times: list[float], full_times: list[float],
          texture: bytes | None, preview: bool, factor_times: list[float]) -> dict:
    """The page's warm colour (module docstring): the texture path where the server gives it,
    ``colour_warm_s`` to the first picture of the colour (the preview where there is one),
    ``colour_warm_full_s`` to the full texture; the factor swap's values on a factor part."""
    if factor_times:
        return {"colour_warm_s": statistics.median(factor_times),
                "colour_warm_max_s": max(factor_times), "colour_warm_all_s": factor_times,
                "colour_warm_path": "factors"}
    if texture is None:
        return {"colour_warm_s": statistics.median(glb_times),
                "colour_warm_max_s": max(glb_times), "colour_warm_path": "model.glb"}
    return {"colour_warm_s": statistics.median(texture_times),
            "colour_warm_max_s": max(texture_times), "colour_warm_all_s": texture_times,
            "colour_warm_full_s": statistics.median(full_times),
            "colour_warm_full_all_s": full_times,
            "colour_warm_path": "texture.png?preview=true" if preview else "texture.png",
            "texture_bytes": len(texture)}


def baselines(glb: bytes, texture: Path | None, work: Path) -> dict:
    """The same process's floors: reading the GLB's bytes from a file, copying the decoded
    texture (numpy)."""
    f = work / "received.glb"
    f.write_bytes(glb)
    out = {"glb_read_s": min(_timed(f.read_bytes) for _ in range(5))}
    if texture is not None:
        from showroom.io.images import read_image

        rgb = np.asarray(read_image(texture).rgb)
        out["texture_copy_s"] = min(_timed(rgb.copy) for _ in range(5))
        out["texture_pixels"] = int(rgb.shape[0] * rgb.shape[1])
    return out


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def measure_colour(name: str, empty: bool, page: bool = False) -> dict | None:
    folder, sub, texture = PRODUCTS[name]
    src = shared(folder)
    if src is None:
        print(f"{name}: skipped (../shared/data/{folder} is absent)")
        return None
    gltf_dir = src / sub if sub else src
    record: dict = {"product": name}
    with tempfile.TemporaryDirectory(prefix="showroom-bench-web-") as tmp:
        work = Path(tmp)
        cache_home = work / "xdg"
        if empty:
            first = one_start(gltf_dir, cache_home, work, "empty")
            first.pop("_glb")
            record.update({f"empty_{k}": v for k, v in first.items()
                           if k not in ("product_id", "warmup_failed", "warmup_log")})
        else:  # the cache as this machine's user has it
            cache_home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        kept = one_start(gltf_dir, cache_home, work, "kept", page)
        glb = kept.pop("_glb")
        record.update(kept)
        record.update(baselines(glb, gltf_dir / texture if texture else None, work))
        record.update(stages(name, work))
    record["warm_over_health"] = record["colour_warm_s"] / record["health_s"]
    if record.get("colour_warm_path") == "texture.png":
        record["glb_over_texture"] = record["colour_warm_glb_s"] / record["colour_warm_s"]
    if "texture_copy_s" in record:
        record["warm_over_texture_copy"] = record["colour_warm_s"] / record["texture_copy_s"]
    return record


def stages(name: str, work: Path) -> dict:
    """The texture swap's stages on the server side, in this process (module docstring, c):
    the product loaded as the pick loads it (its region read from this user's on-disk cache,
    or found), the region's work kept, then for :data:`TEXTURE_COLOURS` the median of the new
    codes, the preview's PNG, the texture's PNG, and the texture made from nothing as before
    (:func:`~showroom.pipeline.texture.setup_texture`: recolour and PNG, the same bytes)."""
    from showroom.app.server.catalogue import Catalogue
    from showroom.app.server.choices import canonical_colour
    from showroom.app.server.pick_view import pick_setup, pick_target
    from showroom.app.server.texture_swap import kept_region, preview_png, swap_codes
    from showroom.io.png import fast_png
    from showroom.pipeline.texture import setup_texture

    folder, sub, texture = PRODUCTS[name]
    src = shared(folder)
    if texture is None or src is None:
        return {}
    cat = Catalogue(scenes_dir=None, gltf_dirs=[src / sub if sub else src],
                    cache_dir=work / "stages")
    prod = next(p for p in cat.products() if p.kind == "gltf")
    part = cat.part(prod.id, None)
    t = time.perf_counter()
    setup = pick_setup(prod, part, None, cat.cache_dir / "product")
    out = {"stage_setup_s": time.perf_counter() - t}
    t = time.perf_counter()
    kept = kept_region(setup)
    out["stage_kept_region_s"] = time.perf_counter() - t
    if kept is None:
        return out
    swap, small, png, before, same = [], [], [], [], True
    setup_texture(setup, pick_target(canonical_colour(READY_COLOUR, prod.variants)), None)
    swap_codes(kept, pick_target(canonical_colour(READY_COLOUR, prod.variants)))
    for c in TEXTURE_COLOURS:
        target = pick_target(canonical_colour(c, prod.variants))
        t = time.perf_counter()
        codes = swap_codes(kept, target)
        swap.append(time.perf_counter() - t)
        small.append(_timed(lambda: preview_png(codes)))
        t = time.perf_counter()
        data = fast_png(codes)
        png.append(time.perf_counter() - t)
        t = time.perf_counter()
        same = same and setup_texture(setup, target, None).png == data
        before.append(time.perf_counter() - t)
    out.update({"stage_swap_s": statistics.median(swap),
                "stage_preview_png_s": statistics.median(small),
                "stage_png_s": statistics.median(png),
                "stage_texture_before_s": statistics.median(before),
                "stage_same_bytes": same,
                "region_texels": int(len(kept.where)),
                "region_colours": int(len(kept.colours.keys))})
    out["stage_before_over_swap"] = out["stage_texture_before_s"] / (out["stage_swap_s"]
                                                                     + out["stage_png_s"])
    return out


def measure_physical_of(name: str) -> dict:
    """The physical figures of :mod:`web_physical` (module docstring, b)."""
    from web_physical import measure_physical

    folder, sub, _ = PRODUCTS[name]
    src = shared(folder)
    phys = measure_physical(src / sub if sub else src)
    return {k: phys[k] for k in phys if k.startswith("physical_") or k in
            ("final_over_first", "job_done_s", "stop")}


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--products", default=",".join(PRODUCTS),
                    help=f"which of {', '.join(PRODUCTS)} (default all)")
    ap.add_argument("--no-empty", action="store_true",
                    help="skip the start with an empty cache (uses this user's cache)")
    ap.add_argument("--no-physical", action="store_true", help="skip the physical picture")
    ap.add_argument("--page", action="store_true",
                    help="the colours in the page too (headless Chromium)")
    ap.add_argument("--keep", action="store_true",
                    help="keep the results file's other figures and products (module docstring)")
    args = ap.parse_args(argv)
    figures = []
    for name in [p.strip() for p in args.products.split(",") if p.strip()]:
        if name not in PRODUCTS:
            raise SystemExit(f"--products: unknown {name!r}; choose from {', '.join(PRODUCTS)}")
        rec = measure_colour(name, empty=not args.no_empty, page=args.page)
        if rec is None:
            continue
        if not args.no_physical:
            rec.update(measure_physical_of(name))
        figures.append(rec)
        _print(rec)
    if not figures:
        print("no product measured")
        return 0
    write_results("web", _kept(figures) if args.keep else figures, args.json)
    return 0


def _kept(figures: list[dict]) -> list[dict]:
    """``figures`` over benchmarks/results/web.json's records (``--keep``)."""
    path = ROOT / "benchmarks" / "results" / "web.json"
    old = json.loads(path.read_text()) if path.is_file() else {"figures": []}
    out = {r["product"]: dict(r) for r in old.get("figures", [])}
    for rec in figures:
        merged = out.setdefault(rec["product"], {})
        merged.update(rec)
        merged["updated"] = {"keys": sorted(rec), "over_results_of": old.get("date")}
    return list(out.values())


def _print(r: dict) -> None:
    def s(key: str) -> str:
        v = r.get(key)
        return "-" if v is None else f"{v:.3f} s" if isinstance(v, float) else str(v)

    print(f"{r['product']} ({r['product_id']}): listening {s('listening_s')}, details "
          f"{s('details_s')}, first colour "
          f"cold {s('first_colour_cold_s')} from the request by "
          f"{r.get('first_colour_cold_path')} ({s('first_colour_from_start_s')} "
          f"from start; full {s('first_colour_cold_full_s')}), ready {s('ready_s')}, first "
          "colour after ready "
          f"{s('first_colour_ready_s')}, warm {s('colour_warm_s')} median (max "
          f"{s('colour_warm_max_s')}) by {r.get('colour_warm_path')}, as a whole GLB "
          f"{s('colour_warm_glb_s')} ({r['glb_bytes'] / 1e6:.1f} MB)"
          + (f", {r['glb_over_texture']:.1f}x the texture's" if "glb_over_texture" in r else ""))
    if "empty_first_colour_cold_s" in r:
        print(f"  cache empty: first colour cold {s('empty_first_colour_cold_s')} from the "
              f"request ({s('empty_first_colour_from_start_s')} from start), ready "
              f"{s('empty_ready_s')} ({r.get('empty_warmup_steps')} warm-up steps), warm "
              f"{s('empty_colour_warm_s')}")
    print(f"  baselines: health {s('health_s')}, GLB read {s('glb_read_s')}, texture copy "
          f"{s('texture_copy_s')}; warm colour = {r['warm_over_health']:.0f}x health"
          + (f", {r['warm_over_texture_copy']:.0f}x texture copy"
             if "warm_over_texture_copy" in r else ""))
    if "colour_warm_full_s" in r:
        print(f"  the full texture after the preview: {s('colour_warm_full_s')} median")
    if "stage_swap_s" in r:
        print(f"  stages in-process: setup {s('stage_setup_s')}, kept region "
              f"{s('stage_kept_region_s')}; per colour: new codes {s('stage_swap_s')}, preview "
              f"PNG {s('stage_preview_png_s')}, texture PNG {s('stage_png_s')}; from nothing "
              f"(before) {s('stage_texture_before_s')}, same bytes {r['stage_same_bytes']}")
    if "page_colour_warm_s" in r:
        swap = "factor" if r.get("colour_warm_path") == "factors" else "texture"
        print(f"  in the page: the first colour by the pick made in the page "
              f"{s('page_colour_first_s')} (full {s('page_colour_first_full_s')}), as a whole "
              f"GLB {s('page_colour_glb_s')}, a further colour by a "
              f"{swap} swap {s('page_colour_warm_s')} median (its request "
              f"{s('page_texture_fetch_s')}), the full texture {s('page_colour_full_s')}")
    for line in r.get("warmup_log", []):
        print("  " + line)
    if "physical_first_s" in r:
        print(f"  physical picture: first {s('physical_first_s')}, final "
              f"{s('physical_final_s')}, floor {r.get('physical_floor_dE00')} dE00")


if __name__ == "__main__":
    sys.exit(main())
