"""Each colourway of the product flow: its texture (the 2-D mapping of the part's texture to the
colourway's colour, or a glTF variant's own), the scene dressed in it, and what is known of its
colour (the metamer mismatch region a relight must stay inside)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..colour.cie import whitepoint_xy
from ..colour.difference import delta_E
from ..colour.encoding import srgb_decode
from ..colour.spaces import XYZ_to_Lab, linear_srgb_to_XYZ
from ..colour.spectral import reflectance_to_XYZ
from ..errors import InputError
from ..io.gltf.colourways import sheen_colour_for, sheen_colour_shifted
from ..io.gltf.to_model import factor_dye
from ..io.images import read_image, write_image
from ..model.materials import Texture
from ..model.spectrum import Spectrum
from ..synthesis.illuminant import transform_for
from ..synthesis.metamerism import mismatch_extent
from .load import ProductSetup, short_name, shown_texture
from ..texture.engine import region_mean_linear
from .texture import colourway_texture, target_XYZ_D65


def recolour_textures(setup: ProductSetup, cws: dict, method: str, folder: Path) -> dict:
    """Each colourway's texture file, with what the mapping reports (mean colour of the region
    against the target, clipped texels); for a part whose colour is its material's factor, each
    colourway's colour instead (:func:`factor_colourway`)."""
    if setup.factor_only:
        return {name: variant_entry(setup, name, None) if target is None
                else factor_colourway(setup, name, target) for name, target in cws.items()}
    img = shown_texture(setup)
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    region = setup.region if setup.region is not None else np.ones(img.shape[:2], bool)
    for name, target in cws.items():
        if target is None:  # an existing variant: its own texture is the colourway
            out[name] = variant_entry(setup, name, region)
            continue
        made = colourway_texture(img, setup.region, target, method)  # one texture per colour
        new, report = made.image, made.report
        path = made.write(folder / f"{name}.png")
        mean_xyz = linear_srgb_to_XYZ(region_mean_linear(new, region))
        wp = whitepoint_xy("D65", 2)
        got = XYZ_to_Lab(mean_xyz, wp)
        # against the colour asked for, not its sRGB-clipped stand-in (a target outside the
        # gamut is mapped to the clipped one: the distance says how far the texture falls short)
        want = XYZ_to_Lab(linear_srgb_to_XYZ(np.asarray(target.linear_srgb(), np.float64)), wp)
        clipped_want = XYZ_to_Lab(linear_srgb_to_XYZ(np.clip(target.linear_srgb(), 0, 1)), wp)
        in_gamut = bool(report.get("target_in_srgb_gamut", True))
        if target.spectrum is not None and setup.region is None:
            out_alpha = alpha_map(new, target, folder / f"{name}-alpha.png")
        else:
            out_alpha = None
        out[name] = {"texture": f"textures/{name}.png", "_path": path, "target": target.text,
                     # the image the file holds, where it holds its codes exactly
                     "_image": new if made.codes is not None else None,
                     "_spectrum": target.spectrum is not None, "_alpha": out_alpha,
                     "_target": target,
                     "rendered_as": ("the measured reflectance × the texture's α map"
                                     if out_alpha is not None else "the recoloured texture "
                                     "(RGB, upsampled to smooth spectra by the renderer)"),
                     "target_XYZ_D65": target_XYZ_D65(target),
                     "mean_dE00_vs_target": float(delta_E(got, want, "CIE 2000")),
                     "in_srgb_gamut": in_gamut,
                     "gamut_clip_dE00": float(delta_E(clipped_want, want, "CIE 2000")),
                     "clipped_texels": int(report.get("clipped_pixels", 0)),
                     "notes": list(report.get("notes", []))}
    return out


def _lab_D65(xyz) -> np.ndarray:
    return XYZ_to_Lab(np.asarray(xyz, np.float64), whitepoint_xy("D65", 2))


