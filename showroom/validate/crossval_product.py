"""Cross-validation routes on a user's product: image-based results against physical renders.

Each route predicts an image that a physical (spectral Mitsuba) render also gives, and is judged
by CIEDE2000 over the pixels it is about (the recoloured region of the part, from the renderer's
own mask: :mod:`showroom.render.mitsuba.masks`):

``preview``
    the pyrender preview of the same colourway under the same light (what the real-time view
    shows; its RGB textures and lights approximate the spectral render);
``recolour``
    the 2-D mapping (:mod:`showroom.texture.mapping`) applied to the physical D65 render of the
    *original* product, aiming the region at the colourway's colour: what a photo-only workflow
    gives from one photograph.  The target is scaled by the region's shading as the photograph
    shows it (the original render's region mean over the original texture's, in luminance), so
    the route is judged on colour and texture, not on an exposure it could not know;
``relight``
    an illuminant transform (6.12; the chapter's 3×3 on the 24 ColorChecker patches, CIE XYZ 2°)
    applied to the physical D65 render of that colourway: the image-only what-if for another
    light.  Its error is bounded below by metamerism: a texture known only as RGB gives every
    texel a smooth spectrum, and no 3×3 maps every spectrum's D65 colour to its A colour.

Beside ``relight``, :func:`region_whatif` gives the what-if of the region's *mean* colour
(:func:`showroom.colour.whatif.predict_colour`, docs/whatif.md): the most likely colour under the
other light and the ΔE00 radius that holds it with 95 % probability, judged against the physical
render's region mean.  The prior is over reflectances, so it is used on the region's mean (a
shaded reflectance factor), not per pixel.

The Monte-Carlo noise floor is the render's own: its samples are taken in two halves with their
own seeds (``n_a`` and ``n_b`` samples, the picture their sample-weighted mean), and
``ΔE00(half a, half b)·√(n_a·n_b)/(n_a + n_b)`` estimates the picture's error against the
noise-free image (:func:`noise_floor_of_halves`; for equal halves ΔE00/2); two full renders at
two seeds give ``ΔE00(seed 1, seed 2)/√2`` (:func:`noise_floor`).  CIELAB is formed relative to the scene's white as the light reaches the product
(:func:`showroom.validate.scene_white.scene_light`), with the light's own chromaticity (no
adaptation: both images are under the same light).
"""

from __future__ import annotations

import math

import numpy as np

from ..colour.difference import delta_E
from ..colour.encoding import srgb_decode, srgb_encode
from ..colour.spaces import Lab_to_XYZ, XYZ_to_Lab, XYZ_to_linear_srgb, linear_srgb_to_XYZ
from ..colour.whatif import predict_colour, reflectance_operator
from ..errors import InputError
from ..kernels.ciede2000 import delta_E00_pairs
from ..synthesis.illuminant import image_transform, transform_for
from ..synthesis.illuminant import validate_method as validate_transform_method
from ..texture.mapping import map_pixels, validate_method

__all__ = ["ROUTES", "region_delta_e", "noise_floor", "noise_floor_of_halves", "recolour_render",
           "relight_render", "lab_of", "region_whatif", "explain"]

ROUTES = ("preview", "recolour", "relight")


def lab_of(xyz, white_Y: float, white_xy) -> np.ndarray:
    """CIELAB of XYZ pixels relative to a white of luminance ``white_Y`` and chromaticity
    ``white_xy``."""
    return XYZ_to_Lab(np.asarray(xyz, dtype=np.float64) / float(white_Y), white_xy)


