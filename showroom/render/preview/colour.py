"""Colour for the real-time preview: spectra → linear sRGB for an RGB rasteriser, and pyrender's
output encodings.

An RGB renderer multiplies a surface's RGB by a light's RGB; a spectral one integrates
``R(λ)·S(λ)``.  The two agree exactly for one illuminant if the light carries the illuminant's
white and the surface carries its colour *relative to that white*, channel by channel:

    light_rgb  = M·XYZ(S)                      (the white of S, Y = 1: IEC 61966-2-1 matrix M)
    albedo_rgb = M·XYZ(R·S) / light_rgb        (CIE 15:2004 eq. 7.1–7.3)

so that ``albedo_rgb ⊙ light_rgb = M·XYZ(R·S)``, the dye's linear sRGB under that light,
unadapted (as :func:`showroom.render.mitsuba.render.xyz_to_outputs` writes a render by default).
Under a second illuminant S' the product ``albedo_rgb ⊙ M·XYZ(S')`` is a von Kries-like guess in
sRGB space, not ``M·XYZ(R·S')``: metamerism and lamp lines cannot show, one reason a preview is
not colorimetric.  A colour outside the sRGB gamut (a negative channel) is clipped to 0 and counted.
The exact mode takes every one of these RGBs in the space of the observer adapted to the
reference light (:func:`adaptation`: CAT02, CIE 159:2004), where that light's white is
``(1, 1, 1)`` and a real surface under A or FL11 is almost always inside the gamut, and maps its
linear frame back to the unadapted scale: only what the adapted observer sees outside the gamut
is clipped before display encoding (clipping unadapted and adapting afterwards turned the sheen
chair's mango velvet pink under A: 6.6 ΔE00 against the physical render, now 0.35).

Integration follows Mitsuba's spectral film: spectra interpolated linearly onto 1 nm over
360–830 nm, end values held (CIE 15:2004 §7.2.2.1), summed against colour-science's 1 nm
colour-matching functions (``colour.sd_to_XYZ`` with the ``Integration`` method), normalised so
that the illuminant's perfect white has ``Y = 1``.

Output encodings.  pyrender's fragment shader writes ``clamp(c^(1/2.2))``: a pure 2.2 power, not
the sRGB curve (IEC 61966-2-1 eq. 2: linear below 0.0031308, exponent 2.4 with an offset above).
:data:`GAMMA22_TO_SRGB` re-encodes such 8-bit values to sRGB (decode 2.2, encode sRGB): pyrender's
code value 15 is sRGB's 6, so its raw output is too light in the shadows by up to 9 code values
(and within one code value of sRGB above about code 100).
"""

from __future__ import annotations

import functools
import importlib.resources
import json
import math
from typing import Any

import numpy as np

from ...colour.cie import observer_name
from ...colour.encoding import srgb_decode, srgb_encode
from ...colour.science import colour_science
from ...colour.spaces import XYZ_to_linear_srgb, linear_srgb_to_XYZ
from ...colour.spectral import XYZ_1nm  # the one owner of the 1 nm sum
from ...errors import InputError
from ...kernels.texels import weighted_sums
from ..mitsuba.variants import import_mitsuba

__all__ = [
    "PREVIEW_OBSERVER",
    "GAMMA",
    "spectrum_XYZ_1nm",
    "adaptation",
    "illuminant_rgb",
    "reflectance_rgb",
    "albedo_rgb",
    "gamma22_to_srgb",
    "GAMMA22_TO_SRGB",
    "SRGB8_TO_LINEAR",
    "srgb8_to_linear",
    "texel_lut",
    "texel_xyz_lut",
    "apply_texel_lut",
    "PREVIEW_NOTE",
    "MEASURED_ERROR",
    "MEASURED_PRODUCT_ERROR",
    "PRODUCT_ILLUMINANTS",
    "FIDELITY_RESOURCE",
    "measured_fidelity",
    "product_error",
    "product_error_text",
    "error_text",
    "preview_metadata",
    "rectangle_irradiance",
    "reference_light",
]

