"""Renderer fidelity on real glTF products (the shoe, the velvet sofa, the sheen chair).

1. Per variant of GlamVelvetSofa and SheenChair: the mean fabric colour (CIELAB, D65, 2°, sRGB
   white) of the physical render (Mitsuba, spectral, with the Charlie sheen BSDF) and of the
   pyrender preview, beside the Khronos reference screenshot's (the sofa's; region statistics of
   screenshot_variants.jpg); render time with and without the sheen layer, in the same process.
2. Preview vs physical per product × illuminant (D65, A, FL11): the mean of per-pixel CIEDE2000
   over the product's pixels and the CIEDE2000 of their mean colours, against the mean of two
   physical renders (seeds 0 and 1) with its noise floor beside it, and what the error comes from
   cause by cause (:func:`preview_vs_physical`); in the catalogue's cross-validation CIELAB
   (white: the illuminant's chromaticity at the physical render's 99th-percentile Y).

Every product stands on the catalogue's generated studio stage (showroom.pipeline.studio.
studio_scene).  ``--before DIR`` runs the same measurement (2) with the showroom package found
in DIR (an export of an older commit), for a before/after table.

    .venv/bin/python benchmarks/bench_product_fidelity.py [--size 128x96] [--spp 64]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from showroom.io.spectrum_syntax import scene_under

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

ILLUMINANTS = ("D65", "A", "FL11")
PRODUCTS = {
    "shoe": ("materials-variants-shoe", "glTF/MaterialsVariantsShoe.gltf", None),
    "sofa": ("glam-velvet-sofa", "GlamVelvetSofa.glb", "Navy"),
    "chair": ("sheen-chair", "SheenChair.glb", "Mango Velvet"),
}
# Fabric regions of screenshot_variants.jpg (x0, x1, y0, y1), one per sofa, clear of overlaps.
SCREENSHOT_BOXES = {"Black": (30, 190, 80, 125), "Champagne": (110, 300, 190, 240),
                    "Gray": (200, 330, 275, 325), "Navy": (290, 500, 375, 430),
                    "Pale Pink": (390, 700, 470, 530)}


def screenshot_lab(path: Path) -> dict:
    """Mean CIELAB (D65) of each sofa's fabric region in the Khronos screenshot: the mean of the
    linear sRGB of the region's pixels (background-white pixels, L* > 95, left out)."""
    import OpenImageIO as oiio

    from showroom.colour.spaces import XYZ_to_Lab, linear_srgb_to_XYZ
    from showroom.colour.encoding import srgb_decode

    img = np.asarray(oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT))[..., :3]
    out = {}
    for name, (x0, x1, y0, y1) in SCREENSHOT_BOXES.items():
        lin = srgb_decode(img[y0:y1, x0:x1].reshape(-1, 3).astype(np.float64))
        lab = XYZ_to_Lab(linear_srgb_to_XYZ(lin))
        keep = lab[:, 0] <= 95
        out[name] = _lab_summary(XYZ_to_Lab(linear_srgb_to_XYZ(lin[keep].mean(axis=0))))
    return out


def _lab_summary(lab) -> dict:
    lab = np.asarray(lab, dtype=np.float64)
    c = float(np.hypot(lab[1], lab[2]))
    h = float(np.degrees(np.arctan2(lab[2], lab[1])) % 360)
    return {"L": round(float(lab[0]), 2), "a": round(float(lab[1]), 2),
            "b": round(float(lab[2]), 2), "C": round(c, 2), "h": round(h, 1)}


def product_scene(key: str, variant, size, spp):
    from showroom.pipeline.studio import studio_scene

    folder, name, _ = PRODUCTS[key]
    from common import shared

    path = shared(folder, name)
    if path is None:
        raise SystemExit(f"needs ../shared/data/{folder}")
    scene, variants = studio_scene(path, key, ROOT / "assets" / "generated")
    if variant is not None:
        scene = scene.with_gltf_variant(key, variant)
    return scene.with_render(width=size[0], height=size[1], spp=spp, seed=0), variants


