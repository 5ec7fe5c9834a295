"""A display profile: per-channel transfer curves, the primaries' matrix and the load term.

The model that :func:`showroom.characterisation.display.fit_display` fits (its module docstring
gives the equations and their sources: Berns 1996; CIE 122-1996): a :class:`GOGCurve` or
:class:`LUTCurve` per channel, additive mixing through the primaries with the optional load term
of a shared supply, its inverse (XYZ → drive, out-of-gamut scalars clipped and flagged), and the
profile file (:func:`load_display_profile`, :func:`save_display_profile`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..colour.science import colour_science
from ..colour.spaces import linear_srgb_to_XYZ
from ..errors import InputError, validate_choice
from ..io.jsonio import to_jsonable
from ..io.profiles import load_json_document, write_json_document

__all__ = [
    "DISPLAY_MODELS",
    "PROFILE_FORMAT",
    "GAMUT_TOLERANCE",
    "LOADING_BOUNDS",
    "GOGCurve",
    "LUTCurve",
    "DisplayProfile",
    "validate_model",
    "load_display_profile",
    "save_display_profile",
]

DISPLAY_MODELS = {
    "gog": "gain-offset-gamma per channel + 3×3 matrix (Berns 1996; CIE 122-1996)",
    "lut": "monotone 1-D LUT per channel (PCHIP) + 3×3 matrix (LCD model)",
}
PROFILE_FORMAT = "showroom display profile"
# Scalars are "out of gamut" beyond this margin outside [0, 1].
GAMUT_TOLERANCE = 1e-6
# The load coefficients' bounds: a patch dims by at most 30 % (or brightens by 10 %).
LOADING_BOUNDS = (-0.1, 0.3)
CHANNELS = ("R", "G", "B")
_INVERSE_GRID = 1 << 16  # samples of a LUT curve for the first guess of its inverse



def validate_model(model: str) -> str:
    """The display model's key in :data:`DISPLAY_MODELS` (case and spacing as users vary them)."""
    return validate_choice(model, DISPLAY_MODELS, "display model")


# --- channel curves ----------------------------------------------------------------------------


@dataclass(frozen=True)
class GOGCurve:
    """``L = (gain·x + offset)^γ`` for ``gain·x + offset > 0``, else 0; ``x = d/(2^N − 1)``
    (Berns 1996 eq. 3)."""
    gain: float
    offset: float
    gamma: float

    def __call__(self, x) -> np.ndarray:
        base = self.gain * np.asarray(x, dtype=np.float64) + self.offset
        return np.where(base > 0, np.maximum(base, 0.0) ** self.gamma, 0.0)

    def inverse(self, scalar) -> np.ndarray:
        """Normalised drive for scalars in [0, 1]; ``L = 0`` gives the drive where the curve
        leaves zero (``−offset/gain``), the continuous choice."""
        s = np.clip(np.asarray(scalar, dtype=np.float64), 0.0, 1.0)
        return np.clip((s ** (1.0 / self.gamma) - self.offset) / self.gain, 0.0, 1.0)

    def to_dict(self) -> dict:
        return {"gain": self.gain, "offset": self.offset, "gamma": self.gamma}


