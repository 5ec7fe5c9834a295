"""``showroom illuminant fit|apply|predict|list``: illuminant transforms T_L (chapter eq. 6.12)
and the what-if of a colour known only by its coordinates (docs/whatif.md)."""

from __future__ import annotations

import logging
from pathlib import Path

from ..colour.difference import delta_E
from ..colour.science import colour_science
from ..colour.spaces import XYZ_to_Lab, XYZ_to_linear_srgb
from ..colour.whatif import predict_colour, reflectance_operator
from ..errors import InputError
from ..io.images import read_image, write_image
from ..io.spectrum_syntax import whatif_source
from ..synthesis.illuminant import (
    TRANSFORM_METHODS,
    evaluate_transform,
    image_transform,
    load_transform,
    other_training_set,
    save_transform,
    transform_for,
)
from ..synthesis.metamerism import mismatch_bound
from ..synthesis.spectral import (
    TRAINING_SETS,
    device_names,
    illuminant_names,
    resolve_illuminant,
    training_pairs,
)
from .common import (
    add_action,
    add_actions,
    add_bit_depth_argument,
    add_json_argument,
    check_output,
    print_json,
)

log = logging.getLogger("showroom")

_TRAINING_HELP = ("colorchecker (24 ColorChecker patches), cie2017 (the 99 CIE 2017 colour "
                  "evaluation samples) or a CSV of measured pairs with columns R,G,B,R2,G2,B2 "
                  "(linear RGB devices) or X,Y,Z,X2,Y2,Z2 (xyz), white = 1 (or percent)")


DESCRIPTION = """
Predict device responses under a second illuminant from those under a first: V' = T_L V (6.12),
fitted on training colours (3x3, root-polynomial) or a chromatic adaptation (cat). Illuminants
are compared at equal illuminance (the white's Y = 1).
"""


def add_arguments(p) -> None:
    isub = add_actions(p, "illuminant_command")

    f = add_action(isub, "fit", run_fit, help="fit T_L and report its errors in and out of sample")
    f.add_argument("--from", dest="source", default="D65",
                   help="source illuminant: a CIE name (A, D50, D65, FL11, LED-B1, ...) or an SPD "
                   "CSV of wavelength,power (default D65)")
    f.add_argument("--to", dest="target", required=True, help="target illuminant (as --from)")
    f.add_argument("--training", default="colorchecker", help=_TRAINING_HELP)
    f.add_argument("--device", default="srgb",
                   help="srgb (linear sRGB, fixed white balance: the image pipeline; default), "
                   "xyz (CIE 1964 10°), xyz2 (CIE 1931 2°) or a camera: 'Nikon 5100 (NPL)', "
                   "'Sigma SDMerill (NPL)'")
    f.add_argument("--method", default="3x3",
                   help="3x3 | root-polynomial | cat | whatif (a 3x3 fitted to the reflectance "
                   "prior's predictions, refitted by 'apply' to each image's own colours; "
                   "docs/whatif.md) (default 3x3)")
    f.add_argument("--degree", type=int, default=2,
                   help="root-polynomial degree, 2 or 3 (default 2)")
    f.add_argument("--cat", default="CAT02", help="chromatic adaptation transform for --method cat "
                   "(CAT02, Bradford, Von Kries, CAT16, ...; default CAT02)")
    f.add_argument("-o", "--output",
                   help="write the transform as JSON (for 'apply' and 'transfer')")
    add_json_argument(f, "print the transform and errors as JSON")

    a = add_action(isub, "apply", run_apply, help="apply a transform to an image, in linear light")
    a.add_argument("transform", metavar="T.json", help="a transform from 'showroom illuminant fit'")
    a.add_argument("image", metavar="IMAGE",
                   help="PNG, TIFF, JPEG or EXR: sRGB or linear images with a transform fitted "
                   "with --device srgb; the renderer's linear CIE XYZ EXRs with --device xyz or "
                   "xyz2 (or srgb: converted through the IEC 61966-2-1 matrix and back)")
    a.add_argument("-o", "--output", required=True, help="output image")
    add_bit_depth_argument(a)
    add_json_argument(a)

    w = add_action(isub, "predict", run_predict,
                   help="what a colour will look like under another light, with its likely range",
                   description="Predict a colour's appearance under --to from its colour under --from alone "
                   "(no spectrum): the most likely colour under a model of measured reflectances, and the "
                   "CIEDE2000 radius that holds the true colour with 95 % probability (docs/whatif.md). The "
                   "chapter's 3x3 T_L (6.12, ColorChecker) is printed beside it.")
    w.add_argument("colours", nargs="+", metavar="COLOUR",
                   help="lab:L,a,b or lch:L,C,h as measured under --from (its white, --observer); "
                   "#rrggbb or srgb:r,g,b (an sRGB colour, seen under D65); spectrum:FILE, "
                   "colorchecker:PATCH or another tabulated dye (a reflectance: its exact colour "
                   "is printed too)")
    w.add_argument("--from", dest="source", default="D65",
                   help="the light the colour is known under: a CIE name or an SPD CSV "
                   "(default D65)")
    w.add_argument("--to", dest="target", required=True, help="the light to predict under")
    w.add_argument("--observer", default="10", help="10 (CIE 1964, default) or 2 (CIE 1931)")
    w.add_argument("--bound", action="store_true",
                   help="also the physical limit: the largest ΔE00 to the metamer mismatch "
                   "region (every reflectance in [0, 1]; a linear program, ~0.3 s a colour)")
    add_json_argument(w, "print the predictions as JSON")

    ls = add_action(isub, "list", run_list,
                    help="list illuminants, devices, training sets and methods")
    add_json_argument(ls, None)


