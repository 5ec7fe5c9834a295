"""Colour transfer I1' = α1·V_B2' + β1·V_S' (§6.5.4): constructions with known α, β, V_B, V_S,
the fused fast path against the numpy reference, and scikit-image's coffee.png."""

import sys
from pathlib import Path

import numpy as np
import pytest

from showroom.errors import InputError
from showroom.synthesis.transfer import (
    body_from_colour,
    body_from_separation,
    separate_image,
    synthesise_transfer,
    white_relative,
)
from showroom.synthesis.transfer_fast import transfer_fast
from test_separation import V_B, V_S, build, sphere


def test_own_body_colour_returns_the_source():
    alpha, beta, on = sphere()
    img = build(alpha, beta)
    sep = separate_image(img, V_S, on)
    own = body_from_separation(sep.regions[0], V_S)
    out, report = synthesise_transfer(img, sep, own)
    np.testing.assert_allclose(out, img, atol=1e-12)
    assert report["out_of_range_pixels"] == 0


def test_transfer_to_a_colour_by_the_construction():
    alpha, beta, on = sphere()
    img = build(alpha, beta)
    sep = separate_image(img, V_S, on)
    alpha_R = sep.regions[0].body.alpha_R
    c = np.array([0.05, 0.2, 0.4])  # linear sRGB, white (1, 1, 1)
    target = body_from_colour(c, V_S)
    # The colour as V_S (at unit luminance) shows it: c ⊙ V_S / (0.2126·0.9 + 0.7152·0.85 + ...).
    y_s = 0.2126 * 0.9 + 0.7152 * 0.85 + 0.0722 * 0.8
    np.testing.assert_allclose(target, c * V_S / y_s, atol=1e-15)
    out, _ = synthesise_transfer(img, sep, target)
    expected = alpha[..., None] / alpha_R * target + beta[..., None] * V_S
    np.testing.assert_allclose(out[on], expected[on], atol=1e-12)
    np.testing.assert_array_equal(out[~on], img[~on])
    # the brightest body pixel V_BR shows the target colour exactly
    j = np.argmin(np.abs(alpha - alpha_R) + (beta > 0))
    np.testing.assert_allclose(out.reshape(-1, 3)[j], target, atol=1e-12)


def test_body_from_another_image_scales_through_V_BR():
    alpha, beta, on = sphere()
    src = build(alpha, beta)
    vb2 = np.array([0.2, 0.3, 0.5])
    tgt = build(0.6 * alpha, beta, vb=vb2)  # another object, lit 0.6 as bright
    # R_B = every matte pixel (they all lie at the largest angle), so V_BR is the brightest one
    usable = on & (alpha + beta > 0)
    f = (usable & (beta == 0)).sum() / usable.sum()
    sep1, sep2 = (separate_image(x, V_S, on, fraction=f, dark_level=1e-9) for x in (src, tgt))
    a_r1, a_r2 = sep1.regions[0].body.alpha_R, sep2.regions[0].body.alpha_R
    assert a_r2 == pytest.approx(0.6 * a_r1, rel=1e-12)  # the same pixel, 0.6 as bright
    out, _ = synthesise_transfer(src, sep1, body_from_separation(sep2.regions[0], V_S))
    # V_B2' = α_R2·V_B2/α_R1 = 0.6·V_B2: the source geometry with the target's body colour.
    expected = alpha[..., None] * 0.6 * vb2 + beta[..., None] * V_S
    np.testing.assert_allclose(out[on], expected[on], atol=1e-12)
    # A target taken under another light: a von Kries diagonal between the two whites.
    vs2 = np.array([0.95, 0.8, 0.6])
    t = body_from_separation(sep2.regions[0], vs2, V_S)
    np.testing.assert_allclose(t, a_r2 * vb2 * white_relative(V_S) / white_relative(vs2))


def test_new_illuminant_colour_for_the_highlight():
    alpha, beta, on = sphere()
    img = build(alpha, beta)
    sep = separate_image(img, V_S, on)
    vs_new = np.array([1.0, 0.7, 0.4])
    out, rep = synthesise_transfer(img, sep, body_from_separation(sep.regions[0], V_S), vs_new)
    expected = alpha[..., None] * V_B + beta[..., None] * vs_new
    np.testing.assert_allclose(out[on], expected[on], atol=1e-12)
    assert rep["V_S_new"] == pytest.approx(vs_new.tolist())


def test_two_regions_two_colours():
    alpha, beta, on = sphere()
    yy, xx = np.mgrid[: on.shape[0], : on.shape[1]]
    left = on & (xx < 32)
    vb_r = np.array([0.15, 0.35, 0.5])
    img = np.where(left[..., None], build(alpha, beta), build(alpha, beta, vb=vb_r))
    sep = separate_image(img, V_S, [left, on & ~left])
    np.testing.assert_allclose(sep.regions[0].body.V_B, V_B, atol=1e-12)
    np.testing.assert_allclose(sep.regions[1].body.V_B, vb_r, atol=1e-12)
    t1, t2 = np.array([0.3, 0.1, 0.1]), np.array([0.1, 0.3, 0.1])
    out, rep = synthesise_transfer(img, sep, [t1, t2])
    for r, t in zip(sep.regions, (t1, t2)):
        expected = alpha[r.mask][:, None] / r.body.alpha_R * t + beta[r.mask][:, None] * V_S
        np.testing.assert_allclose(out[r.mask], expected, atol=1e-12)
    with pytest.raises(InputError, match="3 target body colours for 2 regions"):
        synthesise_transfer(img, sep, [t1, t2, t1])
    with pytest.raises(InputError, match="overlap"):
        separate_image(img, V_S, [on, on])


