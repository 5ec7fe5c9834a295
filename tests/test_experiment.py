"""The psychophysics kit (Shen & Xin §6.4.2): generation, orders, answers, analysis, server, CLI."""

from __future__ import annotations

import json
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest

from showroom.errors import InputError
from showroom.perception.experiment_answers import (
    SubmissionError,
    read_answers,
    save_answers,
    trial_order,
    validate_submission,
)
from showroom.perception.experiment_analysis import analyse_experiment
from showroom.perception.experiment import ExperimentOptions, generate_experiment, load_design

# ISO 105-A02 §2.4: step ΔE*ab and its tolerance (the standard's table, written out here).
A02_TOLERANCE = {0.0: 0.2, 0.8: 0.2, 1.7: 0.3, 2.5: 0.35, 3.4: 0.4, 4.8: 0.5, 6.8: 0.6,
                 9.6: 0.7, 13.6: 1.0}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """Two centres × flat and two weaves × ΔL* ±5, 40-pixel patches."""
    folder = tmp_path_factory.mktemp("exp") / "small"
    design = generate_experiment(folder, ExperimentOptions(
        centres=["grey", "red"], textures=["flat", "plain@0.5", "twill@1.5"], repeats=2, seed=5,
        size=40, observers=["A1"], blank_ms=0))
    return folder, design


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """All five centres and the default textures at 48 pixels (for the simulated observers)."""
    folder = tmp_path_factory.mktemp("exp") / "full"
    return folder, generate_experiment(folder, ExperimentOptions(repeats=2, seed=3, size=48,
                                                             blank_ms=0))


def _displayed_Lab(path):
    """CIELAB of an 8-bit sRGB PNG's mean XYZ, by colour-science (D65, 2°)."""
    import colour

    from showroom.io.images import read_image

    rgb = read_image(path).rgb.astype(np.float64) / 255.0
    xyz = colour.sRGB_to_XYZ(rgb.reshape(-1, 3)).mean(axis=0)
    return colour.XYZ_to_Lab(xyz, colour.RGB_COLOURSPACES["sRGB"].whitepoint)


def test_generation_writes_design_images_and_page(small):
    folder, design = small
    assert load_design(folder)["id"] == design["id"]
    for name in ("index.html", "app.js", "style.css", "design.json"):
        assert (folder / name).is_file()
    assert (folder / "answers").is_dir()
    assert not list(folder.parent.glob(".small.partial-*"))  # the staging folder is gone
    assert len(design["pairs"]) == 2 * 3 * 2
    assert {p["delta_L"] for p in design["pairs"]} == {5.0, -5.0}
    assert design["screen"]["kind"] == "srgb" and "sRGB" in design["screen"]["note"]
    assert any("Table 6.1" in n for n in design["notes"])
    images = {p[k]["image"] for p in design["pairs"] for k in ("standard", "sample")}
    images |= {g["image"] for g in design["grey_scale"]["pairs"]}
    assert len(images) == 2 * 3 * 3 + 9
    for rel in images:
        assert (folder / rel).is_file(), rel
    # The order recorded for observer A1 is the one the server will hand out.
    assert design["order"]["orders"]["A1"] == trial_order(design, "A1")


def test_pair_colour_differences_match_colour_science(small):
    import colour

    folder, design = small
    for p in design["pairs"]:
        std, smp = np.array(p["standard"]["Lab"]), np.array(p["sample"]["Lab"])
        # The specified pair: colour-science's ΔE*ab and CIEDE2000.
        assert p["delta_E"]["CIE 1976"] == pytest.approx(
            float(colour.delta_E(std, smp, method="CIE 1976")), abs=1e-9)
        assert p["delta_E"]["CIE 2000"] == pytest.approx(
            float(colour.delta_E(std, smp, method="CIE 2000")), abs=1e-9)
        assert p["delta_E"]["CIE 1976"] == pytest.approx(5.0)
        # The displayed pair, from the PNGs: within 8-bit quantisation of the ±5 L* asked for.
        shown = [_displayed_Lab(folder / p[k]["image"]) for k in ("standard", "sample")]
        de = float(colour.delta_E(shown[0], shown[1], method="CIE 1976"))
        assert p["delta_E_displayed"]["CIE 1976"] == pytest.approx(de, abs=0.01)
        assert de == pytest.approx(5.0, abs=0.2)
        assert p["standard"]["clipped_pixels"] == p["sample"]["clipped_pixels"] == 0