class LUTCurve:
    """A monotone curve through ``(x, L)`` nodes (normalised drive, scalar): PCHIP interpolation
    (Fritsch & Carlson 1980), which keeps monotone data monotone."""
    def __init__(self, x, scalar):
        from scipy.interpolate import PchipInterpolator

        self.x = np.asarray(x, dtype=np.float64)
        self.scalar = np.asarray(scalar, dtype=np.float64)
        if self.x.ndim != 1 or self.x.shape != self.scalar.shape or self.x.size < 2:
            raise InputError("a LUT curve needs matching drive and scalar nodes (at least 2)")
        if np.any(np.diff(self.x) <= 0) or np.any(np.diff(self.scalar) < 0):
            raise InputError("a LUT curve's nodes must increase in drive and not decrease in "
                             "scalar")
        self._f = PchipInterpolator(self.x, self.scalar, extrapolate=False)
        self._df = self._f.derivative()
        self._grid = None

    def __call__(self, x) -> np.ndarray:
        x = np.clip(np.asarray(x, dtype=np.float64), self.x[0], self.x[-1])
        return self._f(x)

    def inverse(self, scalar) -> np.ndarray:
        """Normalised drive for scalars in [0, 1]: a dense table for the first guess, then
        Newton steps kept inside the table's bracket.  A flat stretch gives its lowest drive."""
        if self._grid is None:
            gx = np.linspace(self.x[0], self.x[-1], _INVERSE_GRID + 1)
            gy = np.maximum.accumulate(self._f(gx))
            self._grid = (gx, gy)
        gx, gy = self._grid
        s = np.clip(np.asarray(scalar, dtype=np.float64), gy[0], gy[-1])
        j = np.clip(np.searchsorted(gy, s, side="left"), 1, len(gy) - 1)
        lo, hi = gx[j - 1], gx[j]
        ylo, yhi = gy[j - 1], gy[j]
        span = yhi - ylo
        with np.errstate(invalid="ignore", divide="ignore"):
            x = np.where(span > 0, lo + (s - ylo) / span * (hi - lo), lo)
        flat = ~(span > 0)
        for _ in range(2):
            slope = self._df(x)
            with np.errstate(invalid="ignore", divide="ignore"):
                step = np.where(slope > 0, (self._f(x) - s) / slope, 0.0)
            x = np.clip(x - step, lo, hi)
        return np.where(flat, lo, x)

    def to_dict(self, top: int) -> dict:
        return {"drive": (self.x * top).tolist(), "scalar": self.scalar.tolist()}


