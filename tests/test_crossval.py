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


# --- the quick run ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def quick():
    setup.configure_libllvm()
    import mitsuba  # noqa: F401 - a hard dependency: a broken install fails here
    try:
        setup.select_variant("llvm_ad_spectral")
    except InputError as exc:
        pytest.skip(f"llvm_ad_spectral not available: {exc}")
    settings = cv.settings_for(quick=True, variant="llvm_ad_spectral")
    return cv.run_crossval(settings, progress=False)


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