# sRGB is defined for the CIE 1931 2° observer (IEC 61966-2-1), and Mitsuba's film defaults to it.
PREVIEW_OBSERVER = 2
# pyrender 0.1.45, shaders/mesh.frag: frag_color = pow(color, 1/2.2).
GAMMA = 2.2
# Mitsuba 3's spectral range (MI_CIE_MIN, MI_CIE_MAX), 1 nm: the grid its specfilm integrates on.
_GRID = np.arange(360.0, 831.0, 1.0)



@functools.lru_cache(maxsize=4)
def _cmfs(observer: str):
    colour = colour_science()
    shape = colour.SpectralShape(float(_GRID[0]), float(_GRID[-1]), 1.0)
    return colour.MSDS_CMFS[observer].copy().align(shape)


def spectrum_XYZ_1nm(reflectance, illuminant, observer=PREVIEW_OBSERVER) -> np.ndarray:
    """XYZ ``(3,)`` of ``reflectance`` (None: a perfect white) under ``illuminant`` (both
    :class:`~showroom.model.Spectrum`), white ``Y = 1`` (CIE 15:2004 eq. 7.1–7.3 as a
    1 nm sum; see the module docstring)."""
    ill = np.asarray(illuminant(_GRID), dtype=np.float64)
    if float(np.sum(ill * _cmfs(observer_name(observer)).values[:, 1])) <= 0:
        raise InputError(f"illuminant {getattr(illuminant, 'name', '')!r} emits nothing the "
                         "eye sees in 360-830 nm")
    r = np.ones_like(_GRID) if reflectance is None else np.asarray(reflectance(_GRID), float)
    return XYZ_1nm(r, ill, observer)


def adaptation(illuminant, observer=PREVIEW_OBSERVER) -> np.ndarray:
    """``(3, 3)``: linear sRGB of a colour under ``illuminant`` → linear sRGB as the observer
    adapted to that light sees it (CAT02 von Kries from its white to D65, CIE 159:2004, as
    :func:`~showroom.colour.spaces.XYZ_to_linear_srgb` adapts), so that the light's white is
    ``(1, 1, 1)``.  The exact mode computes its colours in this space, where real surfaces
    under a warm or green light lie inside the sRGB gamut, and maps the frame back
    (docs/architecture.md §Rendering: clip only at display encoding)."""
    colour = colour_science()
    white_xy = colour.XYZ_to_xy(spectrum_XYZ_1nm(None, illuminant, observer))
    # Row i: the adapted RGB of the unit RGB e_i; as a matrix acting on columns, its transpose.
    return XYZ_to_linear_srgb(linear_srgb_to_XYZ(np.eye(3)), white_xy).T


def _adapted(rgb, adapt) -> np.ndarray:
    return rgb if adapt is None else np.asarray(rgb, np.float64) @ np.asarray(adapt).T


def illuminant_rgb(illuminant, observer=PREVIEW_OBSERVER, adapt=None) -> np.ndarray:
    """Linear sRGB ``(3,)`` of an illuminant's perfect white (``Y = 1``), unadapted (``adapt``
    None) or mapped by ``adapt`` (:func:`adaptation`)."""
    return _adapted(XYZ_to_linear_srgb(spectrum_XYZ_1nm(None, illuminant, observer)), adapt)


def reflectance_rgb(reflectance, illuminant, observer=PREVIEW_OBSERVER,
                    adapt=None) -> np.ndarray:
    """Linear sRGB ``(3,)`` of a reflectance under an illuminant (white ``Y = 1``), unadapted
    (``adapt`` None) or mapped by ``adapt`` (:func:`adaptation`), unclipped."""
    return _adapted(XYZ_to_linear_srgb(spectrum_XYZ_1nm(reflectance, illuminant, observer)),
                    adapt)


def albedo_rgb(reflectance, illuminant, observer=PREVIEW_OBSERVER,
               white=None, adapt=None) -> tuple[np.ndarray, bool]:
    """The RGB albedo an RGB renderer needs so that, lit by :func:`illuminant_rgb`, it shows the
    reflectance's colour under ``illuminant`` (module docstring).  Returns ``(rgb, clipped)``:
    channels below 0 (outside the sRGB gamut) are set to 0 and ``clipped`` is True.  ``white``
    is the illuminant's :func:`illuminant_rgb` (with the same ``adapt``) where the caller has
    it already.  With ``adapt`` (:func:`adaptation`) both are taken in the adapted observer's
    space first, so that only what that observer sees outside the gamut is clipped: clipping
    the unadapted colour of a saturated surface under A (its blue below 0) and adapting
    afterwards brings the lost blue back amplified."""
    white = illuminant_rgb(illuminant, observer, adapt) if white is None else np.asarray(white)
    if np.any(white <= 0):
        raise InputError(
            f"illuminant {getattr(illuminant, 'name', '')!r} lies outside the sRGB gamut "
            f"(linear sRGB {np.round(white, 4).tolist()}): the preview cannot light with it"
        )
    rgb = reflectance_rgb(reflectance, illuminant, observer, adapt) / white
    clipped = bool(np.any(rgb < -1e-6))
    return np.maximum(rgb, 0.0), clipped


