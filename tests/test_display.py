"""Display characterisation: GOG and LUT models fitted to a simulated CRT and LCD.

The simulated display is written out here, independently of the code under test: colour-science's
"Typical CRT Brainard 1997" primaries (spectral radiance → XYZ with colour-science, scaled to an
80 cd/m² white), chosen gain/offset/γ per channel (Berns 1996 eq. 3, normalised: gain + offset = 1),
a black level and seeded measurement noise.
"""

from __future__ import annotations

import functools
import warnings

import colour
import numpy as np
import pytest

from showroom.characterisation.display_profile import (
    DisplayProfile,
    load_display_profile,
    save_display_profile,
)
from showroom.characterisation.display import (
    HoldOut,
    characterise_display,
    evaluate_display,
    fit_display,
    read_display_measurements,
)
from showroom.errors import InputError

# The truth of the simulated CRT.
GAIN = np.array([1.08, 1.05, 1.12])
OFFSET = 1.0 - GAIN
GAMMA = np.array([2.35, 2.20, 2.50])
BLACK = np.array([0.35, 0.38, 0.55])  # cd/m²
WHITE_Y = 80.0  # cd/m² of the primaries together, above black


@functools.lru_cache(maxsize=1)
def _primaries() -> np.ndarray:
    msds = colour.MSDS_DISPLAY_PRIMARIES["Typical CRT Brainard 1997"]
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    with warnings.catch_warnings():  # colour-science aligns the 380-780 nm data to the CMFs
        warnings.simplefilter("ignore", colour.utilities.ColourRuntimeWarning)
        cols = [colour.sd_to_XYZ(colour.SpectralDistribution(dict(zip(msds.wavelengths,
                                                                       msds.values[:, i]))),
                                 cmfs, k=683) for i in range(3)]
    p = np.stack(cols, axis=1)
    return p / p[1].sum() * WHITE_Y


def primaries_XYZ() -> np.ndarray:
    """Columns: XYZ of the Brainard (1997) CRT primaries at full drive, white Y = 80 cd/m²."""
    return _primaries().copy()


def crt_scalars(drive, top=255):
    base = GAIN * (np.asarray(drive, dtype=float) / top) + OFFSET
    return np.where(base > 0, np.maximum(base, 0) ** GAMMA, 0.0)


def lcd_scalars(drive, top=255):
    """An S-shaped LCD-like response (a normalised logistic), which no power law follows."""
    x = np.asarray(drive, dtype=float) / top
    s = lambda v: 1.0 / (1.0 + np.exp(-9.0 * (v - 0.55)))  # noqa: E731
    return (s(x) - s(0.0)) / (s(1.0) - s(0.0))


def protocol(steps=18, mixtures=30, seed=7, top=255):
    """Black ×3, one ramp per channel (``steps`` levels up to full drive), random mixtures and
    the white: the usual CIE 122 measurement set."""
    rng = np.random.default_rng(seed)
    rows = [[0, 0, 0]] * 3
    for c in range(3):
        for level in np.round(np.linspace(0, top, steps))[1:]:
            r = [0, 0, 0]
            r[c] = level
            rows.append(r)
    mix = rng.integers(0, top + 1, (mixtures, 3))
    return np.vstack([rows, mix, [[top] * 3]]).astype(float)


def simulate(drive, scalars=crt_scalars, noise_rel=0.001, noise_abs=0.005, seed=1):
    """XYZ = P·L + black with multiplicative and additive Gaussian noise (seeded)."""
    rng = np.random.default_rng(seed)
    xyz = scalars(drive) @ primaries_XYZ().T + BLACK
    return xyz * (1 + noise_rel * rng.standard_normal(xyz.shape)) + \
        noise_abs * rng.standard_normal(xyz.shape)


def write_csv(path, drive, xyz):
    lines = ["R,G,B,X,Y,Z"] + [",".join(f"{v:.6g}" for v in (*d, *x)) for d, x in zip(drive, xyz)]
    path.write_text("\n".join(lines) + "\n")
    return path


# --- GOG on the simulated CRT -----------------------------------------------------------------


