"""Sampled spectra of the scene model: reflectances and relative spectral power distributions.

Part of the scene model: its units and conventions are in :mod:`showroom.model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from .checks import finite, set_fields

__all__ = ["VISIBLE_NM", "Spectrum"]

# CIE 15:2004 §7.1: the observers are tabulated over 360–830 nm; so is Mitsuba's spectral range.
VISIBLE_NM = (360.0, 830.0)


@dataclass(frozen=True, eq=False)
class Spectrum:
    """A sampled spectrum: reflectance (0–1) or a relative spectral power distribution.

    Parameters
    ----------
    wavelengths : (n,) float
        Nanometres, strictly increasing, inside 360–830 nm, n ≥ 2.
    values : (n,) float
        Finite and non-negative.
    name : str
        A label (``"red"``, ``"D65"``).
    source : str
        How it was given: ``"colorchecker:red"``, ``"lab:40,52,30"``, ``"file:dyes/red.csv"``,
        ``"CIE D65"``, ``"gltf baseColorFactor"``…
    estimated : bool
        True where the spectrum was recovered from a colour (Jakob & Hanika 2019 through
        colour-science): one plausible reflectance among the metamers of that colour, not a
        measurement; renders under other illuminants are then guesses too.
    """

    wavelengths: np.ndarray
    values: np.ndarray
    name: str = ""
    source: str = ""
    estimated: bool = False

    def __post_init__(self):
        wl = np.array(self.wavelengths, dtype=np.float64).reshape(-1)
        v = np.array(self.values, dtype=np.float64).reshape(-1)
        label = f"spectrum {self.name!r}" if self.name else "spectrum"
        if wl.shape != v.shape:
            raise InputError(f"{label}: {wl.size} wavelengths but {v.size} values")
        if wl.size < 2:
            raise InputError(f"{label}: needs at least 2 samples")
        if not (np.all(np.isfinite(wl)) and np.all(np.isfinite(v))):
            raise InputError(f"{label} contains NaN or infinite values")
        if np.any(np.diff(wl) <= 0):
            raise InputError(f"{label}: wavelengths must increase strictly")
        if wl[0] < VISIBLE_NM[0] - 1e-9 or wl[-1] > VISIBLE_NM[1] + 1e-9:
            raise InputError(
                f"{label}: wavelengths {wl[0]:g}-{wl[-1]:g} nm lie outside "
                f"{VISIBLE_NM[0]:g}-{VISIBLE_NM[1]:g} nm"
            )
        if np.any(v < 0):
            raise InputError(f"{label}: values must not be negative")
        wl.setflags(write=False)
        v.setflags(write=False)
        set_fields(self, wavelengths=wl, values=v, name=str(self.name), source=str(self.source),
                   estimated=bool(self.estimated))

    def __eq__(self, other) -> bool:
        if not isinstance(other, Spectrum):
            return NotImplemented
        return (np.array_equal(self.wavelengths, other.wavelengths)
                and np.array_equal(self.values, other.values)
                and (self.name, self.source, self.estimated)
                == (other.name, other.source, other.estimated))

    def __hash__(self) -> int:
        return hash((self.wavelengths.tobytes(), self.values.tobytes(), self.name, self.source,
                     self.estimated))

    def __repr__(self) -> str:
        return (f"Spectrum({self.name!r}, {self.wavelengths[0]:g}-{self.wavelengths[-1]:g} nm, "
                f"{self.wavelengths.size} samples, source={self.source!r}"
                f"{', estimated' if self.estimated else ''})")

    def __call__(self, wavelengths) -> np.ndarray:
        """Values at ``wavelengths`` by linear interpolation, end values held outside the samples
        (the extrapolation CIE 15:2004 §7.2.2.1 recommends)."""
        return np.interp(np.asarray(wavelengths, dtype=np.float64), self.wavelengths, self.values)

    @property
    def range(self) -> tuple[float, float]:
        return float(self.wavelengths[0]), float(self.wavelengths[-1])

    def resampled(self, step: float = 5.0, start: float = VISIBLE_NM[0],
                  end: float = VISIBLE_NM[1]) -> "Spectrum":
        """The spectrum on a regular grid ``start:end:step`` (end values held outside)."""
        wl = np.arange(start, end + 0.5 * step, step)
        return replace(self, wavelengths=wl, values=self(wl))

    def scaled(self, factor: float) -> "Spectrum":
        return replace(self, values=self.values * finite(factor, "scale factor", 0.0))

    def to_sd(self):
        """A colour-science ``SpectralDistribution`` (for colour.sd_to_XYZ and friends).

        Samples on a regular 1, 5, 10 or 20 nm grid go as they are; others are interpolated onto
        1 nm over the same range first, since ASTM E308 integration (colour-science's default)
        needs one of those intervals.
        """
        import colour

        wl, v = self.wavelengths, self.values
        steps = np.diff(wl)
        if not (np.allclose(steps, steps[0]) and round(float(steps[0]), 9) in (1, 5, 10, 20)):
            wl = np.arange(math.ceil(wl[0]), math.floor(wl[-1]) + 1.0)
            v = self(wl)
        return colour.SpectralDistribution(dict(zip(wl, v)), name=self.name or "spectrum")

    @classmethod
    def from_sd(cls, sd, name: str | None = None, source: str = "",
                estimated: bool = False) -> "Spectrum":
        """From a colour-science spectral distribution, trimmed to 360–830 nm."""
        wl = np.asarray(sd.wavelengths, dtype=np.float64)
        v = np.asarray(sd.values, dtype=np.float64)
        keep = (wl >= VISIBLE_NM[0]) & (wl <= VISIBLE_NM[1])
        return cls(wl[keep], v[keep], sd.name if name is None else name, source, estimated)

    @classmethod
    def constant(cls, value: float, name: str = "", source: str = "") -> "Spectrum":
        """A flat spectrum over 360–830 nm every 5 nm (a neutral reflectance, the equi-energy
        illuminant E)."""
        v = finite(value, "constant spectrum", 0.0)
        wl = np.arange(VISIBLE_NM[0], VISIBLE_NM[1] + 2.5, 5.0)
        return cls(wl, np.full(wl.shape, v), name or f"constant {v:g}",
                   source or f"constant:{v:g}")

    def to_dict(self, values: bool = True) -> dict:
        d = {"name": self.name, "source": self.source, "estimated": self.estimated,
             "range_nm": list(self.range), "samples": int(self.wavelengths.size)}
        if values:
            d["wavelengths"] = self.wavelengths.tolist()
            d["values"] = self.values.tolist()
        return d
