"""``showroom regions PRODUCT -o DIR``: the candidate regions of a product, shown before
anything is rendered (:mod:`showroom.region`, docs/regions.md).

Writes each candidate as a mask (``region_NN.png``, white = in, at its texture atlas's
resolution; a part without a texture is the whole part and has no mask), one contact sheet
(``regions.png``: every candidate numbered and overlaid on its atlas, the automatic choice
marked) and ``regions.json``; prints a table (number, part, material, share of the atlas, mean
CIELAB colour, whether it is fabric and why) and the automatic choice with its reason.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..colour.encoding import srgb_encode
from ..colour.spaces import Lab_to_linear_srgb
from ..errors import InputError
from ..io.atomic import atomic_path
from ..io.images import write_mask
from ..region.combine import DEFAULT_SIZE, find_regions
from ..kernels.reduce import box_downsample

# The contact sheet shows each atlas at most this many texels a side.
SHEET_TILE = 384


DESCRIPTION = """
Find the regions of a glTF/GLB product a colourway may recolour: its parts, the texels its own
variants change, and the materials inside each texture (colour clusters and material maps over
whole UV charts, fabric told apart by its texture statistics W_Y and NGTDM). Writes
region_NN.png masks at the atlas resolution, regions.png (each candidate numbered on its atlas)
and regions.json.
"""


def add_arguments(p) -> None:
    p.add_argument("product", metavar="PRODUCT", help="a .glb or .gltf file")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    p.add_argument("--variant", help="show this KHR_materials_variants variant's materials")
    p.add_argument("--work-size", type=int, default=DEFAULT_SIZE, metavar="TEXELS",
                   help=f"texture cues on atlases box-averaged to at most this many texels a "
                   f"side (default {DEFAULT_SIZE}); masks are written at full resolution")


def _overlay(atlas: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """The atlas with the region in its own colours, the rest a dim grey, the region's edge red."""
    from scipy.ndimage import binary_erosion

    img = np.asarray(atlas, np.float64)
    if mask is None:
        return img
    grey = 0.12 + 0.3 * (img @ np.array([0.299, 0.587, 0.114]))[..., None]  # BT.601 luma
    out = np.where(mask[..., None], img, grey)
    edge = mask & ~binary_erosion(mask, iterations=1)
    out[edge] = (1.0, 0.1, 0.1)
    return np.clip(out, 0, 1)


