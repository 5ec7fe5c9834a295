"""The cached Jakob 2019 coefficient table against colour-science's exact per-colour fit."""

from __future__ import annotations

import colour
import numpy as np
import pytest

from showroom.synthesis import upsampling
from showroom.synthesis.reflectance import recover_reflectance
from showroom.synthesis.spectral import training_spectra

CMFS = colour.MSDS_CMFS["CIE 1964 10 Degree Standard Observer"]
D65 = colour.SDS_ILLUMINANTS["D65"]
A = colour.SDS_ILLUMINANTS["A"]


def _lab(sd, ill):
    xyz = colour.sd_to_XYZ(sd, CMFS, ill) / 100
    white = colour.sd_to_XYZ(ill, CMFS) / 100
    return colour.XYZ_to_Lab(xyz, colour.XYZ_to_xy(white))


@pytest.fixture(scope="module")
def samples():
    """XYZ under D65 (10°) of the ColorChecker (Ohta) and the 99 CIE 224:2017 samples."""
    sds = training_spectra("colorchecker") + training_spectra("cie2017")
    assert len(sds) == 24 + 99
    return np.array([colour.sd_to_XYZ(sd, CMFS, D65) / 100 for sd in sds])


def test_table_agrees_with_exact_fit_on_colorchecker_and_cie2017(samples):
    wl, values, source = upsampling.upsample_XYZ(samples, CMFS, D65)
    # The table's cube (BT.2020 adapted to D65) holds every one of these real surface colours.
    assert np.all(source == "table")
    worst = 0.0
    for xyz, v in zip(samples, values):
        table_sd = colour.SpectralDistribution(v, wl)
        fit_sd = colour.XYZ_to_sd(xyz, method="Jakob 2019", cmfs=CMFS, illuminant=D65)
        # Same colour under the recovery light, and the same spectrum: same colour under A.
        for ill in (D65, A):
            de = float(colour.delta_E(_lab(table_sd, ill), _lab(fit_sd, ill), method="CIE 2000"))
            worst = max(worst, de)
    assert worst < 0.05


def test_table_reaches_the_colour(samples):
    wl, values, _ = upsampling.upsample_XYZ(samples[:24], CMFS, D65)
    white = colour.XYZ_to_xy(colour.sd_to_XYZ(D65, CMFS) / 100)
    for xyz, v in zip(samples[:24], values):
        got = colour.sd_to_XYZ(colour.SpectralDistribution(v, wl), CMFS, D65) / 100
        de = colour.delta_E(colour.XYZ_to_Lab(got, white), colour.XYZ_to_Lab(xyz, white),
                            method="CIE 2000")
        assert de < 0.01


def test_colour_outside_the_cube_gets_the_exact_fit():
    # A cyan beyond BT.2020's green–blue edge (its RGB has a negative red): the table cannot
    # hold it, so the per-colour fit is used and gives colour-science's own answer.
    table = upsampling.spectral_table(CMFS, D65)
    xyz = np.array([0.10, 0.25, 0.35])
    rgb = table.XYZ_to_RGB @ xyz
    assert rgb.min() < 0
    wl, values, source = upsampling.upsample_XYZ(xyz, CMFS, D65)
    assert list(source) == ["fit"]
    fit = colour.XYZ_to_sd(xyz, method="Jakob 2019", cmfs=CMFS, illuminant=D65)
    np.testing.assert_allclose(values[0], fit.values, atol=1e-9)


def test_table_is_cached_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("SHOWROOM_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(upsampling, "_TABLES", {})
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    t1 = upsampling.spectral_table(cmfs, colour.SDS_ILLUMINANTS["D50"], size=6)
    assert t1.path is not None and t1.path.is_file() and t1.path.parent.parent == tmp_path
    stamp = t1.path.stat().st_mtime_ns
    monkeypatch.setattr(upsampling, "_TABLES", {})
    t2 = upsampling.spectral_table(cmfs, colour.SDS_ILLUMINANTS["D50"], size=6)
    assert t2.path == t1.path and t2.path.stat().st_mtime_ns == stamp  # read, not rebuilt
    np.testing.assert_array_equal(t1.lut.coefficients, t2.lut.coefficients)
    # A .coeff file colour-science itself reads.
    lut = colour.recovery.LUT3D_Jakob2019().read(t1.path)
    assert lut.size == 6


def test_scene_recovery_uses_the_table():
    # The scene path (lab:… dyes) gives the exact fit's spectrum, sampled every 5 nm.
    xyz = colour.Lab_to_XYZ([45.0, 20.0, -30.0],
                            colour.XYZ_to_xy(colour.sd_to_XYZ(D65, CMFS) / 100))
    spec = recover_reflectance(xyz, "D65", "10", name="t", warn=False)
    fit = colour.XYZ_to_sd(xyz, method="Jakob 2019", cmfs=CMFS, illuminant=D65)
    got = np.interp(spec.wavelengths, fit.wavelengths, fit.values)
    assert np.max(np.abs(np.asarray(spec.values) - got)) < 2e-3
