"""Spectra → Mitsuba 3 spectrum dictionaries (``regular`` / ``irregular`` plugins).

Mitsuba's spectral variants sample wavelengths in 360–830 nm (``MI_CIE_MIN``/``MI_CIE_MAX``) and
interpolate a tabulated spectrum linearly between its samples, returning 0 outside them.  So every
spectrum given to Mitsuba here is checked (finite, increasing wavelengths, inside 360–830 nm) and
extended to the whole range by repeating its end values (CIE 15:2004 §7.2.2.1, as colour-science
extrapolates), and reaches Mitsuba at its own sampling: a spiky lamp such as FL11 keeps its 5 nm
lines, nothing is smoothed or resampled.

Scales (see :mod:`showroom.render.mitsuba.render`): a reflectance is a factor in 0–1; an emitter
spectrum is scaled so that its luminance-weighted mean ``∫S ȳ dλ / ∫ȳ dλ`` (the normalisation
Mitsuba's film applies, CIE 1931 2° by default) equals the requested ``intensity``.  Pure functions
on arrays; Mitsuba itself is never imported here.
"""

from __future__ import annotations

import numpy as np

from ...colour.cie import illuminant_names
from ...colour.science import colour_science
from ...colour.spectral import luminance_weight as cie_luminance_weight  # the one owner
from ...errors import InputError

__all__ = [
    "MITSUBA_RANGE",
    "validate_spectrum",
    "extend_to_range",
    "spectrum_dict",
    "sd_to_dict",
    "reflectance_dict",
    "illuminant_sd",
    "emitter_samples",
    "illuminant_dict",
    "luminance_weight",
    "uniform_dict",
]

# Mitsuba 3's spectral range, nm (include/mitsuba/core/spectrum.h: MI_CIE_MIN, MI_CIE_MAX).
MITSUBA_RANGE = (360.0, 830.0)
_GRID_TOL = 1e-6  # nm: how close to a uniform grid a spacing must be to pass as ``regular``
trapezoid = getattr(np, "trapezoid", None) or getattr(np, "trapz")  # NumPy 2 renamed trapz



