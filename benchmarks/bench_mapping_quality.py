"""Which 2-D mapping method: the chapter's protocols on real and generated fabrics.

a. Self-reproduction (target = the image's own mean): mean pixel ΔE*ab per method, on
   ../shared/data/clearcoat-wicker/wicker_basecolor.png and on the project's generated weaves,
   beside the best possible luminance-only predictor (E[channel | Y], the floor of (6.3)/(6.4)).
b. Cross-colour prediction on ../shared/data/materials-variants-shoe: one knit in three
   colourways; the knit region (L* > 40 and a* > 6 in Beach, b* < −20 in Midnight, eroded 6 px);
   each ordered pair maps the source region to the target's mean colour there and is compared
   pixel-wise with the target; an affine RGB fit that sees the target pixels is the reference.

CIELAB of the sRGB values with the sRGB reference (D65, 2°).  Run: .venv/bin/python
benchmarks/bench_mapping_quality.py [--json FILE]

The figures go to benchmarks/results/mapping_quality.json and, per method, into the package's
table showroom/texture/mapping_quality.py (generated here; ``showroom recolour`` prints the chosen
method's line of it), unless ``--no-package``.
"""

from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import numpy as np

from common import bench_parser, shared, write_results
from showroom.colour.difference import delta_E
from showroom.colour.encoding import srgb_decode
from showroom.colour.spaces import srgb_to_Lab
from showroom.io.images import read_image
from showroom.shading import luma_601
from showroom.texture.mapping import MAPPING_METHODS, map_pixels


def mean_dE(pred, ref):
    return float(delta_E(srgb_to_Lab(np.clip(pred, 0, 1)), srgb_to_Lab(ref), "76").mean())


def luminance_floor(px, bins=256):
    """The best predictor of each channel from Y alone: its mean within each Y bin."""
    y = luma_601(px)
    idx = np.clip((y * (bins - 1)).round().astype(int), 0, bins - 1)
    counts = np.bincount(idx, minlength=bins)
    out = np.empty_like(px)
    for n in range(3):
        sums = np.bincount(idx, weights=px[:, n], minlength=bins)
        out[:, n] = (sums / np.maximum(counts, 1))[idx]
    return out


def self_reproduction(px):
    row = {}
    for name, m in MAPPING_METHODS.items():
        t_enc, t_lin = px.mean(0), srgb_decode(px).mean(0)
        params = {"sigma": px.std(0)} if name == "scaled" else {}
        row[name] = mean_dE(map_pixels(px, name, t_enc, t_lin, **params), px)
    row["scaled (σ_n/σ_Y = S_n/Ȳ)"] = mean_dE(map_pixels(px, "scaled", px.mean(0)), px)
    row["luminance-only floor"] = mean_dE(luminance_floor(px), px)
    return row


def cross_colour(src, dst):
    row = {}
    t_enc, t_lin = dst.mean(0), srgb_decode(dst).mean(0)
    for name in MAPPING_METHODS:
        row[name] = mean_dE(map_pixels(src, name, t_enc, t_lin), dst)
    row["scaled, σ_n of the target"] = mean_dE(map_pixels(src, "scaled", t_enc, sigma=dst.std(0)), dst)
    X = np.c_[src, np.ones(len(src))]
    coef, *_ = np.linalg.lstsq(X, dst, rcond=None)
    row["affine fit that sees the target (reference)"] = mean_dE(X @ coef, dst)
    return row


def shoe_region(lab):
    from scipy.ndimage import binary_erosion

    region = (lab["Beach"][..., 0] > 40) & (lab["Beach"][..., 1] > 6) & (lab["Midnight"][..., 2] < -20)
    return binary_erosion(region, iterations=6)


def print_table(title, rows):
    names = list(next(iter(rows.values())))
    print(f"\n{title}")
    width = max(len(n) for n in names) + 2
    print(" " * width + "".join(f"{k:>20s}" for k in rows))
    for n in names:
        print(f"{n:<{width}s}" + "".join(f"{rows[k][n]:>20.3f}" for k in rows))


