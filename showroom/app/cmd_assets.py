"""``showroom assets [-o assets/generated] [--size N] [--seed S]``: procedural woven fabrics."""

from __future__ import annotations

from ..assets.weaves import generate_assets
from ..errors import InputError
from .common import add_json_argument, print_json, progress, square_size

DEFAULT_FOLDER = "assets/generated"


DESCRIPTION = """
Write deterministic procedural woven fabrics: for each weave a 16-bit height map, an 8-bit
tangent-space normal map, a 16-bit dichromatic alpha map (alpha/2), a 16-bit sheen map and 8-bit
sRGB swatches in named colourways, plus manifest.json.
"""


def add_arguments(p) -> None:
    p.add_argument("-o", "--output", default=DEFAULT_FOLDER,
                   help=f"output folder (default {DEFAULT_FOLDER})")
    p.add_argument("--size", type=square_size, metavar="N", default=512,
                   help="image size in pixels, a square (default 512)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--yarn-px", type=float, default=12.0,
                   help="yarn spacing in pixels, rounded to tile (default 12)")
    p.add_argument("--weave", action="append", metavar="W",
                   help="weave to generate, repeatable: plain, twill[:2/2], satin[:5/2], "
                        "rhomb[:2/2/6] (default all four)")
    add_json_argument(p, "print the list of files as JSON")


def run(args) -> int:
    from pathlib import Path


    if not 8 <= args.size <= 16384:
        raise InputError(f"--size {args.size}: choose 8-16384 pixels")
    if not args.yarn_px > 0:
        raise InputError(f"--yarn-px {args.yarn_px}: must be positive")
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise InputError("is a file; the assets need an output folder", out)
    written = generate_assets(
        out, size=args.size, seed=args.seed, weaves=args.weave, yarn_px=args.yarn_px,
        progress=lambda names: progress(names, total=len(names), desc="weaves"),
    )
    if args.json:
        print_json({"folder": str(out), "seed": args.seed, "size": args.size,
                    "files": [str(p) for p in written]})
    else:
        for p in written:
            print(p)
        print(f"{len(written)} files in {out} (seed {args.seed}, {args.size}x{args.size})")
    return 0
