"""A render's samples in two halves (render_xyz halves=, the Mitsuba back-end's halves=True) and
the noise floor made of them (validate.crossval_product.noise_floor_of_halves), against what they
stand for: the multijitter sampler's own rule for the counts it takes, the picture being the
halves' sample-weighted mean, and — on simulated Monte-Carlo noise of known size — the picture's
true error against the noise-free image, measured with colour-science.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import colour

SCENES = Path(__file__).resolve().parents[1] / "showroom" / "scenes"


@pytest.mark.parametrize("spp", [2, 3, 8, 16, 32, 35, 64, 100, 132])
def test_half_counts_split_the_samples_into_counts_the_sampler_takes(spp):
    from showroom.render.mitsuba.render import half_counts

    a, b = half_counts(spp)
    assert sum(a) + sum(b) == spp and a and b
    if spp in (8, 16, 32, 64, 100):  # splits into two counts of r x c strata, r = floor(sqrt)
        for n in (sum(a), sum(b)):
            assert n % math.isqrt(n) == 0, (spp, a, b)
    assert sum(a) >= spp // 4  # near equal, at worst a quarter
    passes = half_counts(spp, per_pass=3)
    assert sum(passes[0]) == sum(a) and sum(passes[1]) == sum(b)
    assert max(passes[0] + passes[1]) <= 3


def test_the_floor_of_halves_is_the_pictures_own_error():
    # Per-sample noise of known size around a noise-free image: the halves' estimate of the
    # picture's error against what that error is (ΔE00 from colour-science), unequal halves too.
    from showroom.validate.crossval_product import noise_floor_of_halves

    rng = np.random.default_rng(3)
    truth = np.broadcast_to([0.30, 0.28, 0.20], (60, 80, 3)).copy()
    truth *= rng.uniform(0.6, 1.2, truth.shape[:2])[..., None]
    mask = np.ones(truth.shape[:2], bool)
    white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    sigma = 0.05
    for n_a, n_b in ((8, 8), (16, 48)):
        a = truth + rng.normal(0, sigma / math.sqrt(n_a), truth.shape)
        b = truth + rng.normal(0, sigma / math.sqrt(n_b), truth.shape)
        picture = (n_a * a + n_b * b) / (n_a + n_b)
        true_error = float(np.mean(colour.delta_E(colour.XYZ_to_Lab(truth, white),
                                                  colour.XYZ_to_Lab(picture, white),
                                                  method="CIE 2000")))
        floor = noise_floor_of_halves(a, b, n_a, n_b, mask, 1.0, white)
        assert floor == pytest.approx(true_error, rel=0.05), (n_a, n_b)
    with pytest.raises(ValueError):
        noise_floor_of_halves(a, b, 0, 4, mask, 1.0, white)


@pytest.fixture(scope="module")
def cups():
    from showroom.io.scene_toml import load_scene

    return load_scene(SCENES / "cups.toml")


def test_a_render_in_halves_is_their_weighted_mean(cups):
    from showroom.render.backends import render_scene

    try:
        r = render_scene(cups, spp=16, size=(24, 16), progress=False, halves=True)
    except Exception as exc:  # noqa: BLE001 - no LLVM for Mitsuba here
        pytest.skip(f"Mitsuba does not render here: {exc}")
    (a, b), (n_a, n_b) = r.extra["halves"], r.extra["half_spp"]
    assert (n_a, n_b) == (8, 8) and r.spp == 16
    np.testing.assert_allclose((n_a * a.astype(np.float64) + n_b * b) / (n_a + n_b), r.xyz,
                               rtol=1e-5, atol=1e-6)
    assert np.abs(a - b).mean() > 0  # two independent halves, not one picture twice


def test_one_sample_has_no_halves(cups):
    from showroom.errors import InputError
    from showroom.render.backends import render_scene

    with pytest.raises(InputError, match="at least 2 samples"):
        render_scene(cups, spp=1, size=(8, 8), progress=False, halves=True)