def region_delta_e(reference, sample, mask, white_Y: float, white_xy, scale: float = 1.0,
                   gamut: bool = False):
    """``(stats, map)``: CIEDE2000 of ``sample`` against ``reference`` (XYZ ``(H, W, 3)``) over
    ``mask`` (bool ``(H, W)``), times ``scale`` — the package's one region ΔE.

    ``stats`` holds ``dE00_mean``, ``dE00_p95``, ``dE00_max`` and ``pixels`` (per pixel), and
    ``dE00_of_means``: the ΔE00 of the region's mean colours (what a spectrophotometer over it
    would see), and ``Y_ratio``.  With ``gamut``, also the sRGB gamut's part in it:
    ``gamut_dE00_of_means``, how far the reference's mean lies from its own pixels clipped to the
    sRGB gamut (an RGB renderer shows no colour beyond it), and ``dE00_of_means_in_gamut``, the
    sample's mean against that clipped reference's.  ``map`` is ``(H, W)``, NaN outside the
    mask."""
    mask = np.asarray(mask, dtype=bool)
    ref = np.asarray(reference, dtype=np.float64)
    smp = np.asarray(sample, dtype=np.float64)
    if ref.shape != smp.shape or ref.shape[:2] != mask.shape:
        raise ValueError("reference, sample and mask must be the same size!")
    dmap = np.full(mask.shape, np.nan)
    n = int(mask.sum())
    if n == 0:
        return {"dE00_mean": None, "dE00_p95": None, "dE00_max": None, "pixels": 0,
                "dE00_of_means": None, "Y_ratio": None}, dmap
    # CIEDE2000 (CIE 142-2001) by the package's kernel, colour-science's operations in one loop
    dE = delta_E00_pairs(lab_of(ref[mask], white_Y, white_xy),
                         lab_of(smp[mask], white_Y, white_xy)) * float(scale)
    dmap[mask] = dE
    mean_ref, mean_smp = ref[mask].mean(axis=0), smp[mask].mean(axis=0)

    def of_means(a, b) -> float:
        return float(delta_E00_pairs(lab_of(a, white_Y, white_xy)[None],
                                     lab_of(b, white_Y, white_xy)[None])[0]) * float(scale)

    stats = {"dE00_mean": float(dE.mean()), "dE00_p95": float(np.percentile(dE, 95)),
             "dE00_max": float(dE.max()), "pixels": n,
             # where the error comes from: the region's mean colour, and its luminance
             "dE00_of_means": of_means(mean_ref, mean_smp),
             "Y_ratio": float(mean_smp[1] / mean_ref[1]) if mean_ref[1] > 0 else None}
    if gamut:
        clipped = linear_srgb_to_XYZ(np.maximum(XYZ_to_linear_srgb(ref[mask]), 0.0)).mean(axis=0)
        stats.update(gamut_dE00_of_means=of_means(mean_ref, clipped),
                     dE00_of_means_in_gamut=of_means(clipped, mean_smp))
    return stats, dmap


def frame_delta_e(reference, sample, white_xy, scale: float = 1.0, region=None) -> dict:
    """:func:`region_delta_e` over a whole rendered frame: the white is the reference's 99th
    percentile of Y, the pixels those lit above 1 % of it (and inside ``region``, ``(H, W)``
    bool, where given: then with the region's mean colours and the sRGB gamut's part)."""
    y = np.asarray(reference, dtype=np.float64)[..., 1]
    white_Y = float(np.percentile(y, 99))
    if not white_Y > 0:
        return {"dE00_mean": None, "dE00_p95": None, "pixels": 0}
    lit = y >= 0.01 * white_Y
    if region is not None:
        lit &= np.asarray(region, dtype=bool)
        if not lit.any():
            return {"dE00_mean": None, "dE00_p95": None, "pixels": 0, "white_Y": white_Y}
    stats, _ = region_delta_e(reference, sample, lit, white_Y, white_xy, scale,
                              gamut=region is not None)
    keep: tuple[str, ...] = ("dE00_mean", "dE00_p95", "pixels")
    if region is not None:
        keep += ("dE00_of_means", "gamut_dE00_of_means", "dE00_of_means_in_gamut")
    return {**{k: stats[k] for k in keep}, "white_Y": white_Y}


def noise_floor(render_a, render_b, mask, white_Y: float, white_xy) -> float | None:
    """One render's Monte-Carlo error, mean ΔE00: two seeds' difference over √2."""
    stats, _ = region_delta_e(render_a, render_b, mask, white_Y, white_xy, 1 / math.sqrt(2))
    return stats["dE00_mean"]


def noise_floor_of_halves(half_a, half_b, n_a: int, n_b: int, mask, white_Y: float,
                          white_xy) -> float | None:
    """The Monte-Carlo error of a picture made of two independent halves of ``n_a`` and ``n_b``
    samples (its pixels their sample-weighted mean), mean ΔE00 over ``mask``.

    With a per-sample variance σ², a half's error has variance σ²/n, their difference
    σ²(1/n_a + 1/n_b) and the picture's σ²/(n_a + n_b); so the picture's error is the halves'
    difference times √(n_a·n_b)/(n_a + n_b) (½ for equal halves), in ΔE00 to first order, as
    :func:`noise_floor`'s √2 is."""
    n_a, n_b = int(n_a), int(n_b)
    if n_a < 1 or n_b < 1:
        raise ValueError("both halves need samples!")
    stats, _ = region_delta_e(half_a, half_b, mask, white_Y, white_xy,
                              math.sqrt(n_a * n_b) / (n_a + n_b))
    return stats["dE00_mean"]


