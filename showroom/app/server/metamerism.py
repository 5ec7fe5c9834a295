"""How much a fabric's colour moves when the light changes, after the eye adapts: the showroom's
metamerism warning.

Two renders of one scene, under lights 1 and 2, are compared pixel by pixel: the render under
light 2 is chromatically adapted to light 1's white (von Kries scaling in the CAT02 space of
CIECAM02, CIE 159:2004), both go to CIELAB with light 1's white (CIE 15:2004 eq. 8.1–8.3) and
their CIEDE2000 difference (CIE 142-2001) is taken.  A surface whose colour the eye's adaptation
fully explains (any neutral, under any two lights) scores 0; what remains is the colour
inconstancy of the dye between the two lights — the change a customer sees when the sofa bought
under the shop's fluorescent tubes comes home to incandescent lamps.  The same spectral effect
makes two dyes that match under one light part under another (metamerism), so a large value is
a warning that the colour depends on the light.  The summary is over the recoloured part's
pixels, as the difference of their mean colours (averaging first removes the renders' sampling
noise, which the per-pixel map keeps); beyond ``tolerance`` (default 1.0 ΔE00, the upper end of
the textile tolerance of about 0.6–1.0) the showroom warns.  Beside it, the same measure for the
dye alone from its spectrum (a flat patch, no render), where a dye was picked.
"""

from __future__ import annotations

import numpy as np

from ...colour.difference import delta_E
from ...colour.spaces import XYZ_to_Lab
from ...render.preview.colour import spectrum_XYZ_1nm
from ...validate.compare import delta_e_statistics

__all__ = ["INCONSTANCY_TOLERANCE", "ADAPTATION", "MEASURE_NOTE", "light_white_XYZ",
           "colour_inconstancy_map", "mean_colour_inconstancy", "dye_inconstancy", "summarise"]

INCONSTANCY_TOLERANCE = 1.0
ADAPTATION = "CAT02 von Kries (CIE 159:2004)"
MEASURE_NOTE = (
    "Colour inconstancy: the render under the second light is adapted to the first light's "
    "white (CAT02 von Kries, as the eye adapts), then compared pixel by pixel with the render "
    "under the first light in CIEDE2000. 0 means the change of light is fully explained by "
    "adaptation; above the tolerance the fabric's colour visibly depends on the light "
    "(metamerism risk): check it under the lights where it will be sold and used. The headline "
    "compares the part's mean colours (render noise averages out); the per-pixel map also "
    "shows sampling noise, which more samples per pixel reduce."
)


def light_white_XYZ(spectrum, observer=2) -> np.ndarray:
    """XYZ ``(3,)`` of a light's perfect white, ``Y = 1`` (1 nm sums on Mitsuba's grid, as the
    renders integrate: :func:`~showroom.render.preview.colour.spectrum_XYZ_1nm`)."""
    return spectrum_XYZ_1nm(None, spectrum, observer)


def dye_inconstancy(dye, light_1, light_2, observer=2) -> float:
    """The measure for the dye alone, from spectra (no render): a flat patch of reflectance
    ``dye`` lit by ``light_1`` and by ``light_2`` (:class:`~showroom.model.Spectrum`
    each), CIE 15:2004 eq. 7.1–7.3 on Mitsuba's 1 nm grid, then :func:`colour_inconstancy_map`."""
    return float(colour_inconstancy_map(
        spectrum_XYZ_1nm(dye, light_1, observer), light_white_XYZ(light_1, observer),
        spectrum_XYZ_1nm(dye, light_2, observer), light_white_XYZ(light_2, observer)))


def colour_inconstancy_map(xyz_1, white_1, xyz_2, white_2, exposure: float = 1.0) -> np.ndarray:
    """Per-pixel ΔE00 ``(...)`` between ``xyz_1`` (under the light of white ``white_1``) and
    ``xyz_2`` (under ``white_2``) adapted to ``white_1`` (module docstring).  Both images are
    scaled by ``exposure`` first (CIELAB's white is ``Y = 1``); whites have ``Y = 1``."""
    import colour


    a = np.asarray(xyz_1, dtype=np.float64) * float(exposure)
    b = np.asarray(xyz_2, dtype=np.float64) * float(exposure)
    w1 = np.asarray(white_1, dtype=np.float64)
    w2 = np.asarray(white_2, dtype=np.float64)
    b_adapted = colour.chromatic_adaptation(b, w2, w1, method="Von Kries", transform="CAT02")
    xy1 = colour.XYZ_to_xy(w1)
    return np.asarray(delta_E(XYZ_to_Lab(a, xy1), XYZ_to_Lab(b_adapted, xy1), "CIE 2000"))


def mean_colour_inconstancy(xyz_1, white_1, xyz_2, white_2, mask=None,
                            exposure: float = 1.0) -> float:
    """ΔE00 of the mean colour: ``xyz_1`` and ``xyz_2`` averaged over ``mask`` (all pixels when
    None) before :func:`colour_inconstancy_map`.  Averaging first removes most of the renders'
    sampling noise, which the per-pixel map keeps (two noisy renders differ even where the
    colour does not)."""
    a = np.asarray(xyz_1, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(xyz_2, dtype=np.float64).reshape(-1, 3)
    if mask is not None:
        m = np.asarray(mask, dtype=bool).reshape(-1)
        a, b = a[m], b[m]
    return float(colour_inconstancy_map(a.mean(0), white_1, b.mean(0), white_2, exposure))


def summarise(dE, mask=None, tolerance: float = INCONSTANCY_TOLERANCE,
              mean_colour: float | None = None) -> dict:
    """The measure for a report: ``mean_colour`` (:func:`mean_colour_inconstancy`, the
    headline) against ``tolerance`` → ``warning``, and the per-pixel map's mean, median, 95th
    percentile and maximum over ``mask`` (all pixels when None or empty)."""
    d = np.asarray(dE, dtype=np.float64)
    m = None if mask is None or not np.any(mask) else np.asarray(mask, dtype=bool)
    stats = delta_e_statistics(d, m)
    pixels = int(m.sum()) if m is not None else int(d.size)
    headline = stats["mean"] if mean_colour is None else float(mean_colour)
    return {"mean_colour_dE00": round(headline, 4), "tolerance": float(tolerance),
            "warning": bool(headline > tolerance),
            "pixel_dE00": {**{k: round(v, 4) for k, v in stats.items()}, "pixels": pixels},
            "adaptation": ADAPTATION, "formula": "CIEDE2000 (CIE 142-2001)"}
