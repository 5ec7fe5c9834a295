"""``showroom transfer SOURCE -o OUT (--body-from TARGET | --body COLOUR)``: colour transfer between
3-D objects by the dichromatic model (chapter §6.5.4).

SOURCE keeps its geometry (α, β) and takes the target's body colour, from another photograph
(its own separation) or from a colour (``lab:``, ``lch:``, ``#rrggbb``, ``srgb:``, ``spectrum:``).
Multi-coloured objects: ``--regions`` (auto, K or masks), one body colour per region.  A new
illuminant: ``--illuminant-transform T.json`` (a fitted 3×3 or other transform, applied to the
synthesised linear image, V' = T_L·V (6.12)) or ``--to ILLUMINANT [--from D65]`` (a spectral
route where the body colour is a measured spectrum, else the transform computed for the two
illuminants).  The output keeps the source's encoding and bit depth; pixels outside the regions
are copied unless the illuminant changes.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from ..colour.encoding import srgb_encode
from ..colour.targets import TARGET_SYNTAX
from ..errors import InputError
from ..io.images import read_image, read_mask, write_image
from ..io.targets import parse_target
from ..synthesis.illuminant import load_transform, transform_for
from ..synthesis.illuminant_colour import from_user, linear_clip_level
from ..synthesis.segmentation import pair_regions
from ..synthesis.spectral import illuminant_response, reilluminate_reflectance
from ..synthesis.transfer import (
    DEFAULT_SYNTHESIS,
    SYNTHESIS_METHODS,
    body_from_colour,
    body_from_separation,
    white_relative,
)
from ..synthesis.transfer_fast import separate_image_fast as separate_image
from ..synthesis.transfer_fast import synthesise_transfer_fast as synthesise_transfer
from .cmd_separate import (
    add_illuminant_arguments,
    add_region_arguments,
    regions_from_args,
    separate_from_args,
)
from .common import (
    add_bit_depth_argument,
    add_deprecated_alias,
    add_display_argument,
    add_json_argument,
    check_output,
    load_display,
    print_json,
    soft_proof,
)

log = logging.getLogger("showroom")


DESCRIPTION = """
Synthesise I1' = α1·V_B2' + β1·V_S' (chapter §6.5.4): SOURCE's geometry with a target body
colour, V_B2's magnitude set through V_BR.
"""


def add_arguments(p) -> None:
    p.add_argument("source", metavar="SOURCE", help="PNG, TIFF, JPEG or EXR")
    p.add_argument("-o", "--output", required=True, help="output image (never an input)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--body-from", metavar="TARGET_IMAGE",
                   help="take the body colour from another photograph (its own separation)")
    g.add_argument("--body", action="append", metavar="COLOUR",
                   help="the body colour as V_BR shows it: "
                        f"{TARGET_SYNTAX.replace(' | mean', '')}; once, or once per region (the "
                        "object's own body colour is --body-from SOURCE)")
    p.add_argument("--mask", help="SOURCE's object pixels, white = in (default: whole image)")
    p.add_argument("--target-mask", help="TARGET_IMAGE's object pixels (default: whole image)")
    add_region_arguments(p)
    add_region_arguments(p, "--target-regions")
    add_illuminant_arguments(p)
    p.add_argument("--target-illuminant-colour", metavar="r,g,b",
                   help="V_S of TARGET_IMAGE (default: the same light as SOURCE, the chapter's "
                        "one set-up)")
    p.add_argument("--method", default=DEFAULT_SYNTHESIS,
                   help="; ".join(f"{k}: {v}" for k, v in SYNTHESIS_METHODS.items()))
    ill = p.add_mutually_exclusive_group()
    ill.add_argument("--illuminant-transform", metavar="T.json", dest="illuminant",
                     help="apply a fitted illuminant transform (showroom illuminant fit)")
    add_deprecated_alias(ill, "--illuminant", "--illuminant-transform (--illuminant names a "
                         "light in the other commands)", "illuminant")
    ill.add_argument("--to", metavar="ILLUMINANT", help="re-illuminate to a CIE illuminant")
    p.add_argument("--from", dest="from_", default="D65", metavar="ILLUMINANT",
                   help="the light SOURCE was taken under, for --to (default D65)")
    add_bit_depth_argument(p, "as SOURCE")
    add_json_argument(p)
    add_display_argument(p)


def _targets_from_colours(texts, sep, scene_vs):

    targets = []
    for t in texts:
        tgt = parse_target(t)
        if tgt.is_mean:
            raise InputError("--body mean has no meaning here; use --body-from SOURCE for the "
                             "object's own body colour")
        targets.append(tgt)
    if len(targets) not in (1, len(sep.regions)):
        raise InputError(f"{len(targets)} --body colours for {len(sep.regions)} regions: give "
                         "one, or one per region")
    notes = [f"target {t.text} lies outside the sRGB gamut; clipped at 0 before synthesis"
             for t in targets if not t.in_srgb_gamut()]
    return targets, [body_from_colour(t.linear_srgb(), scene_vs) for t in targets], notes


def _targets_from_image(args, sep, scene_vs, clip, dark):

    image = read_image(args.body_from)
    linear = image.linear_rgb()
    base = read_mask(args.target_mask, image.shape) if args.target_mask else None
    vs2 = from_user(args.target_illuminant_colour) if args.target_illuminant_colour else None
    notes = [] if vs2 else ["TARGET_IMAGE taken under SOURCE's light (V_S); give "
                            "--target-illuminant-colour where it was not"]
    vs2_rgb = vs2.rgb if vs2 is not None else scene_vs
    n = len(sep.regions)
    spec = args.target_regions
    if spec is None and n > 1:
        same_masks = args.regions and not (len(args.regions) == 1 and (
            args.regions[0].lower() == "auto" or args.regions[0].isdigit()))
        spec = list(args.regions) if same_masks and image.shape == sep.shape else [str(n)]
    masks, _ = regions_from_args(spec, linear, vs2_rgb, base, args.body_from,
                                 linear_clip_level_of(image), dark)
    try:
        sep2 = separate_image(linear, vs2_rgb, masks, args.fraction, linear_clip_level_of(image),
                              dark)
    except InputError as exc:
        raise exc.with_path(args.body_from)
    if len(sep2.regions) != n:
        raise InputError(f"TARGET_IMAGE has {len(sep2.regions)} regions but SOURCE {n}",
                         args.body_from)
    order, rule = pair_regions([r.mask for r in sep.regions], [r.mask for r in sep2.regions])
    if n > 1:
        notes.append(f"regions paired {rule}")
    targets = [body_from_separation(sep2.regions[j], vs2_rgb, scene_vs) for j in order]
    return image, sep2, targets, notes


def linear_clip_level_of(image) -> float:

    return linear_clip_level(image.encoding)


def _spectral_bodies(tgts, scene_vs, src_ill, dst_ill, sep):
    """Body terms under the target light and V_S' from the reflectances (the spectral route)."""
    w_src, w_tgt = (np.asarray(illuminant_response(i, "srgb"), dtype=np.float64)
                    for i in (src_ill, dst_ill))
    y = float(w_src @ np.array([0.2126, 0.7152, 0.0722]))
    if not y > 0:
        raise InputError(f"illuminant {src_ill} gives no luminance for a white")
    # D: the diagonal from the device's white under the source light to the scene's own white.
    D = white_relative(scene_vs) / (w_src / y)
    bodies = []
    for t in tgts:
        _, c_tgt = reilluminate_reflectance(t.spectrum, src_ill, dst_ill, "srgb")
        bodies.append(D * np.asarray(c_tgt, dtype=np.float64) / y)
    if len(bodies) == 1 and len(sep.regions) > 1:
        bodies = bodies * len(sep.regions)
    return bodies, np.asarray(scene_vs) * w_tgt / w_src