def recolour_render(original_xyz, mask, target_xyz, texture_mean_Y: float, white_Y: float,
                    method: str | None = None, **params):
    """The 2-D mapping applied to a D65 render of the original product: the region ``mask`` of
    ``original_xyz`` aimed at ``target_xyz`` (the colourway's D65 colour, white Y = 1) scaled by
    the region's shading, ``mean Y(render region) / (white_Y · texture_mean_Y)``.  Returns
    ``(xyz, report)``; pixels outside the mask are the original's."""
    m = validate_method(method)
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        raise InputError("the recoloured region is not visible in the render")
    xyz = np.asarray(original_xyz, dtype=np.float64)
    linear = XYZ_to_linear_srgb(xyz / float(white_Y))  # the D65 render as a D65 photograph
    region = linear[mask]
    shading = float(linear_srgb_to_XYZ(region.mean(axis=0))[1]) / max(texture_mean_Y, 1e-9)
    t_lin = XYZ_to_linear_srgb(np.asarray(target_xyz, dtype=np.float64)) * shading
    enc = srgb_encode(np.clip(region, 0.0, None))
    mapped = map_pixels(enc, m.name, srgb_encode(np.clip(t_lin, 0.0, None)), t_lin, **params)
    mapped_lin = srgb_decode(mapped)  # every method returns encoded values
    out = linear.copy()
    out[mask] = mapped_lin
    report = {"method": m.name, "shading": shading, "target_linear": t_lin.tolist()}
    return linear_srgb_to_XYZ(out) * float(white_Y), report


_TRANSFORMS: dict = {}


def relight_render(xyz_d65, illuminant: str, method: str = "3x3", white_Y: float = 1.0):
    """The chapter's illuminant transform (6.12), D65 → ``illuminant``, trained on the 24
    ColorChecker patches in CIE XYZ (2°), applied to every pixel of a D65 render.  Returns
    ``(xyz, description)``.  ``method="whatif"`` fits the 3×3 to the reflectance prior's
    predictions of this render's own colours instead (:func:`~showroom.synthesis.illuminant.
    image_transform`, docs/whatif.md §Images), ``white_Y`` the luminance of the render's white."""
    xyz = np.asarray(xyz_d65, dtype=np.float64)
    if validate_transform_method(method) == "whatif":
        t = image_transform(xyz, "D65", illuminant, "xyz2", white_Y=white_Y)
        return np.asarray(t.apply(xyz)), t.describe()
    key = (illuminant, method)
    if key not in _TRANSFORMS:
        _TRANSFORMS[key] = transform_for("D65", illuminant, device="xyz2", method=method,
                                         training="colorchecker")
    t = _TRANSFORMS[key]
    return np.asarray(t.apply(xyz)), t.describe()


