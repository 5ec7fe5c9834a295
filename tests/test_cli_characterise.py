"""``showroom characterise display|apply|camera``, ``compare --camera`` and ``--display`` (soft
proof) in ``recolour`` and ``transfer``, through the real entry point."""

from __future__ import annotations

import json

import colour
import numpy as np
import pytest
from conftest import shared_file
from test_camera import PHOTO_CORNERS
from test_display import (
    GAIN,
    GAMMA,
    OFFSET,
    lcd_scalars,
    protocol,
    simulate,
    write_csv,
)

from showroom.app.cli import main
from showroom.characterisation.display_profile import load_display_profile
from showroom.io.images import Image, read_image, write_image


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture
def measurements(tmp_path):
    d = protocol()
    return write_csv(tmp_path / "crt.csv", d, simulate(d))


@pytest.fixture
def profile_path(tmp_path, measurements, capsys):
    out = tmp_path / "display.json"
    assert main(["characterise", "display", str(measurements), "-o", str(out)]) == 0
    capsys.readouterr()
    return out


# --- display ----------------------------------------------------------------------------------


def test_display_fit_prints_held_out_errors(measurements, tmp_path, capsys):
    out = tmp_path / "display.json"
    rc, text, err = _run(capsys, "characterise", "display", measurements, "--model", "gog",
                         "-o", out)
    assert rc == 0, err
    data = json.loads(out.read_text())
    assert data["format"] == "showroom display profile" and data["bit_depth"] == 8
    p = data["parameters"]
    np.testing.assert_allclose(p["gain"], GAIN, atol=0.02)
    np.testing.assert_allclose(p["offset"], OFFSET, atol=0.02)
    np.testing.assert_allclose(p["gamma"], GAMMA, atol=0.06)
    held = data["errors"]["held_out"]
    assert "ΔE00 held out (43 patches: 12 ramp, 31 mixture)" in text
    assert f"mean {held['mean']:.3f}" in text and f"max {held['max']:.3f}" in text
    assert held["mean"] < 0.5


def test_display_holdout_file_and_lut(tmp_path, capsys):
    d = protocol()
    train = write_csv(tmp_path / "a.csv", d, simulate(d, scalars=lcd_scalars, seed=1))
    test = write_csv(tmp_path / "b.csv", protocol(steps=9, mixtures=20, seed=9),
                     simulate(protocol(steps=9, mixtures=20, seed=9), scalars=lcd_scalars,
                              seed=2))
    out = tmp_path / "lcd.json"
    rc, text, err = _run(capsys, "characterise", "display", train, "--model", "lut",
                         "--holdout-file", test, "-o", out, "--json")
    assert rc == 0, err
    data = json.loads(text)
    assert data["model"] == "lut"
    assert data["errors"]["held_out"]["selection"] == "a separate measurement file"
    assert data["errors"]["held_out"]["patches"] == 3 + 3 * 8 + 21
    assert data["errors"]["held_out"]["mean"] < 0.6


def test_apply_forward_and_inverse(profile_path, tmp_path, capsys):
    patches = tmp_path / "patches.csv"
    patches.write_text("SAMPLE_ID,R,G,B\nw,255,255,255\ngrey,128,128,128\nred,200,30,40\n")
    xyz_csv = tmp_path / "xyz.csv"
    rc, text, err = _run(capsys, "characterise", "apply", profile_path, patches, "-o", xyz_csv)
    assert rc == 0, err
    lines = xyz_csv.read_text().splitlines()
    assert lines[0] == "SAMPLE_ID,R,G,B,X,Y,Z" and lines[1].startswith("w,255,255,255,")
    profile = load_display_profile(profile_path)
    xyz = np.array([[float(v) for v in ln.split(",")[4:]] for ln in lines[1:]])
    np.testing.assert_allclose(xyz[0], profile.white, rtol=1e-5)
    # Back: X,Y,Z → R,G,B gives the drive values again; a colour twice as bright as the white
    # is out of gamut.
    with open(xyz_csv, "a") as fh:
        fh.write(f"bright,0,0,0,{2 * xyz[0, 0]},{2 * xyz[0, 1]},{2 * xyz[0, 2]}\n")
    rgb_csv = tmp_path / "rgb.csv"
    rc, text, err = _run(capsys, "characterise", "apply", profile_path, xyz_csv, "-o", rgb_csv,
                         "--inverse")
    assert rc == 0, err
    rows = [ln.split(",") for ln in rgb_csv.read_text().splitlines()]
    assert rows[0] == ["SAMPLE_ID", "X", "Y", "Z", "R", "G", "B", "out_of_gamut"]
    back = np.array([[float(v) for v in r[4:7]] for r in rows[1:4]])
    np.testing.assert_allclose(back, [[255] * 3, [128] * 3, [200, 30, 40]], atol=1e-3)
    assert [r[-1] for r in rows[1:]] == ["0", "0", "0", "1"]
    assert "1 outside the display's gamut" in text


