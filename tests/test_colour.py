"""Colour core against colour-science and published reference values."""

import numpy as np
import pytest

import colour
from showroom.colour.cie import OBSERVER_10, OBSERVER_2, VISIBLE_1NM
from showroom.colour.difference import delta_E
from showroom.colour.encoding import srgb_decode, srgb_encode
from showroom.colour.spaces import linear_srgb_to_XYZ, srgb_to_Lab
from showroom.colour.spectral import XYZ_1nm, luminance_weight
from showroom.io.targets import parse_target
from showroom.errors import InputError


def test_srgb_transfer_matches_colour_science(rng):
    v = rng.random((2, 3, 3))
    np.testing.assert_allclose(srgb_decode(v), colour.cctf_decoding(v, "sRGB"), atol=1e-12)
    np.testing.assert_allclose(srgb_encode(v), colour.cctf_encoding(v, "sRGB"), atol=1e-12)
    np.testing.assert_allclose(srgb_encode(srgb_decode(v)), v, atol=1e-12)


def test_srgb_primaries_and_white_in_lab():
    # IEC 61966-2-1: sRGB red is XYZ (0.4124, 0.2126, 0.0193); its CIELAB (D65) is (53.24, 80.09, 67.20).
    np.testing.assert_allclose(linear_srgb_to_XYZ([1, 0, 0]), [0.4124, 0.2126, 0.0193], atol=2e-4)
    # (The standard's 4-digit matrix and colour-science's matrix derived from the primaries differ
    # by ~0.03 in a* and b*.)
    np.testing.assert_allclose(srgb_to_Lab([1.0, 0, 0]), [53.24, 80.09, 67.20], atol=0.04)
    np.testing.assert_allclose(srgb_to_Lab([1.0, 1.0, 1.0]), [100, 0, 0], atol=1e-6)


def test_conversions_keep_leading_shape_and_do_not_modify(rng):
    v = rng.random((2, 3, 3))
    before = v.copy()
    assert srgb_to_Lab(v).shape == (2, 3, 3)
    assert srgb_to_Lab(v.reshape(6, 3)).shape == (6, 3)
    np.testing.assert_array_equal(v, before)


# Sharma, Wu & Dalal (2005), "The CIEDE2000 colour-difference formula: implementation notes",
# Table 1: pairs 1, 7, 17, 19 and 25.
SHARMA = [
    ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
    ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
    ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
    ((50.0, 2.5, 0.0), (50.0, 3.1736, 0.5854), 1.0000),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
]


@pytest.mark.parametrize("a,b,expected", SHARMA)
def test_ciede2000_sharma_2005(a, b, expected):
    assert delta_E(a, b, "00") == pytest.approx(expected, abs=1e-4)


def test_delta_e_family_against_colour_science(rng):
    a = rng.random((6, 3)) * [100, 80, 80] - [0, 40, 40]
    b = a + rng.normal(0, 2, (6, 3))
    np.testing.assert_allclose(delta_E(a, b, "76"), np.linalg.norm(a - b, axis=-1))
    np.testing.assert_allclose(delta_E(a, b, "94"), colour.delta_E(a, b, "CIE 1994"))
    np.testing.assert_allclose(
        delta_E(a, b, "94t"), colour.delta_E(a, b, "CIE 1994", textiles=True)
    )
    np.testing.assert_allclose(delta_E(a, b, "cmc", l=1, c=1), colour.delta_E(a, b, "CMC", l=1))
    with pytest.raises(InputError, match="choose one of"):
        delta_E(a, b, "CIE 2042")


def test_lab_target_round_trips_to_srgb_red():
    t = parse_target("lab:53.2408,80.0925,67.2032,D65,2")
    np.testing.assert_allclose(t.srgb(), [1, 0, 0], atol=2e-3)  # the 4-digit matrix, as above
    assert t.in_srgb_gamut(tolerance=1e-3)


def test_lab_target_defaults_are_textile():
    t = parse_target("lab:50,10,-20")
    assert t.illuminant == "D65" and t.observer == OBSERVER_10
    # The same Lab under the 2° white maps to a slightly different sRGB; both convert exactly back.
    xyz = colour.Lab_to_XYZ([50, 10, -20], colour.CCS_ILLUMINANTS[OBSERVER_10]["D65"])
    np.testing.assert_allclose(t.XYZ(), xyz, atol=1e-12)


def test_lch_hex_and_srgb_targets():
    lch = parse_target("lch:50,30,90")
    np.testing.assert_allclose(lch.Lab, [50, 0, 30], atol=1e-9)
    np.testing.assert_allclose(parse_target("#ff8000").srgb(), [1, 128 / 255, 0])
    np.testing.assert_allclose(parse_target("srgb:255,128,0").srgb(), [1, 128 / 255, 0])
    np.testing.assert_allclose(parse_target("srgb:1.0,0.5,0").srgb(), [1, 0.5, 0])
    assert parse_target("mean").is_mean


def test_target_out_of_gamut_is_reported_not_fatal():
    t = parse_target("lab:50,120,0")
    assert not t.in_srgb_gamut()
    assert t.describe()["in_srgb_gamut"] is False


