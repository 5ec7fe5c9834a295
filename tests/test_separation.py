"""Dichromatic separation (6.10), body colour (6.11), V_S and segmentation, on images built from
known α, β, V_B and V_S: every expected number comes from the construction, scipy or a hand
computation written out here."""

import numpy as np
import pytest
from scipy.optimize import nnls

from showroom.errors import InputError
from showroom.shading import angle_to, separate, separation_matrix
from showroom.synthesis.body_colour import estimate_body_colour, fit_line_through_origin
from showroom.synthesis.illuminant_colour import (
    ESTIMATION_METHODS,
    estimate_illuminant_colour,
    from_user,
    from_white_patch,
    kmeans_chromaticity,
)
from showroom.synthesis.segmentation import segment_regions
from showroom.io.spectrum_syntax import scene_under

V_B = np.array([0.5, 0.3, 0.2])  # a chromaticity: sums to 1, so α is recovered as built
V_S = np.array([0.9, 0.85, 0.8])


def sphere(h=48, w=64, light=(0.4, -0.5, 0.77), shininess=60.0, gain=0.9, spec=0.12):
    """α (Lambert) and β (Blinn-Phong) of a sphere filling the frame; 0 off the sphere."""
    yy, xx = np.mgrid[:h, :w]
    x = (xx - (w - 1) / 2) / (min(h, w) / 2.1)
    y = (yy - (h - 1) / 2) / (min(h, w) / 2.1)
    r2 = x**2 + y**2
    on = r2 < 1
    n = np.stack([x, y, np.sqrt(np.clip(1 - r2, 0, None))], axis=-1)
    ld = np.asarray(light) / np.linalg.norm(light)
    hv = ld + np.array([0, 0, 1.0])
    hv /= np.linalg.norm(hv)
    alpha = np.where(on, gain * np.clip(n @ ld, 0, None), 0.0)
    beta = np.where(on, spec * np.clip(n @ hv, 0, None) ** shininess, 0.0)
    beta[beta < 1e-3] = 0.0  # a highlight with an edge: most of the sphere is pure body colour
    return alpha, beta, on


def build(alpha, beta, vb=V_B, vs=V_S):
    return alpha[..., None] * vb + beta[..., None] * vs


def test_separate_recovers_the_construction_and_keeps_inputs():
    alpha, beta, _ = sphere()
    img = build(alpha, beta)
    before = img.copy()
    a, b = separate(img, V_B, V_S)
    np.testing.assert_allclose(a, alpha, atol=1e-12)
    np.testing.assert_allclose(b, beta, atol=1e-12)
    assert a.shape == img.shape[:2]
    np.testing.assert_array_equal(img, before)
    # any leading shape: (N, 3) and (2, N/2, 3) give the same numbers
    a2, b2 = separate(img.reshape(-1, 3), V_B, V_S)
    np.testing.assert_array_equal(a2, a.ravel())
    a3, _ = separate(img.reshape(2, -1, 3), V_B, V_S)
    np.testing.assert_array_equal(a3.ravel(), a.ravel())


@pytest.mark.parametrize("weights", [None, np.array([1.0, 2.5, 0.4])])
def test_nnls_matches_scipy_on_random_pixels(rng, weights):
    px = rng.uniform(-0.3, 1.2, (2000, 3))
    a, b = separate(px, V_B, V_S, weights)
    w = np.ones(3) if weights is None else weights
    A = np.stack([V_B, V_S], axis=1) * np.sqrt(w)[:, None]
    ref = np.array([nnls(A, p * np.sqrt(w))[0] for p in px])
    np.testing.assert_allclose(a, ref[:, 0], atol=1e-12)
    np.testing.assert_allclose(b, ref[:, 1], atol=1e-12)
    # all three branches met: interior, α only, β only (and the origin)
    assert ((ref[:, 0] > 0) & (ref[:, 1] > 0)).any()
    assert ((ref[:, 0] > 0) & (ref[:, 1] == 0)).any()
    assert ((ref[:, 0] == 0) & (ref[:, 1] > 0)).any()
    assert ((ref[:, 0] == 0) & (ref[:, 1] == 0)).any()


def test_separation_matrix_is_the_weighted_pseudo_inverse():
    w = np.array([2.0, 1.0, 0.5])
    P = separation_matrix(V_B, V_S, w)
    sw = np.sqrt(w)
    A = np.stack([V_B, V_S], axis=1)
    np.testing.assert_allclose(P, np.linalg.pinv(sw[:, None] * A) * sw[None, :], atol=1e-12)
    np.testing.assert_allclose(P @ A, np.eye(2), atol=1e-12)