def test_gog_recovers_the_parameters_exactly_without_noise():
    d = protocol()
    profile = fit_display(d, simulate(d, noise_rel=0, noise_abs=0), "gog")
    got = np.array([[c.gain, c.offset, c.gamma] for c in profile.curves])
    np.testing.assert_allclose(got, np.stack([GAIN, OFFSET, GAMMA], axis=1), atol=1e-6)
    np.testing.assert_allclose(profile.black, BLACK, atol=1e-12)
    np.testing.assert_allclose(profile.matrix, primaries_XYZ(), rtol=1e-12)
    assert profile.white[1] == pytest.approx(WHITE_Y + BLACK[1])
    assert profile.bit_depth == 8  # inferred from the full drive 255


def test_gog_recovers_the_parameters_under_measurement_noise():
    # Noise 0.1 % + 0.005 cd/m²; over 20 seeds the estimates' standard deviation is ≤ 0.0053 in
    # gain and ≤ 0.020 in γ (measured here): the tolerances are about three of those.
    d = protocol()
    profile = characterise_display(d, simulate(d), "gog", holdout=HoldOut(0.25, seed=0))
    for c, curve in enumerate(profile.curves):
        assert curve.gain == pytest.approx(GAIN[c], abs=0.02)
        assert curve.offset == pytest.approx(OFFSET[c], abs=0.02)
        assert curve.gamma == pytest.approx(GAMMA[c], abs=0.06)
    np.testing.assert_allclose(profile.black, BLACK, atol=0.02)
    np.testing.assert_allclose(profile.matrix, primaries_XYZ(), rtol=0.01, atol=0.05)
    held = profile.errors["held_out"]
    assert held["mixtures"]["patches"] == 31 and held["ramps"]["patches"] == 12
    # The model is the truth's own form: what is left is the measurement noise.
    assert held["mean"] < 0.5 and held["max"] < 2.0


def test_gog_forward_matches_the_hand_computation():
    d = protocol()
    profile = fit_display(d, simulate(d, noise_rel=0, noise_abs=0), "gog")
    # drive (128, 0, 200): L_R = (1.08·128/255 − 0.08)^2.35, L_B = (1.12·200/255 − 0.12)^2.5
    l_r = (1.08 * 128 / 255 - 0.08) ** 2.35
    l_b = (1.12 * 200 / 255 - 0.12) ** 2.5
    expected = primaries_XYZ() @ np.array([l_r, 0.0, l_b]) + BLACK
    np.testing.assert_allclose(profile.forward([128, 0, 200]), expected, rtol=1e-9)
    # Below the cut-off drive (−offset/gain·255 = 18.9 for R) the channel gives no light.
    np.testing.assert_allclose(profile.forward([15, 0, 0]), BLACK, atol=1e-12)


def test_errors_are_ciede2000_relative_to_the_display_white():
    d = protocol()
    xyz = simulate(d)
    profile = fit_display(d, xyz, "gog")
    white = profile.forward([255, 255, 255])
    wxy = colour.XYZ_to_xy(white)
    lab_m = colour.XYZ_to_Lab(xyz / white[1], wxy)
    lab_p = colour.XYZ_to_Lab(profile.forward(d) / white[1], wxy)
    dE = colour.delta_E(lab_m, lab_p, method="CIE 2000")
    e = evaluate_display(profile, d, xyz)
    assert e["mean"] == pytest.approx(dE.mean(), rel=1e-9)
    assert e["max"] == pytest.approx(dE.max(), rel=1e-9)


# --- LUT on an S-shaped LCD -------------------------------------------------------------------


def test_lut_follows_an_s_shaped_curve_where_gog_cannot():
    d = protocol(steps=18)
    xyz = simulate(d, scalars=lcd_scalars)
    gog = characterise_display(d, xyz, "gog", holdout=HoldOut(0.25, seed=3))
    lut = characterise_display(d, xyz, "lut", holdout=HoldOut(0.25, seed=3))
    # Held-out ramp levels and mixtures: the LUT is at the noise floor, the power law far off.
    assert lut.errors["held_out"]["mean"] < 0.5
    assert gog.errors["held_out"]["mean"] > 2.0
    assert gog.errors["held_out"]["mean"] > 5 * lut.errors["held_out"]["mean"]
    # The interpolated curve against the truth, between the measured levels.
    x = np.linspace(0, 255, 256)
    for c in range(3):
        drive = np.zeros((256, 3))
        drive[:, c] = x
        np.testing.assert_allclose(lut.scalars(drive)[:, c], lcd_scalars(x), atol=0.01)