_LUT_NODES = 17  # per axis of the texel look-up table
# Its nodes per axis, linear values spaced evenly in their cube root (CIE 1976 L* ∝ Y^⅓) and
# interpolated linearly in value within a cell: a dark texel's spectrum changes shape fast, and
# with nodes even in value every texel below 1/16 (a navy's) lay in the first cell.  Against each
# distinct texel of the shoe's three colourways, a navy recolour and the chair computed directly
# (CIEDE2000, the light's white): mean / max 0.51 / 3.61 → 0.10 / 1.26 under A, 1.56 / 10.4 →
# 0.17 / 1.88 under FL11, 0.03 / 0.21 → 0.02 / 0.21 under D65.
_LUT_AXIS = np.linspace(0.0, 1.0, _LUT_NODES) ** 3


@functools.lru_cache(maxsize=1)
def _texel_spectra():
    """The smooth spectra Mitsuba upsamples the table's grid of texels to, on the 1 nm grid
    (``(17³, 471)``; the same for every dye and light, so fetched once), or None without
    Mitsuba."""
    try:
        m = import_mitsuba().scalar_spectral
    except Exception:  # noqa: BLE001 - no Mitsuba, or a build without that variant
        return None
    g = _LUT_AXIS
    rgb = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    coeff = np.array([list(m.srgb_model_fetch(m.Color3f(*map(float, c)))) for c in rgb])
    lam = _GRID[None, :]
    x = (coeff[:, :1] * lam + coeff[:, 1:2]) * lam + coeff[:, 2:3]
    spectra = 0.5 + 0.5 * x / np.sqrt(x * x + 1.0)  # Mitsuba's srgb_model_eval
    spectra.flags.writeable = False
    return spectra


def texel_lut(dye, illuminant, observer=PREVIEW_OBSERVER, white=None, adapt=None):
    """``(17, 17, 17, 3)``: for linear sRGB texels on a grid over [0, 1]³ (:data:`_LUT_AXIS`
    per axis), the RGB albedo (as
    :func:`albedo_rgb`, relative to ``illuminant``'s white) of ``dye(λ)·S(λ; texel)`` divided
    by the dye's own albedo, where ``S`` is the smooth spectrum Mitsuba upsamples an RGB texel
    to (its ``srgb_model``: Jakob & Hanika 2019's sigmoid of a quadratic in λ), so that the
    preview's texel × albedo(dye) × the light's RGB is what the spectral render shows under
    that light.  ``adapt`` as for :func:`albedo_rgb` (``white`` then with the same ``adapt``).
    None where Mitsuba is not installed (the texels then stay as they are)."""
    spectra = _texel_spectra()
    if spectra is None:
        return None
    ill = np.asarray(illuminant(_GRID), dtype=np.float64)
    d = np.asarray(dye(_GRID), dtype=np.float64) if dye is not None else np.ones_like(_GRID)
    # XYZ_1nm of each texel's spectrum × the dye, as one weighted sum per spectrum: the weights
    # d(λ)·S(λ)·x̄(λ)/Σ S ȳ are XYZ_1nm's own of the dye at each wavelength alone (a diagonal)
    xyz = weighted_sums(spectra, XYZ_1nm(np.diag(d), ill, observer))
    white = illuminant_rgb(illuminant, observer, adapt) if white is None else np.asarray(white)
    albedo = _adapted(XYZ_to_linear_srgb(xyz), adapt) / white
    dye_albedo, _ = albedo_rgb(dye, illuminant, observer, white, adapt) if dye is not None else \
        (np.ones(3), False)
    safe = np.where(dye_albedo > 1e-4, dye_albedo, 1.0)
    out = np.where(dye_albedo > 1e-4, albedo / safe, 0.0)
    return np.maximum(out, 0.0).reshape(_LUT_NODES, _LUT_NODES, _LUT_NODES, 3)


