"""Spectral integration, the package's one owner: reflectance and light spectra to colour.

Three integrations, each used where it matches its consumer:

* :func:`reflectance_to_XYZ`: colour-science's ASTM E308 tables (a measured reflectance's colour);
* :func:`XYZ_1nm`: the plain 1 nm sum of CIE 15:2004 eq. 7.1–7.3 over 360–830 nm, white Y = 1
  (the preview's colours, the renderer's spectra as the renderer samples them);
* :func:`luminance_weight`: ∫S ȳ dλ / ∫ȳ dλ on the same 1 nm grid, by the sum (a light's
  normalisation in a scene, part of every render's content hash) or by the trapezoidal rule
  (Mitsuba's quadrature of the spectra it is given).  The two rules differ only in the half
  weights at 360 and 830 nm, where ȳ < 4e-6: about 1e-8 relative.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, validate_choice
from .cie import (
    OBSERVER_2,
    TEXTILE_ILLUMINANT,
    TEXTILE_OBSERVER,
    VISIBLE_1NM,
    cmfs_1nm,
    illuminant_names,
    observer_name,
    whitepoint_xy,
)
from .science import colour_science, range_warnings_quiet
from .spaces import XYZ_to_Lab

__all__ = ["reflectance_to_XYZ", "reflectance_to_Lab", "XYZ_1nm", "luminance_weight"]

_LUMINANCE_RULES = ("sum", "trapezoid")


def reflectance_to_XYZ(sd: Any, illuminant: str = TEXTILE_ILLUMINANT,
                       observer: str | int = TEXTILE_OBSERVER) -> np.ndarray:
    """Tristimulus values ``(3,)`` (white Y = 1) of a reflectance under a CIE illuminant
    (CIE 15:2004 eq. 7.1–7.3, ASTM E308 integration as colour-science does it).

    Examples
    --------
    >>> import colour
    >>> white = colour.SpectralDistribution({w: 1.0 for w in range(380, 790, 10)})
    >>> reflectance_to_XYZ(white, "D65", 10).round(3).tolist()
    [0.948, 1.0, 1.073]
    """
    colour = colour_science()
    cmfs = colour.MSDS_CMFS[observer_name(observer)]
    ill = colour.SDS_ILLUMINANTS[validate_choice(illuminant, illuminant_names(), "illuminant")]
    with range_warnings_quiet():
        return np.asarray(colour.sd_to_XYZ(sd, cmfs, ill)) / 100.0


def reflectance_to_Lab(sd: Any, illuminant: str = TEXTILE_ILLUMINANT,
                       observer: str | int = TEXTILE_OBSERVER) -> np.ndarray:
    """CIELAB of a reflectance under a CIE illuminant and observer (its own white)."""
    xyz = reflectance_to_XYZ(sd, illuminant, observer)
    return XYZ_to_Lab(xyz, whitepoint_xy(illuminant, observer))


def XYZ_1nm(reflectance: ArrayLike, illuminant: ArrayLike,
            observer: str | int = OBSERVER_2) -> np.ndarray:
    """``Σ R S x̄ / Σ S ȳ`` (CIE 15:2004 eq. 7.1-7.3 as a 1 nm sum): XYZ ``(..., 3)`` with the
    perfect white at Y = 1, for a reflectance ``(..., 471)`` and an illuminant ``(471,)``
    sampled on :data:`~showroom.colour.cie.VISIBLE_1NM`.

    Examples
    --------
    >>> round(float(XYZ_1nm(np.ones(471), np.ones(471))[1]), 12)
    1.0
    """
    cmfs = cmfs_1nm(observer)
    s = np.asarray(illuminant, dtype=np.float64)
    norm = float(np.sum(s * cmfs[:, 1]))
    if not norm > 0:
        raise InputError("the illuminant emits nothing the eye sees in 360-830 nm")
    return (np.asarray(reflectance, dtype=np.float64) * s) @ cmfs / norm


def luminance_weight(spectrum: Callable[[np.ndarray], ArrayLike] | ArrayLike,
                     observer: str | int = OBSERVER_2, rule: str = "sum") -> float:
    """``∫S ȳ dλ / ∫ȳ dλ`` over 360-830 nm of ``spectrum`` (a callable of wavelengths in nm,
    or values on :data:`~showroom.colour.cie.VISIBLE_1NM`), by the 1 nm ``rule``: ``"sum"`` or
    ``"trapezoid"``.

    Examples
    --------
    >>> luminance_weight(lambda wl: np.full_like(wl, 2.0))
    2.0
    """
    rule = validate_choice(rule, _LUMINANCE_RULES, "integration rule")
    ybar = cmfs_1nm(observer)[:, 1]
    s = np.asarray(spectrum(VISIBLE_1NM) if callable(spectrum) else spectrum, dtype=np.float64)
    if rule == "sum":
        return float(np.sum(s * ybar) / np.sum(ybar))
    trapezoid = getattr(np, "trapezoid", None) or getattr(np, "trapz")  # NumPy 2 renamed trapz
    return float(trapezoid(s * ybar, VISIBLE_1NM) / trapezoid(ybar, VISIBLE_1NM))
