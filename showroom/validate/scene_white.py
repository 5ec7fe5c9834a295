"""The white of a rendered scene and the pipeline's device: what every cross-validation compares in.

A render is on the reflectance-factor scale of its lights; :func:`scene_light` finds the luminance
and colour of a perfect white diffuser at the camera's target (the scale, and ``V_S`` of (6.10)
known from the lights), :func:`to_device` and :func:`device_Lab` carry rendered XYZ into the image
pipeline's linear sRGB and CIELAB, and :func:`bin_pixels` / :func:`bin_mask` average pixel blocks
(a render's noise falls with the block's area).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..colour.science import colour_science
from ..colour.spaces import XYZ_to_Lab, XYZ_to_linear_srgb, linear_srgb_to_XYZ
from ..errors import InputError
from ..synthesis.spectral import illuminant_response

__all__ = ["FILTER_RADIUS_PX", "SceneLight", "scene_light", "to_device", "device_Lab",
           "bin_pixels", "bin_mask", "noise_method"]

# Mitsuba's default reconstruction filter is a Gaussian of σ = 0.5 px cut at 4σ: a pixel mixes
# the samples of its neighbours up to 2 px away, so masks are eroded by this much before a region
# is taken as pure (mitsuba3 src/rfilters/gaussian.cpp).
FILTER_RADIUS_PX = 2


# --- the scene's white and the device -----------------------------------------------------------


@dataclass(frozen=True)
class SceneLight:
    """The white of a scene at a point: ``white_Y`` the luminance of a perfect white diffuser
    there (the render's scale), ``V_S`` its linear sRGB at ``white_Y = 1`` (the illuminant colour
    of (6.10), known from the scene's lights), ``white_xy`` its chromaticity (CIE 1931 2°), and
    ``shares`` each light's part of ``white_Y``."""
    white_Y: float
    V_S: np.ndarray
    white_XYZ: np.ndarray
    white_xy: np.ndarray
    shares: dict

    def to_dict(self) -> dict:
        return {"white_Y": self.white_Y, "V_S": self.V_S.tolist(),
                "white_XYZ": self.white_XYZ.tolist(), "white_xy": self.white_xy.tolist(),
                "light_shares": self.shares,
                "V_S_source": "known from the scene's lights (their spectra through the device)",
                "white_source": "a perfect white diffuser at the camera's target facing the key "
                                "light (point-source approximation of the area lights, "
                                "unoccluded ambient)"}


def _light_white(light, point, normal) -> float:
    """Luminance of a perfect white diffuser at ``point`` facing ``normal`` under one light, on
    the render's reflectance-factor scale (render.mitsuba.render: white under unit irradiance → Y = 1).
    An area light of radiance L, area A at distance d: E ≈ L·A·cosθ_l·cosθ_s/d² (a small source);
    a constant light of radiance L: E = π·L; a directional light of irradiance E: E·cosθ_s."""
    if light.kind == "constant":
        return math.pi * light.intensity
    if light.kind == "directional":
        return light.intensity * max(float(-np.dot(normal, light.direction)), 0.0)
    p = np.asarray(light.position, dtype=np.float64)
    v = np.asarray(point, dtype=np.float64) - p
    d = float(np.linalg.norm(v))
    cos_l = max(float(np.dot(light.normal, v / d)), 0.0)
    cos_s = max(float(-np.dot(normal, v / d)), 0.0)
    return light.intensity * light.area * cos_l * cos_s / (d * d)


def scene_light(scene, point=None, normal=None) -> SceneLight:
    """The scene's white at ``point`` (default the camera's target) for a surface facing
    ``normal`` (default: the area light that gives the most; else the camera)."""
    p = np.asarray(scene.camera.target if point is None else point, dtype=np.float64)
    if normal is None:
        best, normal = -1.0, None
        for light in scene.lights:
            if light.kind == "area":
                n = np.asarray(light.position) - p
                n = n / np.linalg.norm(n)
                y = _light_white(light, p, n)
                if y > best:
                    best, normal = y, n
        if normal is None:
            normal = np.asarray(scene.camera.position) - p
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    shares = {light.name: _light_white(light, p, n) for light in scene.lights}
    total = sum(shares.values())
    if not total > 0:
        raise InputError(f"scene {scene.name!r}: no light reaches the camera's target")
    vs = np.zeros(3)
    xyz = np.zeros(3)
    for light in scene.lights:
        w = shares[light.name] / total
        if w > 0:
            sd = light.spectrum.to_sd()
            vs += w * illuminant_response(sd, "srgb")
            xyz += w * illuminant_response(sd, "xyz2")
    return SceneLight(float(total), vs, xyz, np.asarray(colour_science().XYZ_to_xy(xyz)),
                      {k: round(v, 6) for k, v in shares.items()})


def to_device(xyz, light: SceneLight) -> np.ndarray:
    """Rendered XYZ → the pipeline's device: linear sRGB, unadapted, the scene's white at Y = 1."""
    return XYZ_to_linear_srgb(np.asarray(xyz, dtype=np.float64) / light.white_Y)


def device_Lab(linear, light: SceneLight) -> np.ndarray:
    """CIELAB of device values relative to the scene's white (its own chromaticity, 2°)."""
    return XYZ_to_Lab(linear_srgb_to_XYZ(linear), light.white_xy)


def bin_pixels(image, factor: int) -> np.ndarray:
    """Mean of ``factor``×``factor`` pixel blocks of ``(H, W, ...)`` (edges that do not fill a
    block are dropped)."""
    a = np.asarray(image)
    if factor == 1:
        return a
    h, w = (a.shape[0] // factor) * factor, (a.shape[1] // factor) * factor
    return a[:h, :w].reshape(h // factor, factor, w // factor, factor, *a.shape[2:]).mean(
        axis=(1, 3))


def bin_mask(mask, factor: int) -> np.ndarray:
    """A binned pixel is in the mask when all of its pixels are."""
    return bin_pixels(np.asarray(mask, dtype=np.float64), factor) > 1.0 - 1e-9


def noise_method(settings, metric: str) -> str:
    """How the experiments' noise floor was measured with ``settings`` (a
    :class:`~showroom.validate.crossval.CrossvalSettings`), in words for the summaries."""
    if settings.noise == "halves":
        return (f"every render's samples in two halves with their own seeds (the picture their "
                f"sample-weighted mean); the {metric} between the picture and picture + "
                f"k·(half a − half b), k = √(2·n_a·n_b)/(n_a + n_b): a second render of the same "
                f"samples at another seed, to first order, at no cost beyond the picture's")
    return (f"each target rendered again with seed {settings.noise_seed} (the picture: seed "
            f"{settings.seed}), the {metric} between the two")
