"""``showroom grade A B``: ΔE, texture strength, K_W and the ISO 105-A05 grade (§6.4)."""

from __future__ import annotations

from ..colour.difference import delta_E
from ..colour.encoding import srgb_decode
from ..colour.spaces import XYZ_to_Lab, linear_srgb_to_XYZ, srgb_to_Lab
from ..errors import InputError
from ..perception.greyscale import grade_iso105_a05
from ..perception.texture_difference import texture_adjusted_difference
from ..texture.analysis import analyse_texture
from ..validate.compare import compare_images
from .common import (
    add_image_pair_arguments,
    add_json_argument,
    image_pair_report,
    print_json,
    read_image_pair,
)

AVERAGING = {
    "xyz": "CIELAB of the region's mean XYZ (light averaged, as a spectrophotometer aperture does)",
    "lab": "mean of the region's per-pixel CIELAB values",
}


DESCRIPTION = """
Grade image B (the specimen) against image A (the original). Prints pixel-wise ΔE*ab, ΔE94 and
CIEDE2000 statistics (A the reference), the texture strength W_Y (6.5) of A, the parametric
factor K_W and texture-adjusted visual difference K_W·ΔE (Shen & Xin (6.8), Table 6.2, pooled
slope), and the ISO 105-A05 grey-scale grade of B's mean colour against A's. CIELAB of the sRGB
values: D65, 2°.
"""


def add_arguments(p) -> None:
    add_image_pair_arguments(p, "the original / reference (PNG, TIFF, JPEG or EXR)",
                             "the specimen to grade (same size as A)",
                             "mask image, white = the region to grade")
    p.add_argument("--average", choices=sorted(AVERAGING), default="xyz",
                   help="how a region's colour is formed for the grade: " + "; ".join(
                       f"{k}: {v}" for k, v in AVERAGING.items()) + " (default xyz)")
    add_json_argument(p, "print one JSON object")


def region_Lab(encoded, mask, average: str):
    """CIELAB ``(3,)`` (D65, 2°) of a region of an sRGB-encoded image by ``average``."""
    import numpy as np


    px = encoded[mask] if mask is not None else encoded.reshape(-1, 3)
    if average == "lab":
        return np.asarray(srgb_to_Lab(px)).mean(axis=0)
    return np.asarray(XYZ_to_Lab(linear_srgb_to_XYZ(srgb_decode(px)).mean(axis=0)))


def grade_images(encoded_a, encoded_b, mask=None, average: str = "xyz") -> dict:
    """The ``grade`` report of two sRGB-encoded float images ``(H, W, 3)`` (JSON-ready)."""
    if average not in AVERAGING:
        raise InputError(f"unknown averaging {average!r}; choose one of: {', '.join(AVERAGING)}")
    report = compare_images(encoded_a, encoded_b, mask=mask)
    texture = analyse_texture(encoded_a, mask=mask)
    lab_a = region_Lab(encoded_a, mask, average)
    lab_b = region_Lab(encoded_b, mask, average)
    mean_dE76 = float(delta_E(lab_a, lab_b, "CIE 1976"))
    adjusted = texture_adjusted_difference(mean_dE76, texture.W_Y)
    grade = grade_iso105_a05(lab_a, lab_b)
    ts = texture.texture_strength
    return {
        "pixels": report["pixels"],
        "size": report["size"],
        "lab_reference": report["lab_reference"],
        "reference_image": "A (the original; the standard for ΔE94 and CMC)",
        "delta_E": {k: report[k] for k in ("dE76", "dE94", "dE94_textiles", "dE00", "CMC")},
        "texture": {
            "of": "A",
            "W_Y": texture.W_Y,
            "Y_left": ts.y_left,
            "Y_right": ts.y_right,
            "units": "8-bit code values of Y = 0.299R + 0.587G + 0.114B (6.2), sRGB-encoded",
            "smoothing_sigma_bins": ts.smoothing_sigma_bins,
            "notes": list(texture.notes),
        },
        "mean_colour": {
            "averaging": AVERAGING[average],
            "Lab_a": lab_a.tolist(),
            "Lab_b": lab_b.tolist(),
            "dE76": mean_dE76,
            "dE00": float(delta_E(lab_a, lab_b, "CIE 2000")),
        },
        "K_W": adjusted.K_W,
        "texture_adjusted": {**adjusted.to_dict(),
                             "delta_E_basis": "ΔE*ab between the two regions' mean colours"},
        "grade": {
            **grade.to_dict(),
            "graded": "B's region colour (specimen) against A's (original), each one colour "
            f"formed as: {AVERAGING[average]}; not a mean of pixel ΔE",
            "colorimetry_note": "ISO 105-A05 asks for D65 and the 10° observer; these are the "
            "images' sRGB colours (D65, 2°) unless the images were characterised",
        },
    }


def run(args) -> int:

    image_a, image_b, mask = read_image_pair(args.image_a, args.image_b, args.mask)
    report = grade_images(image_a.encoded_rgb(), image_b.encoded_rgb(), mask, args.average)
    report = image_pair_report(args, image_a, image_b, report)
    if args.json:
        print_json(report)
    else:
        _print(report)
    return 0


def _print(r: dict) -> None:
    region = "mask " + r["mask"] if r["mask"] else "all pixels"
    print(f"{r['b']} graded against {r['a']}: {r['pixels']} pixels ({region}); CIELAB D65, 2°")
    print(f"  {'pixel-wise':18s}{'mean':>9s}{'median':>9s}{'p95':>9s}{'max':>9s}")
    for key, label in (("dE76", "ΔE*ab"), ("dE94", "ΔE94"), ("dE00", "ΔE00")):
        s = r["delta_E"][key]
        print(f"  {label:18s}{s['mean']:9.3f}{s['median']:9.3f}{s['p95']:9.3f}{s['max']:9.3f}")
    mc, t, ta, g = r["mean_colour"], r["texture"], r["texture_adjusted"], r["grade"]
    print(f"  mean colours: ΔE*ab {mc['dE76']:.3f}, ΔE00 {mc['dE00']:.3f} ({mc['averaging']})")
    print(f"  texture of A: W_Y {t['W_Y']:.2f} code values (6.5)")
    print(f"  K_W {ta['K_W']:.3f} (pooled slope {ta['relation']['slope_per_W_Y_unit']:g} per W_Y "
          f"unit): texture-adjusted ΔV {ta['delta_V']:.3f}")
    print(f"  ISO 105-A05: ΔE_F {g['delta_E_F']:.3f}, grey scale {g['grey_scale']:.2f}, "
          f"grade {g['label']}")
    for note in t["notes"] + ta["notes"] + g["notes"]:
        print(f"  note: {note}")