def validate_spectrum(
    wavelengths,
    values,
    what: str = "spectrum",
    *,
    trim: bool = False,
    bounded: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Check a tabulated spectrum for Mitsuba; returns float64 copies ``(w, v)``.

    Raises :class:`InputError` (naming ``what``) on NaN or infinite values, fewer than two
    samples, wavelengths that do not increase, samples outside Mitsuba's 360–830 nm (unless
    ``trim``, which cuts the spectrum at the range ends, interpolating its values there), negative
    values, and for ``bounded`` (a reflectance) values above 1.
    """
    w = np.array(wavelengths, dtype=np.float64).ravel()
    v = np.array(values, dtype=np.float64).ravel()
    if w.shape != v.shape:
        raise InputError(f"{what}: {w.size} wavelengths but {v.size} values")
    if w.size < 2:
        raise InputError(f"{what}: needs at least two samples, got {w.size}")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(v))):
        bad = int(np.count_nonzero(~(np.isfinite(w) & np.isfinite(v))))
        raise InputError(f"{what}: {bad} sample(s) are NaN or infinite")
    if np.any(np.diff(w) <= 0):
        raise InputError(f"{what}: wavelengths must increase strictly")
    lo, hi = MITSUBA_RANGE
    if w[0] < lo or w[-1] > hi:
        if not trim or w[-1] <= lo or w[0] >= hi:
            raise InputError(
                f"{what}: samples span {w[0]:g}-{w[-1]:g} nm, outside Mitsuba's "
                f"{lo:g}-{hi:g} nm; trim the spectrum to that range"
            )
        inside = (w > lo) & (w < hi)
        ends = [x for x in (lo, hi) if w[0] <= x <= w[-1]]
        w_new = np.union1d(w[inside], ends)
        v = np.interp(w_new, w, v)
        w = w_new
    if np.any(v < 0):
        raise InputError(f"{what}: values must not be negative (min {v.min():g})")
    if bounded and np.any(v > 1):
        hint = " (it looks like percent: divide by 100)" if v.max() > 1.5 else ""
        raise InputError(f"{what}: a reflectance must lie in 0-1, max {v.max():g}{hint}")
    return w, v


def extend_to_range(w: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Extend a spectrum inside 360–830 nm to the whole range by repeating its end values
    (CIE 15:2004 §7.2.2.1); a uniform grid that divides the gap stays uniform."""
    lo, hi = MITSUBA_RANGE
    w = np.asarray(w, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    step = _uniform_step(w)
    head_w, tail_w = np.empty(0), np.empty(0)
    if w[0] > lo:
        n = (w[0] - lo) / step if step else 0.0
        head_w = (
            w[0] - step * np.arange(round(n), 0, -1)
            if step and abs(n - round(n)) < 1e-6
            else np.array([lo])
        )
    if w[-1] < hi:
        n = (hi - w[-1]) / step if step else 0.0
        tail_w = (
            w[-1] + step * np.arange(1, round(n) + 1)
            if step and abs(n - round(n)) < 1e-6
            else np.array([hi])
        )
    w_out = np.concatenate([head_w, w, tail_w])
    v_out = np.concatenate([np.full(head_w.size, v[0]), v, np.full(tail_w.size, v[-1])])
    return w_out, v_out


def _uniform_step(w: np.ndarray) -> float:
    d = np.diff(w)
    return float(d.mean()) if d.size and np.all(np.abs(d - d.mean()) < _GRID_TOL) else 0.0


def _numbers(a: np.ndarray) -> str:
    # Mitsuba's spectrum plugins parse comma-separated strings; 9 significant digits keep float32.
    return ", ".join(f"{x:.9g}" for x in a)


def spectrum_dict(
    wavelengths,
    values,
    *,
    what: str = "spectrum",
    trim: bool = False,
    bounded: bool = False,
    scale: float = 1.0,
) -> dict:
    """A Mitsuba spectrum dictionary for a tabulated spectrum (see :func:`validate_spectrum`).

    Uniformly sampled spectra become ``{"type": "regular", "wavelength_min", "wavelength_max",
    "values"}``, others ``{"type": "irregular", "wavelengths", "values"}``; both are extended to
    360–830 nm by repeating their end values.  ``scale`` multiplies the values.
    """
    w, v = validate_spectrum(wavelengths, values, what, trim=trim, bounded=bounded)
    w, v = extend_to_range(w, v)
    v = v * float(scale)
    if _uniform_step(w):
        return {
            "type": "regular",
            "wavelength_min": float(w[0]),
            "wavelength_max": float(w[-1]),
            "values": _numbers(v),
        }
    return {"type": "irregular", "wavelengths": _numbers(w), "values": _numbers(v)}


def sd_to_dict(sd, *, what: str | None = None, **kwargs) -> dict:
    """:func:`spectrum_dict` of a colour-science ``SpectralDistribution``."""
    return spectrum_dict(sd.wavelengths, sd.values, what=what or f"spectrum {sd.name!r}", **kwargs)


def reflectance_dict(sd_or_wavelengths, values=None, *, what: str = "reflectance") -> dict:
    """A reflectance (0–1) as a Mitsuba spectrum: a ``SpectralDistribution`` or
    ``(wavelengths, values)``."""
    if values is None:
        sd = sd_or_wavelengths
        return spectrum_dict(sd.wavelengths, sd.values, what=what, bounded=True)
    return spectrum_dict(sd_or_wavelengths, values, what=what, bounded=True)


def illuminant_sd(name: str):
    """A CIE illuminant of colour-science by name (A, D50, D65, FL1–FL12, LED-*, …)."""
    colour = colour_science()
    if name not in colour.SDS_ILLUMINANTS:
        raise InputError(
            f"unknown illuminant {name!r}; choose one of: {', '.join(illuminant_names())}"
        )
    return colour.SDS_ILLUMINANTS[name]


def luminance_weight(wavelengths, values, observer: str | int = 2) -> float:
    """``∫S ȳ dλ / ∫ȳ dλ`` over 360–830 nm for ``S`` interpolated linearly between its samples
    and extended by its end values, as Mitsuba sees it (trapezoidal rule on the observer's 1 nm
    table)."""
    w, v = extend_to_range(*validate_spectrum(wavelengths, values, trim=True))
    return cie_luminance_weight(lambda grid: np.interp(grid, w, v), observer, "trapezoid")


def emitter_samples(
    illuminant, intensity: float = 1.0, observer: str | int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """``(wavelengths, values)`` of an illuminant (a name or a ``SpectralDistribution``), cut to
    360–830 nm and scaled so that its luminance weight (:func:`luminance_weight`) is
    ``intensity``.  colour-science's illuminants are relative (100 at 560 nm); this fixes the
    absolute scale the renderer needs."""
    sd = illuminant_sd(illuminant) if isinstance(illuminant, str) else illuminant
    name = getattr(sd, "name", "illuminant")
    if not np.isfinite(intensity) or intensity <= 0:
        raise InputError(f"illuminant {name!r}: intensity must be positive, got {intensity!r}")
    w, v = validate_spectrum(sd.wavelengths, sd.values, f"illuminant {name!r}", trim=True)
    y = luminance_weight(w, v, observer)
    if y <= 0:
        raise InputError(f"illuminant {name!r}: emits nothing the eye sees in 360-830 nm")
    return w, v * (float(intensity) / y)


def illuminant_dict(illuminant, intensity: float = 1.0, observer: str | int = 2) -> dict:
    """A Mitsuba emitter spectrum for a CIE illuminant or an SPD (see
    :func:`emitter_samples`), at the illuminant's own sampling."""
    w, v = emitter_samples(illuminant, intensity, observer)
    name = illuminant if isinstance(illuminant, str) else getattr(illuminant, "name", "SPD")
    return spectrum_dict(w, v, what=f"illuminant {name!r}")


def uniform_dict(value: float) -> dict:
    """A constant spectrum (Mitsuba's ``uniform`` plugin over 360–830 nm)."""
    if not np.isfinite(value) or value < 0:
        raise InputError(f"a uniform spectrum must be finite and non-negative, got {value!r}")
    return {"type": "uniform", "value": float(value)}
