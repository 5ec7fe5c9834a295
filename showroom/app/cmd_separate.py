"""``showroom separate IMAGE``: dichromatic separation of a photographed object (chapter §6.5).

Finds the illuminant colour ``V_S`` (a white patch, a given value or a named estimate), the body
colour ``V_B`` with its slopes ``η21``, ``η31`` (6.11) and ``V_BR``, and ``α``, ``β`` per pixel
(6.10); prints them (``--json``: one JSON object) and with ``--plots DIR`` writes the α and β
maps (EXR and PNG previews, Fig. 6.13), the ``R_B`` scatter with its line (Fig. 6.12) and
``separation.json``.  The helpers here (``V_S``, regions and the separation itself from the
arguments) serve ``showroom transfer`` too.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.images import Image, read_image, read_mask
from ..io.jsonio import write_json
from ..synthesis import illuminant_colour as ic
from ..synthesis.illuminant_colour import (
    DARK_LEVEL,
    DEFAULT_ESTIMATE,
    ESTIMATION_METHODS,
    linear_clip_level,
)
from ..synthesis.plots import OUTPUT_NAMES, write_separation_files
from ..synthesis.segmentation import segment_regions
from ..synthesis.transfer import Separation
from ..synthesis.transfer_fast import separate_image_fast as separate_image
from .common import add_json_argument, check_output, print_json

log = logging.getLogger("showroom")


def add_illuminant_arguments(p) -> None:
    """The ``V_S`` options shared by ``separate`` and ``transfer``."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--white-box", metavar="x0,y0,x1,y1",
                   help="V_S from a white patch: a box in pixels (x1, y1 exclusive)")
    g.add_argument("--white-mask", metavar="M", help="V_S from a white patch given as a mask image")
    g.add_argument("--illuminant-colour", metavar="r,g,b",
                   help="V_S given: three linear device values")
    g.add_argument("--estimate", metavar="NAME",
                   help=f"V_S estimated by a named method (default {DEFAULT_ESTIMATE}): "
                   + "; ".join(f"{m.name}: {m.summary} [{m.reference}]"
                               for m in ESTIMATION_METHODS.values()))
    p.add_argument("--fraction", type=float, default=0.1,
                   help="fraction of usable pixels with the largest angle to V_S that form R_B "
                        "(default 0.1, the chapter's 10 %%)")
    p.add_argument("--dark-level", type=float, default=None,
                   help="pixels whose largest linear channel is below this are too dark to use "
                        "(default 0.01)")


def add_region_arguments(p, flag: str = "--regions") -> None:
    p.add_argument(flag, nargs="+", metavar="auto|K|MASK",
                   help="several regions (one dye each): 'auto' (k-means in chromaticity, k by "
                        "the silhouette criterion), a number K, or one mask image per region")


def illuminant_from_args(args, linear, image_path, clip_level, mask=None):
    """``V_S`` (an :class:`IlluminantColour`) from the options of
    :func:`add_illuminant_arguments`."""
    dark = ic.DARK_LEVEL if args.dark_level is None else args.dark_level
    try:
        if args.white_box is not None:
            return ic.from_white_patch(linear, box=ic.parse_box(args.white_box),
                                       clip_level=clip_level, dark_level=dark)
        if args.white_mask is not None:
            wm = read_mask(args.white_mask, linear.shape[:2])
            try:
                return ic.from_white_patch(linear, mask=wm, clip_level=clip_level,
                                           dark_level=dark)
            except InputError as exc:
                raise exc.with_path(args.white_mask)
        if args.illuminant_colour is not None:
            return ic.from_user(args.illuminant_colour)
        return ic.estimate_illuminant_colour(linear, args.estimate or ic.DEFAULT_ESTIMATE, mask,
                                             clip_level=clip_level, dark_level=dark)
    except InputError as exc:
        raise exc.with_path(image_path)


def regions_from_args(spec, linear, illuminant, base_mask, image_path, clip_level, dark):
    """Region masks from ``--regions`` (``auto``, ``K`` or mask files) within ``base_mask``."""
    if not spec:
        return ([base_mask] if base_mask is not None else None), None
    if len(spec) == 1 and (spec[0].lower() == "auto" or spec[0].isdigit()):
        k = "auto" if spec[0].lower() == "auto" else int(spec[0])
        try:
            masks, info = segment_regions(linear, illuminant, base_mask, k,
                                          clip_level=clip_level, dark_level=dark)
        except InputError as exc:
            raise exc.with_path(image_path)
        return masks, info
    masks = []
    for path in spec:
        m = read_mask(path, linear.shape[:2])
        if base_mask is not None:
            m = m & base_mask
            if not m.any():
                raise InputError("region mask and --mask have no pixel in common", path)
        masks.append(m)
    return masks, {"k": len(masks), "criterion": "user masks", "masks": list(spec)}


