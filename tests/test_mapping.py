"""2-D colour mapping, equations (6.2)–(6.4), the linear-light and interreflection methods."""

import numpy as np
import pytest

from showroom.io.targets import parse_target
from showroom.colour.encoding import srgb_decode, srgb_encode
from showroom.errors import InputError
from showroom.shading import alpha_from_luminance, interreflection_coefficients, synthesise
from showroom.texture.mapping import MAPPING_METHODS, map_pixels, recolour, validate_method

W601 = np.array([0.299, 0.587, 0.114])  # (6.2), ITU-R BT.601


def test_registry_lists_choices():
    assert set(MAPPING_METHODS) >= {"additive", "scaled", "linear", "interreflection"}
    with pytest.raises(InputError, match="choose one of: additive, scaled"):
        validate_method("magic")


def test_additive_is_equation_6_3(textured):
    px = textured.reshape(-1, 3)
    S = np.array([0.3, 0.5, 0.7])
    out = map_pixels(px, "additive", target_encoded=S)
    y = px @ W601
    np.testing.assert_allclose(out, S + (y - y.mean())[:, None], atol=1e-12)
    np.testing.assert_allclose(out.mean(axis=0), S, atol=1e-12)


def test_scaled_is_equation_6_4_with_user_sigma(textured):
    px = textured.reshape(-1, 3)
    S = np.array([0.3, 0.5, 0.7])
    sigma = np.array([0.02, 0.04, 0.08])
    out = map_pixels(px, "scaled", target_encoded=S, sigma=sigma)
    # The mapped channels have exactly the asked-for standard deviations and means.
    np.testing.assert_allclose(out.std(axis=0), sigma, rtol=1e-10)
    np.testing.assert_allclose(out.mean(axis=0), S, atol=1e-12)
    # Self-reproduction with the source's own σ_n gives the chapter's predictor S + (σ_n/σ_Y)ΔY.
    y = px @ W601
    own = map_pixels(px, "scaled", target_encoded=px.mean(0), sigma=px.std(0))
    np.testing.assert_allclose(own, px.mean(0) + px.std(0) / y.std() * (y - y.mean())[:, None])


def test_scaled_default_ratio_is_target_over_mean_luminance(textured):
    px = textured.reshape(-1, 3)
    S = np.array([0.2, 0.4, 0.6])
    out = map_pixels(px, "scaled", target_encoded=S)
    y = px @ W601
    np.testing.assert_allclose(out.std(axis=0), S / y.mean() * y.std(), rtol=1e-10)


def test_linear_is_alpha_times_target_in_linear_light(textured):
    px = textured.reshape(-1, 3)
    S_lin = np.array([0.05, 0.2, 0.4])
    out = srgb_decode(map_pixels(px, "linear", target_linear=S_lin))
    lin = srgb_decode(px)
    y = lin @ np.array([0.2126, 0.7152, 0.0722])  # CIE Y of linear sRGB
    np.testing.assert_allclose(out, (y / y.mean())[:, None] * S_lin, rtol=1e-10)
    np.testing.assert_allclose(out.mean(axis=0), S_lin, rtol=1e-10)


def test_interreflection_recovers_a_texture_made_by_its_model(rng):
    # A texture made as V_n = g·R_n^m maps to g·G^(-k)·S'_n^k with k = m/m̄ (the reference is the
    # geometric-mean colour G·R^m̄, whose own exponent is m̄) for one body colour S' whose result
    # has the target as its linear mean.
    g = rng.uniform(0.5, 1.5, 500)
    m = rng.uniform(0.9, 1.4, 500)
    R = np.array([0.6, 0.3, 0.2])
    V = g[:, None] * R[None] ** m[:, None]
    S = np.array([0.1, 0.25, 0.5])
    out = srgb_decode(map_pixels(srgb_encode(V), "interreflection", target_linear=S, ridge=0.0))
    np.testing.assert_allclose(out.mean(axis=0), S, rtol=1e-9)
    k = m / m.mean()
    G = np.exp(np.log(g).mean())
    log_body = np.log(out / (g * G ** -k)[:, None]) / k[:, None]  # = log S'_n for every pixel
    np.testing.assert_allclose(log_body, log_body.mean(axis=0)[None].repeat(500, 0), atol=1e-9)
    coeffs = interreflection_coefficients(V, np.exp(np.log(V).mean(0)))
    np.testing.assert_allclose(coeffs[:, 1], k, atol=1e-9)


