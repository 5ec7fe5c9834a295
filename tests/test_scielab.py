"""S-CIELAB (Zhang & Wandell 1996) against hand computations, colour-science and the toolbox."""

from __future__ import annotations

import math

import numpy as np
import pytest

from showroom.colour.spaces import Lab_to_linear_srgb, XYZ_to_Lab, linear_srgb_to_XYZ
from showroom.colour.encoding import srgb_decode
from showroom.colour.encoding import srgb_encode
from showroom.colour.spaces import srgb_to_Lab
from showroom.errors import InputError
from showroom.perception.scielab import (
    OPPONENT_TO_XYZ,
    XYZ_TO_OPPONENT,
    samples_per_degree,
    scielab_delta_e,
    scielab_filter_XYZ,
    scielab_kernels,
)


def _colour_diff():
    import colour

    return colour.difference


def _uniform(lab, shape=(24, 30)):
    return srgb_encode(Lab_to_linear_srgb(np.broadcast_to(np.asarray(lab, float), (*shape, 3))))


def _from_lab(lab):
    return srgb_encode(Lab_to_linear_srgb(lab))


# --- viewing geometry --------------------------------------------------------------------------


def test_samples_per_degree_by_hand():
    # One degree at 500 mm spans 2 * 500 * tan(0.5°) = 8.726868 mm; at 300 dpi a sample is
    # 25.4 / 300 = 0.0846667 mm, so one degree holds 8.726868 / 0.0846667 = 103.0732 samples.
    assert samples_per_degree(500, 300) == pytest.approx(103.0732, abs=1e-4)
    # Twice the distance, twice the samples (to the tan/angle difference, < 1e-4 relative).
    assert samples_per_degree(1000, 300) == pytest.approx(2 * 103.0732, rel=1e-4)
    # 96 dpi screen at 600 mm: 2 * 600 * tan(0.5°) * 96 / 25.4 = 39.5801.
    assert samples_per_degree(600, 96) == pytest.approx(39.5801, abs=1e-3)


@pytest.mark.parametrize("distance, dpi", [(0, 300), (-5, 300), (500, 0), (math.inf, 300)])
def test_samples_per_degree_rejects_bad_geometry(distance, dpi):
    with pytest.raises(InputError):
        samples_per_degree(distance, dpi)


# --- opponent space ----------------------------------------------------------------------------


def test_opponent_matrix_inverse_round_trips():
    rng = np.random.default_rng(3)
    xyz = rng.random((50, 3))
    np.testing.assert_allclose((xyz @ XYZ_TO_OPPONENT.T) @ OPPONENT_TO_XYZ.T, xyz, atol=1e-12)
    np.testing.assert_allclose(XYZ_TO_OPPONENT @ OPPONENT_TO_XYZ, np.eye(3), atol=1e-12)


def test_opponent_inverse_matches_published_port():
    # The opponent→XYZ matrix as printed (to 20 digits) in an independent Java port of the
    # toolbox (Icy plug-in "hybridquantization", ScielabProcessor.mOpptoXYZ).
    published = np.array(
        [
            [0.97959616044562807864, -1.5347157012664408981, 0.44459764330437399288],
            [1.188977906742323787, 0.7643549575179937615, 0.13512574791125839373],
            [1.2318333139247290457, 1.1631592597636512884, 2.0784075888008567862],
        ]
    )
    np.testing.assert_allclose(OPPONENT_TO_XYZ, published, atol=1e-9)


# --- kernels -----------------------------------------------------------------------------------


def _toolbox_gauss(half_width, width):
    # gauss.m of the S-CIELAB toolbox (R. Anthony 1993), transcribed:
    #   alpha = 2*sqrt(log(2))/(halfWidth-1); x = (1:width)-round(width/2);
    #   g = exp(-alpha*alpha*x.*x); g = g/sum(g)
    alpha = 2 * math.sqrt(math.log(2)) / (half_width - 1)
    x = np.arange(1, width + 1) - math.floor(width / 2 + 0.5)
    g = np.exp(-alpha * alpha * x * x)
    return g / g.sum()


