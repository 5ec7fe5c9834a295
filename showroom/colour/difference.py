"""Colour differences by name: ΔE*ab, ΔE94 (graphic arts and textiles), CIEDE2000, CMC(l:c).

One registry (:data:`DELTA_E_METHODS`) and one dispatcher (:func:`delta_E`) over colour-science,
with the textile weightings the field uses (CIE 116-1995, CIE 142-2001, ISO 105-J03).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike

from ..errors import validate_choice
from .science import colour_science

__all__ = ["DELTA_E_METHODS", "delta_E"]


def _dE76(a: Any, b: Any) -> Any:
    return colour_science().difference.delta_E_CIE1976(a, b)


def _dE94(a: Any, b: Any) -> Any:  # graphic-arts weights kL = 1, K1 = 0.045, K2 = 0.015 (CIE 116)
    return colour_science().difference.delta_E_CIE1994(a, b, textiles=False)


def _dE94_textiles(a: Any, b: Any) -> Any:  # textile weights kL = 2, K1 = 0.048, K2 = 0.014
    return colour_science().difference.delta_E_CIE1994(a, b, textiles=True)


def _dE00(a: Any, b: Any) -> Any:  # CIE 142-2001; kL = kC = kH = 1
    return colour_science().difference.delta_E_CIE2000(a, b)


def _dE00_textiles(a: Any, b: Any) -> Any:  # the textile lightness weight kL = 2 (CIE 142 §4)
    return colour_science().difference.delta_E_CIE2000(a, b, textiles=True)


def _cmc(a: Any, b: Any, l: float = 2.0, c: float = 1.0) -> Any:
    # CMC(l:c), BS 6923 / ISO 105-J03; l:c = 2:1 for acceptability
    return colour_science().difference.delta_E_CMC(a, b, l=l, c=c)


DELTA_E_METHODS: dict[str, Callable[..., Any]] = {
    "CIE 1976": _dE76,
    "CIE 1994": _dE94,
    "CIE 1994 textiles": _dE94_textiles,
    "CIE 2000": _dE00,
    "CIE 2000 textiles": _dE00_textiles,
    "CMC": _cmc,
}
_DELTA_E_ALIASES = {
    "76": "CIE 1976", "de76": "CIE 1976", "cie76": "CIE 1976", "ab": "CIE 1976",
    "94": "CIE 1994", "de94": "CIE 1994", "cie94": "CIE 1994",
    "94t": "CIE 1994 textiles", "de94t": "CIE 1994 textiles",
    "00": "CIE 2000", "de00": "CIE 2000", "2000": "CIE 2000", "ciede2000": "CIE 2000",
    "00t": "CIE 2000 textiles", "cmc": "CMC",
}


def delta_E(lab_a: ArrayLike, lab_b: ArrayLike, method: str = "CIE 2000",
            **kwargs: float) -> np.ndarray:
    """Colour difference between CIELAB arrays ``(..., 3)`` by a named formula.

    Parameters
    ----------
    lab_a, lab_b : (..., 3) array_like
        CIELAB colours, broadcast against each other.
    method : str
        One of :data:`DELTA_E_METHODS` or a short alias (76, 94, 94t, 00, 00t, cmc).
    **kwargs
        ``l`` and ``c`` for CMC (default 2:1).

    Returns
    -------
    (...) ndarray
        The difference per colour.

    References
    ----------
    Sharma, Wu and Dalal (2005), "The CIEDE2000 colour-difference formula", Table 1 (pair 1).

    Examples
    --------
    >>> float(delta_E([50.0, 2.6772, -79.7751], [50.0, 0.0, -82.7485]).round(4))
    2.0425
    """
    key = validate_choice(method, DELTA_E_METHODS, "colour-difference method",
                          aliases=_DELTA_E_ALIASES, fold=lambda s: s.lower().replace(" ", ""))
    return np.asarray(DELTA_E_METHODS[key](np.asarray(lab_a), np.asarray(lab_b), **kwargs))
