"""``showroom characterise display|apply|camera``: display profiles (GOG, LUT) and camera models
from a photographed chart (§6.2: the chapter's CRT and scanner were characterised first)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..characterisation.camera import (
    CAMERA_METHODS,
    DEFAULT_REFERENCE,
    fit_camera,
    reference_chart,
    save_camera_model,
)
from ..characterisation.chart import (
    COLORCHECKER_LAYOUT,
    check_chart,
    parse_corners,
    read_boxes,
    sample_image,
)
from ..characterisation.display import (
    HoldOut,
    characterise_display,
    classify_patches,
    read_display_measurements,
)
from ..characterisation.display_profile import (
    DISPLAY_MODELS,
    load_display_profile,
    save_display_profile,
    validate_model,
)
from ..errors import InputError
from ..io.images import read_image
from ..io.profiles import COLUMN_ALIASES, numeric_columns, read_table, write_csv
from .common import add_action, add_actions, add_json_argument, check_output, print_json

log = logging.getLogger("showroom")


DESCRIPTION = """
Device characterisation: a display model turns colour into drive values, a camera model turns
RGB into XYZ (CIE 122-1996; Berns 1996; Finlayson et al. 2015).
"""


def add_arguments(p) -> None:
    csub = add_actions(p, "characterise_command")

    d = add_action(csub, "display", run_display,
                   help="fit a display model to measured patches and report held-out errors",
                   description="Fit a display model to a measurement file: CSV with columns R,G,B (drive "
                   "values 0..2^N-1) and X,Y,Z, or a CGATS export (RGB_R.. XYZ_Z). Black (0,0,0), one ramp "
                   "per channel up to full drive (the other channels at 0) and, for checking, mixtures. "
                   "Models: " + "; ".join(f"{k}: {v}" for k, v in DISPLAY_MODELS.items()) + ". Errors are "
                   "CIEDE2000 in CIELAB relative to the display's white.")
    d.add_argument("measurements", metavar="MEASUREMENTS", help="CSV or CGATS measurement file")
    d.add_argument("--model", default="gog", help="gog (CRT, default) or lut (LCD)")
    d.add_argument("-o", "--output", required=True, help="display profile to write (JSON)")
    d.add_argument("--bit-depth", type=int, metavar="N",
                   help="drive bit depth (default: from the full-drive value 2^N-1)")
    h = d.add_mutually_exclusive_group()
    h.add_argument("--holdout", type=float, default=0.25, metavar="FRACTION",
                   help="fraction of each channel's ramp levels held out of the fit (default "
                   "0.25); mixtures are always held out")
    h.add_argument("--holdout-file", metavar="F",
                   help="a second measurement file to test on (the first is then fitted whole)")
    d.add_argument("--seed", type=int, default=0, help="seed of the hold-out choice (default 0)")
    add_json_argument(d, "print the profile as JSON")

    a = add_action(csub, "apply", run_apply,
                   help="convert a list of drive values to XYZ (or XYZ to drive values)",
                   description="Convert a CSV of R,G,B drive values to X,Y,Z through a display profile, or "
                   "X,Y,Z to R,G,B with --inverse (out-of-gamut colours clipped and flagged).")
    a.add_argument("profile", metavar="display.json", help="a profile from 'characterise display'")
    a.add_argument("patches", metavar="PATCHES", help="CSV (or CGATS) with R,G,B or X,Y,Z")
    a.add_argument("-o", "--output", required=True, help="CSV to write")
    a.add_argument("--inverse", action="store_true", help="X,Y,Z in, drive values R,G,B out")

    c = add_action(csub, "camera", run_camera,
                   help="fit an RGB-to-XYZ model from a photographed ColorChecker",
                   description="Characterise a camera or scanner from a photograph of a 24-patch "
                   "ColorChecker: the central part of each patch is sampled (a perspective homography from "
                   "the four corners), and a model from the image's linear RGB to the reference XYZ is "
                   "fitted. Models: " + "; ".join(f"{k}: {v}" for k, v in CAMERA_METHODS.items()) + ".")
    c.add_argument("photo", metavar="PHOTO", help="PNG, TIFF, JPEG or EXR")
    g = c.add_mutually_exclusive_group(required=True)
    g.add_argument("--corners", metavar="x1,y1,x2,y2,x3,y3,x4,y4",
                   help="outer corners of the corner patches in pixels, clockwise from the "
                   "top-left (dark skin) patch's: then bluish green, black, white")
    g.add_argument("--boxes", metavar="BOXES.csv",
                   help="24 rows x0,y0,x1,y1 (pixels, inclusive) in patch order, sampled as given")
    c.add_argument("--reference", metavar="CSV",
                   help=f"reference colours: 24 rows of 8-bit sRGB (no header), or a header "
                   f"naming R,G,B, X,Y,Z or L,a,b (D50) (default: colour-science's "
                   f"'{DEFAULT_REFERENCE}')")
    c.add_argument("--model", default="3x3", help="3x3 (default) or root-polynomial")
    c.add_argument("--degree", type=int, default=2, help="root-polynomial degree, 2 or 3 "
                   "(default 2)")
    c.add_argument("--fraction", type=float, default=0.5,
                   help="central fraction of each patch's width sampled (default 0.5)")
    c.add_argument("-o", "--output", required=True, help="camera model to write (JSON)")
    add_json_argument(c, "print the model as JSON")


def _stat(label: str, e: dict, extra: str = "") -> str:
    if not e.get("patches"):
        return f"  ΔE00 {label}: no patches"
    return (f"  ΔE00 {label} ({e['patches']} patches{extra}): mean {e['mean']:.3f}, "
            f"median {e['median']:.3f}, max {e['max']:.3f}")


def run_display(args) -> int:

    model = validate_model(args.model)
    out = check_output(args.output, [args.measurements, args.holdout_file])
    meas = read_display_measurements(args.measurements, args.bit_depth)
    held = None
    if args.holdout_file is not None:
        h = read_display_measurements(args.holdout_file, args.bit_depth)
        held = (h.drive, h.xyz)
    try:
        holdout = HoldOut(fraction=args.holdout, seed=args.seed, data=held,
                          path=args.holdout_file)
        profile = characterise_display(meas.drive, meas.xyz, model, args.bit_depth,
                                       holdout=holdout, source=Path(args.measurements).name,
                                       path=args.measurements)
    except InputError as exc:
        raise exc.with_path(args.measurements)
    from dataclasses import replace

    profile = replace(profile, notes=meas.notes + profile.notes)
    save_display_profile(profile, out)
    for n in profile.notes:
        log.warning("%s: %s", args.measurements, n)
    if args.json:
        print_json(profile.to_dict())
        return 0
    sets = classify_patches(meas.drive, profile.bit_depth)
    w, xy = profile.white, profile.white_xy
    print(f"{out}: {model} display model, {profile.bit_depth}-bit, from {args.measurements} "
          f"({len(meas.drive)} patches: {sets.black.size} black, "
          f"{sum(r.size for r in sets.ramps)} ramp, "
          + (f"{sets.greys.size} grey-ramp, " if sets.greys.size else "")
          + f"{sets.mixtures.size} mixture)")
    if np.any(profile.loading):
        print(f"  channel load (additivity failure) a = {np.round(profile.loading, 5).tolist()}")
    print(f"  white XYZ {w[0]:.4g} {w[1]:.4g} {w[2]:.4g} (x {xy[0]:.4f}, y {xy[1]:.4f}); "
          f"black Y {profile.black[1]:.4g}")
    if model == "gog":
        print(f"  {'channel':8s}{'gain':>9s}{'offset':>9s}{'gamma':>9s}")
        for ch, c in zip("RGB", profile.curves):
            print(f"  {ch:8s}{c.gain:9.4f}{c.offset:9.4f}{c.gamma:9.4f}")
    else:
        print("  LUT nodes per channel: " + ", ".join(
            f"{ch} {c.x.size}" for ch, c in zip("RGB", profile.curves)))
    e = profile.errors
    print(_stat("training", e["training"]))
    ho = e["held_out"]
    split = (f": {ho['ramps']['patches']} ramp, {ho['mixtures']['patches']} mixture"
             if ho.get("patches") else "")
    print(_stat("held out", ho, split) + (f"; {ho['selection']}" if ho.get("patches") else ""))
    if ho.get("mixtures", {}).get("patches"):
        print(_stat("held-out mixtures", ho["mixtures"]))
    return 0


def _other_columns(table, used) -> list[int]:

    names = {a.upper() for k in used for a in COLUMN_ALIASES[k]} | {"OUT_OF_GAMUT"}
    return [] if table.fields is None else [j for j, f in enumerate(table.fields)
                                            if f.upper() not in names]


def run_apply(args) -> int:

    out = check_output(args.output, [args.profile, args.patches])
    profile = load_display_profile(args.profile)
    table = read_table(args.patches)
    src, dst = (("X", "Y", "Z"), ("R", "G", "B")) if args.inverse else (("R", "G", "B"),
                                                                         ("X", "Y", "Z"))
    verb = "--inverse takes" if args.inverse else "apply takes"
    values = numeric_columns(table, src, what=f"{verb} columns {','.join(src)}")
    try:
        if args.inverse:
            result, flag = profile.inverse(values)
        else:
            result, flag = profile.forward(values), None
    except InputError as exc:
        raise exc.with_path(args.patches)
    keep = _other_columns(table, src + dst)
    header = [(table.fields or ())[j] for j in keep] + list(src) + list(dst)
    if flag is not None:
        header.append("out_of_gamut")
    rows = []
    for k, row in enumerate(table.rows):
        r = [row[j] for j in keep] + [float(v) for v in values[k]] + [float(v) for v in result[k]]
        if flag is not None:
            r.append(int(flag[k]))
        rows.append(r)
    write_csv(out, header, rows)
    note = ""
    if flag is not None and flag.any():
        note = f"; {int(flag.sum())} outside the display's gamut (clipped, out_of_gamut = 1)"
        log.warning("%s: %d colour(s) outside the display's gamut, clipped", args.patches,
                    int(flag.sum()))
    print(f"{args.patches} -> {out}: {len(rows)} colour(s), {','.join(src)} -> {','.join(dst)} "
          f"through {args.profile} ({profile.model}){note}")
    return 0


# Patches whose encoded mean reaches this in any channel are taken as clipped by the camera.
CLIPPED_LEVEL = 0.99


def run_camera(args) -> int:
    from dataclasses import replace


    out = check_output(args.output, [args.photo, args.reference, args.boxes])
    reference = reference_chart(args.reference, COLORCHECKER_LAYOUT.patches)
    corners = parse_corners(args.corners) if args.corners is not None else None
    boxes = read_boxes(args.boxes) if args.boxes is not None else None
    image = read_image(args.photo)
    try:
        sample = sample_image(image, corners=corners, boxes=boxes, fraction=args.fraction)
        rho = check_chart(sample, reference.XYZ[:, 1], reference.labels)
    except InputError as exc:
        raise exc.with_path(args.photo)
    clipped = (sample.encoded_means >= CLIPPED_LEVEL).any(axis=1)
    notes = []
    if image.assumed:
        notes.append(image.colour_note())
    if clipped.any():
        names = ", ".join(reference.labels[k] for k in np.flatnonzero(clipped))
        notes.append(f"patch(es) {names} clipped by the camera: left out of the fit")
    model = fit_camera(sample.means, reference.XYZ, args.model, args.degree,
                       white_xy=reference.white_xy, reference=reference.source,
                       labels=reference.labels, use=~clipped)
    errors = dict(model.errors)
    errors["chart"] = {
        "photo": str(args.photo),
        "sampling": sample.method,
        "corners": None if corners is None else corners.tolist(),
        "pixels_per_patch_min": int(sample.counts.min()),
        "luminance_rank_correlation": rho,
        "max_patch_std": float(sample.encoded_stds.max()),
    }
    model = replace(model, errors=errors, notes=tuple(notes))
    save_camera_model(model, out)
    for n in notes:
        log.warning("%s: %s", args.photo, n)
    if args.json:
        print_json(model.to_dict())
        return 0
    print(f"{out}: {model.describe()} from {args.photo}")
    print(f"  reference {reference.source}; {sample.method}, ≥ {int(sample.counts.min())} pixels "
          f"a patch; luminance rank correlation {rho:.3f}")
    print(_stat("training", errors["training"]))
    print(_stat("leave-one-out", errors["leave_one_out"]))
    worst = sorted((p for p in errors["patches"] if p["used"]),
                   key=lambda p: -p["dE00_leave_one_out"])[:3]
    print("  worst (leave-one-out): " + ", ".join(
        f"{p['patch']} {p['dE00_leave_one_out']:.2f}" for p in worst))
    return 0
