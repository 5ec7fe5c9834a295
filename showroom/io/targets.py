"""Colour targets as users type them (``lab:62,-12,10``, ``#203050``, ``spectrum:dye.csv``).

The edge where text (and the spectrum file it may name) becomes a
:class:`~showroom.colour.targets.ColourTarget`; every command and the web server read targets here.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..colour.cie import TEXTILE_ILLUMINANT, TEXTILE_OBSERVER, observer_name, whitepoint_xy
from ..colour.science import colour_science
from ..colour.spectral import reflectance_to_Lab
from ..colour.targets import TARGET_SYNTAX, ColourTarget
from ..errors import InputError
from .spectra import read_spectrum

__all__ = ["parse_target"]

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def _numbers(body: str, n: int, text: str) -> tuple[list[float], list[str]]:
    parts = [p.strip() for p in body.split(",")]
    if len(parts) < n or not all(re.fullmatch(_NUMBER, p) for p in parts[:n]):
        raise InputError(f"target {text!r}: expected {n} numbers; syntax: {TARGET_SYNTAX}")
    values = [float(p) for p in parts[:n]]
    if not all(np.isfinite(values)):
        raise InputError(f"target {text!r}: values must be finite")
    return values, parts[n:]


def _illuminant_observer(rest: list[str], text: str) -> tuple[str, str]:
    if len(rest) > 2:
        raise InputError(f"target {text!r}: too many fields; syntax: {TARGET_SYNTAX}")
    illuminant = rest[0] if rest and rest[0] else TEXTILE_ILLUMINANT
    observer = observer_name(rest[1]) if len(rest) > 1 else TEXTILE_OBSERVER
    whitepoint_xy(illuminant, observer)  # validates the illuminant name
    return illuminant, observer


def parse_target(text: str, base_dir: str | Path | None = None) -> ColourTarget:
    """Parse a colour target.

    Parameters
    ----------
    text : str
        ``lab:L,a,b[,ILL[,OBS]]``, ``lch:L,C,h[,ILL[,OBS]]``, ``#rrggbb``, ``srgb:r,g,b``
        (0–255, or 0–1 when written with decimals), ``srgb255:r,g,b``,
        ``spectrum:FILE[,ILL[,OBS]]`` (CSV of wavelength,reflectance or a CGATS spectral file)
        or ``mean`` (the image's own mean colour, the chapter's self-reproduction protocol).
        Illuminant and observer default to D65 and the CIE 1964 10° observer (ISO 105-J01).
    base_dir : path, optional
        The folder a relative spectrum file is found in.

    Returns
    -------
    ColourTarget

    Raises
    ------
    InputError
        Text outside the syntax, values out of range, an unknown illuminant or observer, or an
        unreadable spectrum file (one line naming it).

    Examples
    --------
    >>> parse_target("lab:62,-12,10").Lab.tolist()
    [62.0, -12.0, 10.0]
    >>> parse_target("#ffffff").in_srgb_gamut()
    True
    """
    raw = str(text).strip()
    low = raw.lower()
    if low == "mean":
        return ColourTarget("mean", raw)
    if re.fullmatch(r"#[0-9a-fA-F]{6}", raw):
        rgb = np.array([int(raw[i : i + 2], 16) for i in (1, 3, 5)], dtype=np.float64) / 255
        return ColourTarget("srgb", raw, srgb_given=rgb)
    scheme, sep, body = raw.partition(":")
    scheme = scheme.lower()
    if not sep:
        raise InputError(f"unknown target {raw!r}; syntax: {TARGET_SYNTAX}")
    if scheme in ("srgb", "srgb255"):
        values, rest = _numbers(body, 3, raw)
        if rest:
            raise InputError(f"target {raw!r}: {scheme} takes three values")
        decimals = scheme == "srgb" and any("." in p for p in body.split(","))
        rgb = np.array(values) / (1.0 if decimals else 255.0)
        if np.any(rgb < 0) or np.any(rgb > 1):
            raise InputError(
                f"target {raw!r}: sRGB values lie in 0-255 (whole numbers), or 0-1 with decimals; "
                "for 8-bit values with decimals (as analyse prints means) write srgb255:r,g,b")
        return ColourTarget("srgb", raw, srgb_given=rgb)
    if scheme in ("lab", "lch"):
        values, rest = _numbers(body, 3, raw)
        illuminant, observer = _illuminant_observer(rest, raw)
        if not 0 <= values[0] <= 100:
            raise InputError(f"target {raw!r}: L* must lie in 0-100")
        if scheme == "lch":
            if values[1] < 0:
                raise InputError(f"target {raw!r}: chroma must not be negative")
            lab = np.asarray(colour_science().LCHab_to_Lab(np.array(values)))
        else:
            lab = np.array(values)
        return ColourTarget(scheme, raw, Lab=lab, illuminant=illuminant, observer=observer)
    if scheme == "spectrum":
        parts = body.split(",")
        path = Path(parts[0])
        if base_dir is not None and not path.is_absolute():
            path = Path(base_dir) / path
        illuminant, observer = _illuminant_observer([p.strip() for p in parts[1:]], raw)
        sd = read_spectrum(path)
        lab = reflectance_to_Lab(sd, illuminant, observer)
        return ColourTarget(
            "spectrum", raw, Lab=lab, illuminant=illuminant, observer=observer, spectrum=sd
        )
    raise InputError(f"unknown target scheme {scheme!r} in {raw!r}; syntax: {TARGET_SYNTAX}")