def texel_xyz_lut(dye, illuminant, observer=PREVIEW_OBSERVER):
    """``(17, 17, 17, 3)``: for linear sRGB texels on a grid over [0, 1]³ (:data:`_LUT_AXIS`
    per axis), the XYZ (white
    ``Y = 1``) of ``dye(λ)·S(λ; texel)`` under ``illuminant``, ``S`` the smooth spectrum Mitsuba
    upsamples a texel to (as :func:`texel_lut`, without dividing by the dye's own albedo: no
    channel is lost where the dye reflects almost nothing).  None without Mitsuba."""
    spectra = _texel_spectra()
    if spectra is None:
        return None
    ill = np.asarray(illuminant(_GRID), dtype=np.float64)
    d = np.asarray(dye(_GRID), dtype=np.float64) if dye is not None else np.ones_like(_GRID)
    return XYZ_1nm(spectra * d, ill, observer).reshape(_LUT_NODES, _LUT_NODES, _LUT_NODES, 3)


def apply_texel_lut(lut, texels) -> np.ndarray:
    """Trilinear interpolation of :func:`texel_lut` at linear sRGB ``texels`` ``(..., 3)``
    (clipped to [0, 1]), linear in value within each cell of the table's uneven grid."""
    from scipy.ndimage import map_coordinates

    t = np.interp(np.asarray(texels, dtype=np.float32), _LUT_AXIS,
                  np.arange(_LUT_NODES, dtype=np.float64)).astype(np.float32)
    coords = np.moveaxis(t, -1, 0).reshape(3, -1)
    out = np.stack([map_coordinates(lut[..., c].astype(np.float32), coords, order=1,
                                    mode="nearest") for c in range(3)], -1)
    return out.reshape(np.shape(texels))


def gamma22_to_srgb(encoded):
    """Values encoded with a pure 2.2 power (pyrender's output) → sRGB-encoded, both in 0–1."""
    v = np.clip(np.asarray(encoded, dtype=np.float64), 0.0, 1.0)
    return srgb_encode(v ** GAMMA)


# 8-bit look-up table: pyrender's output code value → the sRGB code value of the same light.
GAMMA22_TO_SRGB = np.rint(gamma22_to_srgb(np.arange(256) / 255.0) * 255.0).astype(np.uint8)


# 8-bit sRGB code value → linear (IEC 61966-2-1 eq. 1).
SRGB8_TO_LINEAR = srgb_decode(np.arange(256) / 255.0)


def srgb8_to_linear(image) -> np.ndarray:
    """8-bit sRGB-encoded ``(..., 3)`` → linear sRGB float64."""
    return srgb_decode(np.asarray(image, dtype=np.float64) / 255.0)


# --- lights -------------------------------------------------------------------------------------


def rectangle_irradiance(radiance: float, width: float, height: float, distance: float) -> float:
    """Irradiance on the axis of a Lambertian rectangle of uniform ``radiance``, at ``distance``
    from its centre, facing it:

        E = 2L[X/√(1+X²)·atan(Y/√(1+X²)) + Y/√(1+Y²)·atan(X/√(1+Y²))], X = w/2d, Y = h/2d

    (π·L times four configuration factors from a differential area to a parallel rectangle with
    its normal through a corner, Howell's catalogue of configuration factors); → L·A/d² far
    away, → πL close."""
    x, y = width / (2.0 * distance), height / (2.0 * distance)
    sx, sy = math.sqrt(1 + x * x), math.sqrt(1 + y * y)
    return 2.0 * radiance * (x / sx * math.atan(y / sx) + y / sy * math.atan(x / sy))


def _light_weight(light) -> float:
    """A proxy of how much a light contributes, to choose the reference illuminant: flux of an
    area light (π·L·A), irradiance of a directional light and of a constant one (π·L)."""
    if light.kind == "area":
        return math.pi * light.intensity * light.area
    if light.kind == "constant":
        return math.pi * light.intensity
    return light.intensity