def masks(scene):
    """``(product, fabric)`` pixel masks from a preview segmentation (same camera and meshes as
    the physical render)."""
    from showroom.render.preview import Preview

    with Preview(scene) as p:
        prod = [o.name for o in scene.objects if not o.name.endswith("studio-floor")]
        fabric = [o for o in prod if "fabric" in o.lower()] or prod
        m_prod = np.zeros((p.height, p.width), bool)
        m_fab = np.zeros_like(m_prod)
        for o in prod:
            m = p.object_mask(o)
            m_prod |= m
            if o in fabric:
                m_fab |= m
    return m_prod, m_fab


def mean_lab(xyz, mask) -> dict:
    from showroom.colour.spaces import XYZ_to_Lab

    return _lab_summary(XYZ_to_Lab(np.asarray(xyz, dtype=np.float64)[mask].mean(axis=0)))


def delta_e_mask(ref_xyz, xyz, mask, illuminant: str) -> dict:
    """CIEDE2000 of ``xyz`` against ``ref_xyz`` over ``mask``, the catalogue's CIELAB (white:
    the illuminant's chromaticity at the reference's 99th-percentile Y)."""
    import colour

    from showroom.colour.spaces import XYZ_to_Lab
    from showroom.colour.difference import delta_E

    white_xy = colour.XYZ_to_xy(colour.sd_to_XYZ(colour.SDS_ILLUMINANTS[illuminant]))
    y = np.asarray(ref_xyz)[..., 1]
    white_Y = float(np.percentile(y, 99))
    a = XYZ_to_Lab(np.asarray(ref_xyz, np.float64)[mask] / white_Y, white_xy)
    b = XYZ_to_Lab(np.asarray(xyz, np.float64)[mask] / white_Y, white_xy)
    de = np.asarray(delta_E(a, b, "CIE 2000"))
    return {"mean": round(float(de.mean()), 3), "p95": round(float(np.percentile(de, 95)), 3)}


def srgb_gamut(xyz):
    """XYZ clipped to the sRGB gamut (linear RGB in 0–1 is kept; brighter than 1 too, only the
    negative channels are clipped): what an RGB renderer can show at all."""
    from showroom.colour.spaces import XYZ_to_linear_srgb, linear_srgb_to_XYZ

    return linear_srgb_to_XYZ(np.maximum(XYZ_to_linear_srgb(np.asarray(xyz, np.float64)), 0.0))


def render(scene, backend: str, **options):
    from showroom.render.backends import render_scene

    t = time.perf_counter()
    r = render_scene(scene, backend=backend, progress=False, **options)
    return r, time.perf_counter() - t


def render_physical(scene, sheen: bool):
    """XYZ and the seconds of ``mi.render`` alone, with or without the sheen layer."""
    from showroom.render.mitsuba.render import render_xyz
    from showroom.render.mitsuba.scene import (load_mitsuba_scene, register_scene_plugins,
                                               translate_scene)
    from showroom.render.mitsuba.variants import select_variant

    select_variant(scene.render.variant)
    register_scene_plugins()
    tr = translate_scene(scene, sheen=sheen)
    loaded = load_mitsuba_scene(tr.scene_dict)
    render_xyz(loaded, 1, seed=1, progress=False)  # kernels traced and compiled
    t = time.perf_counter()
    xyz = render_xyz(loaded, tr.spp, seed=scene.render.seed, progress=False)
    return xyz, time.perf_counter() - t


def _stats(ref_xyz, xyz, mask, illuminant: str, white_Y: float, blur: float = 0.0) -> dict:
    """Mean and p95 of the per-pixel CIEDE2000 over ``mask`` and the CIEDE2000 of the mask's
    mean colours (the mean XYZ of each image over the mask), in the catalogue's CIELAB;
    ``blur``: both images first smoothed by a Gaussian of that many pixels."""
    import colour
    from scipy.ndimage import gaussian_filter

    from showroom.colour.spaces import XYZ_to_Lab
    from showroom.colour.difference import delta_E

    a, b = np.asarray(ref_xyz, np.float64), np.asarray(xyz, np.float64)
    if blur:
        a, b = (np.stack([gaussian_filter(x[..., c], blur) for c in range(3)], -1)
                for x in (a, b))
    white_xy = colour.XYZ_to_xy(colour.sd_to_XYZ(colour.SDS_ILLUMINANTS[illuminant]))
    la, lb = (XYZ_to_Lab(x[mask] / white_Y, white_xy) for x in (a, b))
    de = np.asarray(delta_E(la, lb, "CIE 2000"))
    ma, mb = (XYZ_to_Lab(x[mask].mean(axis=0) / white_Y, white_xy) for x in (a, b))
    return {"per_pixel_mean": round(float(de.mean()), 3),
            "per_pixel_p95": round(float(np.percentile(de, 95)), 3),
            "mean_colour": round(float(delta_E(ma, mb, "CIE 2000")), 3)}


