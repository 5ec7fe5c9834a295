"""``showroom demo -o OUT``: the main job on the project's own generated fabrics, as an HTML report.

0. The product flow (:mod:`showroom.pipeline.product`): the generated cushion, whose fabric photograph
   is itself a physical render of a generated weave, in two colourways under D65, A and FL11,
   every picture cross-validated against the physical render; and, where ../shared/data is
   present beside the checkout, the real shoe (its knit masked) the same way.  The report opens
   with these contact sheets.
1. Generate the woven fabrics (plain, twill, satin, rhomb) and their dyed colourways.
2. Analyse each source swatch: histograms, correlations, W_Y (6.5), NGTDM.
3. Recolour each weave's source colourway to every other colourway by every mapping method and
   compare with the generated swatch of that colourway (ΔE*ab, ΔE00, S-CIELAB), and run the
   chapter's self-reproduction protocol (target = the image's own mean).
4. Write OUT/index.html with the images, ΔE maps, plots and tables, and OUT/results.json.

The folder is built beside OUT and renamed into place at the end, so an interrupted demo leaves
no half-written report; an existing OUT is replaced only if an earlier demo wrote it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from ..assets.weaves import COLOURWAYS, generate_assets
from ..colour.spaces import srgb_to_Lab
from ..errors import InputError
from ..io.atomic import replaced_folder
from ..io.images import read_image, write_image, write_mask
from ..io.jsonio import write_json
from ..io.report import Report
from ..io.targets import parse_target
from ..pipeline.options import DEFAULT_ILLUMINANTS, ProductOptions
from ..pipeline.product import run_product
from ..texture.analysis import analyse_texture
from ..texture.engine import recolour_image
from ..texture.mapping import DEFAULT_METHOD, MAPPING_METHODS
from ..texture.plots import write_texture_plots
from ..validate.compare import compare_images, compare_with_map, write_delta_e_map
from .common import parse_size, progress, square_size

MARKER = ".showroom-demo"
SOURCE_COLOURWAY = "madder"


def add_arguments(p) -> None:
    p.add_argument("-o", "--output", default="out/demo", help="report folder (default out/demo)")
    p.add_argument("--size", type=square_size, metavar="N", default=256,
                   help="swatch size in pixels, a square (default 256)")
    p.add_argument("--seed", type=int, default=0, help="generator seed (default 0)")
    p.add_argument("--product-size", default="160x120", metavar="WxH",
                   help="render size of the product section (default 160x120)")
    p.add_argument("--product-spp", type=int, default=16,
                   help="samples per pixel of the product renders (default 16)")
    p.add_argument("--products", default="cushion,shoe", metavar="LIST",
                   help="products of the 3-D section (default cushion,shoe; the shoe only where "
                   "../shared/data is present beside the checkout); 'none' skips the section")


# The demo's colourways for the products (CIELAB D65/10°): a deep navy and a sage.
PRODUCT_COLOURWAYS = {"navy": "lab:25,2,-25", "sage": "lab:62,-12,10"}
SHARED_DATA = Path(__file__).resolve().parents[3] / "shared" / "data"


def shoe_knit_mask(folder: Path, out: Path) -> Path:
    """The shoe's knit region in texture space: where the Beach colourway has L* > 40 and
    a* > 6 and Midnight b* < −20 (the knit is the only part that differs between them), eroded
    6 texels."""
    from scipy.ndimage import binary_erosion


    lab = {k: srgb_to_Lab(read_image(folder / f"diffuse{k}.jpg").encoded_rgb())
           for k in ("Beach", "Midnight")}
    region = ((lab["Beach"][..., 0] > 40) & (lab["Beach"][..., 1] > 6)
              & (lab["Midnight"][..., 2] < -20))
    return write_mask(out, binary_erosion(region, iterations=6))


def _products(work: Path, args, report, wanted) -> dict:

    size = parse_size(args.product_size)
    assert size is not None  # the option has a default
    jobs: list[tuple[str, str | Path, dict[str, Any]]] = (
        [("cushion", "cushion", {})] if "cushion" in wanted else [])
    shoe = SHARED_DATA / "materials-variants-shoe" / "glTF"
    if "shoe" in wanted and (shoe / "MaterialsVariantsShoe.gltf").is_file():
        # the region the product's own cues give (docs/regions.md), as a user would run it
        jobs.append(("shoe", shoe / "MaterialsVariantsShoe.gltf",
                     {"variant": "beach", "regions": "auto"}))
    out = {}
    report.heading("3-D products: colourways × illuminants, every picture with its error")
    report.paragraph(
        "Each product is put on the studio stage, its fabric part recoloured per colourway by "
        "the default 2-D mapping, rendered physically (Mitsuba, spectral) and as a preview "
        "(pyrender) under D65, A and FL11, and cross-validated over the renderer's own mask of "
        "the recoloured region: the preview, a photo-only recolour of the original's D65 render "
        "and an image-only relight of the D65 render, each against the physical render, beside "
        "the render's Monte-Carlo noise floor. The cushion's fabric photograph is itself a "
        "physical render of a generated twill.")
    for label, product, kw in jobs:
        options = ProductOptions(colourways=PRODUCT_COLOURWAYS,
                                 illuminants=list(DEFAULT_ILLUMINANTS), size=size,
                                 spp=args.product_spp, assets=work / "assets-product", **kw)
        res = run_product(product, work / "product" / label, options, progress=False)
        out[label] = res
        report.heading(label, 3)
        report.link(f"{label}: the whole contact sheet (previews, ΔE maps, product.glb)",
                    f"product/{label}/index.html")
        figs = [(work / "product" / label / r["png"], f"{r['colourway']} under "
                 f"{r['illuminant']} (physical)") for r in res["renders"] if "png" in r]
        report.figures(figs)
        rows = [[r["colourway"], r["illuminant"], r["route"], r["dE00_mean"], r["dE00_p95"],
                 r["noise_floor"]] for r in res["crossval"]]
        report.table(["colourway", "illuminant", "route", "mean ΔE00", "p95 ΔE00",
                      "noise floor"], rows, best_col_min=False)
    return out


def run(args) -> int:

    if args.size < 64 or args.size > 4096:
        raise InputError(f"--size {args.size}: choose 64 to 4096 pixels")
    out = Path(args.output)
    t0 = time.perf_counter()
    with replaced_folder(out, MARKER, "showroom demo", "-o") as work:
        assets = work / "assets"
        generate_assets(assets, size=args.size, seed=args.seed)
        manifest = json.loads((assets / "manifest.json").read_text())
        weaves = list(manifest["weaves"])
        targets = [c for c in COLOURWAYS if c != SOURCE_COLOURWAY]
        results = {"size": args.size, "seed": args.seed, "source_colourway": SOURCE_COLOURWAY,
                   "colourways": COLOURWAYS, "default_method": DEFAULT_METHOD, "weaves": {}}
        report = Report("showroom demo: products and fabrics in colourways, with their errors",
                        work)
        wanted = [x.strip() for x in args.products.split(",") if x.strip()]
        unknown = set(wanted) - {"cushion", "shoe", "none"}
        if unknown:
            raise InputError(f"--products: unknown {', '.join(sorted(unknown))}; choose from "
                             "cushion, shoe, none")
        if wanted and wanted != ["none"]:
            results["products"] = _products(work, args, report, wanted)
        report.heading("2-D fabrics: recolouring generated woven fabrics")
        report.paragraph(
            f"Each weave was generated by showroom's own fabric generator ({args.size}×{args.size} "
            f"px, seed {args.seed}) and dyed in four colourways given as CIELAB (D65, 10°). The "
            f"{SOURCE_COLOURWAY} swatch of each weave is recoloured to the other colourways by every "
            "mapping method and compared pixel by pixel with the generated swatch of that colourway. "
            "CIELAB of the sRGB values, D65 and the 2° observer (the sRGB reference)."
        )
        report.paragraph(
            "Caution in reading the tables: the generator's yarn model includes fibre "
            "interreflection (V = g·R^m), so the 'interreflection' method shares the generator's "
            "assumptions here. The measurements that chose the default method are on real "
            "textures: benchmarks/bench_mapping_quality.py, numbers in the README.",
            note=True,
        )
        for weave in progress(weaves, desc="demo"):
            results["weaves"][weave] = _demo_weave(work, assets, weave, targets, report)
        write_json(work / "results.json", results)
        report.paragraph(f"Made in {time.perf_counter() - t0:.1f} s.", note=True)
        report.write()
    print(f"demo report: {out / 'index.html'} ({len(results['weaves'])} weaves, "
          f"{time.perf_counter() - t0:.1f} s)")
    return 0


def _demo_weave(work: Path, assets: Path, weave: str, targets: list[str], report) -> dict:
    """One generated weave: its source swatch recoloured to every other colourway by every
    method and compared with the generated swatch, its self-reproduction and texture analysis,
    added to ``report``; returns the weave's results."""
    src_path = assets / f"{weave}_{SOURCE_COLOURWAY}.png"
    source = read_image(src_path)
    enc = source.encoded_rgb()
    entry: dict[str, Any] = {"analysis": None, "recolour": {}, "self_reproduction": {}}
    ana = analyse_texture(enc)
    plot_dir = work / "plots" / weave
    plots = write_texture_plots(ana, plot_dir)
    entry["analysis"] = ana.to_dict()
    figs = [(src_path, f"{weave}, {SOURCE_COLOURWAY} (source)")]
    rows = []
    for colourway in targets:
        truth_path = assets / f"{weave}_{colourway}.png"
        truth = read_image(truth_path).encoded_rgb()
        target = parse_target(COLOURWAYS[colourway])
        row = [colourway]
        entry["recolour"][colourway] = {}
        for name in MAPPING_METHODS:
            result, rep = recolour_image(source, target, name)
            mapped = result.encoded_rgb()
            if name == DEFAULT_METHOD:
                stats, dE = compare_with_map(truth, mapped, scielab={})
                img_path = work / "images" / f"{weave}_{SOURCE_COLOURWAY}_to_{colourway}.png"
                write_image(img_path, result)
                map_path = work / "maps" / f"{weave}_{colourway}_dE00.png"
                write_delta_e_map(map_path, dE, vmax=5.0,
                                  title=f"ΔE00, {name} vs generated {colourway}")
                figs += [(truth_path, f"{colourway}: generated"),
                         (img_path, f"{colourway}: recoloured ({name})"),
                         (map_path, f"{colourway}: ΔE00 map")]
            else:
                stats = compare_images(truth, mapped)
            entry["recolour"][colourway][name] = {
                "dE76": stats["dE76"], "dE00": stats["dE00"],
                "scielab_dE00": stats.get("scielab", {}).get("dE00"),
                "clipped_pixels": rep["clipped_pixels"],
            }
            row.append(stats["dE76"]["mean"])
        rows.append(row)
    for name in MAPPING_METHODS:
        result, _ = recolour_image(source, parse_target("mean"), name)
        entry["self_reproduction"][name] = compare_images(enc, result.encoded_rgb())["dE76"]
    s = ana.to_dict()
    report.heading(f"{weave}")
    report.figures(figs)
    report.heading("Cross-colourway prediction, mean ΔE*ab against the generated swatch", 3)
    report.table(["target colourway", *MAPPING_METHODS], rows, best_col_min=False)
    report.heading("Self-reproduction (target = own mean), mean ΔE*ab", 3)
    report.table(list(MAPPING_METHODS),
                 [[entry["self_reproduction"][n]["mean"] for n in MAPPING_METHODS]])
    report.heading("Texture analysis of the source", 3)
    report.paragraph(_analysis_line(s))
    report.figures([(p, p.stem) for p in plots], wide=True)
    return entry


def _analysis_line(s: dict) -> str:
    """One sentence of the analysis numbers, tolerant of which keys the analysis offers."""
    parts = []
    ws = s.get("texture_strength") or s.get("W_Y")
    if isinstance(ws, dict):
        w = ws.get("W_Y", ws.get("width"))
        if w is not None:
            parts.append(f"texture strength W_Y = {w:.2f} (8-bit code values)")
    elif isinstance(ws, (int, float)):
        parts.append(f"texture strength W_Y = {ws:.2f}")
    corr = s.get("correlation")
    if isinstance(corr, dict):
        parts.append("correlation with ΔY: " + ", ".join(
            f"{k} {v:.3f}" for k, v in corr.items() if isinstance(v, (int, float))))
    ng = s.get("ngtdm")
    if isinstance(ng, dict):
        parts.append("NGTDM: " + ", ".join(
            f"{k} {v:.4g}" for k, v in ng.items()
            if k in ("coarseness", "contrast", "busyness", "complexity") and isinstance(v, (int, float))))
    return "; ".join(parts) or "see results.json"