def test_collinear_and_bad_colours_are_input_errors():
    with pytest.raises(InputError, match="collinear"):
        separate(np.ones((4, 3)), V_S * 0.5, V_S)
    with pytest.raises(InputError, match="black"):
        separate(np.ones((4, 3)), np.zeros(3), V_S)
    with pytest.raises(InputError, match="NaN"):
        separate(np.array([[0.1, np.nan, 0.2]]), V_B, V_S)
    with pytest.raises(InputError, match="weights"):
        separate(np.ones((4, 3)), V_B, V_S, weights=[1, 0, 1])


def test_never_nan_on_black_and_negative_pixels():
    px = np.array([[0, 0, 0], [-1, -1, -1], [1e-300, 0, 0], [5, 5, 5.0]])
    a, b = separate(px, V_B, V_S)
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    assert a[0] == b[0] == 0 and a[1] == b[1] == 0


def test_angle_to_by_hand():
    # (1, 0, 0) against (1, 1, 0): 45°; against itself 0°; a black pixel 0 by convention.
    ang = angle_to(np.array([[1.0, 0, 0], [1, 1, 0], [0, 0, 0]]), [1, 1, 0])
    np.testing.assert_allclose(ang, [45.0, 0.0, 0.0], atol=1e-12)


# --- body colour ---------------------------------------------------------------------------------


def test_body_colour_eta_and_chromaticity_611():
    alpha, beta, on = sphere()
    img = build(alpha, beta)
    body = estimate_body_colour(img, V_S, mask=on)
    # η21 = 0.3/0.5, η31 = 0.2/0.5; (6.11): (1, 0.6, 0.4)/2 = V_B.
    assert body.eta == pytest.approx((0.6, 0.4), abs=1e-12)
    np.testing.assert_allclose(body.V_B, V_B, atol=1e-12)
    # V_BR: the R_B pixel with the largest α; every matte (β = 0) pixel is at the largest angle,
    # so it is the brightest matte pixel of the construction, and α_R its α.
    usable = on & (img.max(-1) >= 0.01)
    matte = usable & (beta == 0)
    assert body.pixels == int(np.ceil(0.1 * usable.sum()))
    assert body.alpha_R <= alpha[matte].max() + 1e-12
    np.testing.assert_allclose(body.V_BR, body.alpha_R * V_B, atol=1e-12)
    np.testing.assert_allclose(body.angle_to_V_S, angle_to(V_B[None], V_S)[0], atol=1e-9)
    # R_B = exactly the matte pixels (the largest angle): V_BR is the brightest of them
    every = estimate_body_colour(img, V_S, mask=on, fraction=matte.sum() / usable.sum())
    assert every.pixels == matte.sum()
    assert every.alpha_R == pytest.approx(alpha[matte].max(), abs=1e-12)


def test_body_colour_with_noise_is_close(rng):
    # Selecting the largest angles prefers pixels whose noise points away from V_S: a bias of
    # the chapter's R_B that grows with noise/signal (measured 0.016 in η21 at σ = 0.002).
    alpha, beta, on = sphere(96, 128)
    img = build(alpha, beta) + rng.normal(0, 0.002, alpha.shape + (3,))
    body = estimate_body_colour(np.clip(img, 0, 1), V_S, mask=on)
    assert body.eta == pytest.approx((0.6, 0.4), abs=0.03)
    quiet = build(alpha, beta) + rng.normal(0, 0.0002, alpha.shape + (3,))
    assert estimate_body_colour(quiet, V_S, mask=on).eta == pytest.approx((0.6, 0.4), abs=0.003)


def test_orthogonal_fit_is_the_total_least_squares_line():
    # Points t·(1, 2, 1) + e·(1, 0, −1), e = ±0.1 alternating, so Σ t·e = 0:
    # Σ v vᵀ = T·uuᵀ + E·wwᵀ with u = (1, 2, 1) ⟂ w = (1, 0, −1), T = Σ t², E = Σ e² = 0.2;
    # the principal eigenvector is u/√6 exactly, and the rms orthogonal distance relative to the
    # rms length is √(2E / (6T + 2E)).
    t = np.repeat(np.linspace(0.1, 1, 10), 2)
    e = np.tile([0.1, -0.1], 10)
    px = t[:, None] * [1, 2, 1] + e[:, None] * [1, 0, -1]
    u, rms = fit_line_through_origin(px)
    np.testing.assert_allclose(u, np.array([1, 2, 1]) / np.sqrt(6), atol=1e-12)
    T = (t**2).sum()
    assert rms == pytest.approx(np.sqrt(0.4 / (6 * T + 0.4)), rel=1e-9)