def region_whatif(xyz_d65, xyz_target, mask, light_d65, light_target, target,
                  albedo_Y: float | None = None, observer: str = "2") -> dict | None:
    """The what-if of a region's mean colour, D65 → ``target``, against the physical render.

    ``xyz_d65`` and ``xyz_target`` are physical renders ``(H, W, 3)`` of one colourway under D65
    and under ``target`` (a CIE illuminant name or a spectrum, as
    :func:`~showroom.colour.whatif.predict_colour` takes it), ``light_d65`` / ``light_target``
    their scene whites (:class:`~showroom.validate.scene_white.SceneLight`).  A render's white is
    neither at Y = 1 nor exactly at the integration's white chromaticity, so the D65 region mean
    is carried over through its CIELAB relative to the scene's white (as :func:`region_delta_e`
    forms it) to XYZ relative to the what-if's D65 white (ASTM E308, Y = 1), and the prediction's
    CIELAB (relative to the target's white) is compared with the physical region mean's CIELAB
    relative to the target scene's white.

    The prior is over reflectances, and a render's region mean is the fabric's colour times
    its shading there, which the prior would read as a darker fabric.  With ``albedo_Y`` (the
    fabric's mean luminance factor in the region: its texture's) both region means are first
    divided by the shading ``s = Y(D65 region mean) / (white_Y · albedo_Y)`` (one factor for
    both lights: the geometry is the same), so the what-if is of the fabric's colour.  Returns
    ``predicted_Lab``, ``radius_dE00`` (95 %), ``physical_Lab``, ``dE00_to_physical``,
    ``inside_radius``, ``shading``, ``source_XYZ`` (what was predicted from) and ``observer``;
    None where the mask is empty or unlit."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return None
    m1 = np.asarray(xyz_d65, dtype=np.float64)[mask].mean(axis=0)
    m2 = np.asarray(xyz_target, dtype=np.float64)[mask].mean(axis=0)
    shading = 1.0
    if albedo_Y is not None:
        shading = float(m1[1] / (light_d65.white_Y * albedo_Y)) if albedo_Y > 0 else 0.0
        if not shading > 0:
            return None
        m1, m2 = m1 / shading, m2 / shading
    lab1 = lab_of(m1, light_d65.white_Y, light_d65.white_xy)
    white = reflectance_operator("D65", observer).sum(axis=1)
    x1 = np.clip(Lab_to_XYZ(lab1, white[:2] / white.sum()), 0.0, None)
    pred = predict_colour(x1, "D65", target, observer)
    lab2 = lab_of(m2, light_target.white_Y, light_target.white_xy)
    d = float(np.asarray(delta_E(pred.lab, lab2, "CIE 2000")))
    r = float(pred.radius)
    return {"predicted_Lab": [round(float(v), 3) for v in pred.lab],
            "radius_dE00": r, "physical_Lab": [round(float(v), 3) for v in lab2],
            "dE00_to_physical": d, "inside_radius": bool(d <= r), "shading": shading,
            "source_XYZ": [float(v) for v in x1], "observer": pred.observer}


# Measured by benchmarks/bench_illuminant.py (README, "Dichromatic synthesis and illuminant
# transforms"): the 3×3 D65→A on 99 CIE 2017 colours out of sample, mean ΔE94.
_RELIGHT_OUT_OF_SAMPLE = 1.71


def explain(route: str, stats: dict, floor: float | None, material=None,
            tolerance: float = 1.0) -> str | None:
    """Why a route disagrees with the physical render by more than ``floor + tolerance``
    (None where it does not): the physical reason the numbers point to."""
    if stats.get("dE00_mean") is None or floor is None:
        return None
    if stats["dE00_mean"] <= floor + tolerance:
        return None
    parts = []
    ratio, of_means = stats.get("Y_ratio"), stats.get("dE00_of_means")
    if route == "recolour":
        coat = material is not None and getattr(material, "kind", "") == "plastic"
        if ratio is not None and abs(ratio - 1) > 0.05:
            parts.append(f"the region's luminance is {ratio:.2f}× the physical render's")
            if coat and ratio < 1:
                parts.append("the part's material has a dielectric coat (a glTF "
                             "metallic-roughness surface: a few per cent of Fresnel reflection) "
                             "whose light does not scale with the dye; a 2-D mapping assumes "
                             "β = 0, so dark colourways come out too dark")
        if material is not None and getattr(material, "sheen", None) is not None:
            parts.append("the part has sheen (velvet): the grazing rim light of the original's "
                         "sheen is in the photograph, and the mapping carries it into the new "
                         "colour as if it were dye")
        if of_means is not None and stats["dE00_mean"] - of_means > tolerance:
            parts.append(f"beyond the mean colour ({of_means:.2f} ΔE00) the pixels differ: "
                         "the mapping reads the render's shading and noise as texture")
    elif route == "relight":
        parts.append("metamerism: the renderer gives every texel a smooth spectrum upsampled "
                     "from its RGB, and no 3×3 maps every spectrum's D65 colour to its colour "
                     f"under the other light (out of sample {_RELIGHT_OUT_OF_SAMPLE} ΔE94 on the "
                     "CIE 2017 colours)")
        mm = stats.get("metamer_mismatch") or {}
        if mm.get("relight_vs_smooth_dE00") is not None:
            parts.append(f"for the colourway's colour itself the 3×3 lands "
                         f"{mm['relight_vs_smooth_dE00']:.2f} ΔE00 from the smooth spectrum's "
                         "colour, " + ("inside" if mm["relight_inside"] else "outside")
                         + f" the metamer mismatch region (which reaches "
                         f"{mm['reach_from_smooth_dE00']:.0f} ΔE00 from it): "
                         + ("as good as a colour known by its coordinates allows; a measured "
                            "reflectance removes it" if mm["relight_inside"] else
                            "the transform is wrong for this colour"))
    elif route == "preview":
        parts.append("the preview rasterises RGB textures under point-like RGB lights, "
                     "without interreflection or spectra")
        if ratio is not None and abs(ratio - 1) > 0.05:
            parts.append(f"its region is {ratio:.2f}× as bright as the physical render's")
    return "; ".join(parts) or None
