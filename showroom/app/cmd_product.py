"""``showroom product PRODUCT -o OUTDIR``: a fabric photograph on a 3-D product, rendered under
several lights, every picture cross-validated (:mod:`showroom.pipeline.product`)."""

from __future__ import annotations

import logging
import sys

from ..assets.products import GENERATED_PRODUCTS
from ..errors import InputError
from ..pipeline.options import DEFAULT_ILLUMINANTS, DEFAULT_SIZE, DEFAULT_SPP, ProductOptions
from ..pipeline.product import run_product
from .common import add_json_argument, add_mapping_method_argument, parse_size, print_json

log = logging.getLogger("showroom")


DESCRIPTION = f"""
Put a product (GLB/glTF, a scene file, or a generated product: {', '.join(GENERATED_PRODUCTS)})
on the studio stage, recolour its fabric part's texture (or a photo tiled over it; of a part
without a texture, its material's colour) for every colourway, render every colourway x
illuminant physically (Mitsuba, spectral) and as a preview (pyrender), and measure the preview, a
photo-only recolour and an image-only relight against the physical renders over the renderer's
own mask of the recoloured region. Writes renders, masks, delta-E maps, product.glb (one variant
per colourway), index.html and results.json.
"""


def add_arguments(p) -> None:
    p.add_argument("product", metavar="PRODUCT",
                   help=f"a .glb/.gltf or .toml file, or one of: {', '.join(GENERATED_PRODUCTS)}")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="output folder")
    p.add_argument("--part", help="the part to dress: a glTF material or mesh name (default: "
                   "the product's only textured part, else the one part its variants recolour "
                   "or its one fabric part)")
    p.add_argument("--variant", help="start from this KHR_materials_variants variant")
    p.add_argument("--photo", metavar="IMAGE", help="a fabric photo or scan to put on the part "
                   "(default: the part's own base-colour texture)")
    p.add_argument("--tile-size", type=float, metavar="METRES",
                   help="with --photo: the photo covers this many metres of the part (default: "
                   "once over the part's texture placement)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--region", type=int, metavar="N", help="recolour region N as `showroom "
                   "regions PRODUCT` (with the same --variant) numbers it")
    g.add_argument("--region-mask", "--mask", dest="mask", metavar="MASK", help="the "
                   "recoloured region in texture space (an image of the texture's size; white = "
                   "recolour), e.g. a region_NN.png of `showroom regions`")
    g.add_argument("--regions", choices=["auto", "whole"], help="auto: of a glTF product, the "
                   "fabric its own cues give (its variants, UV charts, texture statistics, "
                   "parts; see `showroom regions`), the default for a glTF product's own "
                   "texture; of other products, the largest region of an automatic "
                   "segmentation of the texture. whole: the whole texture, the default for "
                   "other products and a --photo")
    p.add_argument("--colourway", "-c", action="append", default=[], metavar="NAME=COLOUR",
                   help="a colourway (repeatable): every form --target takes, e.g. "
                   "navy=lab:25,2,-25, sage=#8fa382, dye=spectrum:dye.csv")
    add_illuminants_argument(p)
    p.add_argument("--size", metavar="WxH", default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}",
                   help=f"render size (default {DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]})")
    p.add_argument("--spp", type=int, default=DEFAULT_SPP,
                   help=f"samples per pixel of the physical renders (default {DEFAULT_SPP})")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    add_mapping_method_argument(p)
    p.add_argument("--preview-only", action="store_true",
                   help="previews only: no physical render, so no cross-validation")
    add_json_argument(p, "print results.json")


def add_illuminants_argument(p, note: str = "") -> None:
    """``--illuminant LIST``: the lights of a product run (``product``, ``crossval PRODUCT``),
    read by :func:`illuminants`; ``note`` opens the help."""
    p.add_argument("--illuminant", action="append", metavar="LIST",
                   help=f"{note}illuminants, comma-separated or repeated: CIE names or SPD files "
                   f"(default {','.join(DEFAULT_ILLUMINANTS)})")


def illuminants(args) -> list[str]:
    """The ``--illuminant`` values given, else the product flow's defaults."""
    return args.illuminant or list(DEFAULT_ILLUMINANTS)


def run(args) -> int:

    size = parse_size(args.size)
    assert size is not None  # the option has a default
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: must not be negative")
    options = ProductOptions(
        part=args.part, photo=args.photo, tile_size=args.tile_size, mask=args.mask,
        regions=args.regions, region=args.region, colourways=args.colourway,
        illuminants=illuminants(args), size=size, spp=args.spp,
        method=args.method, preview_only=args.preview_only, variant=args.variant,
        seed=args.seed)
    results = run_product(args.product, args.output, options,
                          progress=None if not args.verbose else True)
    # which region was recoloured and why, one line in the log (the report says it too)
    print(f"region: {results['product']['region']}", file=sys.stderr)
    if args.json:
        print_json(results)
        return 0
    s = results["settings"]
    sampling = "previews only" if s["spp"] is None else f"{s['spp']} spp"
    print(f"{args.output}: {results['product']['name']} part {results['product']['part']}, "
          f"{len(results['colourways'])} colourway(s) x {len(s['illuminants'])} illuminant(s), "
          f"{s['size'][0]}x{s['size'][1]}, {sampling}, {results['seconds']:.0f} s; "
          f"product covers {100 * results['frame']['product_share']:.0f} % of the frame")
    if s["spp"] is not None and s["spp"] != s["spp_requested"]:
        print(f"  sampling: {s['sampler']}")
    for name, cw in results["colourways"].items():
        gamut = ("" if cw.get("in_srgb_gamut", True) else
                 f" (target outside sRGB, clipped into it: {cw['gamut_clip_dE00']:.2f} dE00)")
        if cw.get("factor") is not None:  # a part whose colour is its material's factor
            print(f"  {name}: colour factor {', '.join(f'{v:.4f}' for v in cw['factor'])} "
                  f"(linear sRGB), its dye vs target {cw['mean_dE00_vs_target']:.2f} dE00{gamut}")
            continue
        print(f"  {name}: texture mean vs target {cw['mean_dE00_vs_target']:.2f} dE00 of the "
              f"means{gamut}, {cw['clipped_texels']} texel(s) clipped")
    if results["crossval"]:
        print(f"  CIEDE2000 against the physical render over {results['frame']['region_pixels']} "
              "region pixels: per-pixel mean and p95, and of the region means")
    for r in results["crossval"]:
        floor = r["noise_floor"]
        print(f"  {r['colourway']:>10s} {r['illuminant']:>5s} {r['route']:>9s}: mean "
              f"{r['dE00_mean']:.2f} p95 {r['dE00_p95']:.2f}, of the means "
              f"{r['dE00_of_means']:.2f} dE00 (noise floor {floor:.2f})"
              if r["dE00_mean"] is not None else
              f"  {r['colourway']} {r['illuminant']} {r['route']}: region not visible")
        w = r.get("whatif")
        if w:  # the what-if of the region's mean colour (docs/whatif.md)
            print(f"  {'':>10s} {'':>5s} {'what-if':>9s}: under {r['illuminant']} likely within "
                  f"±{w['radius_dE00']:.1f} dE00 of the means (measured: "
                  f"{w['dE00_to_physical']:.1f})")
    for note in results["notes"]:
        print(f"note: {note}")
    return 0
