"""``showroom fit-sigma IMAGES... -o relation.json``: the σ relation of equation (6.4)."""

from __future__ import annotations

from ..errors import InputError
from ..io.images import read_image, read_mask
from ..io.jsonio import write_json
from ..texture.sigma import fit_sigma_relation, sample_statistics
from .common import add_json_argument, check_output, print_json, progress


def add_arguments(p) -> None:
    p.add_argument("images", nargs="+", metavar="IMAGE",
                   help="one fabric in several colours (at least two)")
    p.add_argument("--mask", action="append",
                   help="mask per image (repeat in the same order) or one for all")
    p.add_argument("-o", "--output", required=True, help="relation JSON to write")
    add_json_argument(p, "print the relation")


def run(args) -> int:

    masks = args.mask or []
    if len(masks) not in (0, 1, len(args.images)):
        raise InputError(f"{len(masks)} masks for {len(args.images)} images: give one or one each")
    out = check_output(args.output, args.images + masks)
    stats = []
    for k, path in enumerate(progress(args.images, desc="fit-sigma")):
        image = read_image(path)
        mask = None
        if masks:
            mask = read_mask(masks[k if len(masks) > 1 else 0], image.shape)
        stats.append(sample_statistics(image.encoded_rgb(), mask))
    relation = fit_sigma_relation(stats, [str(p) for p in args.images])
    write_json(out, relation)
    if args.json:
        print_json(relation)
    else:
        a, b = relation["a"], relation["b"]
        print(f"{out}: σ_n/σ_Y = a + b·S_n with a = {[round(v, 4) for v in a]}, "
              f"b = {[round(v, 4) for v in b]} from {len(stats)} samples")
    return 0
