"""``showroom batch`` on a colourway × illuminant grid: each worker's one loaded Mitsuba scene
(:func:`showroom.app.batch_worker.worker_session`, the default) against the scene loaded afresh for
every job (``render_job(..., session=False)``, the batch before the session), in one run.

Each product's grid goes through :func:`showroom.app.batch.run_batch` as the command runs it (cache
check, render, EXR + PNG + sidecar, manifest, contact sheet) on a one-worker process pool with one
Dr.Jit thread (the batch's default per worker; it leaves the other core to other work), a fresh pool
for every run, warmed by a one-job batch of another scene first so that process start-up,
Mitsuba's import and its variant are left out and both ways begin with the product's caches cold.
Figures: the grid's wall time each way, best of ``--repeat`` rounds (the two ways alternate within a
round), their ratio, and ``wall / Σ sampling`` (Σ over the jobs' sidecars of ``mi.render`` less
Dr.Jit's compile time: 1 would be nothing but Mitsuba's own sampling); the sidecars' per-phase
seconds and how each job's scene was made (``loaded`` or ``updated``).

The web showroom's render worker the same way (``--server``, default on): three consecutive jobs
(a visitor's three colours on the cup of showroom/scenes/cups.toml, each under D65 and A at the job form's
default 160 × 120, 16 spp: one pass a light) through :func:`showroom.app.server.worker.run_render_job`
in this process (one Dr.Jit thread; before each way a job of another scene, then the product's
caches dropped), its process's
session against ``render_scene`` without one (the worker before the session); Σ sampling from the
renders' own timings.

Products: the cups (showroom/scenes/cups.toml: three scene colourways, dyes on one cup) and, where
../shared/data has it, Khronos' MaterialsVariantsShoe (three KHR_materials_variants: 2048² base-colour
textures on the generated studio stage).  Other work shares these 2 cores: the load average is
printed.

Run: nice -n 10 .venv/bin/python benchmarks/bench_batch_grid.py [--size 64] [--spp 16]
     [--repeat 2] [--products cups,shoe] [--no-server] [--results NAME]   (writes benchmarks/results/NAME.json,
     default batch_grid)
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import tempfile
import time
from pathlib import Path

from common import bench_parser, load_average, shared, write_results

ROOT = Path(__file__).resolve().parents[1]
SHOE = ("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
PHASES = ("setup", "build", "load", "compile", "render", "convert", "total")
PRODUCTS = {
    "cups": ('scene = "{path}"', '["red", "yellow", "blue"]', '["D65", "A", "FL11"]'),
    "shoe": ('gltf = "{path}"', '["beach", "midnight", "street"]', '["D65", "A"]'),
}
CATALOGUE = """
[catalogue]
name = "bench-{name}"
illuminants = {illuminants}
assets = "{assets}"

[render]
width = {size}
height = {size}
spp = {spp}
seed = 0

[[products]]
name = "{name}"
{source}
colourways = {colourways}
"""
# The pool's warm-up: another scene (its first job loads the renderer in the worker).
WARM = """
[catalogue]
name = "warm"
illuminants = ["D50"]

[render]
width = 16
height = 16
spp = 1