def reference_light(scene):
    """The light whose illuminant the material colours are computed under: the strongest by
    :func:`_light_weight`, preferring area and directional lights over ambient ones."""
    if not scene.lights:
        return None
    direct = [l for l in scene.lights if l.kind != "constant"] or list(scene.lights)
    return max(direct, key=_light_weight)


# --- what a preview is, and its measured colour error -------------------------------------------

PREVIEW_NOTE = (
    "real-time preview (pyrender rasteriser): NOT colorimetric - RGB lighting with spot lights "
    "for area lights, shadows and occlusion traced per vertex, one bounce from the ground and "
    "no other interreflection, no spectra (no metamerism; textures mapped to the light through "
    "a table); use 'showroom render' for colour decisions"
)

# Measured by measure_preview_error(spp=256) (benchmarks/bench_preview.py prints it again;
# tests/test_preview.py checks it at 64 spp): the 24 ColorChecker (N Ohta) reflectances as flat
# diffuse patches lit head-on by a directional D65 light, 16 px cells at 96×64, against Mitsuba 3
# llvm_ad_spectral (specfilm, CIE 1931 2°) on the same scene; CIEDE2000 of the patch means, sRGB
# white.  The exact mode equals the floor of any 8-bit sRGB picture of the render (its PNG):
# "cyan" lies outside the sRGB gamut (clipped: 2.42), the rest is 8-bit quantisation (black
# 0.81).  Under A and FL11 (lights of one illuminant) the exact mode also equals that floor.
# Re-measure after changing the colour handling.
MEASURED_ERROR: dict[str, Any] = {
    "scene": "24 ColorChecker patches, flat, diffuse, head-on directional D65",
    "reference": "Mitsuba 3 llvm_ad_spectral, specfilm CIE 1931 2°, 256 spp",
    "srgb8_floor": {"mean_dE00": 0.29, "max_dE00": 2.42},
    "exact": {"mean_dE00": 0.29, "max_dE00": 2.42, "max_dE00_in_gamut": 0.81},
    "gamma": {"mean_dE00": 1.26, "max_dE00": 3.10, "max_dE00_in_gamut": 2.33},
    "raw": {"mean_dE00": 1.88, "max_dE00": 3.28, "max_dE00_in_gamut": 2.77},
}


# The preview's (and the page's WebGL view's) measured error on real products ships with the
# package: benchmarks/bench_web_fidelity.py writes it to this file beside this module (the same
# numbers as benchmarks/results/web_fidelity.json), read through importlib.resources so that an
# installed wheel states it too (docs/architecture.md §Rendering).  Each record: ``product`` (the
# data folder), ``key`` (shoe, sofa, chair, wicker), ``file``, ``illuminant``, ``view`` (``webgl``
# or ``preview``), ``region_mean_dE00`` (CIEDE2000 of the fabric region's mean colours against the
# Mitsuba render from the same camera, light and colourway, compared in CIELAB from linear
# floating-point values as an observer adapted to the light sees them), ``pixel_mean_dE00``,
# ``noise_floor_dE00`` (the physical render's own, two seeds) and ``out_of_gamut_share`` (its
# fabric pixels outside the sRGB gamut, which no RGB view can show).  Re-measure after changing
# the shading.
FIDELITY_RESOURCE = "fidelity.json"
PRODUCT_ILLUMINANTS = ("D65", "A", "FL11")
_PRODUCT_KEYS = ("shoe", "sofa", "chair", "wicker")


def measured_fidelity(path=None) -> tuple[dict, ...]:
    """The measured fidelity records (above): the package's own file, or ``path`` (a results
    file of the same form, ``{"figures": [...]}``); empty where it is missing or unreadable."""
    if path is None:
        return _package_fidelity()
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.loads(f.read())
    except (OSError, ValueError):
        return ()
    return _fidelity_figures(doc)