def test_grey_scale_is_within_iso_105_a02_tolerances(small):
    import colour

    folder, design = small
    gs = design["grey_scale"]
    for g in gs["pairs"]:
        from showroom.io.images import read_image

        rgb = read_image(folder / g["image"]).rgb.astype(np.float64) / 255.0
        half = rgb.shape[1] // 2
        a = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(rgb[:, :half].reshape(-1, 3)).mean(0),
                              colour.RGB_COLOURSPACES["sRGB"].whitepoint)
        b = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(rgb[:, half:].reshape(-1, 3)).mean(0),
                              colour.RGB_COLOURSPACES["sRGB"].whitepoint)
        de = float(colour.delta_E(a, b, method="CIE 1976"))
        assert g["delta_E_displayed"] == pytest.approx(de, abs=0.01)
        assert abs(de - g["delta_E_nominal"]) <= A02_TOLERANCE[g["delta_E_nominal"]]
        # ISO 105-A02: the first chip is neutral grey of Y = 12 ± 1.
        assert 11.0 <= colour.Lab_to_XYZ(a)[1] * 100 <= 13.0
        assert np.hypot(a[1], a[2]) < 0.5


def test_texture_strength_rises_with_the_weave_strength(small):
    _, design = small
    t = design["textures"]
    for centre in ("grey", "red"):
        assert t["flat"]["W_Y_by_centre"][centre] == 0.0
        assert 3 < t["plain"]["W_Y_by_centre"][centre] < t["twill"]["W_Y_by_centre"][centre]
    # A pair's W_Y is its standard's, measured on the displayed codes.
    from showroom.io.images import read_image
    from showroom.texture.analysis import analyse_texture

    folder = small[0]
    p = next(p for p in design["pairs"] if p["id"] == "grey-twill-p5")
    w = analyse_texture(read_image(folder / p["standard"]["image"]).float_rgb()).W_Y
    assert p["W_Y"] == pytest.approx(w)


def test_light_centre_strength_is_lowered_to_stay_in_gamut(tmp_path):
    from showroom.colour.spaces import Lab_to_linear_srgb

    design = generate_experiment(tmp_path / "y", ExperimentOptions(
        centres=["yellow"], textures=["flat", "twill@1"], size=32, blank_ms=0))
    s = design["textures"]["twill"]["strength_by_centre"]["yellow"]
    assert 0 < s < 1
    assert any("yellow × twill: strength lowered" in n for n in design["notes"])
    # The lighter sample (L* 92) is in sRGB, with its largest channel near 0.95: the brightest
    # texture pixel α_max must keep it at or under 1.
    top = float(Lab_to_linear_srgb(np.array([92.0, -7.0, 47.0])).max())
    assert 0.9 < top < 1.0
    assert all(p["sample"]["clipped_pixels"] == 0 for p in design["pairs"])


def test_generation_refuses_bad_input(tmp_path):
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "keep.txt").write_text("answers")
    with pytest.raises(InputError, match="not empty"):
        generate_experiment(busy, ExperimentOptions(size=32))
    assert sorted(p.name for p in busy.iterdir()) == ["keep.txt"]
    with pytest.raises(InputError, match="exactly one 'flat'"):
        generate_experiment(tmp_path / "a", ExperimentOptions(textures=["twill"], size=32))
    with pytest.raises(InputError, match="unknown weave"):
        generate_experiment(tmp_path / "b", ExperimentOptions(textures=["flat", "tweed"],
                                                                  size=32))
    with pytest.raises(InputError, match="unknown colour centre"):
        generate_experiment(tmp_path / "c", ExperimentOptions(centres=["mauve"], size=32))
    with pytest.raises(InputError, match="outside 0-100"):
        generate_experiment(tmp_path / "d", ExperimentOptions(centres=["pale=98,0,0"], size=32))
    assert not any(p.name != "busy" for p in tmp_path.iterdir())


