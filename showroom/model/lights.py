"""Lights, camera and render settings of the scene model.

Part of the scene model: its units and conventions are in :mod:`showroom.model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from .checks import finite, set_fields, vector
from .spectrum import Spectrum

__all__ = ["LIGHT_KINDS", "Light", "Camera", "Render"]

LIGHT_KINDS = ("area", "constant", "directional")


def _unit(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise InputError(f"{what} has zero length")
    return a / n


def _look_frame(forward: np.ndarray, up) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mitsuba's ``look_at`` frame (left = up × forward, up, forward), a proper rotation, with
    ``forward`` exact and ``up`` as near as it can; a parallel ``up`` falls back to +Z or +X."""
    f = _unit(forward, "direction")
    for candidate in (up, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)):
        u = np.asarray(candidate, dtype=np.float64)
        r = np.cross(u, f)
        if np.linalg.norm(r) > 1e-6 * max(float(np.linalg.norm(u)), 1e-12):
            break
    r = r / np.linalg.norm(r)
    return r, np.cross(f, r), f


@dataclass(frozen=True)
class Light:
    """A light.

    * ``"area"``: a rectangle ``size = (width, height)`` metres centred at ``position``, facing
      ``target`` (it emits on that side only), its height direction as near ``up`` as it can;
    * ``"constant"``: uniform radiance from every direction (dim ambient light);
    * ``"directional"``: parallel light travelling along ``direction`` (sun).

    ``spectrum`` the relative spectral power, normalised to a luminance-weighted mean of 1
    (module docstring); ``intensity`` the radiance (irradiance for directional) scale;
    ``illuminant`` the name or file as given.
    """

    name: str
    kind: str
    spectrum: Spectrum
    intensity: float = 1.0
    illuminant: str = ""
    position: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None
    size: tuple[float, float] | None = None
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    direction: tuple[float, float, float] | None = None

    def __post_init__(self):
        if self.kind not in LIGHT_KINDS:
            raise InputError(f"unknown light kind {self.kind!r}; choose one of: "
                             f"{', '.join(LIGHT_KINDS)}")
        if not isinstance(self.spectrum, Spectrum):
            raise InputError("a light's spectrum must be a Spectrum")
        values = {"intensity": finite(self.intensity, "intensity", 0.0),
                  "up": vector(self.up, 3, "up")}
        if self.kind == "area":
            if self.position is None or self.target is None or self.size is None:
                raise InputError("an area light needs position, target and size")
            values["position"] = vector(self.position, 3, "position")
            values["target"] = vector(self.target, 3, "target")
            size = vector(self.size, 2, "size")
            if min(size) <= 0:
                raise InputError("an area light's size must be positive")
            values["size"] = size
            if np.allclose(values["position"], values["target"]):
                raise InputError("an area light's target must differ from its position")
        elif self.kind == "directional":
            if self.direction is None:
                raise InputError("a directional light needs a direction")
            values["direction"] = tuple(_unit(vector(self.direction, 3, "direction"), "direction"))
        set_fields(self, **values)

    def placement(self) -> tuple[tuple[float, float, float], tuple[float, float, float],
                                  tuple[float, float]]:
        """An area light's position, target and size (each checked in ``__post_init__``)."""
        if self.kind != "area" or self.position is None or self.target is None \
                or self.size is None:
            raise InputError(f"light {self.name!r} is {self.kind}, not an area light")
        return self.position, self.target, self.size

    def to_world(self) -> np.ndarray:
        """``(4, 4)`` for an area light: maps the square [−1, 1]² in z = 0 with normal +Z
        (Mitsuba's ``rectangle``) onto the light, its normal towards the target."""
        position, target, size = self.placement()
        p = np.asarray(position)
        left, u, f = _look_frame(np.asarray(target) - p, self.up)
        m = np.eye(4)
        m[:3, 0] = left * (0.5 * size[0])
        m[:3, 1] = u * (0.5 * size[1])
        m[:3, 2] = f
        m[:3, 3] = p
        return m

    @property
    def normal(self) -> tuple[float, float, float] | None:
        """The emitting side's normal (area lights)."""
        if self.kind != "area":
            return None
        position, target, _ = self.placement()
        x, y, z = _unit(np.subtract(target, position), "normal")
        return x, y, z

    @property
    def area(self) -> float:
        return float(self.size[0] * self.size[1]) if self.size else 0.0

    def with_spectrum(self, spectrum: Spectrum, illuminant: str | None = None) -> "Light":
        return replace(self, spectrum=spectrum,
                       illuminant=spectrum.name if illuminant is None else illuminant)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera at ``position`` looking at ``target``; ``fov`` the field of view in
    degrees along ``fov_axis`` (``"x"`` horizontal, as Mitsuba's default, or ``"y"``)."""

    position: tuple[float, float, float]
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov: float = 40.0
    fov_axis: str = "x"

    def __post_init__(self):
        p = vector(self.position, 3, "camera position")
        t = vector(self.target, 3, "camera target")
        u = vector(self.up, 3, "camera up")
        if np.allclose(p, t):
            raise InputError("the camera's target must differ from its position")
        view = np.subtract(t, p)
        if np.linalg.norm(np.cross(view, u)) < 1e-9 * np.linalg.norm(view) * np.linalg.norm(u):
            raise InputError("the camera's up is parallel to its view direction")
        if self.fov_axis not in ("x", "y"):
            raise InputError(f"fov_axis {self.fov_axis!r}; choose x or y")
        set_fields(self, position=p, target=t, up=u,
                   fov=finite(self.fov, "fov", 0.0, 179.0, open_lo=True))

    def fov_y(self, aspect: float) -> float:
        """Vertical field of view in degrees for an image ``aspect`` = width / height."""
        if self.fov_axis == "y":
            return self.fov
        return math.degrees(2 * math.atan(math.tan(math.radians(self.fov) / 2) / aspect))

    def fov_x(self, aspect: float) -> float:
        if self.fov_axis == "x":
            return self.fov
        return math.degrees(2 * math.atan(math.tan(math.radians(self.fov) / 2) * aspect))

    def pose(self) -> np.ndarray:
        """``(4, 4)`` camera-to-world in the OpenGL convention (the camera looks along −Z, +Y up:
        pyrender's); Mitsuba's ``look_at`` takes position, target and up directly."""
        p = np.asarray(self.position)
        left, u, f = _look_frame(np.asarray(self.target) - p, self.up)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = -left, u, -f, p  # right, up, back
        return m


@dataclass(frozen=True)
class Render:
    """Render settings: image size, samples per pixel, sampler seed, the back-end's variant
    (Mitsuba: e.g. ``"llvm_ad_spectral"``; None: chosen automatically) and the path depth."""

    width: int = 320
    height: int = 240
    spp: int = 64
    seed: int = 0
    variant: str | None = None
    max_depth: int = 8

    def __post_init__(self):
        for key, lo, hi in (("width", 1, 16384), ("height", 1, 16384), ("spp", 1, 1 << 20),
                            ("seed", 0, 2**31 - 1), ("max_depth", 1, 1024)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise InputError(f"render {key} must be a whole number in {lo}-{hi}, not {v!r}")
            set_fields(self, **{key: int(v)})
        if self.variant is not None and not (isinstance(self.variant, str) and self.variant):
            raise InputError("render variant must be a name such as 'llvm_ad_spectral'")