@functools.lru_cache(maxsize=1)
def _package_fidelity() -> tuple[dict, ...]:
    try:
        doc = json.loads(importlib.resources.files(__package__).joinpath(
            FIDELITY_RESOURCE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return ()
    return _fidelity_figures(doc)


def _fidelity_figures(doc) -> tuple[dict, ...]:
    figures = doc.get("figures") if isinstance(doc, dict) else None
    if not isinstance(figures, list):
        return ()
    return tuple(r for r in figures if isinstance(r, dict) and "region_mean_dE00" in r)


def product_error(records=None) -> dict[str, Any]:
    """The preview's measured error per product and light (:func:`measured_fidelity`'s
    ``preview`` records): ``{key: {illuminant: {"mean_colour", "per_pixel", "noise_floor",
    "out_of_gamut_share"}}}`` with the measurement's description."""
    out: dict[str, Any] = {
        "scene": "glTF products on the studio stage, preview with traced visibility",
        "reference": "Mitsuba 3 llvm_ad_spectral, same camera, light and colourway",
        "metric": "CIEDE2000 of the fabric region's mean colours (and per pixel), CIELAB from "
                  "linear floating-point values",
        "source": f"{__package__}/{FIDELITY_RESOURCE} (benchmarks/bench_web_fidelity.py)"}
    for r in measured_fidelity() if records is None else records:
        if r.get("view") != "preview" or r.get("region_mean_dE00") is None:
            continue
        out.setdefault(str(r.get("key") or r.get("product")), {})[str(r.get("illuminant"))] = {
            "mean_colour": r["region_mean_dE00"], "per_pixel": r.get("pixel_mean_dE00"),
            "noise_floor": r.get("noise_floor_dE00"),
            "out_of_gamut_share": r.get("out_of_gamut_share")}
    return out


MEASURED_PRODUCT_ERROR: dict[str, Any] = product_error()


def product_error_text(error: dict[str, Any] | None = None) -> str:
    """One line: the preview's measured error on the benchmark products per illuminant
    (:data:`MEASURED_PRODUCT_ERROR`): the ΔE00 of the fabric region's mean colour, then the
    mean per-pixel ΔE00 with the physical render's noise floor."""
    e_all = MEASURED_PRODUCT_ERROR if error is None else error
    parts = []
    for product in _PRODUCT_KEYS:
        e = e_all.get(product) or {}
        ills = [i for i in PRODUCT_ILLUMINANTS if i in e]
        if not ills:
            continue
        mean = "/".join(f"{e[i]['mean_colour']:.2f}" for i in ills)
        pix = "/".join(f"{e[i]['per_pixel']:.2f}" if e[i]["per_pixel"] is not None else "-"
                       for i in ills)
        floors = [e[i]["noise_floor"] for i in ills if e[i]["noise_floor"] is not None]
        floor = f", noise floor ≤ {max(floors):.2f}" if floors else ""
        parts.append(f"{product} {'/'.join(ills)} {mean} (per pixel {pix}{floor})")
    if not parts:
        return "preview error on real products not measured"
    return ("measured against Mitsuba on glTF products, ΔE00 of the fabric region's mean "
            "colour: " + "; ".join(parts))


def error_text(mode: str = "exact") -> str:
    """One line: the measured error of a colour mode (:data:`MEASURED_ERROR`)."""
    e = MEASURED_ERROR.get(mode)
    if not e or e.get("mean_dE00") is None:
        return f"error of colour mode {mode!r} against Mitsuba not measured"
    floor = MEASURED_ERROR["srgb8_floor"]["mean_dE00"]
    return (f"measured against Mitsuba on {MEASURED_ERROR['scene']}: mean ΔE00 "
            f"{e['mean_dE00']:.2f}, max {e['max_dE00']:.2f} (colour mode {mode}; an 8-bit sRGB "
            f"PNG of the physical render itself: mean {floor:.2f}); {product_error_text()}")


def preview_metadata(info: dict) -> dict:
    """PNG attributes (written as tEXt chunks) saying what a preview is."""
    mode = info.get("colour_mode", "exact")
    raw = mode == "raw"
    encoding = "pyrender 2.2 gamma, not sRGB" if raw else "sRGB"
    return {
        "oiio:ColorSpace": "srgb_rec709_scene",
        "showroom:encoding": "gamma2.2" if raw else "srgb",
        "showroom:colorimetric": "false",
        "showroom:preview": f"{PREVIEW_NOTE}; {error_text(mode)}",
        "showroom:preview_colour_mode": mode,
        "showroom:reference_illuminant": str(info.get("reference_illuminant", "")),
        "ImageDescription": (f"showroom preview ({encoding}): not colorimetric; "
                             f"{error_text(mode)}"),
    }