def run(args) -> int:
    # The fused kernels: the numpy path's results (tests/test_transfer.py), in a few passes.

    inputs = [args.source, args.body_from, args.mask, args.target_mask, args.white_mask,
              args.illuminant, args.display, *(args.regions or []), *(args.target_regions or [])]
    out_path = check_output(args.output, inputs, image=True)
    for text in args.body or []:  # the colours are checked before any work
        if parse_target(text).is_mean:
            raise InputError("--body mean has no meaning here; use --body-from SOURCE for the "
                             "object's own body colour")
    display = load_display(args.display)
    src = separate_from_args(args, args.source)
    image, linear, ill, sep = src.image, src.linear, src.illuminant, src.separation
    notes = list(ill.notes)
    report: dict[str, Any] = {"input": str(args.source), "output": str(out_path),
                              "colour": image.colour_note(), "source": sep.to_dict(),
                              "segmentation": src.segmentation}
    colour_targets = None
    if args.body is not None:
        colour_targets, targets, more = _targets_from_colours(args.body, sep, ill.rgb)
        report["target"] = [t.describe() for t in colour_targets]
    else:
        _, sep2, targets, more = _targets_from_image(args, sep, ill.rgb, src.clip, src.dark)
        report["target"] = {"input": str(args.body_from), **sep2.to_dict()}
    notes += more
    targets, vs_new, transform, route = _illuminant_route(args, colour_targets, targets, ill,
                                                          sep)
    if args.illuminant is None and args.to is not None:
        notes.append(f"illuminant route: {route}")
    result, synth = synthesise_transfer(linear, sep, targets, vs_new, args.method)
    inside = np.zeros(image.shape, dtype=bool)
    for r in sep.regions:
        inside |= r.mask
    regions = inside.copy()
    if transform is not None:
        regions_new = result[inside]
        result = np.asarray(transform.apply(result), dtype=np.float64)
        if vs_new is not None:  # spectral route: the regions are already under the new light
            result[inside] = regions_new
        inside = np.ones(image.shape, dtype=bool)
    rgb, over = _to_stored(image, result, inside)
    clipped = int(np.count_nonzero(over & regions))  # pixels of the regions, each counted once
    clipped_outside = int(np.count_nonzero(over & ~regions))  # by the illuminant transform
    if display is not None:
        if not np.all(np.isfinite(result)):
            raise InputError("the synthesis produced non-finite values; check the transform")
        stored = image.rgb.dtype if image.rgb.dtype.kind == "u" else np.float32
        rgb, report["display"], proof_notes = soft_proof(result, display, args.display, stored)
        notes += proof_notes
    report.update(synthesis=synth, illuminant_route=route, clipped_pixels=clipped,
                  clipped_outside_regions=clipped_outside,
                  region_pixels=int(np.count_nonzero(regions)), notes=notes)
    depth = args.bit_depth or image.stored_depth
    out_image = image.with_rgb(rgb, encoding="srgb" if display is not None else None)
    report["clipped_on_write"] = write_image(out_path, out_image, bit_depth=depth)
    if image.assumed:
        log.warning("%s: %s", args.source, image.colour_note())
    if clipped:
        log.warning("%s: %d of the %d region pixels clipped to the output range", args.source,
                    clipped, report["region_pixels"])
    if clipped_outside:
        log.warning("%s: %d pixel(s) outside the regions clipped after the illuminant transform",
                    args.source, clipped_outside)
    for n in notes:
        log.warning("%s: %s", args.source, n)
    if args.json:
        print_json(report)
    else:
        outside = (f", {clipped_outside} outside them clipped by the illuminant transform"
                   if transform is not None else "")
        print(f"{args.source} -> {out_path}: {report['region_pixels']} pixels in "
              f"{len(sep.regions)} region(s), {clipped} of them clipped{outside}; "
              f"V_S {ill.method}; {image.colour_note()}")
    return 0