def _line(label: str, e: dict) -> str:
    if "dE94" not in e:
        return f"  {label}: rms {e['rms']:.4g} (device units; {e.get('note', 'no CIELAB')})"
    return (f"  {label}: ΔE94 mean {e['dE94']['mean']:.3f} max {e['dE94']['max']:.2f}; "
            f"ΔE00 mean {e['dE00']['mean']:.3f} max {e['dE00']['max']:.2f}")


def run_fit(args) -> int:
    from dataclasses import replace


    out = None
    if args.output is not None:
        inputs = [p for p in (args.training, args.source, args.target) if Path(p).exists()]
        out = check_output(args.output, inputs)
    t = transform_for(args.source, args.target, args.device, args.method, args.training,
                      args.degree, args.cat)
    errors = dict(t.errors)
    other = other_training_set(args.training)
    if other is not None:
        errors["out_of_sample"] = {"training_set": other, **evaluate_transform(
            t, *training_pairs(other, args.source, args.target, args.device))}
    errors["in_sample"] = {"training_set": t.training, **errors["in_sample"]}
    t = replace(t, errors=errors)
    if out is not None:
        save_transform(t, out)
    if args.json:
        print_json({**t.to_dict(), "output": None if out is None else str(out)})
    else:
        e = t.errors
        print(t.describe())
        print(_line(f"in sample ({e['in_sample']['training_set']}, {e['in_sample']['n']})",
                    e["in_sample"]))
        if "out_of_sample" in e:
            o = e["out_of_sample"]
            print(_line(f"out of sample ({o['training_set']}, {o['n']})", o))
        if out is not None:
            print(f"wrote {out}")
    return 0


def run_apply(args) -> int:
    import numpy as np


    out = check_output(args.output, [args.transform, args.image], image=True)
    t = load_transform(args.transform)
    if t.device not in ("srgb", "xyz", "xyz2"):
        raise InputError(
            f"the transform is for the camera {t.device}, and images are sRGB or CIE XYZ: fit one "
            "with --device srgb (or --device xyz / xyz2 for the renderer's XYZ EXRs)",
            args.transform)
    image = read_image(args.image)
    if t.device == "xyz" and image.encoding != "xyz":
        raise InputError(
            "the transform is for device xyz (CIE XYZ, 1964 10° observer), and this image is "
            f"{'linear sRGB' if image.encoding == 'linear' else 'sRGB'} (CIE 1931 2°): fit one "
            "with --device srgb (or xyz2)", args.transform)
    notes = []
    if t.method == "whatif":  # fitted to this image's own colours (docs/whatif.md §Images)
        own = image.linear_rgb() if t.device == "srgb" else image.xyz()
        try:
            t = image_transform(own, t.source, t.target, t.device)
        except InputError as exc:
            raise exc.with_path(args.image) from None
        notes.append(t.notes[0])
    if t.device == "srgb":  # linear sRGB with a fixed white balance; XYZ through the matrix
        linear = np.asarray(t.apply(image.linear_rgb()), dtype=np.float64)
        if image.encoding == "xyz":
            notes.append("XYZ image taken to linear sRGB (IEC 61966-2-1 matrix, unadapted: the "
                         "srgb device) for the transform and back")
        values = image.encode_linear(linear)
    else:
        observer = "CIE 1964 10°" if t.device == "xyz" else "CIE 1931 2°"
        xyz = np.asarray(t.apply(image.xyz()), dtype=np.float64)
        linear = xyz @ _xyz_to_srgb().T
        if image.encoding == "xyz":
            values = xyz
            notes.append(f"the transform is for XYZ of the {observer} observer; the image's XYZ "
                         "is taken as such (the file does not record its observer)")
        else:
            notes.append(f"{image.encoding} image taken to XYZ through the IEC 61966-2-1 matrix "
                         f"for a transform fitted on XYZ ({observer}) and back")
            values = image.encode_linear(linear)
    outside = int(np.count_nonzero(((linear < 0) | (linear > 1)).any(axis=-1)))
    depth = args.bit_depth or image.stored_depth
    clipped = write_image(out, image.with_rgb(values.astype(np.float32)), bit_depth=depth)
    if image.assumed:
        log.warning("%s: %s", args.image, image.colour_note())
    if outside:
        log.warning("%s: %d pixel(s) fall outside [0, 1] under %s (linear sRGB)", args.image,
                    outside, t.target)
    for n in notes:
        log.info("%s: %s", args.image, n)
    report = {"input": str(args.image), "output": str(out), "transform": t.describe(),
              "device": t.device, "pixels": int(linear.shape[0] * linear.shape[1]),
              "outside_unit_range": outside, "clipped_on_write": clipped,
              "colour": image.colour_note(), "notes": notes}
    if args.json:
        print_json(report)
    else:
        print(f"{args.image} -> {out}: {t.describe()}; {outside} pixel(s) outside [0, 1] in "
              f"linear sRGB, {clipped} clipped on writing; {image.colour_note()}")
    return 0