def factor_colourway(setup: ProductSetup, name: str, target) -> dict:
    """A colourway of a part whose colour is its material's factor (docs/outputs.md §Factor
    parts): the material in the target's colour — the base-colour factor the target's linear
    sRGB (clipped to the gamut, as a glTF factor must be), rendered as the dye a glTF factor is
    rendered in (:func:`~showroom.io.gltf.to_model.factor_dye`: the exported GLB reads back as
    the same spectrum) or, for a measured target, its own reflectance; the sheen, where the
    part has one, moved to the new hue with its strength kept
    (:func:`~showroom.io.gltf.colourways.sheen_colour_shifted`).  ``mean_dE00_vs_target``: the
    material's colour (the dye under D65, CIE 1931 2°) against the colour asked for (a measured
    one's spectrum under D65, 2°)."""
    mat = setup.scene.materials[setup.part]
    want = np.asarray(target.linear_srgb(), np.float64)
    factor = np.clip(want, 0.0, 1.0)
    measured = target.spectrum is not None
    dye = (Spectrum.from_sd(target.spectrum, name=name, source=target.text) if measured
           else factor_dye(factor, f"{short_name(setup.part)} {name}"))
    sheen = (None if mat.sheen is None
             else sheen_colour_shifted(mat.sheen.colour, setup.factor, factor))
    got = _lab_D65(reflectance_to_XYZ(dye.to_sd(), "D65", 2))
    want_lab = _lab_D65(linear_srgb_to_XYZ(want))
    # a measured target is its spectrum: the dye against it for the same observer
    asked = _lab_D65(reflectance_to_XYZ(target.spectrum, "D65", 2)) if measured else want_lab
    notes = []
    if measured:
        notes.append("rendered in the measured reflectance; the GLB's baseColorFactor is its "
                     "sRGB (a glTF material holds no spectrum)")
    return {"texture": None, "target": target.text, "_target": target, "_spectrum": measured,
            "_factor": tuple(float(v) for v in factor), "_dye": dye, "_sheen": sheen,
            "factor": [round(float(v), 6) for v in factor],
            "sheen_colour": None if sheen is None else [round(float(v), 6) for v in sheen],
            "rendered_as": ("the measured reflectance as the part's colour" if measured else
                            "the part's colour factor, as the reflectance a glTF factor is "
                            "rendered in (recovered from its sRGB)"),
            "target_XYZ_D65": target_XYZ_D65(target),
            "mean_dE00_vs_target": float(delta_E(got, asked, "CIE 2000")),
            "in_srgb_gamut": bool(target.in_srgb_gamut()),
            "gamut_clip_dE00": float(delta_E(_lab_D65(linear_srgb_to_XYZ(factor)), want_lab,
                                             "CIE 2000")),
            "clipped_texels": 0, "notes": notes}


# An α map's PNG holds α/2 (16 bits), read back with factor 2: α up to 2 without clipping.
_ALPHA_SCALE = 2.0


def alpha_map(image, target, path: Path) -> Path:
    """``α = Y(texel)/Y(target)`` of a recoloured texture, as a 16-bit linear grey PNG holding
    α/2: with the target's measured reflectance ``R(λ)``, ``α·R(λ)`` is the texture's luminance
    pattern in the measured dye (the linear model, β = 0), which a spectral renderer shows under
    any light without upsampling RGB."""
    lin = np.asarray(image.linear_rgb(), dtype=np.float64)
    y = linear_srgb_to_XYZ(lin)[..., 1]
    y_target = float(linear_srgb_to_XYZ(np.clip(target.linear_srgb(), 0, 1))[1])
    alpha = np.clip(y / max(y_target, 1e-9) / _ALPHA_SCALE, 0.0, 1.0)
    write_image(path, np.repeat(alpha[..., None], 3, -1), bit_depth="uint16", encoding="linear")
    return path


def sheen_for(sheen, target_xyz):

    return replace(sheen, colour=sheen_colour_for(sheen.strength, target_xyz))


def variant_entry(setup: ProductSetup, variant: str, region) -> dict:
    """A KHR_materials_variants variant as a colourway: its texture, and as the target its
    texture's mean colour over the region (the self-reproduction protocol's "mean")."""
    obj = setup.scene.object(setup.objects[0])
    mat = setup.scene.materials[obj.variants.get(variant, obj.material)]
    if setup.factor_only:  # the variant's colour is its material's: its dye under D65
        return {"texture": None, "_variant": variant, "target": f"variant {variant} (its "
                "material's colour)", "target_XYZ_D65": reflectance_to_XYZ(mat.dye.to_sd(),
                                                                            "D65", 2),
                "mean_dE00_vs_target": 0.0, "in_srgb_gamut": True, "gamut_clip_dE00": 0.0,
                "clipped_texels": 0, "notes": []}
    if mat.base_colour is None:
        raise InputError(f"variant {variant!r} of part {short_name(setup.part)!r} has no "
                         "base-colour texture")
    lin = read_image(mat.base_colour.path, grey=True).linear_rgb()
    if lin.shape[:2] != region.shape:
        raise InputError(f"variant {variant!r}: its texture is {lin.shape[1]}x{lin.shape[0]}, "
                         f"the region {region.shape[1]}x{region.shape[0]}")
    xyz = linear_srgb_to_XYZ(np.asarray(lin, np.float64)[region].mean(axis=0))
    return {"texture": None, "_variant": variant, "target": f"variant {variant} (mean of its "
            "texture region)", "target_XYZ_D65": xyz, "mean_dE00_vs_target": 0.0,
            "in_srgb_gamut": True, "gamut_clip_dE00": 0.0,
            "clipped_texels": 0, "notes": []}


