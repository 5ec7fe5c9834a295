"""The renderer's own colorimetry (docs/architecture.md §Cross-validation, flat patches): owns the
flat-patch scene whose answer is analytic (a Lambertian patch under a uniform environment has the
XYZ of its reflectance under the illuminant), its cell means, colour-science's reference XYZ and the
check that compares them (:func:`patch_check`, max ΔE00 over the 24 ColorChecker patches).
"""

from __future__ import annotations

import numpy as np

from ...colour.cie import observer_name
from ...colour.difference import delta_E
from ...colour.science import colour_science
from ...colour.spaces import XYZ_to_Lab
from ...colour.spectral import reflectance_to_XYZ
from .render import constant_environment_dict, look_at, render_xyz, xyz_film_dict
from .spectra import MITSUBA_RANGE, illuminant_sd, reflectance_dict
from .variants import current_variant

__all__ = ["PATCH_CHECK_SPP", "patch_scene_dict", "patch_means", "reference_patch_XYZ",
           "patch_check"]

# Samples per pixel of patch_check: spectral noise then below ~0.05 ΔE00 under FL11, leaving the
# systematic 0.2 of linear interpolation against colour-science's 5 nm ASTM E308 sums.
PATCH_CHECK_SPP = 144  # 12²: multijitter takes it as it is


def _colorchecker():
    colour = colour_science()
    return colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]


def patch_scene_dict(
    reflectances,
    illuminant="D65",
    *,
    size: int = 8,
    spp: int = PATCH_CHECK_SPP,
    film: str = "specfilm",
    observer: str | int = 2,
    sampler: str = "multijitter",
    importance: bool = True,
    columns: int = 6,
) -> dict:
    """Flat, head-on Lambertian patches, one per reflectance, in a grid of ``size``×``size``-pixel
    cells seen by an orthographic camera, under a constant environment of unit irradiance.

    The answer is analytic: uniform radiance L(λ) from every direction gives a diffuse patch the
    outgoing radiance R(λ)·L(λ), so each pixel's XYZ is that of R under the illuminant.  The
    ``direct`` integrator with BSDF sampling only (cosine-weighted, weight R exactly) leaves no
    noise but the spectral (wavelength-sampling) noise; ``importance`` samples wavelengths by
    the illuminant (specfilm only).  ``reflectances`` are ``(wavelengths, values)`` pairs or
    Mitsuba spectrum dicts.
    """
    n = len(reflectances)
    cols = min(columns, n)
    rows = -(-n // cols)
    scene: dict = {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 0, "bsdf_samples": 1},
        "light": constant_environment_dict(illuminant, 1.0, observer),
        "camera": {
            "type": "orthographic",
            # Orthographic: the film spans [-1, 1] horizontally (and ±rows/cols vertically) in
            # camera space; scale it to the grid of 2×2 cells.
            "to_world": look_at([0, 0, 10], [0, 0, 0], [0, 1, 0]) @ np.diag([cols, cols, 1, 1]),
            "film": xyz_film_dict(
                cols * size, rows * size, film=film, observer=observer, rfilter="box",
                importance=illuminant if importance and film == "specfilm" else None,
            ),
            "sampler": {"type": sampler, "sample_count": int(spp)},
        },
    }
    for i, refl in enumerate(reflectances):
        r, c = divmod(i, cols)
        # Cell (r, c) centre in world units; rows run top to bottom as in the image.
        x = -cols + 1 + 2 * c
        y = rows - 1 - 2 * r
        spec = refl if isinstance(refl, dict) else reflectance_dict(*refl, what=f"patch {i}")
        scene[f"patch_{i:02d}"] = {
            "type": "rectangle",
            "to_world": _translate(x, y, 0.0),
            "bsdf": {"type": "diffuse", "reflectance": spec},
        }
    return scene


def _translate(x, y, z) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def patch_means(xyz: np.ndarray, n: int, size: int, columns: int = 6) -> np.ndarray:
    """Mean XYZ ``(n, 3)`` of each cell of a :func:`patch_scene_dict` render."""
    cols = min(columns, n)
    out = np.empty((n, 3))
    for i in range(n):
        r, c = divmod(i, cols)
        out[i] = xyz[r * size:(r + 1) * size, c * size:(c + 1) * size].reshape(-1, 3).mean(0)
    return out


def reference_patch_XYZ(sd, illuminant: str, observer: str | int = 2) -> np.ndarray:
    """colour-science's XYZ of a reflectance under a CIE illuminant, white Y = 1
    (``colour.sd_to_XYZ``, ASTM E308, CIE 15:2004 eq. 7.1–7.3)."""
    return reflectance_to_XYZ(sd, illuminant, observer)


def _white_sd():
    colour = colour_science()
    shape = colour.SpectralShape(MITSUBA_RANGE[0], MITSUBA_RANGE[1], 1)
    return colour.sd_ones(shape)


def patch_check(
    illuminants=("A", "D65", "FL11"),
    spp: int = PATCH_CHECK_SPP,
    size: int = 8,
    *,
    observer: str | int = 2,
    film: str = "specfilm",
    seed: int = 0,
    variant: str | None = None,
    sampler: str = "multijitter",
    importance: bool = True,
) -> dict:
    """Render the 24 ColorChecker (N Ohta) reflectances and a perfect white as flat patches
    under each illuminant and compare with colour-science (same observer as the film).

    Both sides go to CIELAB with colour-science's white of the illuminant (a perfect reflector,
    Y = 1), so the render's absolute scale is checked too.  Returns ``{"max_dE00", "spp",
    "size", "variant", "film", "observer", "illuminants": {name: {"max_dE00", "mean_dE00",
    "white_XYZ", "white_XYZ_reference", "patches": {patch: ΔE00}}}}``.
    """
    colour = colour_science()
    checker = _colorchecker()
    names = list(checker)
    sds = [checker[k] for k in names] + [_white_sd()]
    refl = [(sd.wavelengths, sd.values) for sd in sds]
    result: dict = {
        "spp": int(spp),
        "size": int(size),
        "film": film,
        "observer": observer_name(observer),
        "illuminants": {},
    }
    worst = 0.0
    for ill in illuminants:
        illuminant_sd(ill)  # validates the name
        scene = patch_scene_dict(refl, ill, size=size, spp=spp, film=film, observer=observer,
                                 sampler=sampler, importance=importance)
        xyz = patch_means(render_xyz(scene, spp, seed=seed, progress=False, variant=variant),
                          len(sds), size)
        ref = np.array([reference_patch_XYZ(sd, ill, observer) for sd in sds])
        white_xy = colour.XYZ_to_xy(ref[-1])
        de = delta_E(XYZ_to_Lab(xyz, white_xy), XYZ_to_Lab(ref, white_xy), "CIE 2000")
        entry = {
            "max_dE00": float(de[:-1].max()),
            "mean_dE00": float(de[:-1].mean()),
            "white_dE00": float(de[-1]),
            "white_XYZ": xyz[-1].round(5).tolist(),
            "white_XYZ_reference": ref[-1].round(5).tolist(),
            "patches": {k: round(float(d), 4) for k, d in zip(names, de[:-1])},
        }
        result["illuminants"][ill] = entry
        worst = max(worst, entry["max_dE00"], entry["white_dE00"])
    result["max_dE00"] = worst
    result["variant"] = current_variant()
    return result