[[products]]
name = "swatches"
scene = "{path}"
colourways = ["default"]
"""


def _catalogue(folder: Path, name: str, path: Path, size: int, spp: int) -> Path:
    source, cws, ills = PRODUCTS[name]
    cat = folder / f"{name}.toml"
    cat.write_text(CATALOGUE.format(name=name, illuminants=ills, assets=folder / "assets",
                                    size=size, spp=spp, source=source.format(path=path),
                                    colourways=cws))
    return cat


def run_once(catalogue, folder: Path, warm, session: bool) -> dict:
    """One batch of the grid on a fresh warmed one-worker pool → wall time and sidecar sums."""
    from showroom.app.batch_executors import LocalPool
    from showroom.app.batch_worker import render_job
    from showroom.app.batch import run_batch

    fn = render_job if session else functools.partial(render_job, session=False)
    out = folder / f"out-{'session' if session else 'reload'}-{time.monotonic_ns()}"
    with LocalPool(1, threads=1) as pool:
        run_batch(warm, folder / f"warm-{time.monotonic_ns()}", pool, progress=False,
                  render_fn=fn)
        t = time.perf_counter()
        summary = run_batch(catalogue, out, pool, progress=False, render_fn=fn)
        wall = time.perf_counter() - t
    if summary.failed or summary.rendered != len(catalogue.jobs):
        raise SystemExit(f"the batch failed: {summary.to_dict()}")
    sides = [json.loads((out / f"{j.stem}.json").read_text()) for j in catalogue.jobs]
    phases = {k: sum(s["timings_s"].get(k, 0.0) for s in sides) for k in PHASES}
    sampling = phases["render"] - phases["compile"]
    return {"wall_s": wall, "sampling_s": sampling, "ratio_wall_to_sampling": wall / sampling,
            "phases_s": phases,
            "loads": [s["render"].get("scene_load") or "loaded" for s in sides]}


SERVER_COLOURS = ("colorchecker:red", "colorchecker:cyan", "colorchecker:orange yellow")


def forget_caches() -> None:
    """Drop the translation's kept materials and normal maps and the upsampled textures."""
    from showroom.render.mitsuba import materials as mitsuba_materials
    from showroom.render.mitsuba import session as mitsuba_session

    mitsuba_materials.forget_materials(files=False)
    mitsuba_session.forget_upsampled()


def server_warm(folder: Path) -> None:
    """One job of another scene (the swatch board, two lights): imports, the variant and the
    ΔE maps' code warmed, the cups' caches left cold."""
    from showroom.app.server import worker
    from showroom.app.server.choices import resolve_illuminant
    from showroom.io.scene_toml import load_scene

    job = folder / f"job-warm-{time.monotonic_ns()}"
    job.mkdir()
    worker.run_render_job(str(job), {
        "scene": load_scene(ROOT / "showroom" / "scenes" / "swatch-board.toml"),
        "illuminants": [resolve_illuminant("D50"), resolve_illuminant("D65")], "objects": (),
        "width": 16, "height": 16, "spp": 1, "seed": 0, "tolerance": 1.0})


def server_once(folder: Path, session: bool, size=(160, 120), spp: int = 16) -> dict:
    """The three jobs one after another in this process → wall time, Σ sampling, loads."""
    from showroom.app.server import worker
    from showroom.app.server.catalogue import recolour
    from showroom.app.server.choices import parse_colour, resolve_illuminant
    from showroom.render import backends
    from showroom.io.scene_toml import load_scene

    worker._SESSION.clear()
    server_warm(folder)
    forget_caches()
    base = load_scene(ROOT / "showroom" / "scenes" / "cups.toml")
    lights = [resolve_illuminant("D65"), resolve_illuminant("A")]
    real, seen = backends.render_scene, []

    def render_scene(*a, session=None, **k):
        r = real(*a, **k, **({"session": session} if use_session else {}))
        seen.append(r)
        return r

    use_session = session
    backends.render_scene = render_scene
    try:
        t = time.perf_counter()
        for k, colour in enumerate(SERVER_COLOURS):
            scene, _ = recolour(base, ["cup"], parse_colour(colour).dye, folder / "alpha")
            job = folder / f"job-{'session' if session else 'reload'}-{time.monotonic_ns()}"
            job.mkdir()
            worker.run_render_job(str(job), {
                "scene": scene, "illuminants": lights, "objects": (), "width": size[0],
                "height": size[1], "spp": spp, "seed": 0, "tolerance": 1.0})
        wall = time.perf_counter() - t
    finally:
        backends.render_scene = real
    sampling = sum(r.timings["render"] - r.timings["compile"] for r in seen)
    return {"wall_s": wall, "sampling_s": sampling, "ratio_wall_to_sampling": wall / sampling,
            "load_s": sum(r.timings["load"] for r in seen),
            "build_s": sum(r.timings["build"] for r in seen),
            "loads": [r.extra["load"] for r in seen]}