def main(argv=None):
    ap = bench_parser(__doc__)
    ap.add_argument("--size", type=int, default=512, help="generated weave size")
    ap.add_argument("--no-package", action="store_true",
                    help="do not regenerate showroom/texture/mapping_quality.py")
    args = ap.parse_args(argv)
    results = {"self_reproduction": {}, "cross_colour": {}}

    wicker = shared("clearcoat-wicker", "wicker_basecolor.png")
    if wicker:
        results["self_reproduction"]["wicker"] = self_reproduction(
            read_image(wicker).encoded_rgb().reshape(-1, 3))
    else:
        print("../shared/data/clearcoat-wicker absent: wicker skipped", file=sys.stderr)
    try:
        from showroom.assets.weave_patterns import WEAVES
        from showroom.assets.weaves import render_swatch
        from showroom.assets.weave_surface import weave_maps
        from showroom.io.targets import parse_target

        dye = parse_target("lab:45,25,15").linear_srgb()
        for name in WEAVES:
            maps = weave_maps(name, size=(args.size, args.size), seed=0)
            px = render_swatch(maps, dye).reshape(-1, 3)
            results["self_reproduction"][f"weave {name}"] = self_reproduction(px)
    except ImportError:
        print("weave generator not available: generated weaves skipped", file=sys.stderr)
    print_table("a. self-reproduction, mean ΔE*ab (target = the image's own mean)",
                results["self_reproduction"])

    shoe = shared("materials-variants-shoe", "glTF")
    if shoe:
        names = ["Beach", "Midnight", "Street"]
        enc = {k: read_image(shoe / f"diffuse{k}.jpg").encoded_rgb() for k in names}
        lab = {k: srgb_to_Lab(v) for k, v in enc.items()}
        region = shoe_region(lab)
        results["region_pixels"] = int(region.sum())
        for a, b in itertools.permutations(names, 2):
            results["cross_colour"][f"{a}→{b}"] = cross_colour(enc[a][region], enc[b][region])
        print_table(f"b. cross-colour prediction on the shoe knit ({region.sum()} px), mean ΔE*ab",
                    results["cross_colour"])
    else:
        print("../shared/data/materials-variants-shoe absent: cross-colour skipped", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2, ensure_ascii=False)
    record = write_results("mapping_quality", results)
    if not args.no_package and "wicker" in results["self_reproduction"] and results["cross_colour"]:
        write_package_table(record, results)


PACKAGE_TABLE = Path(__file__).resolve().parents[1] / "showroom" / "texture" / "mapping_quality.py"


def package_table(results: dict) -> dict:
    """Per method: the figures ``showroom recolour`` reports (mean pixel ΔE*ab)."""
    table = {}
    for name in MAPPING_METHODS:
        table[name] = {
            "wicker_self_reproduction": round(results["self_reproduction"]["wicker"][name], 4),
            "weave_self_reproduction": {
                k.removeprefix("weave "): round(v[name], 4)
                for k, v in results["self_reproduction"].items() if k.startswith("weave ")},
            "shoe_cross_colour": {k: round(v[name], 4) for k, v in results["cross_colour"].items()},
        }
    return table


def write_package_table(record_path, results: dict) -> None:
    record = json.loads(Path(record_path).read_text())
    table = package_table(results)
    text = (
        '"""Measured accuracy of each 2-D mapping method (generated: do not edit).\n\n'
        "Written by benchmarks/bench_mapping_quality.py from benchmarks/results/"
        "mapping_quality.json\n"
        f"(commit {record['commit']}, {record['date']}).  Mean pixel ΔE*ab, CIELAB of the sRGB "
        "values (D65, 2°):\n"
        "self-reproduction (target = the image's own mean) of ../shared/data/clearcoat-wicker's "
        "base colour\nand of the generated weaves; cross-colour prediction between the "
        "colourways of the\nmaterials-variants-shoe knit (source region mapped to the target's "
        'mean, compared pixel-wise).\n"""\n\n'
        f"SOURCE = {{'benchmark': 'benchmarks/bench_mapping_quality.py', "
        f"'commit': {record['commit']!r}, 'date': {record['date']!r}, "
        f"'shoe_region_pixels': {results.get('region_pixels')!r}}}\n\n"
        f"MEASURED = {json.dumps(table, indent=4, ensure_ascii=False)}\n"
    )
    tmp = PACKAGE_TABLE.with_name(f".{PACKAGE_TABLE.name}.partial")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(PACKAGE_TABLE)
    print(f"package table: showroom/texture/{PACKAGE_TABLE.name}")


if __name__ == "__main__":
    main()
