"""Cross-validation: what ``showroom crossval``'s default costs against Mitsuba's own sampling, and
against ``--full`` (the renders as they used to be made), with the ΔE figures of both.

a. The default (:data:`~showroom.validate.crossval.DEFAULT_SETTINGS`: each render's samples in two
   halves that give the noise floor, only the film window around the cup rendered) run in this
   process: wall time, the seconds Mitsuba spent sampling (``mi.render`` of the loaded scenes:
   the baseline nothing goes below at these samples per pixel), their ratio, and per experiment.
b. ``--full`` also runs :data:`~showroom.validate.crossval.FULL_SETTINGS` (whole frames, a second
   full render of every target at another seed) in the same process, after the default: the
   ratio of their wall and sampling times, and every headline ΔE of the two beside its noise
   floor, with the difference (two runs measure the same thing when they differ by less than
   their noise floor; the seeds differ, so some difference is expected).
c. ``--noise-study``: the noise floor of the yellow cup's outer wall at one sample budget, three
   ways (single pixels, 2×2-binned, half size at 4× spp), and its render time.

The yarn stacks come from the cache when they are there (``$SHOWROOM_YARN_CACHE``; the first
run renders them): the record says which.  Times are wall clock on a shared machine: compare the
ratios, which are measured in one process.  Run:
.venv/bin/python benchmarks/bench_crossval.py [--full] [--size 192] [--spp 1024] [--json FILE]
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from common import bench_parser, write_results

from showroom.io.scene_toml import load_scene
from showroom.validate import crossval as cv
from showroom.validate.crossval_cups import cup_regions

CUPS = Path(__file__).resolve().parents[1] / "showroom" / "scenes" / "cups.toml"


def headline(s: dict) -> dict:
    """The figures a run reports, each ``(value, noise floor)``."""
    c, f, y = s["cups"], s["fabric"], s["yarn"]
    out = {}
    for name, v in c["variants"].items():
        out[f"cups {name} off-diagonal mean ΔE94"] = (v["offdiag_mean"], v["noise_floor"])
        out[f"cups {name} off-diagonal max ΔE94"] = (v["offdiag_max"], v["noise_floor"])
        out[f"cups {name} noise floor ΔE94"] = (v["noise_floor"], v["noise_floor"])
    for col, e in s["whatif"]["colourways"].items():
        for tgt, r in e.items():
            for m, v in r["methods"].items():
                out[f"what-if {col} D65->{tgt} {m} body ΔE00"] = (v["body"], c["noise_floor"])
    for tgt, e in f["targets"].items():
        floor = e["noise_floor"]["dE00"]
        out[f"2-D {f['weave']} {f['source']}->{tgt} noise floor ΔE00"] = (floor, floor)
        for m, v in e["methods"].items():
            out[f"2-D {f['weave']} {f['source']}->{tgt} {m} ΔE00"] = (v["dE00"], floor)
    floors = [e["noise_floor"]["dE00"] for case in y["cases"].values()
              for e in case["targets"].values()]
    for m, v in y["summary"]["methods"].items():
        out[f"yarn {m} mean ΔE00"] = (v["mean_dE00"], sum(floors) / len(floors))
    out["patches max ΔE00"] = (s["patches"]["max_dE00"], 0.0)
    return out


def timed(settings, keep: str | None = None, name: str = "run") -> dict:
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    result = cv.run_crossval(settings, progress=True)
    wall = time.perf_counter() - t0
    t = result.summary["timings_s"]
    if keep:
        from showroom.io.jsonio import write_json

        Path(keep).mkdir(parents=True, exist_ok=True)
        write_json(Path(keep) / f"{name}.json", result.summary)
    return {"wall_s": wall, "cpu_s": time.process_time() - cpu0, "sampling_s": t["sampling"],
            "wall_over_sampling": wall / t["sampling"], "experiments_s": t,
            "renders": result.summary["renders"], "cups_window": result.summary["cups"]["window"],
            "figures": headline(result.summary)}


def noise_study(size: int, spp: int) -> dict:
    """c.: the yellow cup's outer-wall noise floor three ways at one budget."""
    scene = load_scene(CUPS)
    settings = cv.settings_for(size=(size, size), spp=spp, noise="seeds", crop=False)
    renderer = cv.Renderer(settings, progress=False)
    light = cv.scene_light(scene)
    rows = {}
    try:
        for name, n, k, b in (("single pixels", size, spp, 1), ("2x2-binned", size, spp, 2),
                              ("half size, 4x spp", size // 2, 4 * spp, 1)):
            masks = cup_regions(renderer.coverage(scene, "cup", (n, n)), scene)
            t0 = time.perf_counter()
            pic = renderer.picture(scene, name, noise=True, colourway="yellow", spp=k,
                                   size=(n, n))
            a, c = (cv.bin_pixels(cv.to_device(x, light), b) for x in (pic.xyz, pic.noise))
            mask = cv.bin_mask(masks["outer"], b)
            rows[name] = {"size": n, "spp": k, "binning": b, "pixels": int(mask.sum()),
                          "noise_floor": float(dE94(a, c, light, mask).mean()),
                          "render_s": time.perf_counter() - t0}
    finally:
        renderer.close()
    base = rows["single pixels"]
    for r in rows.values():
        r["noise_ratio"] = r["noise_floor"] / base["noise_floor"]
    return rows


def dE94(a, b, light, mask):
    from showroom.colour.difference import delta_E

    return delta_E(cv.device_Lab(a[mask], light), cv.device_Lab(b[mask], light), "CIE 1994")


def main(argv=None) -> int:
    p = bench_parser(__doc__)
    p.add_argument("--size", type=int, help="cup renders N x N (default the default's)")
    p.add_argument("--spp", type=int, help="cup samples per pixel (default the default's)")
    p.add_argument("--full", action="store_true", help="also run --full in this process")
    p.add_argument("--noise-study", action="store_true", help="run c. (at 96², 256 spp)")
    p.add_argument("--keep", metavar="DIR", help="write each run's whole summary into DIR")
    args = p.parse_args(argv)
    over = {"spp": args.spp}
    if args.size:
        over["size"] = (args.size, args.size)
    cache = os.environ.get("SHOWROOM_YARN_CACHE") or "~/.cache/showroom/yarn"
    out: dict = {"yarn_cache": cache, "note": "wall clock on a 2-core machine shared with other "
                 "work; the ratios are measured in one process"}
    out["default"] = timed(cv.settings_for(**over), args.keep, "default")
    d = out["default"]
    print(f"a. default: {d['wall_s']:.1f} s wall ({d['cpu_s']:.1f} s CPU), Mitsuba sampling "
          f"{d['sampling_s']:.1f} s: {d['wall_over_sampling']:.2f}x its sampling; "
          f"{d['renders']} renders; per experiment "
          + ", ".join(f"{k} {v:.1f} s" for k, v in d["experiments_s"].items()
                      if k in ("cups", "whatif", "fabric", "yarn", "patches")))
    if args.full:
        out["full"] = f = timed(cv.settings_for(full=True, **over), args.keep, "full")
        out["full_over_default"] = {"wall": f["wall_s"] / d["wall_s"],
                                    "sampling": f["sampling_s"] / d["sampling_s"]}
        print(f"b. --full: {f['wall_s']:.1f} s wall ({f['cpu_s']:.1f} s CPU), sampling "
              f"{f['sampling_s']:.1f} s; --full / default: wall "
              f"{out['full_over_default']['wall']:.2f}x, sampling "
              f"{out['full_over_default']['sampling']:.2f}x")
        rows, worst = [], 0.0
        for name, (v_d, floor_d) in d["figures"].items():
            v_f, floor_f = f["figures"][name]
            floor = max(floor_d, floor_f)
            rows.append({"figure": name, "default": v_d, "full": v_f, "difference": v_d - v_f,
                         "noise_floor": floor,
                         "within_floor": abs(v_d - v_f) <= floor or floor == 0.0})
            print(f"   {name:58s} {v_d:7.3f} {v_f:7.3f}  Δ {v_d - v_f:+.3f}  floor {floor:.3f}")
            if floor > 0:
                worst = max(worst, abs(v_d - v_f) / floor)
        out["agreement"] = {"rows": rows, "worst_difference_over_floor": worst,
                            "all_within_floor": all(r["within_floor"] for r in rows)}
        print(f"   worst |default - full| / noise floor: {worst:.2f}")
    if args.noise_study:
        out["noise_study"] = noise_study(96, 256)
        for name, r in out["noise_study"].items():
            print(f"c. {name:18s} {r['size']:4d}² {r['spp']:5d} spp  floor "
                  f"{r['noise_floor']:.3f} ({r['noise_ratio']:.2f}x)  render {r['render_s']:.1f} s")
    write_results("crossval", out, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