def test_no_body_colour_pixels_is_an_input_error():
    alpha, beta, on = sphere()
    grey = build(alpha, beta, vb=V_S / V_S.sum())  # a grey object: its colour is the light's
    with pytest.raises(InputError, match="no body-colour pixels.*along the illuminant"):
        estimate_body_colour(grey, V_S, mask=on)
    with pytest.raises(InputError, match="clipped"):
        estimate_body_colour(np.ones((8, 8, 3)), V_S)
    with pytest.raises(InputError, match="too dark"):
        estimate_body_colour(np.full((8, 8, 3), 0.001), V_S)
    with pytest.raises(InputError, match="NaN"):
        estimate_body_colour(np.full((8, 8, 3), np.nan), V_S)


def test_matte_object_along_one_line():
    # All pixels on one line through the origin (no highlight): V_B is that line, β = 0.
    alpha, _, on = sphere()
    img = build(alpha, np.zeros_like(alpha))
    body = estimate_body_colour(img, V_S, mask=on)
    np.testing.assert_allclose(body.V_B, V_B, atol=1e-12)
    a, b = separate(img[on], body.V_B, V_S)
    np.testing.assert_allclose(b, 0, atol=1e-12)
    np.testing.assert_allclose(a, alpha[on], atol=1e-12)


# --- V_S ---------------------------------------------------------------------------------------


def _with_patch(rng, colour, size=10, noise=0.002):
    alpha, beta, _ = sphere()
    img = build(alpha, beta)
    img[2:2 + size, 2:2 + size] = colour + rng.normal(0, noise, (size, size, 3))
    return img


def test_white_box_gives_the_patch_mean(rng):
    img = _with_patch(rng, np.array([0.8, 0.78, 0.75]))
    vs = from_white_patch(img, box=(2, 2, 12, 12))
    np.testing.assert_allclose(vs.rgb, img[2:12, 2:12].reshape(-1, 3).mean(0), atol=1e-15)
    assert vs.pixels == 100 and vs.clipped_pixels == 0 and "white box" in vs.method
    m = np.zeros(img.shape[:2], bool)
    m[2:12, 2:12] = True
    np.testing.assert_array_equal(from_white_patch(img, mask=m).rgb, vs.rgb)


def test_white_box_clipping_is_reported(rng):
    img = _with_patch(rng, np.array([0.8, 0.78, 0.75]))
    img[2:4, 2:7] = 1.0  # 10 of 100 clipped: left out of the mean, and said so
    vs = from_white_patch(img, box=(2, 2, 12, 12))
    good = np.ones((10, 10), bool)
    good[:2, :5] = False
    np.testing.assert_allclose(vs.rgb, img[2:12, 2:12][good].mean(0), atol=1e-15)
    assert vs.clipped_pixels == 10 and any("10 of 100 pixels clipped" in n for n in vs.notes)
    img[2:12, 2:9] = 1.0  # 70 % clipped
    with pytest.raises(InputError, match="clipped in 70 of 100"):
        from_white_patch(img, box=(2, 2, 12, 12))
    img[2:12, 2:12] = 1.0
    with pytest.raises(InputError, match="clipped in all 100"):
        from_white_patch(img, box=(2, 2, 12, 12))


def test_missing_dark_and_coloured_patches(rng):
    img = _with_patch(rng, np.array([0.8, 0.78, 0.75]))
    with pytest.raises(InputError, match="outside"):
        from_white_patch(img, box=(60, 40, 90, 60))
    with pytest.raises(InputError, match="empty or outside"):
        from_white_patch(img, box=(5, 5, 5, 9))
    with pytest.raises(InputError, match="selects no pixels"):
        from_white_patch(img, mask=np.zeros(img.shape[:2], bool))
    dark = _with_patch(rng, np.array([0.004, 0.004, 0.004]), noise=0.0005)
    with pytest.raises(InputError, match="too dark"):
        from_white_patch(dark, box=(2, 2, 12, 12))
    red = _with_patch(rng, np.array([0.7, 0.05, 0.03]))
    with pytest.raises(InputError, match="strongly coloured"):
        from_white_patch(red, box=(2, 2, 12, 12))
    warm = _with_patch(rng, np.array([0.8, 0.55, 0.3]))  # CIE A-like: a note, not an error
    assert any("not neutral" in n for n in from_white_patch(warm, box=(2, 2, 12, 12)).notes)