def test_trial_order_is_seeded_per_observer(small):
    _, design = small
    ids = sorted(p["id"] for p in design["pairs"])
    a = trial_order(design, "obs1")
    assert [t["trial"] for t in a] == list(range(1, 2 * len(ids) + 1))
    for repeat in (1, 2):  # every pair once per sitting
        assert sorted(t["pair"] for t in a if t["repeat"] == repeat) == ids
    assert trial_order(design, "obs1") == a
    b = trial_order(design, "obs2")
    assert [t["pair"] for t in b] != [t["pair"] for t in a]
    first = [t["pair"] for t in a if t["repeat"] == 1]
    assert first != [t["pair"] for t in a if t["repeat"] == 2]
    assert {t["sample_side"] for t in a} == {"left", "right"}


@pytest.mark.parametrize("payload, field", [
    ([], "body"),
    ({"observer": "../etc", "answers": [{}]}, "observer"),
    ({"observer": "o", "answers": []}, "answers"),
    ({"observer": "o", "answers": [{"pair": "nope", "repeat": 1, "grade": 3}]},
     "answers[0].pair"),
    ({"observer": "o", "answers": [{"pair": "grey-flat-p5", "repeat": 3, "grade": 3}]},
     "answers[0].repeat"),
    ({"observer": "o", "answers": [{"pair": "grey-flat-p5", "repeat": 1, "grade": 3.25}]},
     "answers[0].grade"),
    ({"observer": "o", "answers": [{"pair": "grey-flat-p5", "repeat": 1, "grade": True}]},
     "answers[0].grade"),
    ({"observer": "o", "answers": [{"pair": "grey-flat-p5", "repeat": 1, "grade": 3,
                                    "colour": "x"}]}, "answers[0].colour"),
    ({"observer": "o", "design_id": "other", "answers": [{}]}, "design_id"),
])
def test_bad_submissions_name_the_field(small, payload, field):
    _, design = small
    with pytest.raises(SubmissionError) as err:
        validate_submission(design, payload)
    assert err.value.field == field


def test_answers_merge_and_replace(small, tmp_path):
    folder, design = small
    work = tmp_path / "exp"
    work.mkdir()
    (work / "answers").mkdir()
    _, recs = validate_submission(design, {"observer": "o1", "answers": [
        {"pair": "grey-flat-p5", "repeat": 1, "grade": 3},
        {"pair": "red-twill-m5", "repeat": 2, "grade": 4.5, "trial": 7}]})
    save_answers(work, design, "o1", recs)
    _, again = validate_submission(design, {"observer": "o1", "answers": [
        {"pair": "grey-flat-p5", "repeat": 1, "grade": 2.5}]})
    data = save_answers(work, design, "o1", again)
    got = {(a["pair"], a["repeat"]): a["grade"] for a in read_answers(work, "o1")}
    assert got == {("grey-flat-p5", 1): 2.5, ("red-twill-m5", 2): 4.5}
    assert data["complete"] is False
    assert [p.name for p in (work / "answers").iterdir()] == ["o1.json"]  # no temporary left


def _cubic_inverse(design):
    """The simulated observer's grade for a ΔV: the inverse of the cubic through the displayed
    grey scale (numpy.polyfit), the relation the chapter assumes observers follow."""
    gs = design["grey_scale"]["pairs"]
    coef = np.polyfit([g["grade"] for g in gs], [g["delta_E_displayed"] for g in gs], 3)
    grid = np.linspace(1.0, 5.0, 4001)
    values = np.polyval(coef, grid)
    assert np.all(np.diff(values) < 0)  # monotone over the scale, so the inverse is one-valued
    return lambda dv: np.interp(dv, values[::-1], grid[::-1])


