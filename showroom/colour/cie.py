"""CIE standard observers and illuminants: their names, white points and 1 nm tables.

The names are colour-science's (``"CIE 1964 10 Degree Standard Observer"``, ``"D65"``,
``"FL11"``); short aliases (``2``, ``10``) are accepted wherever an observer is.  Textile
colorimetry uses D65 and the 10° observer (ISO 105-J01, ISO 105-A05).
"""

from __future__ import annotations

import functools

import numpy as np

from ..errors import InputError, validate_choice
from .science import colour_science

__all__ = [
    "OBSERVER_2",
    "OBSERVER_10",
    "TEXTILE_ILLUMINANT",
    "TEXTILE_OBSERVER",
    "VISIBLE_1NM",
    "observer_name",
    "illuminant_names",
    "whitepoint_xy",
    "cmfs_1nm",
]

OBSERVER_2 = "CIE 1931 2 Degree Standard Observer"
OBSERVER_10 = "CIE 1964 10 Degree Standard Observer"
# Textile colorimetry: D65 and the 10° observer (ISO 105-J01, ISO 105-A05).
TEXTILE_ILLUMINANT = "D65"
TEXTILE_OBSERVER = OBSERVER_10
VISIBLE_1NM = np.arange(360.0, 830.5, 1.0)  # the 1 nm grid of the CIE tables, 360-830 nm

OBSERVER_ALIASES = {
    "2": OBSERVER_2,
    "2deg": OBSERVER_2,
    "1931": OBSERVER_2,
    "10": OBSERVER_10,
    "10deg": OBSERVER_10,
    "1964": OBSERVER_10,
}


def observer_name(observer: str | int) -> str:
    """The colour-science name of an observer given as ``2``, ``10`` or a full name.

    Examples
    --------
    >>> observer_name(10)
    'CIE 1964 10 Degree Standard Observer'
    """
    key = str(observer).strip().lower().replace("°", "").replace(" ", "")
    if key in OBSERVER_ALIASES:
        return OBSERVER_ALIASES[key]
    if observer in colour_science().MSDS_CMFS:
        return str(observer)
    raise InputError(f"unknown observer {observer!r}; use 2 or 10")


def illuminant_names() -> list[str]:
    """Names of the CIE illuminants colour-science tabulates (A, D50, D65, FL1–FL12, LED-*, …)."""
    return list(colour_science().SDS_ILLUMINANTS)


def whitepoint_xy(illuminant: str = "D65", observer: str | int = 2) -> np.ndarray:
    """Chromaticity ``(2,)`` of a CIE illuminant for an observer (CIE 15:2004 Table T.3).

    Examples
    --------
    >>> whitepoint_xy("D65", 2).round(4).tolist()
    [0.3127, 0.329]
    """
    # Cached: colour-science's table look-up costs ~10 ms a call (it canonicalises every key),
    # paid twice by each target's conversion.
    return np.array(_whitepoint_xy(illuminant, str(observer)))


@functools.lru_cache(maxsize=64)
def _whitepoint_xy(illuminant: str, observer: str) -> tuple[float, ...]:
    colour = colour_science()
    obs = observer_name(observer)
    table = colour.CCS_ILLUMINANTS[obs]
    if illuminant in table:
        return tuple(float(v) for v in table[illuminant])
    illuminant = validate_choice(illuminant, illuminant_names(), "illuminant")
    if illuminant in table:
        return tuple(float(v) for v in table[illuminant])
    xyz = colour.sd_to_XYZ(colour.SDS_ILLUMINANTS[illuminant], cmfs=colour.MSDS_CMFS[obs])
    return tuple(float(v) for v in colour.XYZ_to_xy(xyz))


@functools.lru_cache(maxsize=4)
def _cmfs_1nm(name: str) -> np.ndarray:
    cmfs = colour_science().MSDS_CMFS[name]
    table = np.stack([np.interp(VISIBLE_1NM, cmfs.wavelengths, cmfs.values[:, k], left=0.0,
                                right=0.0) for k in range(3)], axis=-1)
    table.setflags(write=False)
    return table


def cmfs_1nm(observer: str | int = OBSERVER_2) -> np.ndarray:
    """The observer's colour-matching functions ``(471, 3)`` on :data:`VISIBLE_1NM` (read-only).

    Examples
    --------
    >>> cmfs_1nm(2).shape
    (471, 3)
    """
    return _cmfs_1nm(observer_name(observer))
