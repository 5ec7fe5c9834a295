"""``showroom compare A B``: pixel-wise colour differences, a ΔE map and S-CIELAB (§6.3)."""

from __future__ import annotations

import logging
import math
from pathlib import Path

from ..characterisation.camera import lab_as_srgb, load_camera_model
from ..colour.encoding import srgb_encode
from ..errors import InputError
from ..validate.compare import compare_images, compare_with_map, write_delta_e_map
from .common import (
    add_image_pair_arguments,
    add_json_argument,
    check_output,
    image_pair_report,
    print_json,
    read_image_pair,
)

log = logging.getLogger("showroom")

DEFAULT_VIEWING_DISTANCE_MM = 500.0
DEFAULT_DPI = 300.0


DESCRIPTION = """
Compare two images pixel by pixel in CIELAB (the sRGB reference: D65, 2° observer); A is the
reference. Prints mean, median, 95th percentile and maximum of ΔE*ab, ΔE94 (graphic arts and
textiles), CIEDE2000 and CMC(2:1). --scielab adds the spatial colour difference S-CIELAB (Zhang
& Wandell 1996), which blurs both images as the eye does at the given viewing distance and
resolution.
"""


def add_arguments(p) -> None:
    add_image_pair_arguments(p, "reference image (PNG, TIFF, JPEG or EXR)",
                             "image to compare with A (same size)",
                             "mask image, white = pixels to compare")
    add_json_argument(p, "print one JSON object")
    p.add_argument("--map", metavar="FILE",
                   help="write the ΔE00 map: a .png heat map or the raw values as .exr")
    p.add_argument("--scielab", action="store_true",
                   help="add S-CIELAB ΔE00 and ΔE76 (spatial colour difference)")
    p.add_argument("--viewing-distance", type=float, metavar="MM",
                   help="S-CIELAB viewing distance in mm "
                   f"(default {DEFAULT_VIEWING_DISTANCE_MM:g})")
    p.add_argument("--dpi", type=float,
                   help="S-CIELAB resolution of the image as seen, in dots per inch (default: the "
                   f"file's resolution tag, else {DEFAULT_DPI:g})")
    p.add_argument("--camera", metavar="camera.json",
                   help="a camera model from 'showroom characterise camera': both images go "
                   "through it to XYZ and CIELAB (relative to its reference white), so that ΔE "
                   "is device-independent")


def _positive(value, option: str) -> float | None:
    if value is None:
        return None
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be a positive number, not {value:g}")
    return float(value)


def _file_dpi(image) -> float | None:
    """Resolution from the file's tags (OpenImageIO XResolution/ResolutionUnit), if any."""
    md = image.metadata
    res = md.get("XResolution")
    unit = str(md.get("ResolutionUnit", "")).lower()
    if not isinstance(res, (int, float)) or not res > 0:
        return None
    if unit in ("in", "inch", "2"):
        return float(res)
    if unit in ("cm", "3"):
        return float(res) * 2.54
    return None


def _encoded(image):
    """sRGB values to compare.  XYZ images (the renderer's EXRs) unclipped, so that colours
    outside the sRGB gamut keep their CIELAB (the matrix and transfer function invert exactly)."""
    if image.encoding == "xyz":
        return srgb_encode(image.linear_rgb())
    return image.encoded_rgb()


def _check_map_path(path: str, inputs) -> Path:

    out = check_output(path, inputs)
    if out.suffix.lower() not in (".png", ".exr"):
        raise InputError(f"--map must end in .png or .exr, not {out.suffix or '(none)'}", out)
    if out.is_dir():
        raise InputError("--map is a folder; give a file name", out)
    return out


def run(args) -> int:

    distance = _positive(args.viewing_distance, "--viewing-distance")
    dpi = _positive(args.dpi, "--dpi")
    map_path = None
    if args.map is not None:
        map_path = _check_map_path(args.map, [args.image_a, args.image_b, args.mask, args.camera])
    camera = None
    if args.camera is not None:
        camera = load_camera_model(args.camera)


    image_a, image_b, mask = read_image_pair(args.image_a, args.image_b, args.mask)

    scielab = None
    dpi_source = None
    if args.scielab:
        if dpi is not None:
            dpi_source = "--dpi"
        else:
            dpi = _file_dpi(image_a)
            dpi_source = f"{args.image_a} resolution tag" if dpi is not None else "default"
            dpi = dpi if dpi is not None else DEFAULT_DPI
        distance = distance if distance is not None else DEFAULT_VIEWING_DISTANCE_MM
        scielab = {"viewing_distance_mm": distance, "dpi": dpi}
    elif distance is not None or dpi is not None:
        log.warning("--viewing-distance and --dpi only matter with --scielab")

    if camera is not None:
        # Camera RGB → XYZ → CIELAB (its reference white), carried as the sRGB values with that
        # CIELAB so the comparison below computes its ΔE from the camera's colours.
        a = lab_as_srgb(camera.to_Lab(image_a.linear_rgb()))
        b = lab_as_srgb(camera.to_Lab(image_b.linear_rgb()))
    else:
        a, b = _encoded(image_a), _encoded(image_b)
    if map_path is not None:
        report, dE = compare_with_map(a, b, mask=mask, scielab=scielab, method="CIE 2000")
    else:
        report, dE = compare_images(a, b, mask=mask, scielab=scielab), None
    if scielab is not None:
        report["scielab"]["dpi_source"] = dpi_source
    report = image_pair_report(args, image_a, image_b, report)
    if camera is not None:
        report["lab_reference"] = (f"CIELAB of the camera model {args.camera} "
                                   f"({camera.describe()}), relative to its reference white")
        report["camera"] = str(args.camera)
    if map_path is not None:
        write_delta_e_map(map_path, dE, mask=mask,
                          title=f"ΔE00: {Path(args.image_a).name} vs {Path(args.image_b).name}")
        report["map"] = str(map_path)

    if args.json:
        print_json(report)
    else:
        _print_table(report)
    return 0


_LABELS = (
    ("dE76", "ΔE*ab (1976)"),
    ("dE94", "ΔE94"),
    ("dE94_textiles", "ΔE94 textiles"),
    ("dE00", "ΔE00 (CIEDE2000)"),
    ("CMC", "CMC(2:1)"),
)


def _print_table(report: dict) -> None:
    region = "mask " + report["mask"] if report["mask"] else "all pixels"
    lab = f"camera model {report['camera']}" if report.get("camera") else "CIELAB D65, 2°"
    print(f"{report['a']} (reference) vs {report['b']}: {report['pixels']} pixels ({region}); "
          f"{lab}")
    print(f"  {'':22s}{'mean':>9s}{'median':>9s}{'p95':>9s}{'max':>9s}")

    def row(label, s):
        print(f"  {label:22s}{s['mean']:9.3f}{s['median']:9.3f}{s['p95']:9.3f}{s['max']:9.3f}")

    for key, label in _LABELS:
        row(label, report[key])
    sc = report.get("scielab")
    if sc:
        geometry = (
            f"{sc['viewing_distance_mm']:g} mm, {sc['dpi']:g} dpi ({sc['dpi_source']}), "
            f"{sc['samples_per_degree']:.1f} samples/degree"
        )
        row("S-CIELAB ΔE00", sc["dE00"])
        row("S-CIELAB ΔE*ab", sc["dE76"])
        print(f"  S-CIELAB viewing: {geometry}")
        if sc.get("note"):
            print(f"  note: {sc['note']}")
    if report.get("map"):
        print(f"  ΔE00 map: {report['map']}")
