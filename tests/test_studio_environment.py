"""The studio's light as the 3-D view's environment picture (pipeline/environment.py): a white
diffuser facing the key shows as display white, the floor below the horizon is the grey card
under the stage's light, and the .hdr file reads back (OpenImageIO, an independent reader)."""

from __future__ import annotations

import math

import numpy as np


def _irradiance_over_pi(env: np.ndarray, normal) -> np.ndarray:
    """∫ L cosθ dω / π of an equirectangular picture by midpoint quadrature (three.js's
    mapping: u = atan2(z, x)/2π + ½, v = asin(y)/π + ½, top row up)."""
    h, w = env.shape[:2]
    lat = (0.5 - (np.arange(h) + 0.5) / h) * math.pi
    lon = ((np.arange(w) + 0.5) / w - 0.5) * 2 * math.pi
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    d = np.stack([np.cos(la) * np.cos(lo), np.sin(la), np.cos(la) * np.sin(lo)], -1)
    cos = np.clip(d @ (np.asarray(normal, float) / np.linalg.norm(normal)), 0, None)
    omega = (2 * math.pi / w) * (math.pi / h) * np.cos(la)
    return (env * (cos * omega)[..., None]).sum(axis=(0, 1)) / math.pi


def test_a_white_facing_the_key_is_display_white():
    from showroom.pipeline.environment import studio_environment

    env = studio_environment(512)
    key = np.array([-0.6, 7.0, 0.6])  # where the stage puts its key (pipeline/studio.py)
    white = _irradiance_over_pi(env, key)
    assert np.allclose(white, 1.0, atol=0.02), white
    # ColorChecker neutral 6.5 (Y ≈ 0.36, Ohta's data in colour-science) below the horizon
    import colour

    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["neutral 6.5 (.44 D)"]
    y = colour.sd_to_XYZ(sd, illuminant=colour.SDS_ILLUMINANTS["D65"])[1] / 100
    floor = env[-1, 0]
    up = _irradiance_over_pi(env, (0, 1, 0))  # a white on the floor, facing up
    assert np.allclose(floor, y * up, rtol=0.03), (floor, y, up)


def test_the_hdr_file_reads_back(tmp_path):
    import OpenImageIO as oiio

    from showroom.pipeline.environment import studio_environment, studio_environment_hdr

    f = tmp_path / "studio.hdr"
    f.write_bytes(studio_environment_hdr(64))
    inp = oiio.ImageInput.open(str(f))
    assert inp is not None, oiio.geterror()
    data = np.asarray(inp.read_image(0, 0, 0, 3, "float"))
    inp.close()
    want = studio_environment(64)
    assert data.shape == want.shape
    assert np.allclose(data, want, rtol=0.01, atol=1e-6)  # RGBE keeps 8 bits of mantissa
