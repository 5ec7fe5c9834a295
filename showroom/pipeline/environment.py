"""The studio stage's light as an environment picture for a WebGL viewer (model-viewer's
``environment-image``): the same emitters as the physical render, at the same relative
strengths, on the scale the page shows.

The stage (:func:`~showroom.pipeline.studio.studio_lights`) has a soft D65 key high above, a
dim constant ambient and a grey floor to the horizon; it is the same around every product, in
proportion, so one picture serves them all.  In the equirectangular picture the key is a disc of
its solid angle, the ambient fills the sky, and below the horizon lies the floor lit by both
(Lambert: radiance ρ·E/π).  Exposure is fixed by one convention (docs/architecture.md
§Rendering): a white diffuser at the product's centre facing the key shows as display white
(linear 1), as the physical render's XYZ divided by that white's Y
(:func:`~showroom.validate.scene_white.scene_light`) does — three.js's Lambert term is albedo·E/π,
so radiances are multiplied by π/white_Y.
"""

from __future__ import annotations

import math

import numpy as np

from ..colour.spaces import XYZ_to_linear_srgb
from ..colour.spectra import named_reflectance
from ..colour.spectral import reflectance_to_XYZ
from ..io.rgbe import rgbe_bytes
from ..model.lights import Camera
from ..model.scene import Scene
from ..validate.scene_white import scene_light
from .studio import STAGE_FLOOR_DYE, studio_lights

__all__ = ["studio_environment", "studio_environment_hdr"]


def _directions(width: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions of an equirectangular picture's pixel centres (three.js's mapping:
    u = atan2(z, x)/2π + ½, v = asin(y)/π + ½, top row up) and each pixel's solid angle."""
    h = width // 2
    lat = (0.5 - (np.arange(h) + 0.5) / h) * math.pi
    lon = ((np.arange(width) + 0.5) / width - 0.5) * 2 * math.pi
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    d = np.stack([np.cos(la) * np.cos(lo), np.sin(la), np.cos(la) * np.sin(lo)], axis=-1)
    omega = (2 * math.pi / width) * (math.pi / h) * np.cos(la)
    return d, omega


def studio_environment(width: int = 256) -> np.ndarray:
    """``(width/2, width, 3)`` linear sRGB radiances of the stage's light, white = 1
    (module docstring)."""
    lights = studio_lights(np.zeros(3), 1.0)
    scene = Scene(objects=(), materials={}, lights=tuple(lights),
                  camera=Camera(position=(0.0, 0.35, 1.0), target=(0.0, 0.0, 0.0), fov=30.0))
    white = scene_light(scene)  # a white diffuser at the centre facing the key
    floor_E = scene_light(scene, normal=(0.0, 1.0, 0.0)).white_Y  # the floor, facing up
    scale = math.pi / white.white_Y
    colour = np.asarray(white.V_S, dtype=np.float64)  # the lights' colour (D65: white)
    d, omega = _directions(width)
    env = np.zeros(d.shape, dtype=np.float64)
    sky = d[..., 1] >= 0
    for light in lights:
        if light.kind == "constant":
            env[sky] += scale * light.intensity * colour
        elif light.kind == "area":
            to = np.asarray(light.position, dtype=np.float64)
            dist = float(np.linalg.norm(to))
            to = to / dist
            normal = light.normal
            assert normal is not None  # an area light's (Light.normal)
            cos_l = max(float(-np.dot(normal, to)), 0.0)
            solid = light.area * cos_l / dist ** 2  # the key's solid angle from the centre
            disc = d @ to >= math.cos(math.sqrt(solid / math.pi))
            # the disc's radiance scaled so that its pixels hold the light's power exactly
            env[disc] += scale * light.intensity * solid / float(omega[disc].sum()) * colour
    rho = XYZ_to_linear_srgb(reflectance_to_XYZ(named_reflectance(*STAGE_FLOOR_DYE).to_sd(),
                                                "D65", 2))
    env[~sky] = np.clip(rho, 0.0, None) * floor_E / white.white_Y * colour
    return env


def studio_environment_hdr(width: int = 256) -> bytes:
    """:func:`studio_environment` as the bytes of a Radiance ``.hdr`` file."""
    return rgbe_bytes(studio_environment(width))
