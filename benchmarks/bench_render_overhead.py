"""The project's overhead around ``mi.render``, and the LLVM variant's speed-up over scalar.

a. ``showroom render showroom/scenes/living-room.toml --size 512x512 --spp 64`` in a fresh process (what a
   user runs), best of ``--repeat``: the wall time measured around the process, split into the
   interpreter and imports, reading the scene file (TOML, Jakob 2019 dye recovery, generated
   meshes), setup (Mitsuba import, variant), build (scene → Mitsuba dict: PLY mesh cache, texture
   decoding), load (``mi.load_dict``: textures uploaded, BVH), render (``mi.render``: tracing,
   JIT compilation from Dr.Jit's kernel cache, the samples), convert and write (EXR + PNG).
   Goal (docs/architecture.md §Rendering): build + load + convert + write ≤ 10 % of build + load + render +
   convert + write.
b. The same in one process, the scene file read once, rendered ``--repeat`` times (the path of a
   catalogue batch): best of each phase; and a 1-spp render of the same scene, the fixed cost
   inside ``render`` (tracing the kernel, launching it) that a render pays whatever its spp.
c. ``llvm_ad_spectral`` against ``scalar_spectral`` on the same scene at ``--small`` size and
   ``--small-spp``, in one run: whole renders (the way a user meets them, LLVM warm: its kernel
   compiled) and, for LLVM, the marginal rate (spp and 4×spp, the fixed cost taken out).  The
   scalar variant evaluates the project's Python textures (the dye, the product) once per ray
   in Python, where LLVM traces them into its kernel once.

Other agents' tests share these 2 cores: every number is a best-of, and the load average is
printed.  Run: .venv/bin/python benchmarks/bench_render_overhead.py [--repeat 2] [--json FILE]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import bench_parser, load_average, write_results


ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "showroom" / "scenes" / "living-room.toml"
PHASES = ("build", "load", "render", "convert", "write")
OVERHEAD = ("build", "load", "convert", "write")


def cli_runs(size: int, spp: int, repeat: int, folder: Path) -> dict:
    """Fresh ``showroom render`` processes; the best (lowest wall) run's split."""
    best = None
    for k in range(repeat):
        cmd = [sys.executable, "-m", "showroom", "render", str(SCENE), "--size",
               f"{size}x{size}", "--spp", str(spp), "-o", str(folder / f"cli{k}"), "--json"]
        t = time.perf_counter()
        out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t
        report = json.loads(out.stdout)
        if best is None or wall < best["wall_s"]:
            best = {"wall_s": wall, "timings_s": report["timings_s"], "spp": report["spp"],
                    "variant": report["variant"]}
    t = best["timings_s"]
    best["imports_and_start_s"] = best["wall_s"] - t["total"]
    best["overhead_s"] = sum(t.get(k, 0.0) for k in OVERHEAD)
    around = best["overhead_s"] + t["render"]
    best["overhead_share"] = best["overhead_s"] / around
    best["not_render_share_of_wall"] = 1.0 - t["render"] / best["wall_s"]
    return best


