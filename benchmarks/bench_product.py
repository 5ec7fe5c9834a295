"""The product flow on the real shoe: ``showroom product`` end to end, every route's error.

The shoe of ../shared/data/materials-variants-shoe (Beach colourway's knit, masked: the knit
region is where Beach has L* > 40 and a* > 6 and Midnight b* < −20, eroded 6 texels, as in
bench_mapping_quality.py), navy ``lab:25,2,-25`` and sage ``lab:62,-12,10``, under D65, A and
FL11, at 256² and 64 spp by default.  Prints the wall time of the whole command and every
route's mean ΔE00 over the knit mask with its noise floor; writes
benchmarks/results/product.json.  Without ../shared/data the generated cushion is used.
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="256x256")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--out", help="keep the product folder here")
    args = ap.parse_args(argv)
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
