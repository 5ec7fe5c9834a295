"""``showroom crossval`` (docs/architecture.md §Cross-validation): the image pipeline against physical renders.

The render tests run the quick setting once (tiny images, few samples; about 10 s here), marked
slow, and skip where Mitsuba's LLVM variant is not available.  Their bounds come from outside the
code: the noise floor measured between two renders, the flat-patch tolerance (docs/architecture.md §Cross-validation,
ΔE00 ≤ 0.5), and physics (self-synthesis projects a pixel onto the model's plane, so it cannot
stray further than a second render does; the spectral route is exact for the model's terms; a
matte fabric under one light is the dichromatic model with β = 0, where ``U = α·S`` is exact).
Helper tests use hand computations written out below.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from showroom.app.cli import main
from showroom.errors import InputError
from showroom.render.mitsuba import variants as setup
from showroom.io.scene_toml import load_scene
from showroom.validate import crossval as cv
from showroom.validate import scene_white as sw
from showroom.validate.crossval_cups import cup_regions
from showroom.io.spectrum_syntax import scene_under

ROOT = Path(__file__).resolve().parents[1]
CUPS = ROOT / "showroom" / "scenes" / "cups.toml"


# --- helpers ------------------------------------------------------------------------------------


def test_scene_light_of_the_cups_by_hand():
    scene = load_scene(CUPS)
    light = sw.scene_light(scene)
    # Key light: radiance 8, 0.24 m square at (-0.22, 0.36, 0.26) aimed at (0, 0.04, 0); the
    # camera's target (0, 0.042, 0) faces it: E = L·A·cosθ_l/d² with d² = 0.22² + 0.318² + 0.26².
    v = np.array([0.22, -0.318, -0.26])
    n_l = np.array([0.22, -0.32, -0.26])
    cos_l = v @ n_l / (np.linalg.norm(v) * np.linalg.norm(n_l))
    key = 8.0 * 0.24 ** 2 * cos_l / (0.22 ** 2 + 0.318 ** 2 + 0.26 ** 2)
    ambient = math.pi * 0.08  # a constant radiance L gives a white diffuser E = π·L
    assert light.white_Y == pytest.approx(key + ambient, rel=1e-9)
    assert light.shares["ambient"] == pytest.approx(ambient, abs=1e-6)
    # D65 is sRGB's white (IEC 61966-2-1): V_S = (1, 1, 1), chromaticity (0.3127, 0.3290).
    np.testing.assert_allclose(light.V_S, [1.0, 1.0, 1.0], atol=5e-4)
    np.testing.assert_allclose(light.white_xy, [0.3127, 0.3290], atol=5e-4)


def test_scene_light_under_a_keeps_the_level_and_takes_a_white():
    scene = load_scene(CUPS)
    a = sw.scene_light(scene_under(scene, "A"))
    assert a.white_Y == pytest.approx(sw.scene_light(scene).white_Y, rel=1e-9)
    # CIE A, 2°: x, y = 0.44757, 0.40745 (CIE 15:2004 Table T.3).
    np.testing.assert_allclose(a.white_xy, [0.44757, 0.40745], atol=5e-4)


def test_bin_pixels_and_mask_by_hand():
    img = np.arange(4 * 6 * 3, dtype=np.float64).reshape(4, 6, 3)
    b = sw.bin_pixels(img, 2)
    assert b.shape == (2, 3, 3)
    # Block (0, 0) holds pixels (0,0), (0,1), (1,0), (1,1): channel 0 values 0, 3, 18, 21.
    assert b[0, 0, 0] == pytest.approx((0 + 3 + 18 + 21) / 4)
    assert sw.bin_pixels(img, 1) is img
    mask = np.ones((4, 6), bool)
    mask[3, 5] = False
    np.testing.assert_array_equal(sw.bin_mask(mask, 2), [[True, True, True], [True, True, False]])


def test_cup_regions_classify_walls_by_their_normals():
    scene = load_scene(CUPS)
    h, w = 20, 20
    pos = np.zeros((h, w, 3))
    nrm = np.zeros((h, w, 3))
    # Left half: the front of the outer wall (radial +Z, normal +Z); right half: the back of the
    # inner wall seen through the opening (radial −Z, normal +Z towards the camera and the axis).
    pos[:, :10] = (0.0, 0.05, 0.03)
    pos[:, 10:] = (0.0, 0.05, -0.03)
    nrm[...] = (0.0, 0.0, 1.0)
    masks = cup_regions({"alpha": np.ones((h, w)), "position": pos, "normal": nrm}, scene)
    # Eroded by 2 px (the film filter's reach) from the image border and from each other.
    assert masks["whole"].sum() == 16 * 16
    assert masks["outer"].sum() == 16 * 6 and masks["outer"][2:18, 2:8].all()
    assert masks["inner"].sum() == 16 * 6 and masks["inner"][2:18, 12:18].all()


def test_settings_refuse_nonsense():
    with pytest.raises(InputError, match="16x16"):
        cv.settings_for(size=(8, 8))
    with pytest.raises(InputError, match="second seed"):
        cv.settings_for(seed=3, noise_seed=3)
    with pytest.raises(InputError, match="binning"):
        cv.settings_for(binning=0)


def test_cli_bad_size_is_one_line(capsys):
    assert main(["crossval", "--size", "fooxbar"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--size" in err[0]


# --- what the default renders (its cost in samples; never its time) ---------------------------


def test_default_takes_the_noise_floor_from_halves_in_a_window():
    d, f = cv.DEFAULT_SETTINGS, cv.FULL_SETTINGS
    # The same pictures as --full: 192², 1024 spp, 2x2-binned, the same cases.
    assert (d.size, d.spp, d.binning, d.fabric_size, d.fabric_spp) == ((192, 192), 1024, 2, 128, 512)
    assert (f.size, f.spp, f.binning) == (d.size, d.spp, d.binning)
    assert (d.yarn_size, d.yarn_spp, d.yarn_fabrics) == (96, 48, ("plain", "twill", "satin", "jersey"))
    # ...but no second render for the noise floor, and only the window around the cup.
    assert d.noise == "halves" and d.crop and not d.full
    assert f.noise == "seeds" and not f.crop and f.full
    # The same cases, one progress line each; the default adds the what-if's whole frames (for
    # the colours its image-fitted route sees) at a quarter of the samples.
    plan_d, plan_f = cv.plan_cases(d), cv.plan_cases(f)
    assert [k for k in plan_d if not k.endswith(" frame")] == list(plan_f)
    assert [k for k in plan_d if k.endswith(" frame")] == ["what-if red frame",
                                                           "what-if yellow frame"]
    # Samples of the cups, what-if and fabric renders: the default's window (at most the frame)
    # once per picture, against --full's whole frame and a second render of every target.
    frame = 192 * 192 * 1024
    full = (8 + 4) * frame + 7 * 128 * 128 * 512
    default_at_most = (4 + 4) * frame + 2 * frame // 4 + 4 * 128 * 128 * 512
    assert default_at_most < 0.75 * full


def test_plan_names_every_case_once():
    plan = cv.plan_cases(cv.DEFAULT_SETTINGS)
    assert list(plan)[:5] == ["mask cup", "cup red", "cup green", "cup blue", "cup yellow"]
    assert [k for k in plan if k.startswith("what-if")] == [
        "what-if red frame", "what-if red A", "what-if red FL11",
        "what-if yellow frame", "what-if yellow A", "what-if yellow FL11"]
    assert [k for k in plan if k.startswith("yarn")][:2] == ["yarn plain/scanner",
                                                            "yarn plain/showroom"]
    assert len(plan) == 1 + 4 + 6 + 4 + 8 + 3 and all(v > 0 for v in plan.values())


def test_second_render_from_halves_has_a_second_renders_spread():
    # Per-sample values ~ N(0, 1): a render of N samples has error variance 1/N; two independent
    # renders differ by variance 2/N.  Halves of 300 and 724 samples (N = 1024), 20000 pixels.
    rng = np.random.default_rng(7)
    na, nb, px = 300, 724, 20000
    a = rng.normal(0.0, 1.0, (px, na)).mean(axis=1)
    b = rng.normal(0.0, 1.0, (px, nb)).mean(axis=1)
    picture = (na * a + nb * b) / (na + nb)
    stand_in = cv.second_render_from_halves(picture, a, b, na, nb)
    diff = stand_in - picture
    assert diff.std() == pytest.approx(math.sqrt(2 / 1024), rel=0.02)
    assert abs(diff.mean()) < 3 * math.sqrt(2 / 1024 / px)
    with pytest.raises(ValueError):
        cv.second_render_from_halves(picture, a, b, 0, nb)


def test_cup_window_by_hand():
    from showroom.validate.crossval_cups import cup_window

    alpha = np.zeros((40, 60))
    alpha[11:21, 23:30] = 0.3  # rows 11..20, columns 23..29
    # Grown by 2 px (rows 9..22, columns 21..31), corners on the 2-px grid: x 20..32, y 8..24.
    assert cup_window(alpha, 2) == (20, 8, 12, 16)
    assert cup_window(alpha, 1) == (21, 9, 11, 14)
    alpha[0, 0] = alpha[39, 59] = 1.0  # touching the border: the whole frame
    assert cup_window(alpha, 2) == (0, 0, 60, 40)
    with pytest.raises(InputError, match="no pixel"):
        cup_window(np.zeros((8, 8)))


def test_progress_lines_count_cases_and_time_left():
    import io

    out = io.StringIO()
    prog = cv.CaseProgress({"a": 1.0, "b": 3.0}, stream=out)
    prog.case("a", 2.0)
    prog.case("b", 6.0)
    lines = out.getvalue().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("crossval [1/2] a ") and " 2.0 s " in lines[0]
    assert "elapsed 0:00" in lines[0] and "ETA" in lines[0]
    assert lines[1].startswith("crossval [2/2] b ") and lines[1].endswith("ETA 0:00")
    quiet = io.StringIO()
    cv.CaseProgress({"a": 1.0}, enabled=False, stream=quiet).case("a", 1.0)
    assert quiet.getvalue() == ""


def test_cli_quick_and_full_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as exc:  # argparse's usage error: one line, status 2
        main(["crossval", "--quick", "--full"])
    assert exc.value.code == 2
    assert "--full: not allowed with argument --quick" in capsys.readouterr().err
    with pytest.raises(InputError, match="not both"):
        cv.settings_for(quick=True, full=True)


def test_cli_passes_full_and_quiet(monkeypatch, capsys):
    import showroom.app.cmd_crossval as cmd_crossval

    seen = []

    class Stop(Exception):
        pass

    def fake(settings, progress=None):
        seen.append((settings, progress))
        raise Stop

    monkeypatch.setattr(cmd_crossval, "run_crossval", fake)
    for argv in (["crossval"], ["crossval", "--full", "-q"], ["crossval", "--quiet"]):
        with pytest.raises(Stop):
            main(argv)
    assert seen[0][0] == cv.DEFAULT_SETTINGS and seen[0][1] is True
    assert seen[1][0] == cv.FULL_SETTINGS and seen[1][1] is False
    assert seen[2][1] is False


# --- the quick run ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def quick():
    setup.configure_libllvm()
    import mitsuba  # noqa: F401 - a hard dependency: a broken install fails here
    try:
        setup.select_variant("llvm_ad_spectral")
    except InputError as exc:
        pytest.skip(f"llvm_ad_spectral not available: {exc}")
    import contextlib
    import io

    settings = cv.settings_for(quick=True, variant="llvm_ad_spectral")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        result = cv.run_crossval(settings, progress=True)
    result.progress_lines = err.getvalue().splitlines()
    return result


@pytest.mark.slow
def test_quick_run_prints_a_line_per_planned_case(quick):
    plan = cv.plan_cases(cv.settings_for(quick=True))
    lines = [ln for ln in quick.progress_lines if ln.startswith("crossval [")]
    assert len(lines) == len(plan)
    for line, case in zip(lines, plan):
        assert f"] {case} " in line and "elapsed" in line and "ETA" in line
    assert lines[-1].endswith("ETA 0:00")


@pytest.mark.slow
def test_quick_run_renders_the_cup_window_with_halves(quick):
    c = quick.summary["cups"]
    x, y, w, h = c["window"]
    assert 0 <= x and 0 <= y and x + w <= 64 and y + h <= 64 and w * h < 64 * 64
    assert x % 2 == y % 2 == w % 2 == h % 2 == 0  # on the 2x2 binning grid
    assert np.asarray(quick.images["cups"]["renders"]["red"]).shape[:2] == (h // 2, w // 2)
    assert "two halves" in c["noise_method"]
    # One render a picture: mask, 4 cups, 2 what-if and its frame, 2 fabric, 3 patches (and the
    # yarn stacks' renders where they were not cached).
    assert quick.summary["renders"] >= 1 + 4 + 3 + 2 + 3


@pytest.mark.slow
def test_quick_run_structure(quick):
    s = quick.summary
    c = s["cups"]
    for key in ("offdiag_mean", "offdiag_max", "noise_floor"):
        assert np.isfinite(c[key]) and c[key] >= 0
    assert np.asarray(c["matrix"]).shape == (4, 4)
    assert c["colourways"] == ["red", "green", "blue", "yellow"]
    assert set(c["variants"]) >= {"outer", "whole"}
    assert c["region"] == "outer" and c["offdiag_mean"] == c["variants"]["outer"]["offdiag_mean"]
    assert set(s["whatif"]["colourways"]["red"]) == {"A", "FL11"}
    for res in s["whatif"]["colourways"]["red"].values():  # the metamer mismatch beside each
        assert res["metamer_mismatch"]["predictions"]["spectral"]["inside"]
    assert set(s["fabric"]["targets"]["indigo"]["methods"]) == {
        "additive", "scaled", "linear", "interreflection"}
    assert set(s["patches"]["illuminants"]) == {"A", "D65", "FL11"}
    json.dumps(s, allow_nan=False, default=float)  # JSON-ready (numbers finite)


@pytest.mark.slow
def test_self_synthesis_is_within_the_noise_floor(quick):
    # Self-synthesis replaces each pixel by its projection on the (V_B, V_S) plane: on the outer
    # wall, where one body colour holds, only one render's out-of-plane noise is left, which is
    # less than the difference between two independent renders of the same target.
    c = quick.summary["cups"]
    diag = np.diag(np.asarray(c["matrix"]))
    floors = np.array([c["noise_floor_per_target"][t] for t in c["colourways"]])
    assert np.all(diag <= floors), (diag, floors)


@pytest.mark.slow
def test_patches_match_colour_science(quick):
    assert quick.summary["patches"]["max_dE00"] <= 0.5


@pytest.mark.slow
def test_spectral_route_beats_3x3_on_body_pixels(quick):
    for tgt, res in quick.summary["whatif"]["colourways"]["red"].items():
        m = res["methods"]
        assert m["spectral"]["body"] <= m["3x3"]["body"], tgt
        assert m["spectral"]["body"] < m["none"]["body"], tgt


@pytest.mark.slow
def test_linear_mapping_of_a_matte_fabric_is_within_the_noise_floor(quick):
    e = quick.summary["fabric"]["targets"]["indigo"]
    assert e["methods"]["linear"]["dE00"] <= e["noise_floor"]["dE00"]


@pytest.mark.slow
def test_cli_json_and_report(quick, tmp_path, monkeypatch, capsys):
    import showroom.app.cmd_crossval as cmd_crossval

    # the name the command calls
    monkeypatch.setattr(cmd_crossval, "run_crossval", lambda settings, progress=None: quick)
    out = tmp_path / "report"
    assert main(["crossval", "--quick", "--json", "--report", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    for key in ("offdiag_mean", "offdiag_max", "noise_floor"):
        assert printed["cups"][key] == pytest.approx(quick.summary["cups"][key])
    assert printed["patches"]["max_dE00"] == pytest.approx(quick.summary["patches"]["max_dE00"])
    assert (out / "index.html").is_file() and (out / "plots" / "summary.png").is_file()
    written = json.loads((out / "results.json").read_text())
    assert written["cups"]["matrix"] == printed["cups"]["matrix"]
    assert list((out / "maps" / "cups").glob("*.png"))
    # A second run replaces its own report; nothing temporary is left beside it.
    assert main(["crossval", "--quick", "--report", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]
    # A folder crossval did not write is refused and left alone.
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "keep.txt").write_text("x")
    assert main(["crossval", "--quick", "--report", str(foreign)]) == 2
    assert [p.name for p in foreign.iterdir()] == ["keep.txt"]