# Per-centre K_W slopes of the simulated panel (per W_Y unit; Table 6.2's pooled is −0.005).
SIM_SLOPES = {"grey": -0.006, "red": -0.004, "yellow": -0.005, "green": -0.005, "blue": -0.003}


def _simulate(design, observers, noise, rng, slopes=SIM_SLOPES, extra=None):
    """Observers who see ``ΔV = 5·(1 + slope·W_Y)`` (K_W (6.8) linear in W_Y), grade it on the
    grey scale with Gaussian noise (σ in grades) and answer the nearest half step."""
    inverse = _cubic_inverse(design)
    pairs = {p["id"]: p for p in design["pairs"]}
    out = {}
    plan = [(f"sim{k:02d}", noise) for k in range(observers)] + list(extra or [])
    for name, sigma in plan:
        recs = []
        for t in trial_order(design, name):
            p = pairs[t["pair"]]
            w = design["textures"][p["texture"]]["W_Y_by_centre"][p["centre"]]
            g = inverse(5.0 * (1.0 + slopes[p["centre"]] * w)) + sigma * rng.standard_normal()
            recs.append({"pair": p["id"], "repeat": t["repeat"],
                         "grade": float(np.clip(np.round(2 * g) / 2, 1.0, 5.0))})
        out[name] = recs
    return out


def test_analysis_recovers_the_simulated_kw_slopes(full):
    _, design = full
    rng = np.random.default_rng(20261212)
    answers = _simulate(design, 60, 0.3, rng)
    result = analyse_experiment(design, answers)
    rows = result.K_W
    assert all(r["K_W"] == pytest.approx(1.0) for r in rows if r["texture"] == "flat")
    # Pooled: the least-squares slope of the TRUE K_W over the same (W_Y) points.
    w = np.array([r["W_Y"] for r in rows])
    true_kw = np.array([1 + SIM_SLOPES[r["centre"]] * r["W_Y"] for r in rows])
    pooled_truth = float(np.polyfit(w, true_kw, 1)[0])
    pooled = result.slopes["K_W"]["pooled"]
    assert pooled["slope"] == pytest.approx(pooled_truth, abs=6e-4)
    # Per centre, where the textures span a useful W_Y range (the yellow centre's weaves are
    # gamut-limited to W_Y ≈ 4, too little to fit a slope on).
    for centre, slope in SIM_SLOPES.items():
        fit = result.slopes["K_W"][centre]
        if fit["W_Y_range"][1] < 20:
            assert centre == "yellow"
            continue
        assert fit["slope"] == pytest.approx(slope, abs=1.5e-3), centre
        assert fit["intercept"] == pytest.approx(1.0, abs=0.05)
    # ΔV_t,W falls as 5·slope per W_Y unit (ΔV_t,0 = 5 for the ±5 L* pairs).
    dv = result.slopes["delta_V_tw"]["5"]["grey"]
    assert dv["slope"] == pytest.approx(5 * SIM_SLOPES["grey"], abs=7.5e-3)
    assert dv["intercept"] == pytest.approx(5.0, abs=0.3)


def test_accuracy_and_repeatability_rank_observers(full):
    _, design = full
    rng = np.random.default_rng(7)
    answers = _simulate(design, 6, 0.3, rng, extra=[("careless", 1.0), ("exact", 0.0)])
    result = analyse_experiment(design, answers)
    acc = {o: v["PF3"] for o, v in result.observer_accuracy.items()}
    rep = {o: v["PF3"] for o, v in result.repeatability.items()}
    assert acc["careless"] == max(acc.values())
    assert rep["careless"] == max(rep.values())
    # The noise-free observer answers the same in both sittings: PF/3 is 0 (γ 1, V_AB 0, CV 0).
    assert rep["exact"] == pytest.approx(0.0, abs=1e-9)
    assert acc["exact"] < acc["sim00"]


