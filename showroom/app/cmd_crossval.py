"""``showroom crossval``: the image pipeline against physical renders (docs/architecture.md §Cross-validation).

Four experiments (:mod:`showroom.validate.crossval`): the cups of the chapter's Table 6.3, the
illuminant what-if (D65 → A, FL11), the 2-D mapping of one weave in two dyes, and the renderer's
own colorimetry.  ``--json`` prints one object (``cups.offdiag_mean``, ``cups.offdiag_max``,
``cups.noise_floor``, ``patches.max_dE00`` and the rest); ``--report DIR`` writes an HTML report
with images, ΔE maps, tables and a plot, built beside DIR and renamed into place, so an interrupted
run leaves no half-written report; an existing DIR is replaced only if crossval wrote it.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ..io.atomic import replaced_folder
from ..pipeline.options import ProductOptions
from ..pipeline.product import run_product
from ..validate.crossval import run_crossval, settings_for
from ..validate.crossval_report import write_report
from .cmd_product import add_illuminants_argument, illuminants
from .common import add_json_argument, add_mitsuba_variant_argument, parse_size, print_json

MARKER = ".showroom-crossval"


DESCRIPTION = """
Cups (Table 6.3), the illuminant what-if, the 2-D mapping and the renderer's colorimetry against
Mitsuba 3 renders. The default renders each picture once (its noise floor from its own two
half-sample halves) and only the window around the cup: about 140 s of CPU, under 3 minutes on 2
free cores, once the yarn stacks are cached; the first run renders them too (about 150 s of CPU
more, kept in ~/.cache/showroom/yarn). A line per case on stderr gives the time so far and an
estimate of the time left. --full renders as crossval used to (about 310 s of CPU, the same
noise floor).
"""


def add_arguments(p) -> None:
    p.add_argument("source", nargs="?", metavar="SCENE|PRODUCT",
                   help="cross-validate this product or scene instead of the built-in "
                   "experiments: a GLB/glTF product's KHR_materials_variants (or a scene's "
                   "textured part) under --illuminant, every route against the physical render "
                   "(as showroom product does; report in --report DIR, default out/crossval-NAME)")
    add_illuminants_argument(p, "with SCENE|PRODUCT: ")
    p.add_argument("--mask", metavar="MASK", help="with SCENE|PRODUCT: the region in texture "
                   "space to measure (default the whole part)")
    p.add_argument("--part", help="with SCENE|PRODUCT: the part (default its only textured one)")
    add_json_argument(p, "print the results as one JSON object")
    p.add_argument("--report", metavar="DIR", help="write an HTML report into DIR")
    p.add_argument("--size", metavar="WxH", help="size of the cup renders (default 192x192; "
                   "only the window around the cup is rendered)")
    p.add_argument("--spp", type=int, help="samples per pixel of the cup renders (default 1024)")
    p.add_argument("--bin", type=int, dest="binning", metavar="N",
                   help="compare NxN-binned pixels (default 2)")
    p.add_argument("--seed", type=int, help="render seed (default 0; with --full the noise floor "
                   "renders seed+1)")
    add_mitsuba_variant_argument(p)
    preset = p.add_mutually_exclusive_group()
    preset.add_argument("--quick", action="store_true",
                        help="tiny renders (seconds): structure and coarse numbers only")
    preset.add_argument("--full", action="store_true",
                        help="the renders as they used to be made: whole frames, and a second "
                        "full render of every target at another seed for the noise floor "
                        "(the default takes the floor from each render's two half-sample "
                        "halves instead, the same samples per pixel)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress lines on stderr (default: one line per case with its "
                   "time, the time so far and an estimate of the time left)")


def _headline(s: dict) -> str:
    import numpy as np

    c, p = s["cups"], s["patches"]
    lines = [
        f"cups ({c['region']} wall, ΔE94, {c['binning']}x{c['binning']}-binned): off-diagonal "
        f"mean {c['offdiag_mean']:.3f}, max {c['offdiag_max']:.3f}; noise floor "
        f"{c['noise_floor']:.3f}; goal {'met' if c['goal_met'] else 'not met'}",
    ]
    for name, v in c["variants"].items():
        if name != c["region"]:
            lines.append(f"  region {name}: off-diagonal mean {v['offdiag_mean']:.3f}, max "
                         f"{v['offdiag_max']:.3f}, noise floor {v['noise_floor']:.3f}")
    for col, e in s["whatif"]["colourways"].items():
        for tgt, r in e.items():
            parts = ", ".join(f"{m} {v['body']:.2f}" for m, v in r["methods"].items()
                              if m != "none")
            lines.append(f"what-if {col} D65->{tgt} (ΔE00, body): {parts}")
    f = s["fabric"]
    for tgt, e in f["targets"].items():
        parts = ", ".join(f"{m} {v['dE00']:.2f}" for m, v in e["methods"].items())
        lines.append(f"2-D β = 0 sanity check, {f['weave']} {f['source']}->{tgt} (ΔE00): "
                     f"{parts}; noise floor {e['noise_floor']['dE00']:.2f}")
    y = s.get("yarn")
    if y:
        parts = ", ".join(f"{m} {v['mean_dE00']:.2f}" for m, v in y["summary"]["methods"].items())
        floor = np.mean([e["noise_floor"]["dE00"] for c in y["cases"].values()
                         for e in c["targets"].values()])
        lines.append(f"yarn-level renders ({len(y['cases'])} fabric x lighting cases, "
                     f"{y['source']} -> {', '.join(next(iter(y['cases'].values()))['targets'])}),"
                     f" mean ΔE00: {parts}; noise floor {floor:.2f}")
    lines.append(f"patches (A, D65, FL11): max ΔE00 {p['max_dE00']:.3f}")
    return "\n".join(lines)


def run(args) -> int:

    if args.source is not None:
        return _run_source(args)
    for flag in ("illuminant", "mask", "part"):
        if getattr(args, flag) is not None:
            raise InputError(f"--{flag} needs a SCENE|PRODUCT to cross-validate")
    overrides = {"spp": args.spp, "binning": args.binning, "variant": args.mitsuba_variant}
    if args.size is not None:
        overrides["size"] = parse_size(args.size)
    if args.seed is not None:
        overrides["seed"], overrides["noise_seed"] = args.seed, args.seed + 1
    settings = settings_for(quick=args.quick, full=args.full, **overrides)
    out = Path(args.report) if args.report else None
    if out is None:
        result = run_crossval(settings, progress=not args.quiet)
    else:
        with replaced_folder(out, MARKER, "showroom crossval", "--report") as work:
            result = run_crossval(settings, progress=not args.quiet)
            write_report(result, work)
    if args.json:
        print_json(result.summary)
    else:
        print(_headline(result.summary))
        if out is not None:
            print(f"report: {out / 'index.html'}")
    return 0


def _run_source(args) -> int:
    """``crossval SCENE|PRODUCT``: the product flow's routes on the product's own colourways."""
    import re


    size = (parse_size(args.size) if args.size else None) or (256, 192)
    name = re.sub(r"[^A-Za-z0-9._-]+", "-", Path(args.source).stem).strip("-") or "product"
    out = Path(args.report) if args.report else Path("out") / f"crossval-{name}"
    options = ProductOptions(part=args.part, mask=args.mask, colourways="variants",
                             illuminants=illuminants(args), size=size,
                             spp=args.spp or 64, seed=args.seed or 0,
                             mitsuba_variant=args.mitsuba_variant)
    results = run_product(args.source, out, options)
    if args.json:
        print_json(results)
        return 0
    print(f"{out}/index.html: {results['product']['name']}, "
          f"{len(results['colourways'])} variant(s) x {len(results['settings']['illuminants'])} "
          f"illuminant(s)")
    for r in results["crossval"]:
        if r["dE00_mean"] is None:
            continue
        print(f"  {r['colourway']:>10s} {r['illuminant']:>5s} {r['route']:>9s}: mean "
              f"{r['dE00_mean']:.2f} p95 {r['dE00_p95']:.2f} dE00 (noise floor "
              f"{r['noise_floor']:.2f})")
    return 0