def test_never_nan_and_clipping_is_counted():
    alpha, beta, on = sphere()
    img = build(alpha, beta)
    img[0, 0] = 0.0  # black pixels inside the region
    mask = on.copy()
    mask[0, 0] = True
    sep = separate_image(img, V_S, mask)
    out, rep = synthesise_transfer(img, sep, body_from_colour([3.0, 0.0, 0.0], V_S))
    assert np.all(np.isfinite(out))
    assert rep["out_of_range_pixels"] == int(((out[mask] > 1) | (out[mask] < 0)).any(-1).sum()) > 0
    with pytest.raises(InputError, match="black"):
        body_from_colour([0, 0, 0], V_S)
    with pytest.raises(InputError, match="unknown synthesis method"):
        synthesise_transfer(img, sep, body_from_colour([0.2, 0.2, 0.2], V_S), method="magic")


# --- the fused fast path against the numpy reference ----------------------------------------------


def _photo(rng, h=90, w=120, dtype=np.float64, quantise=False):
    alpha, beta, on = sphere(h, w)
    img = build(alpha, beta) + rng.normal(0, 0.003, (h, w, 3))
    img = np.clip(img, 0, 1)
    if quantise:  # 8-bit codes: many exactly tied angles
        img = np.round(img * 255) / 255
    return img.astype(dtype), on


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("method", ["dichromatic", "residual"])
def test_fast_path_matches_the_reference(rng, dtype, masked, method):
    img, on = _photo(rng, dtype=dtype)
    mask = on if masked else None
    target = np.array([0.1, 0.25, 0.5])
    sep = separate_image(img.astype(np.float64), V_S, mask)
    ref, _ = synthesise_transfer(img.astype(np.float64), sep, target, method=method)
    out, info = transfer_fast(img, V_S, target, mask=mask, method=method, keep_maps=True)
    body = sep.regions[0].body
    assert info["R_B_pixels"] == body.pixels
    tol = 1e-10 if dtype == np.float64 else 2e-5
    np.testing.assert_allclose(info["V_B"], body.V_B, atol=tol)
    assert info["alpha_R"] == pytest.approx(body.alpha_R, abs=tol)
    assert out.dtype == dtype
    np.testing.assert_allclose(out, np.clip(ref, 0, 1) if not masked else
                               np.where(on[..., None], np.clip(ref, 0, 1), img), atol=5 * tol)
    np.testing.assert_allclose(info["alpha"][sep.regions[0].mask], sep.regions[0].alpha,
                               atol=5 * tol)
    assert info["clipped_pixels"] == int(((ref[sep.regions[0].mask] < 0)
                                         | (ref[sep.regions[0].mask] > 1)).any(-1).sum())


def test_fast_path_takes_ties_like_the_reference(rng):
    img, on = _photo(rng, quantise=True)
    sep = separate_image(img, V_S, on)
    _, info = transfer_fast(img, V_S, np.array([0.2, 0.2, 0.4]), mask=on)
    # exactly ceil(10 % of the usable pixels), ties included, and the same body colour
    want = int(np.ceil(0.1 * info["usable_pixels"]))
    assert info["R_B_pixels"] == sep.regions[0].body.pixels == want
    np.testing.assert_allclose(info["V_B"], sep.regions[0].body.V_B, atol=1e-9)


def test_fast_path_input_errors():
    with pytest.raises(InputError, match="NaN"):
        transfer_fast(np.full((4, 4, 3), np.nan), V_S, V_B)
    with pytest.raises(InputError, match="clipped or too dark"):
        transfer_fast(np.ones((4, 4, 3)), V_S, V_B)
    alpha, beta, on = sphere()
    with pytest.raises(InputError, match="along V_S"):
        transfer_fast(build(alpha, beta, vb=V_S / V_S.sum()), V_S, V_B, mask=on)


# --- scikit-image's coffee.png -------------------------------------------------------------------


@pytest.fixture(scope="module")
def coffee():
    import skimage  # noqa: F401 - a hard dependency: a broken install fails here
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        import bench_coffee
    finally:
        sys.path.pop(0)
    return bench_coffee.measure()


def test_coffee_highlight_lands_in_beta_not_alpha(coffee):
    assert coffee["region_pixels"] > 60000 and coffee["highlight_pixels"] > 200
    # every highlight pixel is dominated by its β term, almost no other pixel is
    assert coffee["highlight_beta_dominated_share"] > 0.95
    assert coffee["body_pixels_beta_dominated_share"] < 0.05
    # the highlight is not a bright spot in α (rather a dip: NNLS gives α = 0 where the highlight
    # is bluer than V_S, see the report)
    assert coffee["highlight_alpha_over_ring_alpha"] < 1.0


def test_coffee_self_transfer(coffee):
    # The chapter's model is not the whole photograph: reflections of the wooden table in the
    # glaze are not the light's colour.  Regression check: measured 1.62 mean / 1.03 median (the
    # goal, 1.0 on the mean, is not met); the residual method reproduces it through 8-bit output.
    d = coffee["self_dE00_dichromatic"]
    assert d["median"] < 1.1 and d["mean"] < 1.8
    assert coffee["self_dE00_residual"]["p95"] < 0.5


def test_coffee_other_colour_keeps_the_highlight_neutral(coffee):
    o = coffee["other_colour"]
    # C*ab relative to V_S: the highlights stay no more coloured than in the photograph, and far
    # less than the new body colour (≈ 41)
    assert o["highlight_chroma_output"] <= o["highlight_chroma_source"] + 1.0
    assert o["highlight_chroma_output"] < 0.35 * o["body_chroma_output"]
