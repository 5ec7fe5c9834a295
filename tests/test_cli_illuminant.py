"""``showroom illuminant fit|apply|list`` end to end."""

import json
import subprocess
import sys

import colour
import numpy as np
import pytest

from showroom.app.cli import main
from showroom.io.images import Image, read_image, write_image


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "showroom", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


@pytest.fixture
def photo(tmp_path, textured):
    p = tmp_path / "photo.png"
    write_image(p, Image(textured), bit_depth="uint8")
    return p


def test_fit_writes_a_transform_and_reports_in_and_out_of_sample(tmp_path, capsys):
    out = tmp_path / "T.json"
    assert main(["illuminant", "fit", "--from", "D65", "--to", "A", "--training", "colorchecker",
                 "--device", "xyz", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "in sample (colorchecker, 24): ΔE94 mean 1.413" in text  # regression check (README: 1.41)
    assert "out of sample (cie2017, 99): ΔE94 mean 1.706" in text  # regression check (README: 1.71)
    data = json.loads(out.read_text())
    assert data["method"] == "3x3" and np.array(data["matrix"]).shape == (3, 3)
    assert data["errors"]["out_of_sample"]["training_set"] == "cie2017"


def test_fit_json_root_polynomial(capsys):
    assert main(["illuminant", "fit", "--to", "FL11", "--method", "root-polynomial", "--degree",
                 "2", "--training", "cie2017", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["device"] == "srgb" and len(data["terms"]) == 6
    assert data["errors"]["in_sample"]["n"] == 99 and data["errors"]["out_of_sample"]["n"] == 24
    assert data["output"] is None


def test_apply_identity_transform_reproduces_the_image(tmp_path, photo):
    # D65 → D65 fitted on exact pairs is the identity: the image comes back to the code value.
    t = tmp_path / "id.json"
    assert main(["illuminant", "fit", "--to", "D65", "-o", str(t)]) == 0
    out = tmp_path / "same.png"
    assert main(["illuminant", "apply", str(t), str(photo), "-o", str(out)]) == 0
    a, b = read_image(photo), read_image(out)
    assert b.rgb.dtype == np.uint8 and b.shape == a.shape
    assert np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max() <= 1


def test_apply_is_the_matrix_in_linear_light(tmp_path, photo, capsys):
    t = tmp_path / "a.json"
    assert main(["illuminant", "fit", "--to", "A", "-o", str(t)]) == 0
    capsys.readouterr()
    out = tmp_path / "under_A.png"
    assert main(["illuminant", "apply", str(t), str(photo), "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["pixels"] == 48 * 64
    m = np.array(json.loads(t.read_text())["matrix"])
    src = read_image(photo).rgb.astype(np.float64) / 255
    # IEC 61966-2-1 decoding and encoding, as colour-science implements them.
    lin = colour.cctf_decoding(src, function="sRGB") @ m.T
    want = colour.cctf_encoding(np.clip(lin, 0, None), function="sRGB")
    got = read_image(out).rgb.astype(np.float64) / 255
    assert np.abs(got - np.clip(want, 0, 1)).max() <= 0.5 / 255 + 1e-9
    # Under A with a D65 white balance the picture turns warm: mean R up, mean B down.
    assert got[..., 0].mean() > src[..., 0].mean() and got[..., 2].mean() < src[..., 2].mean()


def test_list(capsys):
    assert main(["illuminant", "list", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert "FL11" in info["illuminants"] and "srgb" in info["devices"]


@pytest.mark.parametrize("args, message", [
    (["fit", "--to", "D66"], "unknown illuminant 'D66'"),
    (["fit", "--to", "A", "--device", "rgb"], "unknown device 'rgb'"),
    (["fit", "--to", "A", "--training", "munsell"], "unknown training set 'munsell'"),
    (["fit", "--to", "A", "--method", "spectral"], "not a fitted transform"),
    (["fit", "--to", "A", "--method", "root-polynomial", "--degree", "7"], "degree must be 2 or 3"),
])
def test_fit_bad_input_exit_2_one_line(args, message, capsys):
    assert main(["illuminant", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_bad_input_through_the_entry_point_has_no_traceback():
    r = run_cli("illuminant", "fit", "--to", "D66")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.startswith("showroom illuminant: error: unknown illuminant 'D66'")


def test_singular_csv_training_exit_2(tmp_path, capsys):
    p = tmp_path / "pairs.csv"
    p.write_text("R,G,B,R2,G2,B2\n0.1,0.1,0.1,0.2,0.1,0.05\n0.2,0.2,0.2,0.4,0.2,0.1\n"
                 "0.3,0.3,0.3,0.6,0.3,0.15\n")
    assert main(["illuminant", "fit", "--to", "A", "--training", str(p), "-o",
                 str(tmp_path / "T.json")]) == 2
    err = capsys.readouterr().err
    assert "singular fit" in err and "not collinear" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "T.json").exists()


def test_apply_bad_inputs_exit_2_without_output(tmp_path, photo, capsys):
    xyz_t = tmp_path / "xyz.json"
    assert main(["illuminant", "fit", "--to", "A", "--device", "xyz", "-o", str(xyz_t)]) == 0
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "showroom illuminant transform", "method": "3x3", '
                   '"matrix": [[1, 0], [0, 1]]}')
    good = tmp_path / "good.json"
    assert main(["illuminant", "fit", "--to", "A", "-o", str(good)]) == 0
    out = tmp_path / "o.png"
    cases = [
        ([xyz_t, photo, "-o", out], "device xyz"),
        ([bad, photo, "-o", out], "matrix must be 3×3"),
        ([good, tmp_path / "missing.png", "-o", out], "no such file"),
        ([good, photo, "-o", photo], "overwrite an input"),
    ]
    capsys.readouterr()
    for args, message in cases:
        assert main(["illuminant", "apply", *map(str, args)]) == 2, args
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_predict_prints_the_likely_range_beside_the_3x3(tmp_path, capsys):
    # CIE 13.3 TCS09 (a strong red, not a training spectrum of the what-if model) as a file.
    sd = colour.quality.datasets.SDS_TCS["CIE 1995"]["TCS09"]
    spectrum = tmp_path / "tcs09.csv"
    spectrum.write_text("wavelength,reflectance\n" + "".join(
        f"{w:g},{v:.6f}\n" for w, v in zip(sd.wavelengths, sd.values)))
    assert main(["illuminant", "predict", "lab:50,40,20", f"spectrum:{spectrum}",
                 "--to", "A"]) == 0
    out = capsys.readouterr().out
    assert out.count("likely within ±") == 2 and out.count("3x3 T_L (ColorChecker)") == 2
    assert "the measured reflectance gives" in out
    assert main(["illuminant", "predict", "lab:50,40,20", "--to", "FL11", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["predictions"][0]
    assert row["target"] == "FL11" and 0 < row["radius_dE00_95"] < 10


@pytest.mark.parametrize("args, words", [
    (["lab:50,40,20", "--to", "TL84-ish"], "unknown illuminant"),
    (["mean", "--to", "A"], "give a colour"),
    (["lab:50,40", "--to", "A"], "lab"),
])
def test_predict_bad_input_is_one_line(args, words, capsys):
    assert main(["illuminant", "predict", *args]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
