"""The product flow on the real shoe: ``showroom product`` end to end, every route's error.

The shoe of ../shared/data/materials-variants-shoe (Beach colourway's knit, masked: the knit
region is where Beach has L* > 40 and a* > 6 and Midnight b* < −20, eroded 6 texels, as in
bench_mapping_quality.py), navy ``lab:25,2,-25`` and sage ``lab:62,-12,10``, under D65, A and
FL11, at 256² and 64 spp by default.  Prints the wall time of the whole command and every
route's mean ΔE00 over the knit mask with its noise floor; writes
benchmarks/results/product.json.  Without ../shared/data the generated cushion is used.

``--profile`` runs the shoe, the sheen chair and the generated cushion (the glTF products where
../shared/data has them) with one colourway (twice: the first pays the process's one-time costs) and with two, and prints, per
stage (load, recolour,
masks, Mitsuba scene build, compilation, sampling, previews, writing, cross-validation, export,
report), wall seconds and share, from the profile each run records in results.json; the
baseline is Mitsuba's own sampling time in the same runs.  The second colourway's cost is the
difference between the two runs.  Its ``figures`` (product, total_s, mitsuba_sampling_s,
second_colourway_s, second_colourway_sampling_s) go into the results file beside the routes.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import shared, write_results  # noqa: E402


def knit_mask(folder: Path, out: Path) -> Path:
    """The knit region, as the demo makes it (showroom.app.cmd_demo.shoe_knit_mask)."""
    from showroom.app.cmd_demo import shoe_knit_mask

    return shoe_knit_mask(folder, out)


PROFILE_PRODUCTS = (("shoe", ("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf"),
                     {"variant": "beach", "regions": "auto"}),
                    ("chair", ("sheen-chair", "SheenChair.glb"), {"regions": "auto", "part": "SheenChair_fabric"}),
                    ("cushion", None, {}))
COLOURWAYS = {"navy": "lab:25,2,-25", "sage": "lab:62,-12,10"}


def _flat(stages: dict) -> dict[str, float]:
    """The profile's stages with the render stage's parts in place of its total."""
    out: dict[str, float] = {}
    for k, v in stages.items():
        if isinstance(v, dict):
            out.update({f"render.{p}": x for p, x in v.items() if p != "total"})
        else:
            out[k] = v
    return out


def profile(w: int, h: int, spp: int, work: Path) -> list[dict]:
    """One and two colourways of each product; the stage table of the two-colourway run."""
    from showroom.pipeline.options import ProductOptions
    from showroom.pipeline.product import run_product

    figures = []
    for name, data, kw in PROFILE_PRODUCTS:
        if data is None:
            product = "cushion"
        else:
            product = shared(*data)
            if product is None:
                print(f"{name}: not in ../shared/data, skipped")
                continue
        runs = {}
        # one colourway twice (the first pays the process's one-time costs: imports, Dr.Jit's
        # compilation, the preview's GL context, the product's region), then two colourways
        for key, n in (("warm-up", 1), (1, 1), (2, 2)):
            cws = dict(list(COLOURWAYS.items())[:n])
            res = run_product(product, work / f"{name}-{key}", ProductOptions(
                colourways=cws, illuminants=["D65", "A", "FL11"], size=(w, h), spp=spp, **kw),
                progress=False)
            runs[key] = res["profile"]
        first = runs["warm-up"]["total_s"]
        p = runs[2]
        total, sampling = p["total_s"], p["mitsuba_sampling_s"]
        print(f"\n{name}: {w}x{h}, {spp} spp, 2 colourways x 3 lights: {total:.1f} s, of which "
              f"Mitsuba sampling {sampling:.1f} s ({100 * p['share_sampling']:.0f} %); "
              f"total / sampling {total / sampling:.1f}x")
        for stage, sec in _flat(p["stages"]).items():
            print(f"  {stage:24s} {sec:8.2f} s {100 * sec / total:5.1f} %")
        second = total - runs[1]["total_s"]
        second_sampling = sampling - runs[1]["mitsuba_sampling_s"]
        print(f"  second colourway: {second:.1f} s, of which sampling {second_sampling:.1f} s")
        print(f"  the first run in the process: {first:.1f} s (one colourway)")
        figures.append({"product": name, "size": [w, h], "spp": spp, "total_s": total,
                        "first_run_s": first,
                        "mitsuba_sampling_s": sampling,
                        "total_over_sampling": round(total / sampling, 2),
                        "second_colourway_s": round(second, 2),
                        "second_colourway_sampling_s": round(second_sampling, 2),
                        "stages": p["stages"]})
    return figures


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="256x256")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--out", help="keep the product folder here")
    ap.add_argument("--profile", action="store_true",
                    help="the per-stage profile of the shoe, chair and cushion (figures)")
    args = ap.parse_args(argv)
    if args.profile:
        w, h = (int(v) for v in args.size.split("x"))
        figures = profile(w, h, args.spp, Path(tempfile.mkdtemp(prefix="bench-product-")))
        write_results("product_profile", {"figures": figures})
        return 0
    from showroom.pipeline.product import run_product
    from showroom.pipeline.options import ProductOptions

    w, h = (int(v) for v in args.size.split("x"))
    work = Path(tempfile.mkdtemp(prefix="bench-product-"))
    shoe = shared("materials-variants-shoe", "glTF")
    if shoe:
        product, kw = shoe / "MaterialsVariantsShoe.gltf", {"variant": "beach",
                                                            "mask": knit_mask(shoe, work / "knit.png")}
        label = "shoe (Beach knit, masked)"
    else:
        product, kw, label = "cushion", {}, "generated cushion"
    out = Path(args.out) if args.out else work / "product"
    t = time.perf_counter()
    res = run_product(product, out, ProductOptions(
        colourways={"navy": "lab:25,2,-25", "sage": "lab:62,-12,10"},
        illuminants=["D65", "A", "FL11"], size=(w, h), spp=args.spp, **kw), progress=True)
    wall = time.perf_counter() - t
    print(f"{label}: {w}x{h}, {args.spp} spp, whole command {wall:.1f} s; product covers "
          f"{100 * res['frame']['product_share']:.0f} % of the frame, "
          f"{res['frame']['region_pixels']} region pixels")
    print(f"{'colourway':>10s} {'light':>5s} {'route':>9s} {'mean':>6s} {'p95':>6s} {'floor':>6s}"
          f" {'means':>6s} {'Y ratio':>7s}")
    for r in res["crossval"]:
        print(f"{r['colourway']:>10s} {r['illuminant']:>5s} {r['route']:>9s} "
              f"{r['dE00_mean']:6.2f} {r['dE00_p95']:6.2f} {r['noise_floor']:6.2f} "
              f"{r['dE00_of_means']:6.2f} {r['Y_ratio']:7.3f}")
        if r.get("why"):
            print(f"{'':>27s} why: {r['why']}")
    write_results("product", {"product": label, "size": [w, h], "spp": args.spp,
                              "wall_s": round(wall, 1), "frame": res["frame"],
                              "colourways": res["colourways"], "crossval": [
                                  {k: r.get(k) for k in ("colourway", "illuminant", "route",
                                                          "dE00_mean", "dE00_p95", "noise_floor",
                                                          "dE00_of_means", "Y_ratio", "why",
                                                          "metamer_mismatch")}
                                  for r in res["crossval"]]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