def test_user_value():
    np.testing.assert_array_equal(from_user("0.9,0.8,0.7").rgb, [0.9, 0.8, 0.7])
    for bad in ("1,2", "a,b,c", "-1,1,1", "0,0,0", "nan,1,1"):
        with pytest.raises(InputError):
            from_user(bad)


def test_grey_world_and_max_rgb_by_hand():
    px = np.array([[[0.2, 0.4, 0.6], [0.6, 0.4, 0.2], [0.4, 0.4, 0.4], [1.0, 1.0, 1.0]]])
    # the clipped (1, 1, 1) is left out: mean of the other three (0.4, 0.4, 0.4), max (0.6, ...)
    gw = estimate_illuminant_colour(px, "grey-world")
    np.testing.assert_allclose(gw.rgb, [0.4, 0.4, 0.4])
    assert "grey-world" in gw.method and "Buchsbaum" in gw.reference
    mx = estimate_illuminant_colour(px, "max-rgb")
    np.testing.assert_allclose(mx.rgb, [0.6, 0.4, 0.6])
    assert "Land" in mx.reference


def test_unknown_estimate_lists_the_choices():
    with pytest.raises(InputError, match="choose one of: " + ", ".join(ESTIMATION_METHODS)):
        estimate_illuminant_colour(np.ones((2, 2, 3)) * 0.5, "magic")


def test_dichromatic_planes_find_the_common_illuminant():
    # Two objects of different dyes under one light: their planes meet along V_S.
    alpha, beta, on = sphere(48, 64)
    left = build(alpha, beta, vb=np.array([0.6, 0.3, 0.1]))
    right = build(alpha, beta, vb=np.array([0.15, 0.35, 0.5]))
    img = np.concatenate([left, right], axis=1)
    vs = estimate_illuminant_colour(img, "dichromatic-planes")
    cos = vs.rgb @ V_S / np.linalg.norm(vs.rgb) / np.linalg.norm(V_S)
    assert np.degrees(np.arccos(min(cos, 1.0))) < 0.05
    with pytest.raises(InputError, match="undetermined|at least two"):
        estimate_illuminant_colour(left, "dichromatic-planes")


# --- segmentation ---------------------------------------------------------------------------------


def _two_dyes():
    alpha, beta, on = sphere(48, 64)
    yy, xx = np.mgrid[:48, :64]
    red = on & (xx < 32)
    img = np.where(red[..., None], build(alpha, beta, vb=np.array([0.6, 0.3, 0.1])),
                   build(alpha, beta, vb=np.array([0.15, 0.35, 0.5])))
    return img, on, red


def test_auto_segmentation_finds_the_two_dyes():
    img, on, red = _two_dyes()
    masks, info = segment_regions(img, V_S, on, "auto")
    assert info["k"] == 2 and len(masks) == 2
    usable = on & (img.max(-1) >= 0.01)
    agree = max(((masks[0] == red) & usable).sum(), ((masks[1] == red) & usable).sum())
    assert agree / usable.sum() > 0.99
    assert (masks[0] | masks[1])[on].all() and not (masks[0] & masks[1]).any()


def test_one_dye_stays_one_region():
    alpha, beta, on = sphere(48, 64)
    masks, info = segment_regions(build(alpha, beta), V_S, on, "auto")
    assert info["k"] == 1 and len(masks) == 1


def test_kmeans_chromaticity_separates_two_hues():
    px = np.array([[1, 0, 0], [1, 0.01, 0], [0, 1, 0], [0, 1, 0.01]], float)
    labels, centres, info = kmeans_chromaticity(px, 2)
    assert info["k"] == 2 and labels[0] == labels[1] != labels[2] == labels[3]
    with pytest.raises(InputError, match="regions"):
        kmeans_chromaticity(px, "x")


# --- the illuminant colour of one glossy surface (dichromatic line on the locus) -------------------


def _cie_light(name):
    """A CIE illuminant's linear sRGB (colour-science's tables, not the locus code's spectra)."""
    import colour

    xyz = colour.sd_to_XYZ(colour.SDS_ILLUMINANTS[name],
                           colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]) / 100
    return colour.XYZ_to_RGB(xyz, colour.RGB_COLOURSPACES["sRGB"], apply_cctf_encoding=False,
                             chromatic_adaptation_transform=None)


def _angle(a, b):
    return float(np.degrees(np.arccos(min(a @ b / np.linalg.norm(a) / np.linalg.norm(b), 1.0))))