def in_process(size: int, spp: int, repeat: int, folder: Path) -> dict:
    from showroom.app.cmd_render import write_outputs
    from showroom.render.backends import render_scene
    from showroom.io.scene_toml import load_scene

    t = time.perf_counter()
    scene = load_scene(SCENE)
    scene_s = time.perf_counter() - t
    runs = []
    for k in range(repeat):
        res = render_scene(scene, size=(size, size), spp=spp, progress=False)
        t = time.perf_counter()
        write_outputs(res.xyz, folder / f"proc{k}")
        runs.append({**res.timings, "write": time.perf_counter() - t})
    best = {p: min(r[p] for r in runs) for p in (*PHASES, "setup")}
    first = runs[0]
    # The fixed cost: a 1-spp render once compiled (the first 1-spp render compiles its kernel).
    fixed = min(render_scene(scene, size=(size, size), spp=1, progress=False).timings["render"]
                for _ in range(2))
    overhead = sum(best[k] for k in OVERHEAD)
    return {
        "scene_file_s": scene_s,
        "best_s": best,
        "first_s": first,
        "overhead_s": overhead,
        "overhead_share": overhead / (overhead + best["render"]),
        "render_fixed_1spp_s": fixed,
        "passes": -(-size * size * spp // (1 << 23)),
        "variant": res.variant,
        "spp": res.spp,
    }


def speedup(width: int, height: int, spp: int) -> dict:
    from showroom.render.backends import render_scene
    from showroom.render.mitsuba.variants import available_variants
    from showroom.io.scene_toml import load_scene

    have = available_variants()
    if "llvm_ad_spectral" not in have or "scalar_spectral" not in have:
        return {"skipped": f"needs llvm_ad_spectral and scalar_spectral; available: {have}"}
    scene = load_scene(SCENE)

    def once(variant, n):
        return render_scene(scene, size=(width, height), spp=n, variant=variant,
                              progress=False).timings["render"]

    # Warm-up: each sample count is its own kernel, compiled once (or found in Dr.Jit's cache).
    once("llvm_ad_spectral", spp)
    once("llvm_ad_spectral", 4 * spp)
    llvm = min(once("llvm_ad_spectral", spp) for _ in range(2))
    llvm_4x = min(once("llvm_ad_spectral", 4 * spp) for _ in range(2))
    scalar = once("scalar_spectral", spp)  # one run: it is the slow one
    samples = width * height * spp
    marginal = (llvm_4x - llvm) / (3 * samples)  # seconds per sample, fixed cost taken out
    return {
        "size": [width, height], "spp": spp,
        "scalar_s": scalar, "llvm_s": llvm, "llvm_4x_spp_s": llvm_4x,
        "scalar_Msamples_per_s": samples / scalar / 1e6,
        "llvm_Msamples_per_s": samples / llvm / 1e6,
        "llvm_marginal_Msamples_per_s": (1e-6 / marginal) if marginal > 0 else float("inf"),
        "llvm_over_scalar": scalar / llvm,
        "llvm_marginal_over_scalar": scalar / samples * (1 / marginal) if marginal > 0
        else float("inf"),
    }


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--small", default="128x96", help="size for the LLVM/scalar comparison")
    ap.add_argument("--small-spp", type=int, default=16)
    args = ap.parse_args(argv)
    sw, sh = (int(v) for v in args.small.lower().split("x"))
    print(f"load average at start: {load_average()}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        os.environ.setdefault("SHOWROOM_MESH_CACHE", str(folder / "meshes"))
        a = cli_runs(args.size, args.spp, args.repeat, folder)
        t = a["timings_s"]
        print(f"a. showroom render living-room {args.size}x{args.size}, {a['spp']} spp "
              f"({a['variant']}), fresh process, best of {args.repeat}: wall {a['wall_s']:.2f} s")
        print(f"   interpreter+imports {a['imports_and_start_s']:.2f}  scene file "
              f"{t.get('scene', 0):.2f}  setup {t['setup']:.2f}  build {t['build']:.2f}  "
              f"load {t['load']:.2f}  render {t['render']:.2f}  convert {t['convert']:.3f}  "
              f"write {t['write']:.2f} s")
        print(f"   overhead (build+load+convert+write) {a['overhead_s']:.2f} s = "
              f"{100 * a['overhead_share']:.1f} % of build..write (goal <= 10 %); everything "
              f"but mi.render: {100 * a['not_render_share_of_wall']:.1f} % of the wall")
        b = in_process(args.size, args.spp, args.repeat, folder)
        bb = b["best_s"]
        print(f"b. in one process, scene file read once ({b['scene_file_s']:.2f} s), best of "
              f"{args.repeat}: " + "  ".join(f"{k} {bb[k]:.3f}" for k in PHASES) + " s")
        print(f"   overhead {b['overhead_s']:.2f} s = {100 * b['overhead_share']:.1f} %; first "
              f"run render {b['first_s']['render']:.2f} s; a 1-spp render "
              f"{b['render_fixed_1spp_s']:.2f} s (fixed cost of tracing and launching, paid "
              f"per pass: {b['passes']} pass(es) here)")
    c = speedup(sw, sh, args.small_spp)
    if "skipped" in c:
        print(f"c. {c['skipped']}")
    else:
        print(f"c. living-room {sw}x{sh}, {args.small_spp} spp: scalar_spectral "
              f"{c['scalar_s']:.2f} s, llvm_ad_spectral {c['llvm_s']:.2f} s (warm) -> "
              f"{c['llvm_over_scalar']:.1f}x; marginal LLVM rate "
              f"{c['llvm_marginal_Msamples_per_s']:.2f} Msamples/s against scalar "
              f"{c['scalar_Msamples_per_s']:.3f} -> {c['llvm_marginal_over_scalar']:.1f}x")
    print(f"load average at end: {load_average()}")
    write_results("render_overhead", {"cli": a, "in_process": b, "speedup": c}, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