def scene_for(setup: ProductSetup, texture_path: Path | None, name: str, variant=None,
               info: dict | None = None):
    """The product scene with the part's base colour replaced by ``texture_path`` (None: as it
    is, with the setup's texture), or switched to a glTF ``variant``; where the colourway is a
    measured reflectance over the whole texture (``info["_alpha"]``), the part is that
    reflectance times the texture's α map instead (no RGB upsampling)."""
    scene = setup.scene
    if variant is not None:
        return scene.with_gltf_variant(setup.name, variant)
    mat = scene.materials[setup.part]
    if setup.texture is None:  # a factor part: the colourway's dye and sheen (as it is: None)
        return _dressed(scene, setup, _factor_material(mat, name, info))
    tex = setup.texture if texture_path is None else replace(setup.texture, path=texture_path)
    new = replace(mat, name=f"{setup.part}@{name}", base_colour=tex)
    if texture_path is not None or setup.photo:  # the texture carries the whole colour now
        new = replace(new, dye=Spectrum.constant(1.0, name="white"))
    if texture_path is not None and info is not None and mat.sheen is not None:
        new = replace(new, sheen=sheen_for(mat.sheen, info["target_XYZ_D65"]))
    elif texture_path is None and setup.photo and mat.sheen is not None:  # the photo's own hue
        lin = np.asarray(shown_texture(setup).linear_rgb(), np.float64).reshape(-1, 3)
        new = replace(new, sheen=sheen_for(mat.sheen, linear_srgb_to_XYZ(lin.mean(axis=0))))
    if info is not None and info.get("_alpha") is not None:
        sd = info["_target"].spectrum
        new = replace(mat, name=f"{setup.part}@{name}", base_colour=None,
                      dye=Spectrum.from_sd(sd, name=name, source=info["target"]),
                      alpha=Texture(info["_alpha"], "linear", _ALPHA_SCALE,
                                    setup.texture.uv_transform))
    return _dressed(scene, setup, new)


def _factor_material(mat, name: str, info: dict | None):
    """A factor part's material in a colourway (:func:`factor_colourway`; None: as it is)."""
    new = replace(mat, name=f"{mat.name}@{name}")
    if info is None or info.get("_dye") is None:
        return new
    new = replace(new, dye=info["_dye"])
    if mat.sheen is not None and info.get("_sheen") is not None:
        new = replace(new, sheen=replace(mat.sheen, colour=info["_sheen"]))
    return new


def _dressed(scene, setup: ProductSetup, material):
    """``scene`` with the part's objects drawn in ``material``."""
    scene = scene.with_materials(material)
    for o in setup.objects:
        scene = scene.with_material(o, material.name)
    return scene


def metamer_mismatch(info: dict, ill: str) -> dict | None:
    """The metamer mismatch region of a colourway's colour D65 → ``ill`` where the colour is known
    only by its coordinates (a measured spectrum, or a variant's texture, has none to report),
    with the 3×3 relight of that colour judged against it: inside, it is as good as the data
    allow (:mod:`showroom.synthesis.metamerism`)."""
    if info.get("_variant") is not None or info.get("_spectrum"):
        return None
    xyz = np.asarray(info["target_XYZ_D65"], dtype=np.float64)
    t = transform_for("D65", ill, device="xyz2")
    try:
        r = mismatch_extent(xyz, "D65", ill, observer="2", predicted={"relight": t.apply(xyz)})
    except InputError as exc:
        return {"note": str(exc)}
    p = r["predictions"]["relight"]
    return {"reach_from_smooth_dE00": r["max_dE00_from_smooth"],
            "diameter_dE00": r["diameter_dE00"], "relight_inside": p["inside"],
            "relight_vs_smooth_dE00": p["dE00_to_smooth"], "method": r["method"]}


def texture_mean_Y(setup) -> float:
    """The luminance (Y, D65) of the part's colour as shown: the shown texture's mean over the
    region, or a factor part's dye."""
    if setup.factor_only:
        return float(reflectance_to_XYZ(setup.scene.materials[setup.part].dye.to_sd(), "D65",
                                        2)[1])
    img = shown_texture(setup)
    region = setup.region if setup.region is not None else np.ones(img.shape[:2], bool)
    if img.encoding == "srgb":  # its codes decoded by table (region_mean_linear)
        return float(linear_srgb_to_XYZ(region_mean_linear(img, region))[1])
    lin = srgb_decode(img.encoded_rgb())
    return float(linear_srgb_to_XYZ(lin[region].mean(axis=0))[1])