def test_lut_reproduces_its_noise_free_nodes_and_is_monotone():
    d = protocol(steps=12)
    profile = fit_display(d, simulate(d, scalars=lcd_scalars, noise_rel=0, noise_abs=0), "lut")
    nodes = np.round(np.linspace(0, 255, 12))
    for c in range(3):
        drive = np.zeros((12, 3))
        drive[:, c] = nodes
        np.testing.assert_allclose(profile.scalars(drive)[:, c], lcd_scalars(nodes), atol=1e-12)
        fine = np.zeros((2551, 3))
        fine[:, c] = np.linspace(0, 255, 2551)
        assert np.all(np.diff(profile.scalars(fine)[:, c]) >= 0)


# --- inverse ----------------------------------------------------------------------------------


@pytest.mark.parametrize("model, scalars", [("gog", crt_scalars), ("lut", lcd_scalars)])
def test_inverse_of_forward_is_the_identity_in_gamut(model, scalars):
    d = protocol()
    profile = fit_display(d, simulate(d, scalars=scalars), model)
    rng = np.random.default_rng(11)
    # Above each channel's cut-off, where the drive is the only one that gives its light.
    drive = rng.uniform(32, 255, (500, 3))  # the fitted cut-offs lie below 28
    back, out = profile.inverse(profile.forward(drive))
    assert not out.any()
    np.testing.assert_allclose(back, drive, atol=1e-6)
    # and the other way: XYZ inside the gamut (random scalars) come back exactly
    xyz = rng.uniform(0.02, 1.0, (200, 3)) @ profile.matrix.T + profile.black
    drive2, out2 = profile.inverse(xyz)
    assert not out2.any()
    np.testing.assert_allclose(profile.forward(drive2), xyz, rtol=1e-9, atol=1e-9)


def test_inverse_clips_and_flags_out_of_gamut_colours():
    d = protocol()
    profile = fit_display(d, simulate(d), "gog")
    # Twice the white, a spectral green (520 nm, far outside a CRT's gamut) and black − 0.2.
    green = colour.wavelength_to_XYZ(520) / colour.wavelength_to_XYZ(520)[1] * 30.0
    xyz = np.array([2 * profile.white, green, profile.black - 0.2, 0.5 * profile.white])
    drive, out = profile.inverse(xyz)
    assert out.tolist() == [True, True, True, False]
    assert drive.min() >= 0 and drive.max() <= 255
    np.testing.assert_allclose(drive[0], 255)


def test_lab_to_drive_and_back():
    d = protocol()
    profile = fit_display(d, simulate(d), "gog")
    lab = np.array([[50.0, 10.0, -20.0], [70.0, -15.0, 25.0], [30.0, 0.0, 0.0]])
    drive, out = profile.Lab_to_drive(lab)
    assert not out.any()
    np.testing.assert_allclose(profile.drive_to_Lab(drive), lab, atol=1e-8)


def test_linear_srgb_white_and_greys_map_to_the_display_white_and_its_greys():
    d = protocol()
    profile = fit_display(d, simulate(d), "gog")
    drive, out = profile.linear_srgb_to_drive(np.array([[1.0, 1.0, 1.0], [0.2, 0.2, 0.2]]))
    assert not out.any()
    np.testing.assert_allclose(drive[0], 255, atol=1e-6)
    lab = profile.drive_to_Lab(drive[1])
    # sRGB linear 0.2 grey: L* = 116·0.2^(1/3) − 16 (CIE 15:2004), neutral on the display.
    assert lab[0] == pytest.approx(116 * 0.2 ** (1 / 3) - 16, abs=1e-6)
    np.testing.assert_allclose(lab[1:], 0, atol=1e-6)
    # sRGB black is darker than the display's black: out of gamut, shown as black: a drive at
    # which the true CRT emits nothing visible (its GOG cut-off, 255·(−offset/gain), is where the
    # light fades below 1e-6 of the white, so the fit places it within a code or two).
    black, out = profile.linear_srgb_to_drive(np.zeros(3))
    assert out and np.all(crt_scalars(black) < 1e-5)
    assert np.all(black <= 255 * (-OFFSET / GAIN) + 3)