@dataclass(frozen=True)
class SeparatedInput:
    """An image read and separated as the shared options of ``separate`` and ``transfer`` say."""

    image: Image
    linear: np.ndarray
    clip: float  # the linear level at which the stored values clip
    dark: float
    illuminant: Any  # V_S with its method and notes (illuminant_from_args)
    segmentation: dict
    separation: Separation


def separate_from_args(args, path) -> SeparatedInput:
    """``path`` read and separated by the options of :func:`add_illuminant_arguments`,
    :func:`add_region_arguments`, ``--mask``, ``--fraction`` and ``--dark-level`` (chapter
    §6.5: V_S, the regions, then V_B, α and β in each)."""
    image = read_image(path)
    linear = image.linear_rgb()
    mask = read_mask(args.mask, image.shape) if args.mask is not None else None
    clip = linear_clip_level(image.encoding)
    dark = DARK_LEVEL if args.dark_level is None else args.dark_level
    ill = illuminant_from_args(args, linear, path, clip, mask)
    masks, seg = regions_from_args(args.regions, linear, ill.rgb, mask, path, clip, dark)
    try:
        sep = separate_image(linear, ill, masks, args.fraction, clip, dark)
    except InputError as exc:
        raise exc.with_path(path)
    return SeparatedInput(image, linear, clip, dark, ill, seg, sep)


DESCRIPTION = """
Separate a photographed object into body and highlight terms, V = α·V_B + β·V_S (6.10), on
linear device values (chapter §6.5).
"""


def add_arguments(p) -> None:
    p.add_argument("image", metavar="IMAGE", help="PNG, TIFF, JPEG or EXR")
    p.add_argument("--mask", help="the object's pixels, white = in (default: the whole image)")
    add_illuminant_arguments(p)
    add_region_arguments(p)
    add_json_argument(p, "print one JSON object")
    p.add_argument("--plots", metavar="DIR",
                   help="write alpha/beta maps (EXR, PNG), body_scatter.png, separation.json")


def _summary(path, d: dict) -> str:
    ill = d["illuminant"]
    lines = [f"{path}: {d['colour']}",
             f"  V_S = {_vec(ill['V_S'])} ({ill['method']}"
             + (f"; {ill['reference']}" if ill["reference"] else "") + ")"]
    for j, r in enumerate(d["regions"]):
        head = f"  region {j + 1}: " if len(d["regions"]) > 1 else "  "
        lines.append(f"{head}V_B = {_vec(r['V_B'])} (6.11), η21 = {r['eta21']:.5g}, "
                     f"η31 = {r['eta31']:.5g}, V_BR = {_vec(r['V_BR'])} (α_R {r['alpha_R']:.5g}); "
                     f"R_B {r['R_B_pixels']} of {r['usable_pixels']} usable pixels; "
                     f"β > 0 in {100 * r['beta_nonzero_fraction']:.1f} % of {r['pixels']}")
    lines += [f"  note: {n}" for n in d["notes"]]
    lines += [f"  file: {p}" for p in d["files"]]
    return "\n".join(lines)


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.5g}" for x in v) + ")"


def run(args) -> int:
    src = separate_from_args(args, args.image)
    image, ill, sep = src.image, src.illuminant, src.separation
    result = {"input": str(args.image), "colour": image.colour_note(), **sep.to_dict(),
              "segmentation": src.segmentation, "notes": list(ill.notes), "files": []}
    if image.assumed:
        log.warning("%s: %s", args.image, image.colour_note())
    for n in ill.notes:
        log.warning("%s: %s", args.image, n)
    if args.plots is not None:
        inputs = [args.image, args.mask, args.white_mask, *(args.regions or [])]
        for name in (*OUTPUT_NAMES, "separation.json"):
            check_output(Path(args.plots) / name, inputs)
        files = write_separation_files(sep, args.plots)
        result["files"] = [str(f) for f in files] + [str(Path(args.plots) / "separation.json")]
        write_json(Path(args.plots) / "separation.json", result)
    if args.json:
        print_json(result)
    else:
        print(_summary(args.image, result))
    return 0
