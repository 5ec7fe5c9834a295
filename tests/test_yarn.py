"""Yarn-level swatches, the bounce stack and the yarn cross-validation.

Bounds come from outside the code under test: numpy's polynomial evaluation, colour-science's
integration of a reflectance under D65 (ASTM E308), the CIE D65 chromaticity, the weave matrices of
:mod:`showroom.assets.weaves` (the textile definitions of plain, 2/2 twill and 5/2 satin), a second
Mitsuba render (an off-node albedo with the same seed; a direct spectral render of a dye) and
physics (light that meets a dye more often is more saturated).  The Mitsuba tests render tiny
swatches (≤ 24², few samples, depth ≤ 3) and skip where the LLVM variant is not available.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from showroom.assets import yarns
from showroom.errors import InputError
from showroom.render.mitsuba import variants as setup
from showroom.validate import crossval_yarn as cy

TINY = yarns.YarnModel(depth=3, fibres=3, plies=2)


# --- without a renderer -------------------------------------------------------------------------


def test_lagrange_interpolation_of_a_polynomial_is_exact():
    nodes = yarns.chebyshev_nodes(7)
    assert np.all(np.diff(nodes) > 0) and nodes[0] > 0 and nodes[-1] < 1
    coeffs = np.array([0.0, 0.7, 0.15, 0.08, 0.04, 0.02, 0.01])  # degree 6
    x = np.linspace(0, 1, 41)
    truth = np.polynomial.polynomial.polyval(x, coeffs)
    samples = np.polynomial.polynomial.polyval(nodes, coeffs)
    interp = yarns.lagrange_basis(nodes, x) @ samples
    np.testing.assert_allclose(interp, truth, atol=1e-12)


def test_dye_weights_of_white_are_the_illuminant_white():
    nodes = yarns.chebyshev_nodes(4)
    w = yarns.dye_weights(nodes, (np.array([360.0, 830.0]), np.array([1.0, 1.0])), "D65")
    xyz = w.sum(axis=0)  # P(r) = 1 for every r: a white that meets the light once, unattenuated
    assert xyz[1] == pytest.approx(1.0, abs=1e-9)
    # CIE 15:2004 Table T.3: D65 at x = 0.31272, y = 0.32903 (2°).
    assert xyz[0] / xyz.sum() == pytest.approx(0.31272, abs=2e-4)
    assert xyz[1] / xyz.sum() == pytest.approx(0.32903, abs=2e-4)


def test_single_bounce_weights_are_the_dye_under_d65():
    import colour

    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["moderate red"]
    nodes = yarns.chebyshev_nodes(5)
    w = yarns.dye_weights(nodes, (sd.wavelengths, sd.values), "D65")
    xyz = nodes @ w  # P(r) = r: one dye interaction
    ref = colour.sd_to_XYZ(sd, colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"],
                           colour.SDS_ILLUMINANTS["D65"]) / 100
    lab = colour.XYZ_to_Lab(xyz, colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])
    lab_ref = colour.XYZ_to_Lab(ref,
                                colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])
    assert colour.delta_E(lab, lab_ref, method="CIE 2000") < 0.1


@pytest.mark.parametrize("fabric,pattern", [("plain", "plain"), ("twill", "twill:2/2"),
                                            ("satin", "satin:5/2")])
def test_woven_yarns_cross_as_the_weave_matrix_says(fabric, pattern):
    from showroom.assets.weave_patterns import weave_matrix

    m = weave_matrix(pattern)  # row = weft pick, column = warp end, 1 = warp over weft
    lines, floor = yarns.yarn_centrelines(fabric, half=2.0)
    warp = {k: c for kind, k, c, _ in lines if kind == "warp"}
    weft = {k: c for kind, k, c, _ in lines if kind == "weft"}
    assert floor < min(c[:, 2].min() for c in warp.values())
    for i in range(-2, 3):
        for j in range(-2, 3):
            zw = np.interp(i, warp[j][:, 1], warp[j][:, 2])  # warp end j where it meets pick i
            zf = np.interp(j, weft[i][:, 0], weft[i][:, 2])
            assert (zw > zf) == bool(m[i % m.shape[0], j % m.shape[1]]), (i, j)
    fibres, _ = yarns.fabric_fibres(fabric, TINY, half=2.0)
    # Every fibre is a valid B-spline (≥ 4 control points) of positive radius.
    assert all(len(f) >= 4 and np.all(f[:, 3] > 0) for f in fibres)


def test_jersey_has_loops_that_turn_back():
    lines, _ = yarns.yarn_centrelines("jersey", half=3.0)
    f = lines[len(lines) // 2][2]
    dx = np.diff(f[:, 0])
    # A knitted loop's legs lean back against the course direction; a woven yarn never does.
    assert (dx < 0).mean() > 0.1 and (dx > 0).mean() > 0.5


def test_yarn_model_refuses_nonsense():
    with pytest.raises(InputError, match="packing"):
        yarns.YarnModel(packing=1.5)
    with pytest.raises(InputError, match="depth"):
        yarns.YarnModel(depth=0)
    with pytest.raises(InputError, match="unknown yarn fabric"):
        yarns.fabric_fibres("velvet")


def test_m_statistics_recover_a_known_exponent():
    from showroom.colour.encoding import srgb_encode

    rng = np.random.default_rng(3)
    body = np.array([0.5, 0.2, 0.1])
    m = rng.uniform(0.8, 1.6, 4000)
    g = rng.uniform(0.6, 1.0, 4000)
    lin = g[:, None] * body[None, :] ** m[:, None]
    st = cy.texture_statistics(srgb_encode(lin).reshape(40, 100, 3))
    # The reference is the geometric mean, so the fitted m are the true ones rescaled about it:
    # the spread (p95 − p5) of a uniform 0.8–1.6 is 0.72, divided by the mean exponent ≈ 1.2.
    assert st["m"]["spread"] == pytest.approx(0.72 / 1.2, rel=0.1)
    assert st["m"]["p50"] == pytest.approx(1.0, abs=0.05)
    assert st["W_Y"] > 0


def test_summary_by_hand():
    e = {"pair_dE76": 10.0, "noise_floor": {"dE00": 0.2},
         "methods": {"linear": {"dE00": 1.0}, "interreflection": {"dE00": 0.6}}}
    far = {"pair_dE76": 50.0, "noise_floor": {"dE00": 0.2},
           "methods": {"linear": {"dE00": 3.0}, "interreflection": {"dE00": 2.0}}}
    out = {"default_method": "interreflection", "pair_limit_dE76": 30.0,
           "cases": {"a": {"targets": {"x": e, "y": far}}}}
    s = cy.summarise(out)
    assert s["ranking"] == ["interreflection", "linear"]
    assert s["methods"]["linear"]["mean_dE00"] == pytest.approx(2.0)
    assert s["methods"]["interreflection"]["max_excess_near"] == pytest.approx(0.4)
    assert s["default_goal_met"] is True


def test_crossval_settings_refuse_unknown_yarn_names():
    from showroom.validate import crossval as cv

    with pytest.raises(InputError, match="unknown yarn dye 'teal'"):
        cv.settings_for(quick=True, yarn_targets=("teal",))
    with pytest.raises(InputError, match="unknown yarn fabric"):
        cv.settings_for(quick=True, yarn_fabrics=("velvet",))


# --- with Mitsuba -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def llvm(tmp_path_factory):
    setup.configure_libllvm()
    import mitsuba  # noqa: F401 - a hard dependency: a broken install fails, it does not skip
    try:
        setup.select_variant("llvm_ad_spectral")
    except InputError as exc:
        pytest.skip(f"llvm_ad_spectral not available: {exc}")
    return tmp_path_factory.mktemp("yarn-cache")


@pytest.fixture(scope="module")
def stack(llvm):
    return yarns.render_stack(yarns.Swatch("twill", "showroom", 20, 8, model=TINY), cache=llvm)


@pytest.mark.slow
def test_stack_interpolates_an_off_node_albedo_exactly(stack, llvm):
    # Same seed and spp as the stack's first half: the same paths, so a uniform albedo between
    # the nodes must come out as the Lagrange interpolation of the nodes' renders.
    r = 0.37
    direct = yarns.render_direct(yarns.Swatch("twill", "showroom", size=20, spp=4, model=TINY),
                                 r, illuminant={"type": "uniform", "value": 1.0},
                                 render_seed=0, cache=llvm)[..., 1]
    interp = np.einsum("k,khw->hw", yarns.lagrange_basis(stack.nodes, r), stack.halves[0])
    assert direct.mean() > 0.05
    np.testing.assert_allclose(interp, direct, rtol=1e-5, atol=1e-6)  # float32 sums; seeds: ~1
    # And the cache gives the same stack back without rendering.
    again = yarns.render_stack(yarns.Swatch("twill", "showroom", 20, 8, model=TINY), cache=llvm)
    np.testing.assert_array_equal(again.halves, stack.halves)


@pytest.mark.slow
def test_stack_matches_a_direct_spectral_render_of_a_dye(llvm):
    from showroom.colour.spaces import XYZ_to_Lab, XYZ_to_linear_srgb
    from showroom.colour.encoding import srgb_encode
    from showroom.io.spectrum_syntax import reflectance_spectrum
    from showroom.validate.compare import compare_images

    model = yarns.YarnModel(depth=2, fibres=3, plies=2)
    st = yarns.render_stack(yarns.Swatch("plain", "scanner", 16, 32, model=model), cache=llvm)
    sd = reflectance_spectrum(cy.YARN_DYES["madder"])
    via_stack = st.xyz(sd, "D65")
    direct = yarns.render_direct(yarns.Swatch("plain", "scanner", size=16, spp=32, model=model),
                                 sd, "D65", render_seed=5, cache=llvm)
    enc = [srgb_encode(np.clip(XYZ_to_linear_srgb(x), 0, 1)) for x in (via_stack, direct)]
    # Mean colours agree to well within a textile tolerance …
    lab = [XYZ_to_Lab(x.reshape(-1, 3).mean(0)) for x in (via_stack, direct)]
    assert np.linalg.norm(lab[0] - lab[1]) < 1.0
    # … and pixel by pixel to within the Monte-Carlo noise of two independent renders (the two
    # halves of the stack, each half the samples: √2 × a full render's noise).
    halves = [srgb_encode(np.clip(XYZ_to_linear_srgb(st.xyz(sd, "D65", half=h)), 0, 1))
              for h in (0, 1)]
    floor = compare_images(*halves)["dE00"]["mean"]
    assert compare_images(*enc)["dE00"]["mean"] <= 1.2 * floor


@pytest.mark.slow
def test_light_that_meets_the_dye_more_often_is_more_saturated(stack):
    # Multiple dye interactions multiply R(λ) into itself: shadowed (dark) pixels are deeper in
    # colour, so the exponent m of V = g·R^m falls with luminance.
    from showroom.colour.spaces import XYZ_to_linear_srgb
    from showroom.io.spectrum_syntax import reflectance_spectrum
    from showroom.shading import interreflection_coefficients

    lin = XYZ_to_linear_srgb(stack.xyz(reflectance_spectrum(cy.YARN_DYES["madder"])))
    px = np.maximum(lin.reshape(-1, 3), 1e-4)
    ref = np.exp(np.log(px).mean(0))
    m = interreflection_coefficients(px, ref)[:, 1]
    y = px @ np.array([0.2126, 0.7152, 0.0722])
    assert np.corrcoef(m, y)[0, 1] < -0.2
    shares = stack.bounce_shares()
    assert shares[1] > 0.5 and shares[2:].sum() > 0.05  # some light meets the dye twice or more


@pytest.mark.slow
def test_yarn_experiment_structure(llvm):
    import types

    settings = types.SimpleNamespace(
        yarn_fabrics=("jersey",), yarn_lightings=("showroom",), yarn_source="madder",
        yarn_targets=("rust", "indigo"), yarn_size=16, yarn_spp=4, yarn_depth=2, seed=0,
        variant="llvm_ad_spectral")
    out, images = cy.yarn_experiment(settings, cache=llvm)
    case = out["cases"]["jersey/showroom"]
    assert set(case["targets"]) == {"rust", "indigo"}
    methods = set(case["targets"]["rust"]["methods"])
    assert methods == {"additive", "scaled", "linear", "interreflection", cy.TRANSFER}
    # rust is a near pair of madder, indigo a far one (CIELAB of the swatches' mean colours).
    assert case["targets"]["rust"]["pair_dE76"] < 30 < case["targets"]["indigo"]["pair_dE76"]
    for e in case["targets"].values():
        assert 0 < e["noise_floor"]["dE00"] < 10
        assert all(math.isfinite(v["dE00"]) for v in e["methods"].values())
    assert images["jersey/showroom"]["targets"]["rust"]["truth"].shape == (16, 16, 3)
    assert out["summary"]["ranking"][0] in out["methods"]
    json.dumps(out, allow_nan=False)
    # The report's section: tables, images and ΔE maps of every case.
    from showroom.io.report import Report
    from showroom.validate.crossval_report import _yarn

    folder = llvm / "report"
    folder.mkdir()
    report = Report("yarn", folder)
    _yarn(report, folder, out, images)
    html = report.write().read_text()
    assert "yarn-level renders" in html and "jersey, showroom" in html
    assert (folder / "images" / "yarn" / "jersey_showroom_rust.png").is_file()
    assert list((folder / "maps" / "yarn").glob("jersey_showroom_rust_*.png"))