@pytest.mark.parametrize("content, message", [
    ("R,G,B,X,Y\n0,0,0,1,1\n", "missing column(s) Z"),
    ("R,G,B,X,Y,Z\n0,0,0,1,1,nan\n", "line 2: Z is nan"),
    ("R,G,B,X,Y,Z\n0,0,0,1,1,1\n255,0,0,40,20,2\n0,255,0,30,60,10\n0,0,255,20,10,90\n",
     "too few patches"),
    ("R,G,B,X,Y,Z\n0,0,0,1,1,1\nfoo,0,0,1,1,1\n", "line 3: R is 'foo'"),
])
def test_display_bad_measurements(tmp_path, capsys, content, message):
    path = tmp_path / "m.csv"
    path.write_text(content)
    out = tmp_path / "display.json"
    rc, text, err = _run(capsys, "characterise", "display", path, "-o", out)
    assert rc == 2 and message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob(".display*"))


def test_display_non_monotonic_ramp_exits_2(tmp_path, capsys):
    d = protocol()
    xyz = simulate(d)
    g = np.flatnonzero((d[:, 1] == 120) & (d[:, 0] == 0) & (d[:, 2] == 0))
    xyz[g] *= 0.3
    path = write_csv(tmp_path / "m.csv", d, xyz)
    out = tmp_path / "display.json"
    rc, _, err = _run(capsys, "characterise", "display", path, "-o", out, "--model", "lut")
    assert rc == 2 and "not monotonic" in err and not out.exists()
    rc, _, err = _run(capsys, "characterise", "display", path, "-o", out, "--model", "crt")
    assert rc == 2 and "choose one of: gog, lut" in err
    rc, _, err = _run(capsys, "characterise", "display", path, "-o", path)
    assert rc == 2 and "overwrite an input" in err


# --- camera -----------------------------------------------------------------------------------


def test_camera_on_the_real_photograph_and_compare(tmp_path, capsys):
    photo = shared_file("colorchecker-photos", "below_fishbox.jpg")
    photo2 = shared_file("colorchecker-photos", "below_fishbox2.jpg")
    out = tmp_path / "camera.json"
    rc, text, err = _run(capsys, "characterise", "camera", photo, "--corners", PHOTO_CORNERS,
                         "--model", "root-polynomial", "-o", out)
    assert rc == 0, err
    data = json.loads(out.read_text())
    assert data["format"] == "showroom camera model" and len(data["terms"]) == 6
    e = data["errors"]
    assert f"mean {e['training']['mean']:.3f}" in text and "leave-one-out" in text
    assert e["leave_one_out"]["mean"] >= e["training"]["mean"]
    assert e["chart"]["luminance_rank_correlation"] > 0.95
    # The two photographs are one exposure saved twice (mean difference 0.17 code values): in
    # the camera's CIELAB they agree closely, and a photograph agrees with itself exactly.
    crop = tmp_path / "a.png"
    crop2 = tmp_path / "b.png"
    a, b = read_image(photo), read_image(photo2)
    write_image(crop, a.rgb[950:1230, 1300:1730])
    write_image(crop2, b.rgb[950:1230, 1300:1730])
    rc, text, err = _run(capsys, "compare", crop, crop2, "--camera", out, "--json")
    assert rc == 0, err
    rep = json.loads(text)
    assert rep["camera"] == str(out) and "camera model" in rep["lab_reference"]
    # Measured: 0.78 (0.59 through plain sRGB: the model stretches the dark chart body, where
    # the recompression differs most).
    assert rep["dE00"]["mean"] < 1.0
    rc, text, _ = _run(capsys, "compare", crop, crop, "--camera", out, "--json")
    assert json.loads(text)["dE00"]["max"] == pytest.approx(0, abs=1e-6)


def test_compare_camera_is_ciede2000_of_the_models_cielab(tmp_path, capsys):
    # A camera model written by hand; compare --camera must give colour-science's CIEDE2000
    # between the two images' XYZ = M·RGB (linear RGB of the files), Lab relative to D50.
    m = np.array([[0.45, 0.35, 0.15], [0.22, 0.72, 0.06], [0.02, 0.12, 0.75]])
    d50 = [0.3457, 0.3585]
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({"format": "showroom camera model", "model": "3x3",
                               "matrix": m.tolist(), "white_xy": d50}))
    rng = np.random.default_rng(5)
    a = rng.integers(20, 236, (12, 16, 3)).astype(np.uint8)
    b = np.clip(a.astype(int) + rng.integers(-8, 9, a.shape), 0, 255).astype(np.uint8)
    pa, pb = tmp_path / "a.png", tmp_path / "b.png"
    write_image(pa, a)
    write_image(pb, b)
    rc, text, err = _run(capsys, "compare", pa, pb, "--camera", cam, "--json")
    assert rc == 0, err
    rep = json.loads(text)
    lab = [colour.XYZ_to_Lab(colour.cctf_decoding(x / 255.0, "sRGB") @ m.T, d50) for x in (a, b)]
    dE = colour.delta_E(*lab, method="CIE 2000")
    assert rep["dE00"]["mean"] == pytest.approx(dE.mean(), rel=1e-6)
    assert rep["dE00"]["max"] == pytest.approx(dE.max(), rel=1e-6)
    assert rep["dE76"]["mean"] == pytest.approx(colour.delta_E(*lab, method="CIE 1976").mean(),
                                                rel=1e-6)


