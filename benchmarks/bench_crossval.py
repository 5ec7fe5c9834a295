"""Cross-validation: what lowers the Monte-Carlo noise floor of the cups cheapest, and what the
pipeline's own work costs beside the renders.

a. Noise floor of the yellow cup's outer wall (ΔE94 between two seeds, as ``showroom crossval``
   measures it) at one sample budget, three ways: ``S``² px at ``N`` spp compared on single pixels
   (the baseline), the same renders compared on 2×2-binned pixels, and ``(S/2)``² px at ``4N`` spp
   on single pixels (the same samples per compared pixel, rendered directly).  Ratios of noise
   floor and render time against the baseline.
b. The cups experiment's analysis (separations, the 16 transfers of each region variant, ΔE94)
   against its renders: the share of the wall time that is the pipeline's, not Mitsuba's.

Ratios are measured in one run on one machine.  Run: .venv/bin/python benchmarks/bench_crossval.py
[--json FILE] [--size 96] [--spp 256]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from common import write_results

from showroom.io.scene_toml import load_scene
from showroom.validate import crossval as cv
from showroom.validate.crossval_cups import _dE94, cup_regions, cups_experiment

CUPS = Path(__file__).resolve().parents[1] / "showroom" / "scenes" / "cups.toml"


def noise_floor(scene, size: int, spp: int, binning: int, renderer, colour: str = "yellow",
                renders=None) -> dict:
    """ΔE94 between two seeds on the outer wall; ``renders`` reuses a pair of device images."""
    light = cv.scene_light(scene)
    masks = cup_regions(renderer.coverage(scene, "cup", (size, size)), scene)
    t = 0.0
    if renders is None:
        renders = []
        for seed in (0, 1):
            t0 = time.perf_counter()
            xyz = renderer.xyz(scene, f"{colour} seed {seed}", colourway=colour, seed=seed,
                               spp=spp, size=(size, size))
            t += time.perf_counter() - t0
            renders.append(cv.to_device(xyz, light))
    a, b = (cv.bin_pixels(r, binning) for r in renders)
    mask = cv.bin_mask(masks["outer"], binning)
    return {"size": size, "spp": spp, "binning": binning, "pixels": int(mask.sum()),
            "noise_floor": float(_dE94(a, b, light, mask).mean()), "render_s": t,
            "_renders": renders}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=96)
    p.add_argument("--spp", type=int, default=256)
    p.add_argument("--json", help="write the results to this file")
    args = p.parse_args(argv)
    scene = load_scene(CUPS)
    settings = cv.settings_for(size=(args.size, args.size), spp=args.spp)
    renderer = cv.Renderer(settings, total=0, progress=False)
    try:
        base = noise_floor(scene, args.size, args.spp, 1, renderer)
        binned = noise_floor(scene, args.size, args.spp, 2, renderer, renders=base["_renders"])
        binned["render_s"] = base["render_s"]
        small = noise_floor(scene, args.size // 2, 4 * args.spp, 1, renderer)
        rows = {"single pixels": base, "2x2-binned": binned, "half size, 4x spp": small}
        for r in rows.values():
            r.pop("_renders")
            r["noise_ratio"] = r["noise_floor"] / base["noise_floor"]
            r["time_ratio"] = r["render_s"] / base["render_s"]
        t0 = time.perf_counter()
        seconds0 = renderer.seconds
        cups_experiment(scene, settings, renderer)
        wall = time.perf_counter() - t0
        render = renderer.seconds - seconds0
    finally:
        renderer.close()
    analysis = {"wall_s": wall, "render_s": render, "analysis_s": wall - render,
                "analysis_share": (wall - render) / wall}
    print(f"a. noise floor of the yellow cup's outer wall (ΔE94 between two seeds), "
          f"baseline {args.size}² px at {args.spp} spp")
    for name, r in rows.items():
        print(f"   {name:18s} {r['size']:4d}² {r['spp']:5d} spp  floor {r['noise_floor']:.3f} "
              f"({r['noise_ratio']:.2f}x)  render {r['render_s']:.1f} s ({r['time_ratio']:.2f}x)"
              f"  {r['pixels']} px")
    print(f"b. cups experiment at {args.size}², {args.spp} spp: {wall:.1f} s, of which renders "
          f"{render:.1f} s; the pipeline's analysis {analysis['analysis_s']:.2f} s "
          f"({100 * analysis['analysis_share']:.1f} %)")
    write_results("crossval", {"noise": rows, "analysis": analysis}, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
