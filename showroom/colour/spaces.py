"""Colour spaces: linear and encoded sRGB, CIE XYZ and CIELAB, and the luma weights of (6.2).

Conventions (docs/architecture.md §Colour conventions): arrays are channels-last ``(..., 3)``,
any leading shape, never modified in place; tristimulus values are on the scale where the
reference white has ``Y = 1``; CIELAB follows colour-science (``L*`` in 0–100); an image's CIELAB
is computed with the sRGB reference, D65 and the CIE 1931 2° observer (IEC 61966-2-1).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .encoding import srgb_decode
from .science import colour_science

__all__ = [
    "LUMA_WEIGHTS",
    "srgb_matrices",
    "linear_srgb_to_XYZ",
    "XYZ_to_linear_srgb",
    "XYZ_to_Lab",
    "Lab_to_XYZ",
    "linear_srgb_to_Lab",
    "srgb_to_Lab",
    "Lab_to_linear_srgb",
    "paired_colours",
]

# Luma weights of equation (6.2) (ITU-R BT.601).
LUMA_WEIGHTS = np.array([0.299, 0.587, 0.114])


@functools.cache
def _srgb_matrices() -> tuple[np.ndarray, np.ndarray]:
    # sRGB primaries to XYZ, D65 (IEC 61966-2-1 eq. 3, as colour-science derives it from the
    # primaries), and its exact inverse, not colour-science's 4-decimal tabulated XYZ→RGB
    # matrix (IEC 61966-2-1 prints both rounded; they differ by ~2.5e-4): round trips are exact.
    M = np.asarray(colour_science().RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ)
    return M, np.linalg.inv(M)


def srgb_matrices() -> tuple[np.ndarray, np.ndarray]:
    """``(RGB→XYZ, XYZ→RGB)`` of linear sRGB, D65, white Y = 1: the primaries' matrix (IEC
    61966-2-1 eq. 3) and its exact inverse, the one pair every module uses (copies).

    Examples
    --------
    >>> M, Minv = srgb_matrices()
    >>> M.sum(axis=1).round(4).tolist()
    [0.9505, 1.0, 1.089]
    """
    M, Minv = _srgb_matrices()
    return M.copy(), Minv.copy()


def linear_srgb_to_XYZ(rgb: ArrayLike) -> np.ndarray:
    """Linear sRGB ``(..., 3)`` → XYZ (D65, white Y = 1)."""
    return np.asarray(rgb, dtype=np.float64) @ _srgb_matrices()[0].T


def XYZ_to_linear_srgb(xyz: ArrayLike, illuminant_xy: ArrayLike | None = None) -> np.ndarray:
    """XYZ → linear sRGB; XYZ relative to ``illuminant_xy`` is CAT02-adapted to D65 first
    (CIE 159:2004)."""
    xyz = np.asarray(xyz, dtype=np.float64)
    if illuminant_xy is not None:
        colour = colour_science()
        d65 = colour.RGB_COLOURSPACES["sRGB"].whitepoint
        if not np.allclose(illuminant_xy, d65, atol=1e-6):
            xyz = colour.chromatic_adaptation(
                xyz, colour.xy_to_XYZ(illuminant_xy), colour.xy_to_XYZ(d65), method="Von Kries",
                transform="CAT02",
            )
    return xyz @ _srgb_matrices()[1].T


def _srgb_white_xy() -> np.ndarray:
    # The white of the RGB→XYZ matrix itself (its row sums), so that RGB (1, 1, 1) is exactly
    # L* = 100, a* = b* = 0; the tabulated (0.3127, 0.3290) differs from it in the 5th decimal.
    return colour_science().XYZ_to_xy(_srgb_matrices()[0].sum(axis=1))


def XYZ_to_Lab(xyz: ArrayLike, illuminant_xy: ArrayLike | None = None) -> np.ndarray:
    """XYZ → CIELAB (CIE 15:2004 eq. 8.1–8.3); white defaults to sRGB's D65, 2°.

    Examples
    --------
    >>> [abs(round(float(v), 6)) for v in XYZ_to_Lab(linear_srgb_to_XYZ([1.0, 1.0, 1.0]))]
    [100.0, 0.0, 0.0]
    """
    wp = _srgb_white_xy() if illuminant_xy is None else illuminant_xy
    return colour_science().XYZ_to_Lab(np.asarray(xyz, dtype=np.float64), wp)


def Lab_to_XYZ(lab: ArrayLike, illuminant_xy: ArrayLike | None = None) -> np.ndarray:
    """CIELAB → XYZ; white defaults to sRGB's D65, 2°."""
    wp = _srgb_white_xy() if illuminant_xy is None else illuminant_xy
    return colour_science().Lab_to_XYZ(np.asarray(lab, dtype=np.float64), wp)


def linear_srgb_to_Lab(rgb: ArrayLike) -> np.ndarray:
    """Linear sRGB → CIELAB (D65, 2°: the sRGB reference)."""
    return XYZ_to_Lab(linear_srgb_to_XYZ(rgb))


def srgb_to_Lab(encoded: ArrayLike) -> np.ndarray:
    """Encoded sRGB in [0, 1] → CIELAB (D65, 2°)."""
    return linear_srgb_to_Lab(srgb_decode(encoded))


def Lab_to_linear_srgb(lab: ArrayLike) -> np.ndarray:
    """CIELAB (D65, 2°) → linear sRGB (unclipped)."""
    return XYZ_to_linear_srgb(Lab_to_XYZ(lab))


def paired_colours(a: ArrayLike, b: ArrayLike, names: tuple[str, str],
                   row: tuple[str, str] = ("row", "rows"),
                   path: str | Path | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Two sets of colours paired row by row (a device's values and the reference's, a colour
    under one light and under another) as float64 ``(N, 3)`` arrays of the same ``N``, every
    value finite; otherwise one :class:`InputError` naming them (``names``), the first bad row
    (``row``: its name, singular and plural) and ``path``."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape != b.shape:
        raise InputError(f"{names[0]} and {names[1]} must be two (N, 3) arrays of the same N, not "
                         f"{a.shape} and {b.shape}", path)
    for name, v in zip(names, (a, b)):
        bad = ~np.isfinite(v).all(axis=1)
        if bad.any():
            n = int(bad.sum())
            raise InputError(f"{name} contain NaN or infinite values in {n} "
                             f"{row[0] if n == 1 else row[1]} (first: {row[0]} "
                             f"{int(np.argmax(bad)) + 1})", path)
    return a, b
