"""``showroom analyse IMAGE [--mask M] [--json] [--plots DIR]``: texture analysis (§6.3).

Prints the statistics, channel–luminance correlations, texture strength W_Y (6.5) and NGTDM
features of an image (or the region of a mask) in 8-bit code values of its encoded RGB, and
writes the histogram and correlation plots.  A constant image has no texture to analyse and is
an input error (exit status 2), as for ``recolour``.
"""

from __future__ import annotations

import logging
from pathlib import Path

from ..errors import InputError
from ..io.images import read_image, read_mask
from ..texture.analysis import DEFAULT_LEVELS, DEFAULT_SMOOTHING, analyse_texture
from ..texture.ngtdm import NEIGHBOURHOODS
from ..texture.plots import PLOT_NAMES, write_texture_plots
from .common import add_json_argument, check_output, print_json

log = logging.getLogger("showroom")


DESCRIPTION = """
Analyse the texture of a fabric image in 8-bit code values of its sRGB-encoded RGB: mean and σ
per channel and of Y (6.2), correlation of each channel's deviation with the luminance deviation
(Fig. 6.4), histograms (Fig. 6.3), texture strength W_Y (6.5) and the NGTDM features of Amadasun
& King (1989).
"""


def add_arguments(p) -> None:
    p.add_argument("image", metavar="IMAGE", help="PNG, TIFF, JPEG or EXR")
    p.add_argument("--mask", help="mask image, white = analyse")
    add_json_argument(p, "print one JSON object")
    p.add_argument("--plots", metavar="DIR", help="write histograms.png and correlation.png here")
    p.add_argument("--bins", type=int, default=256, help="histogram bins (default 256)")
    p.add_argument("--smoothing", type=float, default=DEFAULT_SMOOTHING,
                   help=f"σ in bins of the Gaussian smoothing the luminance histogram for W_Y "
                        f"(default {DEFAULT_SMOOTHING:g}; 0 = none)")
    p.add_argument("--levels", type=int, default=DEFAULT_LEVELS,
                   help=f"NGTDM grey levels over [0, 255] (default {DEFAULT_LEVELS})")
    p.add_argument("--distance", "-d", type=int, default=1,
                   help="NGTDM neighbourhood size d, window (2d+1)^2 (default 1)")
    p.add_argument("--neighbourhood", choices=NEIGHBOURHOODS, default="full",
                   help="NGTDM windows: full (Amadasun & King) or partial (IBSI, pyradiomics)")


def _fmt(v, spec=".4g") -> str:
    return "undefined" if v is None else format(v, spec)


def _summary(path, colour, d: dict, plots) -> str:
    ts = d["texture_strength"]
    lines = [
        f"{path}: {d['pixels']} pixels, {colour}; values in 8-bit code values",
        "  mean    " + "  ".join(f"{k} {d['mean'][k]:7.2f}" for k in ("R", "G", "B", "Y")),
        "  std     " + "  ".join(f"{k} {d['std'][k]:7.2f}" for k in ("R", "G", "B", "Y")),
        "  r(ΔV,ΔY) " + "  ".join(f"{k} {_fmt(d['correlation'][k], '.3f')}" for k in "RGB"),
        f"  W_Y (6.5) = {ts['W_Y']:.2f}  (Y_L {ts['Y_L']:.2f}, Y_R {ts['Y_R']:.2f}; "
        f"{len(d['histograms']['Y']['counts'])} bins, Gaussian smoothing "
        f"σ = {ts['smoothing']['sigma_bins']:g} bins, outermost half-maximum crossings)",
    ]
    n = d["ngtdm"]
    if n is not None:
        lines.append(
            f"  NGTDM ({n['grey_levels']} levels, d = {n['d']}, {n['neighbourhood']} "
            f"neighbourhoods, {n['valid_pixels']} pixels): "
            + ", ".join(f"{k} {_fmt(n[k])}" for k in
                        ("coarseness", "contrast", "busyness", "complexity", "strength"))
        )
    lines.append(f"  as a target: --target {d['mean_target']} (the mean colour above)")
    lines += [f"  note: {t}" for t in d["notes"]]
    lines += [f"  plot: {p}" for p in plots]
    return "\n".join(lines)


def run(args) -> int:

    image = read_image(args.image)
    mask = read_mask(args.mask, image.shape) if args.mask is not None else None
    try:
        analysis = analyse_texture(
            image.encoded_rgb(), mask, bins=args.bins, smoothing=args.smoothing,
            levels=args.levels, d=args.distance, neighbourhood=args.neighbourhood,
        )
    except InputError as exc:
        raise exc.with_path(args.image)
    if analysis.constant:
        raise InputError(
            "the image (or masked region) is constant (σ_Y = 0): it has no texture to analyse",
            args.image,
        )
    if image.assumed:
        log.warning("%s: %s", args.image, image.colour_note())
    plots = []
    if args.plots is not None:
        for name in PLOT_NAMES:
            check_output(Path(args.plots) / name, [args.image, args.mask])
        plots = write_texture_plots(analysis, args.plots)
    result = analysis.to_dict()
    # The mean in the form --target takes (recolour, transfer --body): 8-bit values with decimals.
    result["mean_target"] = "srgb255:" + ",".join(f"{result['mean'][k]:.2f}" for k in "RGB")
    if args.json:
        print_json({"input": str(args.image), "mask": args.mask, "colour": image.colour_note(),
                    **result, "plots": [str(p) for p in plots]})
    else:
        print(_summary(args.image, image.colour_note(), result, plots))
    return 0