def _illuminant_route(args, colour_targets, targets, ill, sep):
    """The illuminant change: ``(targets, V_S', transform, route)``, V_S' (spectral route only)
    and a transform of the whole image after synthesis (6.12), or ``None``s for no change."""
    if args.illuminant is not None:
        transform = load_transform(args.illuminant)
        return (targets, None, transform,
                f"transform {args.illuminant} applied to the synthesised linear image (6.12)")
    if args.to is None:
        return targets, None, None, None
    spectral = colour_targets is not None and all(t.spectrum is not None for t in colour_targets)
    transform = transform_for(args.from_, args.to, device="srgb")
    if spectral:
        targets, vs_new = _spectral_bodies(colour_targets, ill.rgb, args.from_, args.to, sep)
        return (targets, vs_new, transform,
                f"spectral: the body reflectance re-illuminated {args.from_} → {args.to}; "
                f"V_S' from a perfect white; pixels outside the regions by the "
                f"{args.from_} → {args.to} transform")
    return (targets, None, transform,
            f"transform {args.from_} → {args.to} (transform_for, 3×3 on the "
            "ColorChecker) applied to the synthesised image; give --body spectrum:FILE "
            "for the exact spectral route")


def _to_stored(image, linear, changed):
    """Linear result → the source's encoding and dtype; unchanged pixels copied exactly.

    Returns ``(rgb, over)``: integer outputs clip to [0, 1], float outputs at 0; ``over`` marks
    the changed pixels that needed it (a pixel once, however many channels).  XYZ sources (the
    renderer's EXRs) get XYZ back.  NaN cannot arise (the solve has no division by a
    pixel value), but a NaN from a transform would be caught here rather than written.
    """
    if not np.all(np.isfinite(linear[changed])):
        raise InputError("the synthesis produced non-finite values; check the transform")
    integer = image.rgb.dtype.kind == "u"
    hi = 1.0 if integer or image.encoding == "srgb" else np.inf
    over = ((linear < 0) | (linear > hi)).any(axis=-1) & changed
    v = np.clip(linear, 0.0, hi)
    v = srgb_encode(v) if image.encoding == "srgb" else image.encode_linear(v)
    if integer:
        top = np.iinfo(image.rgb.dtype).max
        v = np.rint(v * top).astype(image.rgb.dtype)
    else:
        v = v.astype(np.float32)
    v[~changed] = image.rgb[~changed]
    return v, over
