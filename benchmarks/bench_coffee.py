"""A real photograph: scikit-image's coffee.png, a glazed red cup and saucer with highlights.

The object region (reproducible, no hand painting):
1. the red glaze: rgb chromaticity r = R/(R+G+B) of linear sRGB > 0.8 (the wooden table and the
   crema reach 0.72, the porcelain interior 0.46-0.53) and largest linear channel ≥ 0.004;
2. inside the saucer's outline, a hand-specified ellipse centred at (x, y) = (278, 233) px with
   semi-axes 203 × 158 px, which keeps the table's dark red grain out;
3. the largest connected component; then closing by a disk of radius 2 and filling the holes of
   up to 600 px: the highlights, which fail 1. but lie inside the glaze, join the region, while
   the spoon (≈ 8,000 px) stays out.

V_S from a white box on the cup's porcelain interior wall, (x0, y0, x1, y1) = (260, 30, 320, 45);
the max-RGB estimate is reported beside it.  Highlight pixels are defined on the source alone: the
region's pixels within 15° of V_S (the glaze's body colour lies ~38° from it).

Measured:
a. the highlight lands in β, not α: the share of highlight pixels whose β term carries more than
   half of the luminance, and the median α of highlight pixels over that of the body pixels in a
   3-px ring around them (1 = the highlight leaves no trace in α), also without the clipped
   pixels (whose colour is lost);
b. self-transfer (the cup to its own body colour, through 8-bit output as the CLI writes it):
   CIEDE2000 on the object region, mean / median / 95th percentile, for both synthesis methods;
c. transfer to another colour (lab:45,5,-45, D65/10°): C*ab of the highlight pixels in CIELAB with
   V_S as the white (0 = the light's own colour) before and after, beside the new body's C*ab.

Run: .venv/bin/python benchmarks/bench_coffee.py [--json FILE]
"""

from __future__ import annotations

import json

import numpy as np
from common import bench_parser, write_results

from showroom.io.jsonio import to_jsonable

WHITE_BOX = (260, 30, 320, 45)
ELLIPSE = ((278.0, 233.0), (203.0, 158.0))
HIGHLIGHT_ANGLE = 15.0
OTHER_COLOUR = "lab:45,5,-45"


def coffee_linear() -> tuple[np.ndarray, np.ndarray]:
    """(8-bit sRGB image, linear float64) of skimage.data.coffee()."""
    from skimage import data

    from showroom.colour.encoding import srgb_decode

    rgb8 = data.coffee()
    return rgb8, srgb_decode(rgb8 / 255.0)


def coffee_region(linear: np.ndarray) -> np.ndarray:
    """The glazed cup and saucer, boolean (H, W), by the steps of the module docstring."""
    from scipy import ndimage as ndi

    h, w = linear.shape[:2]
    yy, xx = np.mgrid[:h, :w]
    (cx, cy), (ax, ay) = ELLIPSE
    ellipse = ((xx - cx) / ax) ** 2 + ((yy - cy) / ay) ** 2 <= 1.0
    s = linear.sum(axis=-1)
    r = np.where(s > 0, linear[..., 0] / np.where(s > 0, s, 1), 0.0)
    glaze = (r > 0.8) & (linear.max(axis=-1) >= 0.004) & ellipse
    labels, _ = ndi.label(glaze)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    glaze = labels == int(np.argmax(sizes))
    disk = np.hypot(*np.mgrid[-2:3, -2:3]) <= 2
    closed = ndi.binary_closing(glaze, structure=disk)
    holes = ndi.binary_fill_holes(closed) & ~closed
    hl, _ = ndi.label(holes)
    hole_sizes = np.bincount(hl.ravel())
    small = (hole_sizes <= 600)[hl] & holes
    return (closed | small) & ellipse