def _tile_mask(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A full-resolution mask at a tile's shape (nearest sample)."""
    ys = (np.arange(shape[0]) * mask.shape[0] // shape[0]).clip(0, mask.shape[0] - 1)
    xs = (np.arange(shape[1]) * mask.shape[1] // shape[1]).clip(0, mask.shape[1] - 1)
    return mask[np.ix_(ys, xs)]


class _AutoTile:
    """The automatic choice in one atlas, shown as one region on the sheet."""
    def __init__(self, image: int, regions):
        self.image = image
        self.mask = regions.auto_mask(image)
        self.share = float(self.mask.mean())
        nums = [c.number for c in regions.candidates if c.number in regions.auto
                and c.image == image]
        self.label = f"regions {', '.join(map(str, nums))} of {regions.atlases[image].name}"
        self.number = 0


def write_contact_sheet(regions, dest: Path) -> Path:
    """One PNG: a tile per candidate (its atlas with the region lit, or the part's colour for a
    part without a texture), titled with its number, name, share and verdict; the automatic
    choice marked AUTO."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    tiles = {}
    for img, atlas in regions.atlases.items():
        step = max(1, int(np.ceil(max(atlas.texture.shape[:2]) / SHEET_TILE)))
        tiles[img] = np.clip(box_downsample(atlas.texture, step), 0, 1)
    # first, per atlas, the automatic choice as one region; then every candidate
    cands = [_AutoTile(img, regions) for img in regions.atlases
             if regions.auto_mask(img) is not None] + list(regions.candidates)
    cols = min(4, len(cands))
    rows = -(-len(cands) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.6 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, c in zip(axes.ravel(), cands):
        if c.image is not None and c.mask is not None:
            base = tiles[c.image]
            ax.imshow(_overlay(base, _tile_mask(c.mask, base.shape[:2])), interpolation="nearest")
        else:
            rgb = np.clip(srgb_encode(np.clip(Lab_to_linear_srgb(np.asarray(c.lab)), 0, 1)), 0, 1)
            ax.imshow(np.broadcast_to(rgb, (8, 8, 3)))
            ax.text(4, 4, "whole part\n(no texture)", ha="center", va="center", fontsize=8,
                    color="white" if c.lab[0] < 50 else "black")
        share = "" if c.share is None else f", {100 * c.share:.1f} % of atlas"
        auto = "  AUTO" if c.number in regions.auto else ""
        if isinstance(c, _AutoTile):
            ax.set_title(f"AUTO: {_wrap(c.label)}\n{100 * c.share:.1f} % of atlas",
                         fontsize=7, color="darkred")
            continue
        ax.set_title(f"{c.number}{auto}: {_wrap(c.label)}\n"
                     f"{'fabric' if c.fabric else 'not fabric'}{share}", fontsize=7,
                     color="darkred" if auto else "black")
    fig.suptitle(f"{regions.path.name}: {len(regions.candidates)} candidate regions "
                 f"(atlas overlay; AUTO = the automatic choice)", fontsize=9)
    fig.tight_layout()
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return dest


def _wrap(text: str, width: int = 44) -> str:
    out, line = [], ""
    for word in text.split(" "):
        if line and len(line) + 1 + len(word) > width:
            out.append(line)
            line = word
        else:
            line = f"{line} {word}".strip()
    return "\n".join(out + [line])


def table(regions) -> str:
    """The candidates as a text table (number, part, material, share, CIELAB, fabric, why)."""
    lines = [f"{'#':>3}  {'part':<52} {'material':<24} {'share':>7}  {'L*':>5} {'a*':>6} "
             f"{'b*':>6}  fabric  why"]
    for c in regions.candidates:
        share = "  whole" if c.share is None else f"{100 * c.share:6.1f}%"
        mark = "*" if c.number in regions.auto else " "
        lines.append(f"{c.number:>2}{mark}  {c.label[:52]:<52} {c.material[:24]:<24} {share:>7}  "
                     f"{c.lab[0]:5.1f} {c.lab[1]:6.1f} {c.lab[2]:6.1f}  "
                     f"{'yes' if c.fabric else 'no':<6}  {c.why}")
    return "\n".join(lines)


def run(args) -> int:

    product = Path(args.product)
    if product.suffix.lower() not in (".glb", ".gltf"):
        raise InputError("regions needs a .glb or .gltf product", product)
    if args.work_size < 8:
        raise InputError(f"--work-size {args.work_size}: must be at least 8 texels")
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise InputError("output is a file, not a folder", out)
    regions = find_regions(product, variant=args.variant, size=args.work_size)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for c in regions.candidates:
        if c.mask is None:
            continue
        dest = out / f"region_{c.number:02d}.png"
        with atomic_path(dest) as tmp:
            write_mask(tmp, c.mask)
        written[c.number] = dest.name
    sheet = write_contact_sheet(regions, out / "regions.png")
    doc = {"product": str(product), "variant": args.variant, "auto": list(regions.auto),
           "reason": regions.reason, "contact_sheet": sheet.name,
           "contact_sheet_shows": "each candidate over its texture atlas (no render overlay)",
           "candidates": [{**c.to_dict(), "mask": written.get(c.number)}
                          for c in regions.candidates]}
    with atomic_path(out / "regions.json") as tmp:
        Path(tmp).write_text(json.dumps(doc, indent=1, ensure_ascii=False), encoding="utf-8")
    print(table(regions))
    print(f"auto (*): {regions.reason}")
    print(f"wrote {len(written)} masks, {sheet.name} and regions.json to {out}")
    return 0