def _xyz_to_srgb():
    """M⁻¹: XYZ (D65, white Y = 1) → linear sRGB, the matrix of IEC 61966-2-1 inverted."""
    import numpy as np


    # XYZ_to_linear_srgb(v) = v @ M⁻¹ᵀ: its rows for the unit vectors are M⁻¹ᵀ, so M⁻¹ = that ᵀ.
    return np.asarray(XYZ_to_linear_srgb(np.eye(3))).T


def _light(text: str):
    """A CIE name as colour-science spells it, or the spectrum of an SPD file."""
    name, sd = resolve_illuminant(text)
    return name if name in colour_science().SDS_ILLUMINANTS else sd


def run_predict(args) -> int:
    import numpy as np


    source, target = _light(args.source), _light(args.target)
    pairs = [whatif_source(t, source, args.observer) for t in args.colours]
    xyz1 = np.array([p[0] for p in pairs])
    pred = predict_colour(xyz1, source, target, args.observer)
    bound = None
    if args.bound:
        bound = mismatch_bound(xyz1, pred.xyz, source, target, args.observer)
    device = "xyz2" if pred.observer.startswith("CIE 1931") else "xyz"
    t = transform_for(args.source, args.target, device, "3x3", "colorchecker")
    A2 = reflectance_operator(target, args.observer)
    white = colour_science().XYZ_to_xy(A2.sum(axis=1))
    lab3 = XYZ_to_Lab(t.apply(xyz1), white)
    rows = []
    for i, text in enumerate(args.colours):
        r = pairs[i][1]
        row = {"colour": text, "source": pred.source, "target": pred.target,
               "observer": pred.observer, "Lab": pred.lab[i].tolist(),
               "radius_dE00_95": float(pred.radius[i]),
               "3x3_colorchecker_Lab": lab3[i].tolist(),
               "3x3_dE00_from_prediction": float(delta_E(lab3[i], pred.lab[i]))}
        if bound is not None:
            row["physical_bound_dE00"] = None if np.isnan(bound[i]) else float(bound[i])
        if r is not None:
            exact = XYZ_to_Lab(A2 @ r, white)
            row["measured_Lab"] = exact.tolist()
            row["measured_dE00_from_prediction"] = float(delta_E(exact, pred.lab[i]))
        rows.append(row)
    if args.json:
        print_json({"predictions": rows})
        return 0
    for row in rows:
        L, a, b = row["Lab"]
        print(f"{row['colour']} under {row['source']} -> under {row['target']}: L* {L:.1f} "
              f"a* {a:.1f} b* {b:.1f}, likely within ±{row['radius_dE00_95']:.1f} ΔE00 (95 %)")
        L, a, b = row["3x3_colorchecker_Lab"]
        print(f"  3x3 T_L (ColorChecker): L* {L:.1f} a* {a:.1f} b* {b:.1f}, "
              f"{row['3x3_dE00_from_prediction']:.1f} ΔE00 from it")
        if row.get("physical_bound_dE00") is not None:
            print(f"  physically at most {row['physical_bound_dE00']:.1f} ΔE00 from it (metamer "
                  "mismatch region, every reflectance in [0, 1])")
        if "measured_Lab" in row:
            L, a, b = row["measured_Lab"]
            print(f"  the measured reflectance gives L* {L:.1f} a* {a:.1f} b* {b:.1f} exactly "
                  f"({row['measured_dE00_from_prediction']:.1f} ΔE00 from the prediction)")
    return 0


def run_list(args) -> int:

    info = {"illuminants": illuminant_names(), "devices": device_names(),
            "training_sets": TRAINING_SETS, "methods": TRANSFORM_METHODS}
    if args.json:
        print_json(info)
    else:
        print("illuminants: " + ", ".join(info["illuminants"]))
        print("devices: " + ", ".join(info["devices"]))
        print("training sets: " + "; ".join(f"{k} ({v})" for k, v in TRAINING_SETS.items()))
        print("methods: " + "; ".join(f"{k}: {v}" for k, v in TRANSFORM_METHODS.items()))
    return 0