def test_analysis_of_partial_answers_notes_what_is_missing(small):
    _, design = small
    answers = {"o1": [{"pair": "grey-twill-p5", "repeat": 1, "grade": 3.0},
                      {"pair": "grey-flat-p5", "repeat": 1, "grade": 2.5}]}
    result = analyse_experiment(design, answers)
    assert any("red-flat-p5: no gradings" in n for n in result.notes)
    row = next(r for r in result.K_W if r["texture"] == "twill")
    assert row["K_W"] is not None and row["n"] == 1
    with pytest.raises(InputError, match="no answers"):
        analyse_experiment(design, {})


# --- server and CLI ----------------------------------------------------------------------------


@pytest.fixture
def server(small):
    from showroom.app.cmd_experiment import make_server

    folder, _ = small
    srv = make_server(folder, "127.0.0.1", 0)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    try:
        yield "http://%s:%d" % srv.server_address[:2], folder
    finally:
        srv.shutdown()
        srv.server_close()
        thread.join(5)
        for f in (folder / "answers").glob("*.json"):
            f.unlink()


def _request(url, body=None, ctype="application/json"):
    data = None if body is None else (body if isinstance(body, bytes) else
                                      json.dumps(body).encode())
    req = urllib.request.Request(url, data=data, headers={"Content-Type": ctype} if data else {})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def test_server_serves_the_page_and_takes_answers(server, small):
    base, folder = server
    _, design = small
    status, page = _request(base + "/")
    assert status == 200 and b"app.js" in page
    status, body = _request(base + "/" + design["pairs"][0]["standard"]["image"])
    assert status == 200 and body[:8] == b"\x89PNG\r\n\x1a\n"
    for bad in ("/images/../design.json", "/../pyproject.toml", "/answers/x.json", "/nope"):
        assert _request(base + bad)[0] == 404, bad
    status, body = _request(base + "/api/session?observer=web1")
    session = json.loads(body)
    assert status == 200 and session["trials"] == trial_order(design, "web1")
    assert session["answers"] == []
    status, body = _request(base + "/api/answers", {"observer": "web1", "answers": [
        {"pair": "grey-flat-p5", "repeat": 1, "grade": 9}]})
    assert status == 400 and json.loads(body)["field"] == "answers[0].grade"
    assert _request(base + "/api/answers", b"{not json")[0] == 400
    assert _request(base + "/api/answers", b"{}", ctype="text/plain")[0] == 415
    status, body = _request(base + "/api/answers", {"observer": "web1", "design_id": design["id"],
                                                    "answers": [{"pair": "grey-flat-p5",
                                                                 "repeat": 1, "grade": 2.5}]})
    assert status == 200 and json.loads(body)["answered"] == 1
    saved = json.loads((folder / "answers" / "web1.json").read_text())
    assert saved["answers"][0]["grade"] == 2.5
    session = json.loads(_request(base + "/api/session?observer=web1")[1])
    assert [a["pair"] for a in session["answers"]] == ["grey-flat-p5"]  # a session resumes