def main() -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--products", default="cups,shoe")
    ap.add_argument("--server", action=argparse.BooleanOptionalAction, default=True,
                    help="also the web showroom's render worker (default on)")
    ap.add_argument("--results", default="batch_grid",
                    help="benchmarks/results/NAME.json (default batch_grid)")
    args = ap.parse_args()
    from showroom.app.batch_catalogue import load_catalogue

    figures = {"size": args.size, "spp": args.spp, "repeat": args.repeat,
               "pool": "1 worker x 1 Dr.Jit thread", "load_average_start": load_average(),
               "products": {}}
    print(f"batch grids at {args.size}x{args.size}, {args.spp} spp, one worker x one thread, "
          f"best of {args.repeat}; load {load_average()}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        warm_cat = folder / "warm.toml"
        warm_cat.write_text(WARM.format(path=ROOT / "showroom" / "scenes" / "swatch-board.toml"))
        warm = load_catalogue(warm_cat)
        for name in [n for n in args.products.split(",") if n]:
            if name not in PRODUCTS:
                ap.error(f"--products: {name!r} is not one of {', '.join(PRODUCTS)}")
            path = ROOT / "showroom" / "scenes" / "cups.toml" if name == "cups" else shared(*SHOE)
            if path is None:
                print(f"{name}: ../shared/data absent, skipped")
                continue
            catalogue = load_catalogue(_catalogue(folder, name, path, args.size, args.spp))
            runs = {"session": [], "reload": []}
            for _ in range(args.repeat):
                for way in ("session", "reload"):  # the session first: it pays the compile
                    runs[way].append(run_once(catalogue, folder, warm, way == "session"))
            best = {w: min(r, key=lambda x: x["wall_s"]) for w, r in runs.items()}
            entry = {"jobs": len(catalogue.jobs),
                     "grid": f"{len({j.colourway for j in catalogue.jobs})} colourways x "
                             f"{len({j.illuminant for j in catalogue.jobs})} illuminants",
                     "session": best["session"], "reload": best["reload"],
                     "walls_s": {w: [round(x["wall_s"], 3) for x in r] for w, r in runs.items()},
                     "speedup": best["reload"]["wall_s"] / best["session"]["wall_s"],
                     "saved_per_job_s": (best["reload"]["wall_s"] - best["session"]["wall_s"])
                     / len(catalogue.jobs)}
            figures["products"][name] = entry
            s, r = best["session"], best["reload"]
            print(f"\n{name}: {entry['grid']} ({entry['jobs']} jobs)")
            print(f"  {'phase (sidecars, s)':<20s} {'reload':>8s} {'session':>8s}")
            for k in PHASES:
                print(f"  {k:<20s} {r['phases_s'][k]:8.2f} {s['phases_s'][k]:8.2f}")
            print(f"  {'batch wall':<20s} {r['wall_s']:8.2f} {s['wall_s']:8.2f}")
            print(f"  wall / sum(sampling): reload {r['ratio_wall_to_sampling']:.2f}, session "
                  f"{s['ratio_wall_to_sampling']:.2f} (goal <= 1.2); the session's batch "
                  f"{entry['speedup']:.2f}x faster ({entry['saved_per_job_s']:.2f} s a job); its "
                  f"jobs: {s['loads']}")
        if args.server:
            import drjit as dr

            from showroom.render.mitsuba.variants import import_mitsuba

            import_mitsuba()
            dr.set_thread_count(1)
            runs = {"session": [], "reload": []}
            for _ in range(args.repeat):
                for way in ("session", "reload"):
                    runs[way].append(server_once(folder, way == "session"))
            best = {w: min(r, key=lambda x: x["wall_s"]) for w, r in runs.items()}
            s, r = best["session"], best["reload"]
            entry = {"jobs": len(SERVER_COLOURS), "lights": ["D65", "A"], "size": [160, 120],
                     "spp": 16, "session": s, "reload": r,
                     "walls_s": {w: [round(x["wall_s"], 3) for x in v] for w, v in runs.items()},
                     "speedup": r["wall_s"] / s["wall_s"]}
            figures["server"] = entry
            print(f"\nserver render worker: {len(SERVER_COLOURS)} jobs x 2 lights, 160x120, 16 spp")
            print(f"  {'':<20s} {'reload':>8s} {'session':>8s}")
            for k in ("build_s", "load_s", "sampling_s", "wall_s"):
                print(f"  {k:<20s} {r[k]:8.2f} {s[k]:8.2f}")
            print(f"  wall / sum(sampling): reload {r['ratio_wall_to_sampling']:.2f}, session "
                  f"{s['ratio_wall_to_sampling']:.2f}; the session's jobs {entry['speedup']:.2f}x "
                  f"faster; its renders: {s['loads']}")
    write_results(args.results, {**figures, "load_average_end": load_average()}, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