# --- files ------------------------------------------------------------------------------------


def test_profile_json_round_trip(tmp_path):
    d = protocol()
    xyz = simulate(d, scalars=lcd_scalars)
    for model in ("gog", "lut"):
        profile = characterise_display(d, xyz, model)
        path = tmp_path / f"{model}.json"
        save_display_profile(profile, path)
        again = load_display_profile(path)
        assert isinstance(again, DisplayProfile) and again.model == model
        np.testing.assert_allclose(again.forward(d), profile.forward(d), rtol=1e-12)
        assert again.errors["held_out"]["mean"] == pytest.approx(
            profile.errors["held_out"]["mean"])


def test_cgats_export_is_read(tmp_path):
    d = protocol(steps=6, mixtures=2)
    xyz = simulate(d)
    rows = "\n".join(f"{k + 1} {' '.join(f'{v:.6f}' for v in (*dd, *xx))}"
                     for k, (dd, xx) in enumerate(zip(d, xyz)))
    path = tmp_path / "meas.txt"
    path.write_text('CGATS.17\nORIGINATOR "instrument"\nNUMBER_OF_FIELDS 7\nBEGIN_DATA_FORMAT\n'
                    "SAMPLE_ID RGB_R RGB_G RGB_B XYZ_X XYZ_Y XYZ_Z\nEND_DATA_FORMAT\n"
                    f"NUMBER_OF_SETS {len(d)}\nBEGIN_DATA\n{rows}\nEND_DATA\n")
    m = read_display_measurements(path)
    np.testing.assert_allclose(m.drive, d)
    np.testing.assert_allclose(m.xyz, xyz, atol=1e-6)


def test_csv_with_semicolons_and_lower_case_header(tmp_path):
    d = protocol(steps=6, mixtures=2)
    xyz = simulate(d)
    path = tmp_path / "m.csv"
    path.write_text("r;g;b;x;y;z\n" + "\n".join(";".join(f"{v:.6g}" for v in (*a, *b))
                                                for a, b in zip(d, xyz)) + "\n")
    m = read_display_measurements(path)
    np.testing.assert_allclose(m.drive, d)


# --- bad input --------------------------------------------------------------------------------


def _one_line(exc) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


def test_non_monotonic_ramp_is_refused():
    d = protocol()
    xyz = simulate(d)
    g = np.flatnonzero((d[:, 1] == 120) & (d[:, 0] == 0) & (d[:, 2] == 0))
    xyz[g] = xyz[g] * 0.3 + BLACK * 0.7  # a mid level far darker than its neighbours
    with pytest.raises(InputError) as exc:
        fit_display(d, xyz, "lut")
    assert "channel G ramp is not monotonic" in _one_line(exc)