def test_recolour_with_mask_leaves_the_rest(textured):
    mask = np.zeros(textured.shape[:2], bool)
    mask[10:30, 5:40] = True
    res = recolour(textured, parse_target("#3366cc"), "additive", mask)
    np.testing.assert_array_equal(res.rgb[~mask], textured[~mask])
    assert res.region_pixels == mask.sum()
    np.testing.assert_allclose(res.rgb[mask].mean(0), np.array([0x33, 0x66, 0xCC]) / 255, atol=1e-9)


def test_mean_target_reproduces_in_each_methods_space(textured):
    for name in MAPPING_METHODS:
        res = recolour(textured, parse_target("mean"), name)
        if MAPPING_METHODS[name].space == "encoded":
            np.testing.assert_allclose(res.rgb.reshape(-1, 3).mean(0), textured.reshape(-1, 3).mean(0), atol=1e-3)
        else:
            np.testing.assert_allclose(srgb_decode(res.rgb).reshape(-1, 3).mean(0),
                                       srgb_decode(textured).reshape(-1, 3).mean(0), rtol=2e-3)


def test_clipping_is_counted_and_out_of_gamut_target_reported(textured):
    res = recolour(textured, parse_target("srgb:250,250,250"), "additive")
    y = textured.reshape(-1, 3) @ W601
    expected = np.count_nonzero((250 / 255 + (y - y.mean())) > 1)
    assert res.clipped_pixels == expected > 0
    res = recolour(textured, parse_target("lab:50,120,0"), "additive")
    assert not res.target_in_gamut and "outside the sRGB gamut" in res.notes[0]
    assert np.all((res.rgb >= 0) & (res.rgb <= 1))


def test_constant_image_is_refused_without_warnings():
    flat = np.full((8, 8, 3), 0.4)
    for name in MAPPING_METHODS:
        with pytest.raises(InputError, match="constant"):
            recolour(flat, parse_target("#808080"), name)


def test_wrong_parameter_for_method_is_named(textured):
    with pytest.raises(InputError, match="takes no sigma"):
        recolour(textured, parse_target("#808080"), "additive", sigma=0.1)


def test_shading_core_pieces(rng):
    lin = rng.random((20, 3))
    a = alpha_from_luminance(lin)
    assert a.mean() == pytest.approx(1.0)
    np.testing.assert_allclose(synthesise(a, [1, 2, 3], a * 0 + 0.5, [1, 1, 1]),
                               a[:, None] * [1, 2, 3] + 0.5)
    with pytest.raises(InputError):
        alpha_from_luminance(np.zeros((4, 3)))


def test_interreflection_reaches_saturated_targets_by_raising_the_ridge(rng, caplog):
    # Some pixels with m < 0 (chromaticity opposite to the mean, e.g. white fibres in a dyed knit)
    # make the mean non-monotone in the body colour; a dark, saturated target is then unreachable at
    # the default ridge.  The method must still hit the target mean exactly, and say what it did.
    g = rng.uniform(0.3, 1.2, 4000)
    m = np.where(rng.random(4000) < 0.15, rng.uniform(-1.5, -0.5, 4000), rng.uniform(0.8, 1.3, 4000))
    R = np.array([0.55, 0.35, 0.3])
    V = np.clip(g[:, None] * R[None] ** m[:, None], 1e-3, 1)
    S = np.array([0.004, 0.002, 0.12])  # a deep blue
    with caplog.at_level("WARNING", logger="showroom"):
        out = srgb_decode(map_pixels(srgb_encode(V), "interreflection", target_linear=S))
    np.testing.assert_allclose(out.mean(axis=0), S, rtol=1e-8)
    assert not np.isnan(out).any()
    assert "ridge raised" in caplog.text