def preview_vs_physical(size, spp, preview_options: dict, noise: bool = True,
                        causes: bool = True) -> dict:
    """Per product × illuminant, the preview against the physical render, over the product's
    pixels less a 2-pixel rim (silhouette pixels mix product and background through different
    reconstruction filters: Mitsuba's Gaussian, pyrender's 4× multisampling box), both as the
    mean of per-pixel ΔE00 and as the ΔE00 of the mask's mean colours.

    The reference is the mean of two physical renders of ``spp`` samples (seeds 0 and 1); its
    noise floor is their ΔE00 / 2 (the noise of one render is ΔE00(seed 0, seed 1) / √2, of the
    mean of two / 2): a noiseless preview that matched the physics exactly would still score it
    per pixel.  ``causes``: what the remaining error comes from, one measurement each: the rim
    (the whole mask), sub-pixel detail (both images smoothed by σ = 1 px), the traced
    visibility (the preview without it), the sRGB gamut (the reference clipped to it, and
    the reference against itself clipped: what no sRGB frame can show) and
    interreflection (the error on pixels whose light is ≥ 25 % indirect in the physical render,
    from a direct-only render, ``max_depth`` 2, beside the rest)."""
    from scipy.ndimage import binary_erosion

    out = {}
    for key, (_, _, variant) in PRODUCTS.items():
        scene, _ = product_scene(key, variant, size, spp)
        m_prod, _ = masks(scene)
        inner = binary_erosion(m_prod, iterations=2)
        for ill in ILLUMINANTS:
            s = scene_under(scene, ill)
            phys0, _ = render(s, "mitsuba")
            phys1, _ = render(s.with_seed(1), "mitsuba") if noise else (phys0, 0)
            ref = 0.5 * (np.asarray(phys0.xyz, np.float64) + np.asarray(phys1.xyz, np.float64))
            white_Y = float(np.percentile(ref[..., 1], 99))
            prev, t_prev = render(s, "pyrender", **preview_options)
            row = _stats(ref, prev.xyz, inner, ill, white_Y)
            row["preview_s"] = round(t_prev, 2)
            if noise:
                floor = _stats(phys0.xyz, phys1.xyz, inner, ill, white_Y)
                row["noise_floor"] = {k: round(v / 2, 3) for k, v in floor.items()}
            if causes:
                c = {"with_rim": _stats(ref, prev.xyz, m_prod, ill, white_Y),
                     "smoothed_1px": _stats(ref, prev.xyz, inner, ill, white_Y, blur=1.0),
                     "vs_srgb_gamut": _stats(srgb_gamut(ref), prev.xyz, inner, ill, white_Y),
                     # how far the physical render itself lies outside what sRGB can show
                     "srgb_gamut_floor": _stats(ref, srgb_gamut(ref), inner, ill, white_Y)}
                plain, _ = render(s, "pyrender", visibility=False, **preview_options)
                c["without_traced_visibility"] = _stats(ref, plain.xyz, inner, ill, white_Y)
                direct, _ = render(s.with_render(max_depth=2), "mitsuba")
                share = 1 - np.asarray(direct.xyz)[..., 1] / np.maximum(ref[..., 1], 1e-9)
                lit = inner & (share >= 0.25)
                c["indirect_share_mean"] = round(float(share[inner].mean()), 3)
                c["pixels_mostly_indirect"] = round(float(lit.sum() / inner.sum()), 3)
                if lit.any():
                    c["on_pixels_mostly_indirect"] = _stats(ref, prev.xyz, lit, ill, white_Y)
                if (inner & ~lit).any():
                    c["on_pixels_mostly_direct"] = _stats(ref, prev.xyz, inner & ~lit, ill,
                                                          white_Y)
                row["causes"] = c
            out.setdefault(key, {})[ill] = row
            print(f"  {key:6s} {ill:5s} preview vs physical ΔE00 per pixel "
                  f"{row['per_pixel_mean']:.2f} (p95 {row['per_pixel_p95']:.2f}), of the mean "
                  f"colours {row['mean_colour']:.2f}"
                  + (f"; noise floor {row['noise_floor']['per_pixel_mean']:.2f} / "
                     f"{row['noise_floor']['mean_colour']:.2f}" if noise else "")
                  + (f"; without traced visibility "
                     f"{row['causes']['without_traced_visibility']['per_pixel_mean']:.2f} / "
                     f"{row['causes']['without_traced_visibility']['mean_colour']:.2f}"
                     if causes else ""), flush=True)
    return out