def test_kernels_follow_separable_filters_m():
    spd = 100.0
    width = math.ceil(spd / 2) * 2 - 1  # separableFilters.m: one degree, odd
    assert width == 99
    # separableFilters.m's normalised parameters [halfwidth weight ...] for O2 (red-green).
    g1 = _toolbox_gauss(0.0685 * spd, width)
    g2 = _toolbox_gauss(0.826 * spd, width)
    expected = 0.616725 * np.outer(g1, g1) + 0.383275 * np.outer(g2, g2)
    kernels = scielab_kernels(spd)
    assert [k.shape for k in kernels] == [(99, 99)] * 3
    np.testing.assert_allclose(kernels[1], expected, rtol=1e-12, atol=1e-15)
    # O1 (luminance) has the negative 7° surround: weights 1.00327, 0.114416, -0.117686.
    h = [_toolbox_gauss(w * spd, width) for w in (0.05, 0.225, 7.0)]
    expected1 = sum(wt * np.outer(g, g) for wt, g in zip((1.00327, 0.114416, -0.117686), h))
    np.testing.assert_allclose(kernels[0], expected1, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("filter_set", ["toolbox", "paper"])
@pytest.mark.parametrize("spd", [5.0, 20.6, 103.07])
def test_kernels_sum_to_one(spd, filter_set):
    for k in scielab_kernels(spd, filter_set):
        assert k.sum() == pytest.approx(1.0, abs=1e-12)
        assert k.shape[0] % 2 == 1
        np.testing.assert_allclose(k, k.T, atol=1e-15)  # isotropic


def test_unknown_filter_set_lists_choices():
    with pytest.raises(InputError, match="toolbox"):
        scielab_kernels(50.0, "nonsense")


# --- filtering ---------------------------------------------------------------------------------


def test_fft_filtering_matches_direct_separable_convolution():
    # Reference path: the toolbox's separableConv idea, one row pass and one column pass per
    # Gaussian, with scipy.ndimage's half-sample "reflect" boundary (pad4conv.m's reflection).
    from scipy.ndimage import correlate1d

    rng = np.random.default_rng(7)
    xyz = rng.random((37, 45, 3)) * [0.95, 1.0, 1.09]
    spd = 30.0
    width = math.ceil(spd / 2) * 2 - 1
    params = (
        ((0.05, 1.00327), (0.225, 0.114416), (7.0, -0.117686)),
        ((0.0685, 0.616725), (0.826, 0.383275)),
        ((0.0920, 0.567885), (0.6451, 0.432115)),
    )
    opp = xyz @ XYZ_TO_OPPONENT.T
    out = np.zeros_like(opp)
    for c, terms in enumerate(params):
        for half_width, weight in terms:
            g = _toolbox_gauss(half_width * spd, width)
            rows = correlate1d(opp[..., c], g, axis=1, mode="reflect")
            out[..., c] += weight * correlate1d(rows, g, axis=0, mode="reflect")
    expected = out @ OPPONENT_TO_XYZ.T
    np.testing.assert_allclose(scielab_filter_XYZ(xyz, spd), expected, atol=1e-12)


@pytest.mark.parametrize("spd", [4.0, 20.0, 103.07, 300.0])
@pytest.mark.parametrize("filter_set", ["toolbox", "paper"])
def test_uniform_pair_gives_plain_cielab(spd, filter_set):
    # Unit-sum kernels leave a uniform field unchanged, so S-CIELAB is CIELAB there (the
    # paper's design requirement), borders included.
    a = _uniform([52.0, 18.0, -9.0])
    b = _uniform([55.0, 14.0, -4.0])
    diff = _colour_diff()
    lab_a, lab_b = srgb_to_Lab(a[0, 0]), srgb_to_Lab(b[0, 0])
    for method, plain in (
        ("CIE 2000", diff.delta_E_CIE2000(lab_a, lab_b)),
        ("CIE 1976", diff.delta_E_CIE1976(lab_a, lab_b)),
    ):
        dE = scielab_delta_e(a, b, samples_per_degree=spd, method=method, filter_set=filter_set)
        assert dE.shape == a.shape[:2]
        np.testing.assert_allclose(dE, plain, rtol=1e-9, atol=1e-9)


def _chromatic_checkerboard(n=64, base=(55.0, 0.0, 0.0), amplitude=12.0):
    y, x = np.mgrid[:n, :n]
    lab = np.broadcast_to(np.asarray(base), (n, n, 3)).copy()
    lab[..., 1] += amplitude * (((x + y) % 2) * 2 - 1)  # a* alternates ±12 pixel by pixel
    return _uniform(base, (n, n)), _from_lab(lab)


def test_fine_chromatic_checkerboard_attenuated_far_not_near():
    a, b = _chromatic_checkerboard()
    diff = _colour_diff()
    plain = float(np.mean(diff.delta_E_CIE2000(srgb_to_Lab(a), srgb_to_Lab(b))))
    assert plain == pytest.approx(12.8, abs=0.2)

    # 3 m at 300 dpi: 618 samples/degree, the 1-pixel checks are far above the eye's limit.
    far = scielab_delta_e(a, b, viewing_distance_mm=3000, dpi=300)
    # 10 cm at 300 dpi: 20.6 samples/degree, the checks are at 10 cycles/degree.
    near = scielab_delta_e(a, b, viewing_distance_mm=100, dpi=300)
    assert far.mean() < 0.1 * plain
    assert near.mean() > 0.5 * plain
    # Fully blurred, the checkerboard looks like its mean in XYZ (light adds): the far ΔE
    # tends to ΔE00 between A and the Lab of B's mean tristimulus values.
    xyz_mean = linear_srgb_to_XYZ(srgb_decode(b)).reshape(-1, 3).mean(axis=0)
    limit = float(diff.delta_E_CIE2000(srgb_to_Lab(a[0, 0]), XYZ_to_Lab(xyz_mean)))
    assert far[16:48, 16:48].mean() == pytest.approx(limit, abs=0.01)


@pytest.mark.parametrize("period", [8, 16])
def test_chroma_blurred_more_than_luminance(period):
    # Poirson & Wandell / Zhang & Wandell: chromatic sensitivity falls off at lower spatial
    # frequencies than luminance, so at 12.5 and 6.25 cycles/degree a lightness grating keeps
    # more of its ΔE than an a* or b* grating of the same CIELAB amplitude.
    n, spd = 64, 100.0
    base = np.array([55.0, 0.0, 0.0])
    wave = np.sin(2 * np.pi * np.arange(n) / period)[None, :].repeat(n, axis=0)
    a = _uniform(base, (n, n))
    diff = _colour_diff()
    ratios = []
    for channel in range(3):
        lab = np.broadcast_to(base, (n, n, 3)).copy()
        lab[..., channel] += 5.0 * wave
        b = _from_lab(lab)
        plain = diff.delta_E_CIE1976(srgb_to_Lab(a), srgb_to_Lab(b)).mean()
        spatial = scielab_delta_e(a, b, samples_per_degree=spd, method="CIE 1976").mean()
        ratios.append(spatial / plain)
    lightness, red_green, yellow_blue = ratios
    assert lightness > 2 * red_green
    assert lightness > 2 * yellow_blue


def test_inputs_not_modified_and_shapes_checked():
    a = _uniform([50, 0, 0], (10, 12))
    b = _uniform([52, 3, 0], (10, 12))
    a0, b0 = a.copy(), b.copy()
    scielab_delta_e(a, b, samples_per_degree=30)
    np.testing.assert_array_equal(a, a0)
    np.testing.assert_array_equal(b, b0)
    with pytest.raises(InputError):
        scielab_delta_e(a, b[:5])
    with pytest.raises(InputError):
        scielab_delta_e(a, b, samples_per_degree=0)
