"""The product flow's memory in a long-lived process: resident set size after consecutive runs.

Runs ``showroom product`` (:func:`showroom.pipeline.product.run_product`) on the shoe
(../shared/data/materials-variants-shoe, Beach, its automatic region, two colourways under D65,
A and FL11, at a small size: the textures, 2048², not the picture, are what a run keeps) ``--runs``
times in one process, each into a folder of its own that is removed afterwards (as a server's or
the batch runner's jobs are), and prints the process's resident set size (RSS) after each run
and its growth since the first.  The decoded textures the process keeps between runs are
bounded in bytes (showroom.lru.LruCache's ``max_bytes``): the RSS levels off instead of growing
with every run.  Writes benchmarks/results/product_memory.json.
Without ../shared/data the generated cushion is used.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import bench_parser, load_average, shared, write_results  # noqa: E402

COLOURWAYS = {"navy": "lab:25,2,-25", "sage": "lab:62,-12,10"}


def rss_mb() -> float:
    """The process's resident set size now, MB (10^6 bytes)."""
    import psutil

    return psutil.Process().memory_info().rss / 1e6


def main(argv=None) -> int:
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--runs", type=int, default=6, help="consecutive product runs (default 6)")
    ap.add_argument("--size", default="64x48", help="WxH (default 64x48)")
    ap.add_argument("--spp", type=int, default=4, help="default 4")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x"))
    from showroom.pipeline.options import ProductOptions
    from showroom.pipeline.product import run_product

    shoe = shared("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    product, kw = (shoe, {"variant": "beach", "regions": "auto"}) if shoe else ("cushion", {})
    work = Path(tempfile.mkdtemp(prefix="bench-product-memory-"))
    load = load_average()
    start = rss_mb()
    rows = []
    try:
        for i in range(1, args.runs + 1):
            folder = work / f"run-{i}"
            run_product(product, folder, ProductOptions(
                colourways=COLOURWAYS, illuminants=["D65", "A", "FL11"], size=(w, h),
                spp=args.spp, **kw), progress=False)
            shutil.rmtree(folder)
            rows.append({"run": i, "rss_mb": round(rss_mb(), 1)})
            print(f"after run {i}: RSS {rows[-1]['rss_mb']:8.1f} MB "
                  f"(+{rows[-1]['rss_mb'] - rows[0]['rss_mb']:7.1f} MB since run 1)", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    per_run = (rows[-1]["rss_mb"] - rows[0]["rss_mb"]) / max(1, len(rows) - 1)
    print(f"{'shoe' if shoe else 'cushion'}: RSS before the first run {start:.1f} MB; growth "
          f"per run after the first {per_run:.1f} MB; load {load} -> {load_average()}")
    write_results("product_memory", {
        "product": "shoe" if shoe else "cushion", "size": [w, h], "spp": args.spp,
        "colourways": len(COLOURWAYS), "rss_start_mb": round(start, 1), "runs": rows,
        "growth_per_run_mb": round(per_run, 1),
        "load_average": {"before": load, "after": load_average()}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