def fabric_colours(size, spp) -> dict:
    from common import shared

    shot = shared("glam-velvet-sofa", "screenshot_variants.jpg")
    reference = screenshot_lab(shot) if shot is not None else {}
    out = {}
    for key in ("sofa", "chair"):
        scene, variants = product_scene(key, None, size, spp)
        m_prod, m_fab = masks(scene)
        for v in variants:
            s = scene.with_gltf_variant(key, v)
            phys, t_sheen = render_physical(s, True)
            _, t_plain = render_physical(s, False)
            prev, _ = render(s, "pyrender")
            row = {"physical": mean_lab(phys, m_fab), "preview": mean_lab(prev.xyz, m_fab),
                   "render_s_with_sheen": round(t_sheen, 2),
                   "render_s_without_sheen": round(t_plain, 2),
                   "sheen_time_ratio": round(t_sheen / t_plain, 2),
                   "preview_vs_physical_dE00": delta_e_mask(phys, prev.xyz, m_prod, "D65"),
                   "preview_vs_physical_mean_colour_dE00": _stats(
                       phys, prev.xyz, m_fab, "D65",
                       float(np.percentile(np.asarray(phys)[..., 1], 99)))["mean_colour"]}
            if key == "sofa" and v in reference:
                row["khronos_screenshot"] = reference[v]
            out.setdefault(key, {})[v] = row
            print(f"  {key} {v:15s} physical {row['physical']}  preview {row['preview']}  "
                  f"screenshot {row.get('khronos_screenshot')}  time with/without sheen "
                  f"{t_sheen:.1f}/{t_plain:.1f} s", flush=True)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="128x96")
    ap.add_argument("--spp", type=int, default=64, help="samples per pixel of the colour renders")
    ap.add_argument("--reference-spp", type=int, default=256,
                    help="samples per pixel of the physical render the preview is compared with")
    ap.add_argument("--before", type=Path, default=None,
                    help="only measurement 2, with the showroom package in this folder")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    if args.before is not None:
        sys.path.insert(0, str(args.before.resolve()))
        import showroom

        print(f"showroom from {Path(showroom.__file__).parent}")
        from showroom.render.mitsuba.variants import select_variant

        select_variant(None)  # Dr.Jit's LLVM started before the preview's EGL loads Mesa's
        figures = {"preview_vs_physical": preview_vs_physical(size, args.spp, {}, causes=False)}
        if args.json:
            args.json.write_text(json.dumps(figures, indent=2))
        return
    from common import write_results

    from showroom.render.mitsuba.variants import select_variant

    figures: dict = {"size": list(size), "spp": args.spp, "reference_spp": args.reference_spp,
                     "variant": select_variant(None)}
    print("fabric colours per variant (D65)")
    figures["fabric_colours"] = fabric_colours(size, args.spp)
    print("preview vs physical (the preview as it renders by default: traced visibility, no "
          "shadow maps)")
    figures["preview_vs_physical"] = preview_vs_physical(size, args.reference_spp, {})
    before = ROOT / "benchmarks" / "results" / "product_fidelity_before.json"
    if before.is_file():
        figures["preview_vs_physical_before"] = json.loads(before.read_text())[
            "preview_vs_physical"]
    write_results("product_fidelity", figures)


if __name__ == "__main__":
    main()