def test_missing_columns_are_named(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("R,G,B,X,Y\n0,0,0,1,1\n")
    with pytest.raises(InputError) as exc:
        read_display_measurements(path)
    assert "missing column(s) Z" in _one_line(exc)


def test_too_few_patches():
    d = protocol(steps=4, mixtures=0)  # 2 levels between black and full drive a channel
    with pytest.raises(InputError) as exc:
        fit_display(d, simulate(d), "gog")
    assert "too few patches" in _one_line(exc)


def test_nan_is_refused_in_arrays_and_files(tmp_path):
    d = protocol(steps=6, mixtures=2)
    xyz = simulate(d)
    xyz[4, 1] = np.nan
    with pytest.raises(InputError) as exc:
        fit_display(d, xyz)
    assert "NaN" in _one_line(exc)
    path = write_csv(tmp_path / "m.csv", d, xyz)
    with pytest.raises(InputError) as exc:
        read_display_measurements(path)
    assert "line 6: Y is nan" in _one_line(exc)


def test_no_black_or_full_drive_patch():
    d = protocol()
    keep = ~(d == 0).all(axis=1)
    with pytest.raises(InputError, match="no black patch"):
        fit_display(d[keep], simulate(d)[keep])
    keep = ~((d[:, 2] == 255) & (d[:, 0] == 0) & (d[:, 1] == 0))
    with pytest.raises(InputError, match="no full-drive patch"):
        fit_display(d[keep], simulate(d)[keep], bit_depth=8)


def test_drive_values_outside_the_bit_depth():
    d = protocol()
    profile = fit_display(d, simulate(d))
    with pytest.raises(InputError, match="0-255"):
        profile.forward([300, 0, 0])


def test_argyll_ti3_percent_drive_values(tmp_path):
    d = protocol(steps=6, mixtures=2)
    xyz = simulate(d)
    rows = "\n".join(f"{k + 1} {' '.join(f'{v:.6f}' for v in (*(dd / 2.55), *xx))}"
                     for k, (dd, xx) in enumerate(zip(d, xyz)))
    path = tmp_path / "display.ti3"
    path.write_text('CTI3\n\nDESCRIPTOR "Argyll Calibration Target chart information 3"\n'
                    'KEYWORD "DEVICE_CLASS"\nDEVICE_CLASS "DISPLAY"\nKEYWORD "COLOR_REP"\n'
                    'COLOR_REP "RGB_XYZ"\nNUMBER_OF_FIELDS 7\nBEGIN_DATA_FORMAT\n'
                    "SAMPLE_ID RGB_R RGB_G RGB_B XYZ_X XYZ_Y XYZ_Z\nEND_DATA_FORMAT\n\n"
                    f"NUMBER_OF_SETS {len(d)}\nBEGIN_DATA\n{rows}\nEND_DATA\n")
    m = read_display_measurements(path)
    np.testing.assert_allclose(m.drive, d, atol=1e-4)  # percent → 0-255
    assert "percent" in m.notes[0]
    m10 = read_display_measurements(path, bit_depth=10)
    np.testing.assert_allclose(m10.drive, d / 255 * 1023, atol=1e-3)


# --- additivity failure: a CRT whose guns load the supply ------------------------------------

# The simulated supply: every gun's beam current (in shares 0.40, 0.35, 0.25 at full drive)
# loads it, and the whole screen dims by LOAD_K times the total (4 % for a full white).
LOAD_K = 0.04
BEAM_SHARE = np.array([0.40, 0.35, 0.25])


def simulate_loaded(drive, noise_rel=0.001, noise_abs=0.005, seed=1):
    rng = np.random.default_rng(seed)
    L = crt_scalars(drive)
    dim = 1.0 - LOAD_K * (L @ BEAM_SHARE)
    xyz = (L @ primaries_XYZ().T) * dim[:, None] + BLACK
    return xyz * (1 + noise_rel * rng.standard_normal(xyz.shape)) + \
        noise_abs * rng.standard_normal(xyz.shape)


def loaded_protocol(steps=18, top=255):
    """Black ×3, a ramp per channel and a grey ramp (R = G = B), ``steps`` levels each."""
    rows = [[0, 0, 0]] * 3
    levels = np.round(np.linspace(0, top, steps))[1:]
    for c in range(3):
        for level in levels:
            r = [0, 0, 0]
            r[c] = level
            rows.append(r)
    rows += [[v, v, v] for v in levels]
    return np.asarray(rows, dtype=float)


def _plain_gog_max_dE00(d, xyz, d_test, xyz_test, top=255):
    """The textbook baseline: per channel, scalars from the full-drive matrix, then gain, offset
    and γ free by least squares on those scalars (scipy), additive mixing."""
    from scipy.optimize import curve_fit

    black = xyz[np.all(d == 0, axis=1)].mean(axis=0)
    M = np.stack([xyz[(d[:, c] == top) & (d.sum(axis=1) == top)].mean(axis=0) - black
                  for c in range(3)], axis=1)
    s = (xyz - black) @ np.linalg.inv(M).T
    params = []
    for c in range(3):
        rows = (d[:, c] > 0) & (d.sum(axis=1) == d[:, c])
        x = np.concatenate([[0.0], d[rows, c] / top])
        y = np.concatenate([[0.0], s[rows, c]])

        def f(x, g, o, gam):
            b = g * x + o
            return np.where(b > 0, np.abs(b) ** gam, 0.0)

        p, _ = curve_fit(f, x, y, p0=[1.0, 0.0, 2.2], maxfev=20000)
        params.append(p)
    x = d_test / top
    L = np.stack([np.where(params[c][0] * x[:, c] + params[c][1] > 0,
                           np.abs(params[c][0] * x[:, c] + params[c][1]) ** params[c][2], 0.0)
                  for c in range(3)], axis=1)
    pred = L @ M.T + black
    white = M.sum(axis=1) + black
    lab = lambda v: colour.XYZ_to_Lab(v / white[1], colour.XYZ_to_xy(white))  # noqa: E731
    return float(colour.delta_E(lab(xyz_test), lab(pred), method="CIE 2000").max())


@pytest.fixture(scope="module")
def loaded():
    """Training: the loaded protocol, measured with noise; test: 300 random patches with the
    simulated display's true XYZ (what a perfect model predicts)."""
    d = loaded_protocol()
    rng = np.random.default_rng(42)
    d_test = rng.integers(0, 256, (300, 3)).astype(float)  # random patches, none fitted
    return d, simulate_loaded(d), d_test, simulate_loaded(d_test, 0, 0)


@pytest.mark.parametrize("model", ["gog", "lut"])
def test_loaded_crt_random_patches_beat_plain_least_squares_gog(loaded, model):
    d, xyz, d_test, xyz_test = loaded
    plain = _plain_gog_max_dE00(d, xyz, d_test, xyz_test)
    assert plain > 0.4  # the additivity failure shows on random patches
    profile = characterise_display(d, xyz, model, holdout=HoldOut(data=(d_test, xyz_test)))
    held = profile.errors["held_out"]
    assert held["patches"] == 300 and held["mixtures"]["patches"] > 250
    assert held["max"] < 0.5 * plain
    assert held["max"] < 0.3  # what the measurement noise leaves
    # The fitted load is the simulated one: LOAD_K times each gun's share of the beam current.
    np.testing.assert_allclose(profile.loading, LOAD_K * BEAM_SHARE, atol=0.004)
    assert any("additivity failure modelled" in n for n in profile.notes)


def test_loaded_crt_noise_free_is_recovered_exactly():
    d = loaded_protocol()
    rng = np.random.default_rng(4)
    d_test = rng.integers(0, 256, (100, 3)).astype(float)
    profile = characterise_display(d, simulate_loaded(d, 0, 0), "gog", holdout=HoldOut(
        data=(d_test, simulate_loaded(d_test, 0, 0))))
    np.testing.assert_allclose(profile.loading, LOAD_K * BEAM_SHARE, atol=1e-6)
    got = np.array([[c.gain, c.gamma] for c in profile.curves])
    np.testing.assert_allclose(got, np.stack([GAIN, GAMMA], axis=1), atol=1e-6)
    assert profile.errors["held_out"]["max"] < 1e-6


def test_loaded_crt_without_a_grey_ramp_is_additive_and_says_so(loaded):
    d, xyz, d_test, xyz_test = loaded
    single = np.flatnonzero((d > 0).sum(axis=1) <= 1)
    white = np.array([[255.0, 255, 255]])
    d2 = np.vstack([d[single], white])
    x2 = np.vstack([xyz[single], simulate_loaded(white, seed=3)])
    additive = characterise_display(d2, x2, "gog", holdout=HoldOut(data=(d_test, xyz_test)))
    with_greys = characterise_display(d, xyz, "gog", holdout=HoldOut(data=(d_test, xyz_test)))
    assert np.all(additive.loading == 0)
    assert any("darker than the sum of its primaries" in n and "grey ramp" in n
               for n in additive.notes)
    assert with_greys.errors["held_out"]["max"] < 0.5 * additive.errors["held_out"]["max"]


@pytest.mark.parametrize("model", ["gog", "lut"])
def test_loaded_profile_inverse_and_json_round_trip(loaded, model, tmp_path):
    d, xyz, d_test, _ = loaded
    profile = fit_display(d, xyz, model)
    # Drives above every channel's cut-off (below it the curve is flat at 0: not invertible).
    lit = d_test[np.all(d_test >= 40, axis=1)]
    back, out = profile.inverse(profile.forward(lit))
    assert not out.any()
    np.testing.assert_allclose(back, lit, atol=1e-6)
    save_display_profile(profile, tmp_path / "p.json")
    again = load_display_profile(tmp_path / "p.json")
    np.testing.assert_allclose(again.loading, profile.loading)
    np.testing.assert_allclose(again.forward(d_test), profile.forward(d_test), rtol=1e-10)