def test_cli_generate_and_analyse(tmp_path, capsys):
    from showroom.app.cli import main

    exp = tmp_path / "cli"
    assert main(["experiment", "generate", "-o", str(exp), "--centres", "grey",
                 "--textures", "flat,twill@1", "--size", "32", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["pairs"] == 4 and summary["gradings_per_observer"] == 8
    design = load_design(exp)
    answers = {"p1": [{"pair": p["id"], "repeat": r, "grade": 2.5 if p["texture"] == "flat"
                       else 3.0} for p in design["pairs"] for r in (1, 2)]}
    for obs, recs in answers.items():
        save_answers(exp, design, obs, recs)
    plots = tmp_path / "plots"
    assert main(["experiment", "analyse", str(exp), "--json", "--plots", str(plots)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["observers"] == ["p1"]
    assert {r["texture"]: r["n"] for r in out["K_W"]} == {"flat": 4, "twill": 4}
    for name in out["plots"]:
        assert open(name, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    assert main(["experiment", "analyse", str(exp)]) == 0
    assert "slope of K_W against W_Y, grey" in capsys.readouterr().out
    # Bad input: one line, status 2, nothing written.
    assert main(["experiment", "generate", "-o", str(exp), "--size", "32"]) == 2
    assert main(["experiment", "analyse", str(tmp_path)]) == 2
    assert main(["experiment", "generate", "-o", str(tmp_path / "x"), "--steps", "a"]) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and "design.json" in err and "--steps" in err
    assert not (tmp_path / "x").exists()
    (exp / "answers" / "p1.json").write_text("{")
    assert main(["experiment", "analyse", str(exp)]) == 2
    assert "p1.json" in capsys.readouterr().err


# A CRT-like display with known GOG parameters (Berns 1996): sRGB primaries at 100 cd/m² white,
# gain 1.1, offset −0.1, γ 2.4 per channel, a black of 0.5 cd/m² (written out for the test).
_GAIN, _OFFSET, _GAMMA = 1.1, -0.1, 2.4
_M = np.array([[41.24, 35.76, 18.05], [21.26, 71.52, 7.22], [1.93, 11.92, 95.05]])
_BLACK = np.array([0.475, 0.5, 0.545])


def _crt_forward(codes):
    """XYZ (cd/m²) of 8-bit drive values on that display, computed here by hand."""
    x = np.asarray(codes, dtype=np.float64) / 255.0
    base = _GAIN * x + _OFFSET
    L = np.where(base > 0, np.maximum(base, 0) ** _GAMMA, 0.0)
    return L @ _M.T + _BLACK


def test_generation_through_a_display_profile(tmp_path):
    import colour

    from showroom.app.cli import main
    from showroom.characterisation.display_profile import (
        DisplayProfile,
        GOGCurve,
        save_display_profile,
    )
    from showroom.io.images import read_image

    curve = GOGCurve(_GAIN, _OFFSET, _GAMMA)
    profile = DisplayProfile(model="gog", bit_depth=8, matrix=_M, black=_BLACK,
                             curves=(curve, curve, curve))
    path = tmp_path / "crt.json"
    save_display_profile(profile, path)
    exp = tmp_path / "exp"
    assert main(["experiment", "generate", "-o", str(exp), "--display", str(path),
                 "--centres", "grey,blue", "--textures", "flat,twill@1", "--size", "32"]) == 0
    design = load_design(exp)
    assert design["screen"]["kind"] == "display profile"
    assert design["screen"]["profile"] == "crt.json"
    white = _crt_forward(np.full(3, 255.0))

    def lab_of(rel):
        xyz = _crt_forward(read_image(exp / rel).rgb).reshape(-1, 3).mean(axis=0)
        return colour.XYZ_to_Lab(xyz / white[1], colour.XYZ_to_xy(white))

    for p in design["pairs"]:
        a, b = lab_of(p["standard"]["image"]), lab_of(p["sample"]["image"])
        assert a == pytest.approx(p["standard"]["displayed_Lab"], abs=1e-6)
        de = float(colour.delta_E(a, b, method="CIE 1976"))
        assert de == pytest.approx(p["delta_E_displayed"]["CIE 1976"], abs=1e-6)
        assert de == pytest.approx(5.0, abs=0.25)
        assert b[0] - a[0] == pytest.approx(p["delta_L"], abs=0.25)
    # The grey scale is neutral relative to the display's own white.
    for g in design["grey_scale"]["pairs"]:
        chips = read_image(exp / g["image"]).rgb
        for half in (chips[:, : chips.shape[1] // 2], chips[:, chips.shape[1] // 2:]):
            xyz = _crt_forward(half).reshape(-1, 3).mean(axis=0)
            lab = colour.XYZ_to_Lab(xyz / white[1], colour.XYZ_to_xy(white))
            assert np.hypot(lab[1], lab[2]) < 0.6