def measure(v_s: str = "white-box", method_names=("dichromatic", "residual")) -> dict:
    """The numbers of the module docstring; ``v_s`` is ``white-box`` or an estimate's name."""
    from scipy import ndimage as ndi

    from showroom.colour.difference import delta_E
    from showroom.colour.spaces import linear_srgb_to_Lab, linear_srgb_to_XYZ
    from showroom.io.targets import parse_target
    from showroom.colour.encoding import srgb_decode, srgb_encode
    from showroom.shading import Y_LINEAR_SRGB, angle_to
    from showroom.synthesis.illuminant_colour import (
        estimate_illuminant_colour,
        from_white_patch,
        linear_clip_level,
    )
    from showroom.synthesis.transfer import (
        body_from_colour,
        body_from_separation,
        separate_image,
        synthesise_transfer,
    )

    rgb8, lin = coffee_linear()
    region = coffee_region(lin)
    vs = (from_white_patch(lin, box=WHITE_BOX) if v_s == "white-box"
          else estimate_illuminant_colour(lin, v_s))
    sep = separate_image(lin, vs, region)
    r = sep.regions[0]
    px = lin[region]
    clipped = (px >= linear_clip_level("srgb")).any(axis=1)
    highlight = angle_to(px, vs.rgb) < HIGHLIGHT_ANGLE
    body_lum = r.alpha * float(r.body.V_B @ Y_LINEAR_SRGB)
    spec_lum = r.beta * float(vs.rgb @ Y_LINEAR_SRGB)
    share = spec_lum / np.maximum(body_lum + spec_lum, 1e-12)
    hmap = np.zeros(region.shape, dtype=bool)
    hmap[region] = highlight
    hmap_unclipped = np.zeros(region.shape, dtype=bool)
    hmap_unclipped[region] = highlight & ~clipped
    ring = ndi.binary_dilation(hmap, iterations=3) & ~hmap & region
    amap = sep.alpha_map()
    out = {
        "region_pixels": int(region.sum()),
        "V_S": vs.to_dict(),
        "V_S_max_rgb_chromaticity": estimate_illuminant_colour(lin, "max-rgb").chromaticity,
        "body": r.body.to_dict(),
        "highlight_pixels": int(highlight.sum()),
        "highlight_beta_dominated_share": float((share[highlight] > 0.5).mean()),
        "highlight_clipped_pixels": int((highlight & clipped).sum()),
        "highlight_alpha_over_ring_alpha": float(np.median(amap[hmap]) / np.median(amap[ring])),
        "unclipped_highlight_alpha_over_ring_alpha": float(np.median(amap[hmap_unclipped])
                                                           / np.median(amap[ring])),
        "body_pixels_beta_dominated_share": float((share[~highlight] > 0.5).mean()),
    }

    def as_8bit(linear):
        return np.rint(srgb_encode(np.clip(linear, 0, 1)) * 255) / 255

    lab_src = linear_srgb_to_Lab(lin[region])
    own = body_from_separation(r, vs.rgb, vs.rgb)
    for m in method_names:
        res, _ = synthesise_transfer(lin, sep, own, method=m)
        dE = delta_E(linear_srgb_to_Lab(srgb_decode(as_8bit(res))[region]), lab_src, "CIE 2000")
        out[f"self_dE00_{m}"] = {"mean": float(dE.mean()), "median": float(np.median(dE)),
                                 "p95": float(np.percentile(dE, 95))}
    # Chroma relative to the light: CIELAB with V_S (at Y = 1) as the white.
    white = linear_srgb_to_XYZ(vs.rgb / float(vs.rgb @ Y_LINEAR_SRGB))

    def chroma(linear):
        import colour

        from showroom.colour.spaces import XYZ_to_Lab

        lab = XYZ_to_Lab(linear_srgb_to_XYZ(linear), colour.XYZ_to_xy(white))
        return np.hypot(lab[..., 1], lab[..., 2])

    tgt = parse_target(OTHER_COLOUR)
    res, rep = synthesise_transfer(lin, sep, body_from_colour(tgt.linear_srgb(), vs.rgb))
    new = srgb_decode(as_8bit(res))[region]
    out["other_colour"] = {
        "target": OTHER_COLOUR,
        "highlight_chroma_source": float(chroma(px[highlight]).mean()),
        "highlight_chroma_output": float(chroma(new[highlight]).mean()),
        "body_chroma_output": float(np.median(chroma(new[~highlight]))),
        "highlight_angle_to_V_S_output_deg": float(angle_to(new[highlight], vs.rgb).mean()),
        "clipped_pixels": rep["out_of_range_pixels"],
    }
    return out


def main(argv=None) -> int:
    p = bench_parser(__doc__)
    args = p.parse_args(argv)
    result = to_jsonable(measure())
    print(json.dumps(result, indent=2))
    write_results("coffee", result, also=args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
