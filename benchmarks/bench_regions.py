"""The automatic region on the real shoe, against the truth its own colourways give
(docs/regions.md §Measured).

Truth: the texels where any two of the shoe's three base-colour textures (Beach, Midnight,
Street) differ by more than 20 8-bit codes in some channel, computed here from the files and
nothing else.  For the shoe as shipped (variants) and with its variants stripped (one
material, one texture: Midnight, the default, or Beach, or Street), the automatic region's
intersection-over-union with that truth and the share of the other texels it takes, over every
texel of the atlas and over the texels a triangle covers; the regions the earlier ``--regions
auto`` (the largest k-means region of the body-colour direction) chose, for comparison; and,
with the project's default mapping to navy inside the automatic region, what
:func:`showroom.region.measure.region_change` reports against the truth.

    .venv/bin/python benchmarks/bench_regions.py [--size 1024]
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
from common import bench_parser
from shoe_cases import VARIANTS, stripped_shoe, truth_mask

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "materials-variants-shoe" / "glTF"


def scores(mask, truth, used) -> dict:
    out = {}
    for name, sel in (("atlas", np.ones_like(used)), ("used", used)):
        t, m = truth & sel, mask & sel
        out[name] = {"iou": float((t & m).sum() / max((t | m).sum(), 1)),
                     "other_taken": float((m & ~t).sum() / max((~t & sel).sum(), 1)),
                     "truth_missed": float((t & ~m).sum() / max(t.sum(), 1))}
    return out


def old_auto(texture_path) -> np.ndarray:
    from showroom.io.images import read_image
    from showroom.synthesis.segmentation import segment_regions

    img = read_image(texture_path)
    masks, _ = segment_regions(img.linear_rgb(), np.ones(3) / math.sqrt(3))
    return np.asarray(max(masks, key=lambda m: int(np.count_nonzero(m))), bool)


def main(argv=None) -> int:
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--size", type=int, default=1024, help="working resolution of the cues")
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"real data not present: {DATA}", file=sys.stderr)
        return 2
    from showroom.io.gltf.read import load_gltf
    from showroom.io.images import read_image
    from showroom.io.targets import parse_target
    from showroom.region.charts import rasterise_charts
    from showroom.region.combine import auto_texture_region
    from showroom.region.measure import region_change
    from showroom.texture.engine import recolour_image

    truth = truth_mask(DATA)
    part = load_gltf(DATA / "MaterialsVariantsShoe.gltf").parts[0]
    used = rasterise_charts(part.uv, part.faces, truth.shape) > 0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cases = [("with variants (default: Midnight)", DATA / "MaterialsVariantsShoe.gltf",
                  "diffuseMidnight.jpg")]
        cases += [(f"variants stripped ({v})", stripped_shoe(DATA, Path(tmp) / v, f"diffuse{v}.jpg"),
                   f"diffuse{v}.jpg") for v in VARIANTS]
        for name, path, image in cases:
            mask, why = auto_texture_region(path, 0, size=args.size)
            row = {"case": name, "auto": scores(mask, truth, used), "reason": why}
            row["previous_auto"] = scores(old_auto(DATA / image), truth, used)
            src = read_image(DATA / image)
            out, _ = recolour_image(src, parse_target("lab:25,2,-25"), mask=mask)
            change = region_change(src.encoded_rgb(), out.encoded_rgb(), truth)
            row["navy_vs_truth"] = {k: v for k, v in change.to_dict().items()
                                    if k in ("share_of_atlas", "changed_outside",
                                             "changed_outside_share", "outside_p99_de00",
                                             "colour_clusters")}
            own = region_change(src.encoded_rgb(), out.encoded_rgb(), mask)
            row["navy_vs_own_region"] = {k: v for k, v in own.to_dict().items()
                                         if k in ("share_of_atlas", "changed_outside_share",
                                                  "outside_p99_de00", "colour_clusters",
                                                  "warnings")}
            rows.append(row)
            a, u, p = row["auto"]["atlas"], row["auto"]["used"], row["previous_auto"]["atlas"]
            print(f"{name}: IoU {a['iou']:.3f} (used texels {u['iou']:.3f}), other texels "
                  f"taken {100 * a['other_taken']:.2f} % (used {100 * u['other_taken']:.2f} %); "
                  f"previous auto IoU {p['iou']:.3f}, other {100 * p['other_taken']:.1f} %; "
                  f"navy: {100 * change.changed_outside_share:.2f} % of non-knit texels "
                  f"changed (the knit is {100 * change.share_of_atlas:.1f} % of the atlas)")
    print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