def test_camera_chart_not_found(tmp_path, capsys):
    photo = shared_file("colorchecker-photos", "below_fishbox.jpg")
    out = tmp_path / "camera.json"
    corners = [float(v) for v in PHOTO_CORNERS.split(",")]
    outside = ",".join(str(v + 2000) if i % 2 == 0 else str(v) for i, v in enumerate(corners))
    rotated = ",".join(str(v) for v in corners[4:] + corners[:4])
    for c, message in ((outside, "outside the 2879x1294 image"), (rotated, "lightness order")):
        rc, _, err = _run(capsys, "characterise", "camera", photo, "--corners", c, "-o", out)
        assert rc == 2 and message in err and "chart not found" in err
        assert len(err.strip().splitlines()) == 1
        assert not out.exists()
    rc, _, err = _run(capsys, "characterise", "camera", photo, "--corners", "1,2,3", "-o", out)
    assert rc == 2 and "eight" in err


# --- soft proof: --display --------------------------------------------------------------------


def test_recolour_display_writes_drive_values(profile_path, tmp_path, capsys, textured):
    img = np.zeros((48, 64, 3))
    img[:, :32] = textured[:, :32]
    img[:, 32:48] = 128 / 255.0  # a mid grey, outside the mask: copied, then encoded
    img[:, 48:] = 1.0  # white
    src = tmp_path / "fabric.png"
    write_image(src, Image(img), bit_depth="uint8")
    mask = np.zeros((48, 64, 3))
    mask[:, :32] = 1
    mpath = tmp_path / "mask.png"
    write_image(mpath, mask, bit_depth="uint8")
    plain, proof = tmp_path / "plain.png", tmp_path / "proof.png"
    args = ["recolour", src, "--target", "lab:40,30,20", "--mask", mpath, "-m", "additive"]
    assert _run(capsys, *args, "-o", plain)[0] == 0
    rc, text, err = _run(capsys, *args, "-o", proof, "--display", profile_path, "--json")
    assert rc == 0, err
    rep = json.loads(text)
    assert rep["display"]["profile"] == str(profile_path)
    assert any("drive values" in n for n in rep["notes"])
    profile = load_display_profile(profile_path)
    out = read_image(proof).rgb.astype(float)
    # White is the display's white; the sRGB grey keeps its CIELAB lightness (colour-science's
    # L* of sRGB 128) and shows neutral on the display.
    np.testing.assert_array_equal(out[:, 48:], 255)
    lab_grey = profile.drive_to_Lab(out[0, 40])
    cs = colour.RGB_COLOURSPACES["sRGB"]
    l_srgb = colour.XYZ_to_Lab(colour.RGB_to_XYZ(np.full(3, 128 / 255), cs,
                                                 apply_cctf_decoding=True), cs.whitepoint)[0]
    assert lab_grey[0] == pytest.approx(l_srgb, abs=0.4)  # 8-bit drive quantisation
    assert np.hypot(*lab_grey[1:]) < 0.8
    # The recoloured pixels: the plain output's colours, re-encoded for the display.
    plain_lin = read_image(plain).linear_rgb()
    drive, _ = profile.linear_srgb_to_drive(plain_lin[:, :32])
    assert np.abs(out[:, :32] - np.rint(drive)).max() <= 1


def test_transfer_display(profile_path, tmp_path, capsys):
    from showroom.colour.encoding import srgb_encode
    from test_separation import V_S, build, sphere

    alpha, beta, on = sphere(32, 40)
    img = build(alpha, beta)
    img[2:8, 2:8] = V_S
    src = tmp_path / "cup.png"
    write_image(src, Image(srgb_encode(img)), bit_depth="uint16")
    plain, proof = tmp_path / "plain.png", tmp_path / "proof.png"
    args = ["transfer", src, "--body", "srgb:0.1,0.2,0.6", "--white-box", "2,2,8,8"]
    assert _run(capsys, *args, "-o", plain)[0] == 0
    rc, text, err = _run(capsys, *args, "-o", proof, "--display", profile_path, "--json")
    assert rc == 0, err
    rep = json.loads(text)
    assert "display" in rep and any("drive values" in n for n in rep["notes"])
    profile = load_display_profile(profile_path)
    res = read_image(proof)
    assert res.rgb.dtype == np.uint16
    drive, _ = profile.linear_srgb_to_drive(read_image(plain).linear_rgb())
    # Against the plain output re-encoded: within its 16-bit quantisation, amplified by the
    # display's curve near black.
    np.testing.assert_allclose(res.rgb / 65535.0, drive / 255.0, atol=5e-4)
    rc, _, err = _run(capsys, *args, "-o", tmp_path / "x.png", "--display", tmp_path / "no.json")
    assert rc == 2 and "no such file" in err