@pytest.mark.parametrize("light", ["D65", "A", "D50"])
@pytest.mark.parametrize("dye", [np.array([0.5, 0.15, 0.1]), np.array([0.1, 0.35, 0.12]),
                                 np.array([0.08, 0.1, 0.4])])
def test_dichromatic_locus_finds_a_cie_light_from_one_surface(light, dye):
    # One glossy sphere, body = dye ⊙ light, highlight = the light: the line through its pixels
    # crosses the locus at the light (CIE A is Planckian, D50/D65 on the daylight locus).
    vs = _cie_light(light)
    vs = vs / vs.max() * 0.7
    alpha, beta, on = sphere(48, 64)
    img = build(alpha, beta, vb=dye * vs / vs.max(), vs=vs)
    est = estimate_illuminant_colour(img[on], "dichromatic-locus")
    assert _angle(est.rgb, vs) < 0.3
    assert np.all(np.isfinite(est.rgb)) and "Finlayson" in est.reference


def test_dichromatic_locus_needs_highlights():
    alpha, _, on = sphere(48, 64)
    matte = alpha[..., None] * np.array([0.5, 0.2, 0.1])
    with pytest.raises(InputError, match="needs highlights"):
        estimate_illuminant_colour(matte[on], "dichromatic-locus")


def test_dichromatic_planes_on_one_surface_says_it_needs_two_never_nan():
    alpha, beta, on = sphere(48, 64)
    rng = np.random.default_rng(3)
    one = build(alpha, beta, vb=np.array([0.5, 0.2, 0.1]))
    noisy = one * (1 + 0.01 * rng.standard_normal(one.shape))
    for img in (one, noisy):
        with pytest.raises(InputError, match="at least two") as exc:
            estimate_illuminant_colour(img[on], "dichromatic-planes")
        assert "dichromatic-locus" in str(exc.value)  # another estimate is suggested


def test_grey_world_warns_on_a_one_coloured_scene():
    alpha, beta, on = sphere(48, 64)
    one = build(alpha, beta, vb=np.array([0.5, 0.2, 0.1]))
    gw = estimate_illuminant_colour(one[on], "grey-world")
    assert any(n.startswith("warning: the scene is essentially one colour") for n in gw.notes)
    # Many colours around grey: what grey world assumes; no warning.
    rng = np.random.default_rng(5)
    varied = rng.uniform(0.05, 0.9, (2000, 3))
    gw2 = estimate_illuminant_colour(varied, "grey-world")
    assert not any("one colour" in n for n in gw2.notes)


def test_default_estimate_is_the_locus_one():
    from showroom.synthesis.illuminant_colour import DEFAULT_ESTIMATE

    assert DEFAULT_ESTIMATE == "dichromatic-locus"  # chosen by bench_illuminant_estimate.py


def test_dichromatic_locus_on_a_physical_render(llvm):
    # The red plastic cup rendered by Mitsuba (a dielectric coat over a spectral body) under the
    # scene's D65 and under CIE A: V_S from the cup's pixels alone against the lights' own V_S.
    from showroom.io.scene_toml import load_scene
    from showroom.validate.crossval import CrossvalSettings, Renderer
    from showroom.validate.scene_white import scene_light, to_device
    from showroom.io.bundled import scenes_dir
    from showroom.validate.crossval_cups import CUP_OBJECT, cup_regions

    base = load_scene(scenes_dir() / "cups.toml")
    r = Renderer(CrossvalSettings(size=(64, 64), spp=64, binning=1), total=3, progress=False)
    mask = cup_regions(r.coverage(base, CUP_OBJECT, (64, 64)), base)["whole"]
    for ill in ("D65", "A"):
        scene = base if ill == "D65" else scene_under(base, ill)
        light = scene_light(scene)
        img = to_device(r.xyz(scene, ill, colourway="red", seed=0, spp=64, size=(64, 64)), light)
        est = estimate_illuminant_colour(img, "dichromatic-locus", mask, clip_level=np.inf)
        assert _angle(est.rgb, light.V_S) < 2.0
        mx = estimate_illuminant_colour(img, "max-rgb", mask, clip_level=np.inf) \
            if ill == "D65" else None
        if mx is not None:  # the old default is far off on a single-coloured object
            assert _angle(mx.rgb, light.V_S) > 10.0
        with pytest.raises(InputError, match="at least two"):
            estimate_illuminant_colour(img, "dichromatic-planes", mask, clip_level=np.inf)
    r.close()
