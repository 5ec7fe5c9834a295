"""The product flow's speed: where a user's wait goes, against Mitsuba's own sampling time.

Runs ``showroom product`` (:func:`showroom.pipeline.product.run_product`) on the shoe
(../shared/data/materials-variants-shoe, Beach, its automatic region), the velvet sofa
(glam-velvet-sofa) and the sheen chair (sheen-chair), each with one colourway (after a warm-up
run that pays the process's one-time costs: imports, the preview's GL context, the product's
region) and with two (navy ``lab:25,2,-25`` and sage ``lab:62,-12,10``), under D65, A and FL11,
and prints per stage (load, recolour, masks, Mitsuba scene build, compilation, sampling, the
previews' visibility trace, the wait for the previews, writing, cross-validation, export, report) the
wall seconds and share, from the profile each run records in results.json, and the seconds
done meanwhile in the other threads (the previews; the checks that need no render).  The
baseline is Mitsuba's own sampling of the same renders alone in the same process, nothing
beside it (:func:`pure_sampling`): inside a run its sampling shares the two cores with the
previews and checks and takes longer, and that extra is their cost, not the samples' (both are
printed).  The second colourway's cost is the difference between the two runs (the product
already loaded), noise floor included, against its three renders' sampling alone; each is run
``--repeat`` times (default 2) in turn and the fastest kept, as
other work on the machine only ever slows a run.  Writes benchmarks/results/product.json: ``figures``, a list of records
(product, total_s, mitsuba_sampling_s — the baseline —, total_over_sampling,
second_colourway_s, second_colourway_sampling_s, second_over_sampling, sampling_in_run_s, stages,
overlapped, the routes' ΔE00); another
size or sample count into a file of its own (``--name``: benchmarks/results/product_192.json is
the shoe at 192², 32 spp, the size of a user's first run).
Without ../shared/data the generated cushion is used.

``--routes`` instead runs the shoe's knit (masked as bench_mapping_quality.py does) at 256² and
64 spp by default and prints every route's mean ΔE00 with its noise floor
(benchmarks/results/product_routes.json).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import bench_parser, load_average, shared, write_results  # noqa: E402


def knit_mask(folder: Path, out: Path) -> Path:
    """The knit region, as the demo makes it (showroom.app.cmd_demo.shoe_knit_mask)."""
    from showroom.app.cmd_demo import shoe_knit_mask

    return shoe_knit_mask(folder, out)


PROFILE_PRODUCTS = (("shoe", ("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf"),
                     {"variant": "beach", "regions": "auto"}),
                    # the sofa's velvet has no texture: dressed in the chair's fabric photo
                    ("sofa", ("glam-velvet-sofa", "GlamVelvetSofa.glb"),
                     {"part": "GlamVelvetSofa_fabric",
                      "photo": ("sheen-chair", "chair_fabric_albedo.png")}),
                    ("chair", ("sheen-chair", "SheenChair.glb"),
                     {"regions": "auto", "part": "SheenChair_fabric"}))
COLOURWAYS = {"navy": "lab:25,2,-25", "sage": "lab:62,-12,10"}
ILLUMINANTS = ("D65", "A", "FL11")
ROUTE_KEYS = ("colourway", "illuminant", "route", "dE00_mean", "dE00_p95", "noise_floor",
              "dE00_of_means", "Y_ratio")


def _flat(stages: dict) -> dict[str, float]:
    """The profile's stages with the render stage's parts in place of its total."""
    out: dict[str, float] = {}
    for k, v in stages.items():
        if isinstance(v, dict):
            out.update({f"render.{p}": x for p, x in v.items() if p != "total"})
        else:
            out[k] = v
    return out


def _products(names: list[str]) -> list[tuple[str, object, dict]]:
    out = []
    for name, data, kw in PROFILE_PRODUCTS:
        if name not in names:
            continue
        product = shared(*data)
        # a tuple names a file of ../shared/data
        kw = {k: shared(*v) if isinstance(v, tuple) else v for k, v in kw.items()}
        if product is None or any(v is None for v in kw.values()):
            print(f"{name}: not in ../shared/data, skipped")
            continue
        out.append((name, product, kw))
    if not out:
        print("no product of ../shared/data: the generated cushion instead")
        out.append(("cushion", "cushion", {}))
    return out


def pure_sampling(product, kw: dict, cws: dict, w: int, h: int, spp: int,
                  work: Path) -> dict[str, float]:
    """The baseline: Mitsuba's sampling of the renders a two-colourway run makes (the original
    under D65 and every colourway × light, each in two halves as the run takes them), alone in
    this process, nothing else running beside it: the product set up and recoloured by the
    flow's own stages (:mod:`showroom.pipeline.load`, :mod:`showroom.pipeline.colourways`,
    :func:`showroom.pipeline.product.grid_scenes`),
    rendered through one kept :class:`~showroom.render.mitsuba.session.MitsubaSession` after
    one unmeasured render that loads the scene.  The run's own sampling seconds are longer
    where its previews and checks share the cores with Mitsuba: they are that work's cost too.
    Returns ``{"sampling_s", "second_sampling_s", "scene_s"}``: the sampling of every render,
    of the second colourway's, and the session's updates between renders."""
    from showroom.pipeline.colourways import recolour_textures
    from showroom.pipeline.load import cache_root, load_product, parse_colourways
    from showroom.pipeline.options import ProductOptions
    from showroom.pipeline.product import grid_scenes, original_scene
    from showroom.render.backends import render_scene
    from showroom.render.mitsuba.session import MitsubaSession

    options = ProductOptions(colourways=cws, size=(w, h), spp=spp, **kw)
    setup = load_product(product, cache_root(), options, aspect=w / h)
    setup.scene = setup.scene.with_render(width=w, height=h, spp=spp, seed=options.seed)
    textures = recolour_textures(setup, parse_colourways(cws), options.method,
                                 work / "textures")
    # the renders the run makes, built by the flow's own functions
    scenes = [original_scene(setup), *grid_scenes(setup, textures, list(ILLUMINANTS)).values()]
    session = MitsubaSession()
    try:
        render_scene(scenes[0], progress=False, session=session, halves=True)
        each, scene_s = [], 0.0
        for scene in scenes:
            t = render_scene(scene, progress=False, session=session, halves=True).timings
            each.append(float(t["render"]) - float(t.get("compile", 0.0)))
            scene_s += sum(float(t.get(k, 0.0)) for k in ("setup", "build", "load", "convert"))
    finally:
        session.close()
    second = each[-len(ILLUMINANTS):] if len(textures) > 1 else []
    return {"sampling_s": round(sum(each), 3), "second_sampling_s": round(sum(second), 3),
            "scene_s": round(scene_s, 3)}


def profile(w: int, h: int, spp: int, work: Path, names: list[str],
            repeat: int = 2) -> list[dict]:
    """One and two colourways of each product, each ``repeat`` times in turn; the stage table
    of the fastest two-colourway run, and the second colourway's cost from the fastest run of
    each (other work on the machine only ever slows a run)."""
    from showroom.pipeline.options import ProductOptions
    from showroom.pipeline.product import run_product

    figures = []
    warm = False
    for name, product, kw in _products(names):
        runs: dict = {}
        pures: list[dict] = []
        load = load_average()  # the machine's load (1, 5, 15 min): other work slows every stage
        # one colourway (the first run in the process twice: the first pays its one-time
        # costs: imports, the preview's GL context, Dr.Jit's kernels), then two colourways
        plan = ((("warm-up", 1),) if not warm else ()) + ((1, 1), (2, 2)) * max(1, repeat)
        for key, n in plan:
            cws = dict(list(COLOURWAYS.items())[:n])
            res = run_product(product, work / f"{name}-{key}", ProductOptions(
                colourways=cws, illuminants=list(ILLUMINANTS), size=(w, h), spp=spp, **kw),
                progress=False)
            if key not in runs or res["profile"]["total_s"] < runs[key]["total_s"]:
                runs[key] = res["profile"]
                if n == 2:
                    routes = [{k: r.get(k) for k in ROUTE_KEYS} for r in res["crossval"]]
            if n == 2:  # the baseline, alone, right after each run: the same minutes' load
                pures.append(pure_sampling(product, kw, COLOURWAYS, w, h, spp,
                                           work / f"{name}-pure"))
        warm = True
        pure = min(pures, key=lambda r: r["sampling_s"])  # the fastest, as for the runs
        p = runs[2]
        total, sampling, in_run = p["total_s"], pure["sampling_s"], p["mitsuba_sampling_s"]
        print(f"\n{name}: {w}x{h}, {spp} spp, 2 colourways x 3 lights: {total:.1f} s; Mitsuba's "
              f"sampling of the same renders alone {sampling:.1f} s: total / sampling "
              f"{total / sampling:.2f}x (in the run its sampling took {in_run:.1f} s, "
              f"{in_run / sampling:.2f}x: the cores shared with the previews and checks)")
        for stage, sec in _flat(p["stages"]).items():
            print(f"  {stage:24s} {sec:8.2f} s {100 * sec / total:5.1f} %")
        for part, sec in p.get("overlapped", {}).items():
            print(f"  {'(beside) ' + part:24s} {sec:8.2f} s  in another thread")
        second = total - runs[1]["total_s"]
        second_sampling = pure["second_sampling_s"]
        print(f"  second colourway: {second:.1f} s, its sampling alone {second_sampling:.1f} s "
              f"({second / second_sampling:.2f}x)")
        if "warm-up" in runs:
            print(f"  the first run in the process: {runs['warm-up']['total_s']:.1f} s "
                  "(one colourway)")
        figures.append({"product": name, "size": [w, h], "spp": spp, "total_s": total,
                        "mitsuba_sampling_s": sampling,
                        "total_over_sampling": round(total / sampling, 2),
                        "second_colourway_s": round(second, 2),
                        "second_colourway_sampling_s": second_sampling,
                        "second_over_sampling": round(second / second_sampling, 2),
                        "sampling_in_run_s": in_run,
                        "second_sampling_in_run_s": round(
                            in_run - runs[1]["mitsuba_sampling_s"], 3),
                        "pure_scene_updates_s": pure["scene_s"],
                        **({"first_run_s": runs["warm-up"]["total_s"]}
                           if "warm-up" in runs else {}),
                        "load_average": {"before": load, "after": load_average()},
                        "stages": p["stages"], "overlapped": p.get("overlapped", {}),
                        "crossval": routes})
    return figures


def routes(w: int, h: int, spp: int, out: str | None) -> dict:
    """Every route's error on the shoe's knit (masked)."""
    from showroom.pipeline.options import ProductOptions
    from showroom.pipeline.product import run_product

    work = Path(tempfile.mkdtemp(prefix="bench-product-"))
    shoe = shared("materials-variants-shoe", "glTF")
    if shoe:
        product, kw = shoe / "MaterialsVariantsShoe.gltf", {
            "variant": "beach", "mask": knit_mask(shoe, work / "knit.png")}
        label = "shoe (Beach knit, masked)"
    else:
        product, kw, label = "cushion", {}, "generated cushion"
    folder = Path(out) if out else work / "product"
    t = time.perf_counter()
    res = run_product(product, folder, ProductOptions(
        colourways=COLOURWAYS, illuminants=["D65", "A", "FL11"], size=(w, h), spp=spp, **kw),
        progress=True)
    wall = time.perf_counter() - t
    print(f"{label}: {w}x{h}, {spp} spp, whole command {wall:.1f} s; product covers "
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
    return {"product": label, "size": [w, h], "spp": spp, "wall_s": round(wall, 1),
            "frame": res["frame"], "colourways": res["colourways"], "crossval": [
                {k: r.get(k) for k in (*ROUTE_KEYS, "why", "metamer_mismatch")}
                for r in res["crossval"]]}


def main(argv=None) -> int:
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--size", default=None, help="WxH (default 128x96; --routes 256x256)")
    ap.add_argument("--spp", type=int, default=None, help="default 16 (--routes 64)")
    ap.add_argument("--products", default="shoe,sofa,chair",
                    help="comma-separated, of shoe, sofa, chair (default all three)")
    ap.add_argument("--repeat", type=int, default=2,
                    help="runs of one and of two colourways per product, the fastest kept")
    ap.add_argument("--routes", action="store_true",
                    help="every route's error on the shoe's knit instead (product_routes.json)")
    ap.add_argument("--out", help="--routes: keep the product folder here")
    ap.add_argument("--name", default="product",
                    help="the results file, benchmarks/results/NAME.json (default product; "
                         "another size or sample count: e.g. product_192)")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in (args.size or ("256x256" if args.routes else "128x96")).split("x"))
    spp = args.spp or (64 if args.routes else 16)
    if args.routes:
        write_results("product_routes", routes(w, h, spp, args.out))
        return 0
    figures = profile(w, h, spp, Path(tempfile.mkdtemp(prefix="bench-product-")),
                      [n.strip() for n in args.products.split(",")], args.repeat)
    write_results(args.name, figures)  # type: ignore[arg-type]  # figures: a list of records
    return 0


if __name__ == "__main__":
    sys.exit(main())