def pool_adjacent_violators(y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The weighted least-squares non-decreasing fit to ``y`` (isotonic regression, PAV)."""
    vals, wts, counts = [], [], []
    for yi, wi in zip(y, w):
        vals.append(yi)
        wts.append(wi)
        counts.append(1)
        while len(vals) > 1 and vals[-2] > vals[-1]:
            v1, w1, c1 = vals.pop(), wts.pop(), counts.pop()
            v0, w0, c0 = vals.pop(), wts.pop(), counts.pop()
            vals.append((v0 * w0 + v1 * w1) / (w0 + w1))
            wts.append(w0 + w1)
            counts.append(c0 + c1)
    return np.repeat(vals, counts)


# --- the profile ------------------------------------------------------------------------------


@dataclass(frozen=True)
class DisplayProfile:
    """A characterised display: channel curves, the primaries' matrix and the black.

    ``matrix`` is ``(3, 3)``, its columns the XYZ of each primary at full drive minus ``black``;
    ``curves`` three :class:`GOGCurve` or :class:`LUTCurve`; XYZ in the measurement's unit.
    """
    model: str
    bit_depth: int
    matrix: np.ndarray
    black: np.ndarray
    curves: tuple
    errors: dict = field(default_factory=dict)
    source: str = ""
    notes: tuple[str, ...] = ()
    loading: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        if np.asarray(self.loading).shape != (3,) or not np.all(
                (np.asarray(self.loading) >= LOADING_BOUNDS[0] - 1e-12)
                & (np.asarray(self.loading) <= LOADING_BOUNDS[1] + 1e-12)):
            raise InputError(f"loading must be three coefficients in {LOADING_BOUNDS[0]}-"
                             f"{LOADING_BOUNDS[1]}")
        for name in ("matrix", "black", "loading"):
            a = np.array(getattr(self, name), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if np.linalg.cond(self.matrix) > 1e12:
            raise InputError("the primaries are linearly dependent (singular matrix): check "
                             "the full-drive patches")

    @property
    def max_drive(self) -> int:
        return 2**self.bit_depth - 1

    @property
    def unloaded_matrix(self) -> np.ndarray:
        """``M_u = M / (1 − a)``: the primaries without the load (``M`` where ``a = 0``)."""
        return self.matrix / (1.0 - self.loading)

    @property
    def white(self) -> np.ndarray:
        """XYZ at full drive on all channels (the model's white, the load included)."""
        return self.unloaded_matrix.sum(axis=1) * (1.0 - self.loading.sum()) + self.black

    @property
    def white_xy(self) -> np.ndarray:
        w = self.white
        return w[:2] / w.sum()

    # forward and inverse
    def scalars(self, drive) -> np.ndarray:
        """Radiometric scalars ``(..., 3)`` of drive values ``(..., 3)`` in 0 … 2^N − 1."""
        d = np.asarray(drive, dtype=np.float64)
        if d.shape[-1:] != (3,):
            raise InputError(f"drive values must be (..., 3), not shape {d.shape}")
        if not np.all(np.isfinite(d)):
            raise InputError("drive values contain NaN or infinite values")
        if d.size and (d.min() < -1e-9 or d.max() > self.max_drive + 1e-9):
            raise InputError(f"drive values must lie in 0-{self.max_drive} "
                             f"({self.bit_depth}-bit), found {d.min():g}-{d.max():g}")
        x = np.clip(d / self.max_drive, 0.0, 1.0)
        return np.stack([self.curves[c](x[..., c]) for c in range(3)], axis=-1)

    def forward(self, drive) -> np.ndarray:
        """Drive values → XYZ: ``M·L + XYZ_black`` (CIE 122-1996 eq. 1), with the load term
        ``(M_u·L)(1 − a·L) + XYZ_black`` where one was fitted."""
        return forward_model(self.scalars(drive), self.unloaded_matrix, self.loading, self.black)

    def scalars_of_XYZ(self, xyz) -> np.ndarray:
        """``L = M⁻¹(XYZ − XYZ_black)``, unclipped; with a load, ``q = M_u⁻¹(XYZ − XYZ_black)
        = s·L`` and ``s = 1 − a·L`` solve ``s² − s + a·q = 0`` (the root near 1)."""
        x = np.asarray(xyz, dtype=np.float64)
        if x.shape[-1:] != (3,):
            raise InputError(f"XYZ must be (..., 3), not shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise InputError("XYZ values contain NaN or infinite values")
        q = (x - self.black) @ np.linalg.inv(self.unloaded_matrix).T
        if not np.any(self.loading):
            return q
        aq = q @ self.loading
        s = 0.5 * (1.0 + np.sqrt(np.clip(1.0 - 4.0 * aq, 0.0, None)))
        return q / s[..., None]

    def drive_of_scalars(self, scalars) -> tuple[np.ndarray, np.ndarray]:
        """Scalars → drive values (float, 0 … 2^N − 1) and the out-of-gamut flag ``(...)``."""
        s = np.asarray(scalars, dtype=np.float64)
        out = np.asarray(((s < -GAMUT_TOLERANCE) | (s > 1 + GAMUT_TOLERANCE)).any(axis=-1))
        s = np.clip(s, 0.0, 1.0)
        x = np.stack([self.curves[c].inverse(s[..., c]) for c in range(3)], axis=-1)
        return x * self.max_drive, out

    def inverse(self, xyz) -> tuple[np.ndarray, np.ndarray]:
        """XYZ → drive values and a boolean out-of-gamut flag per colour (clipped where set)."""
        return self.drive_of_scalars(self.scalars_of_XYZ(xyz))

    # CIELAB relative to the display's white
    def XYZ_to_Lab(self, xyz) -> np.ndarray:
        return colour_science().XYZ_to_Lab(np.asarray(xyz, dtype=np.float64) / self.white[1],
                                    self.white_xy)

    def Lab_to_XYZ(self, lab) -> np.ndarray:
        return colour_science().Lab_to_XYZ(np.asarray(lab, dtype=np.float64), self.white_xy) * \
            self.white[1]

    def drive_to_Lab(self, drive) -> np.ndarray:
        """CIELAB (relative to the display's white) of drive values."""
        return self.XYZ_to_Lab(self.forward(drive))

    def Lab_to_drive(self, lab) -> tuple[np.ndarray, np.ndarray]:
        """Drive values that show CIELAB ``lab`` (relative to the display's white), with the
        out-of-gamut flag: the psychophysics route from a specified colour to the screen."""
        return self.inverse(self.Lab_to_XYZ(lab))

    def relative_to_drive(self, xyz, white_xy=None) -> tuple[np.ndarray, np.ndarray]:
        """Relative XYZ (the input white has ``Y = 1`` at chromaticity ``white_xy``, default
        sRGB's D65) → drive values, media-relative: the input white is CAT02-adapted (CIE
        159:2004) onto the display's white and scaled to its luminance, so white shows as the
        display's white and everything else keeps its CIELAB.  Darker than the display's black
        is out of gamut (no black-point compensation)."""
        return self.inverse(np.asarray(xyz, dtype=np.float64) @
                            self._relative_matrix(white_xy).T)

    def _relative_matrix(self, white_xy=None) -> np.ndarray:
        colour = colour_science()
        if white_xy is None:
            white_xy = colour.XYZ_to_xy(linear_srgb_to_XYZ(np.ones(3)))
        src = colour.xy_to_XYZ(np.asarray(white_xy, dtype=np.float64))
        dst = colour.xy_to_XYZ(self.white_xy)
        cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(src, dst, transform="CAT02")
        return np.asarray(cat) * self.white[1]

    def linear_srgb_to_drive(self, linear) -> tuple[np.ndarray, np.ndarray]:
        """Linear sRGB ``(..., 3)`` (white = 1) → drive values: sRGB → XYZ (IEC 61966-2-1),
        then :meth:`relative_to_drive`."""
        rgb = np.asarray(linear, dtype=np.float64)
        return self.relative_to_drive(linear_srgb_to_XYZ(rgb))

    # description and JSON
    def parameters(self) -> dict:
        if self.model == "gog":
            return {k: [getattr(c, k) for c in self.curves] for k in ("gain", "offset", "gamma")}
        return {ch: c.to_dict(self.max_drive) for ch, c in zip(CHANNELS, self.curves)}

    def to_dict(self) -> dict:
        return {
            "format": PROFILE_FORMAT,
            "version": 1,
            "model": self.model,
            "description": DISPLAY_MODELS[self.model],
            "equation": (("XYZ = M L + XYZ_black" if not np.any(self.loading) else
                          "XYZ = (M_u L)(1 - loading . L) + XYZ_black, M_u = M / (1 - loading)")
                         + ("; L = (gain d/(2^N-1) + offset)^gamma, 0 where the base is not "
                            "positive (Berns 1996; CIE 122-1996)" if self.model == "gog" else
                            "; L = PCHIP interpolation of the measured ramp")),
            "bit_depth": self.bit_depth,
            "channels": list(CHANNELS),
            "matrix": self.matrix.tolist(),
            "black": self.black.tolist(),
            "loading": self.loading.tolist(),
            "white": self.white.tolist(),
            "white_xy": self.white_xy.tolist(),
            "parameters": self.parameters(),
            "errors": self.errors,
            "source": self.source,
            "notes": list(self.notes),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "DisplayProfile":
        """From the dict :meth:`to_dict` made (:func:`load_display_profile` names the file)."""
        model = validate_model(data["model"])
        n = int(data["bit_depth"])
        if not 1 <= n <= 16:
            raise InputError(f"bit_depth must be 1-16, not {n}")
        m = np.array(data["matrix"], dtype=np.float64)
        black = np.array(data["black"], dtype=np.float64)
        if m.shape != (3, 3) or black.shape != (3,):
            raise InputError("matrix must be 3×3 and black 3 values")
        if not (np.all(np.isfinite(m)) and np.all(np.isfinite(black))):
            raise InputError("matrix or black contain NaN or infinite values")
        p = data["parameters"]
        curves: tuple[GOGCurve | LUTCurve, ...]
        if model == "gog":
            gog = tuple(GOGCurve(float(p["gain"][c]), float(p["offset"][c]),
                                 float(p["gamma"][c])) for c in range(3))
            if not all(c.gain > 0 and c.gamma > 0 for c in gog):
                raise InputError("GOG gain and gamma must be positive")
            curves = gog
        else:
            top = 2**n - 1
            curves = tuple(LUTCurve(np.array(p[ch]["drive"], dtype=np.float64) / top,
                                    p[ch]["scalar"]) for ch in CHANNELS)
        loading = np.array(data.get("loading", [0.0, 0.0, 0.0]), dtype=np.float64)
        if loading.shape != (3,) or not np.all(np.isfinite(loading)):
            raise InputError("loading must be three finite numbers")
        return cls(model=model, bit_depth=n, matrix=m, black=black, curves=curves,
                   errors=dict(data.get("errors") or {}), source=str(data.get("source", "")),
                   notes=tuple(str(x) for x in data.get("notes") or ()), loading=loading)


def load_display_profile(path: str | Path) -> DisplayProfile:
    """Read a profile written by :func:`save_display_profile` (``showroom characterise
    display``)."""
    return load_json_document(path, PROFILE_FORMAT, "display profile", DisplayProfile.from_dict)


def save_display_profile(profile: DisplayProfile, path: str | Path) -> None:
    """Write ``profile`` as a display-profile JSON file (atomically)."""
    write_json_document(path, to_jsonable(profile.to_dict()))


def forward_model(L, M_u, loading, black) -> np.ndarray:
    """``(M_u·L)(1 − a·L) + XYZ_black`` for scalars ``L (..., 3)``."""
    return (L @ M_u.T) * (1.0 - L @ loading)[..., None] + black