@pytest.mark.parametrize(
    "text",
    ["lab:50,10", "lab:x,1,2", "lab:150,0,0", "lch:50,-3,10", "cmyk:1,2,3,4", "#12345",
     "srgb:300,0,0", "lab:50,0,0,D99", "lab:50,0,0,D65,7", "teal", "lab:nan,0,0"],
)
def test_bad_targets_raise_one_line(text):
    with pytest.raises(InputError) as err:
        parse_target(text)
    assert "\n" not in str(err.value)


def _colorchecker_sd(name="dark skin"):
    return colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"][name]


def test_spectrum_target_csv_and_cgats(tmp_path):
    sd = _colorchecker_sd().copy().align(colour.SpectralShape(380, 780, 10))
    wl, v = sd.wavelengths, sd.values
    csv_path = tmp_path / "dye.csv"
    csv_path.write_text("wavelength,reflectance\n" + "".join(f"{w:g},{r:.6f}\n" for w, r in zip(wl, v)))
    cmfs = colour.MSDS_CMFS[OBSERVER_10]
    xyz = colour.sd_to_XYZ(sd, cmfs, colour.SDS_ILLUMINANTS["D65"]) / 100
    expected = colour.XYZ_to_Lab(xyz, colour.CCS_ILLUMINANTS[OBSERVER_10]["D65"])
    t = parse_target(f"spectrum:{csv_path}")
    np.testing.assert_allclose(t.Lab, expected, atol=0.02)
    # CGATS.17 as a spectrophotometer exports it, in percent.
    fields = " ".join(f"SPECTRAL_NM{int(w)}" for w in wl)
    cg = tmp_path / "dye.cgats"
    cg.write_text(
        "CGATS.17\nNUMBER_OF_FIELDS " + str(len(wl) + 1) + "\nBEGIN_DATA_FORMAT\nSAMPLE_ID " + fields
        + "\nEND_DATA_FORMAT\nNUMBER_OF_SETS 1\nBEGIN_DATA\n1 "
        + " ".join(f"{100 * r:.4f}" for r in v) + "\nEND_DATA\n"
    )
    t2 = parse_target(f"spectrum:{cg}")
    np.testing.assert_allclose(t2.Lab, expected, atol=0.02)


def test_bad_spectra(tmp_path):
    p = tmp_path / "nan.csv"
    p.write_text("400,0.5\n500,nan\n600,0.4\n")
    with pytest.raises(InputError, match="NaN"):
        parse_target(f"spectrum:{p}")
    p.write_text("300,0.5\n500,0.4\n600,0.4\n")
    with pytest.raises(InputError, match="outside"):
        parse_target(f"spectrum:{p}")
    with pytest.raises(InputError, match="no such"):
        parse_target(f"spectrum:{tmp_path / 'missing.csv'}")


# --- spectral integration (the package's one owner) ---------------------------------------------


@pytest.mark.parametrize("observer", [OBSERVER_2, OBSERVER_10])
@pytest.mark.parametrize("illuminant", ["D65", "A", "FL11"])
def test_XYZ_1nm_is_colour_sciences_integration(illuminant, observer):
    # colour-science's sd_to_XYZ(method="Integration") is CIE 15:2004 eq. 7.1-7.3 as a sum.
    grid = VISIBLE_1NM
    ill = colour.SDS_ILLUMINANTS[illuminant].copy().align(colour.SpectralShape(360, 830, 1))
    patch = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["blue"].copy().align(
        colour.SpectralShape(360, 830, 1))
    cmfs = colour.MSDS_CMFS[observer]
    for sd in (patch, colour.SpectralDistribution(np.ones_like(grid), grid)):
        ref = colour.sd_to_XYZ(sd, cmfs, ill, method="Integration") / 100
        np.testing.assert_allclose(XYZ_1nm(sd.values, ill.values, observer), ref, rtol=1e-12)
    stack = np.stack([patch.values, np.ones_like(grid)])
    assert XYZ_1nm(stack, ill.values, observer).shape == (2, 3)
    with pytest.raises(InputError, match="emits nothing"):
        XYZ_1nm(patch.values, np.zeros_like(grid), observer)


def test_luminance_weight_rules_against_numpy():
    # The two 1 nm rules against numpy's own sum and trapezoid over the CIE 1931 ȳ table.
    cmfs = colour.MSDS_CMFS[OBSERVER_2]
    ybar = cmfs.values[:, 1]
    assert cmfs.wavelengths[0] == 360 and cmfs.wavelengths[-1] == 830
    s = colour.SDS_ILLUMINANTS["FL11"].copy().align(colour.SpectralShape(360, 830, 1)).values
    trapz = getattr(np, "trapezoid", None) or np.trapz
    assert luminance_weight(s) == pytest.approx(np.sum(s * ybar) / np.sum(ybar), rel=1e-14)
    assert luminance_weight(s, rule="trapezoid") == pytest.approx(
        trapz(s * ybar, cmfs.wavelengths) / trapz(ybar, cmfs.wavelengths), rel=1e-14)
    # The rules differ only in the half weights at 360 and 830 nm, where ȳ < 4e-6.
    assert abs(luminance_weight(s) / luminance_weight(s, rule="trapezoid") - 1) < 5e-8
    assert luminance_weight(lambda w: np.full_like(w, 2.5)) == pytest.approx(2.5, rel=1e-14)
    with pytest.raises(InputError, match="unknown integration rule"):
        luminance_weight(s, rule="simpson")
