"""``showroom separate`` and ``showroom transfer`` end to end, through the real entry point."""

import json
import subprocess
import sys

import numpy as np
import pytest

from showroom.app.cli import main
from showroom.colour.encoding import srgb_decode
from showroom.io.images import Image, read_image, write_image
from test_separation import V_B, V_S, build, sphere


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "showroom", *map(str, args)],
                          capture_output=True, text=True)


@pytest.fixture
def scene():
    """A dyed sphere with a highlight and a white card at (2, 2)-(12, 12), as linear values."""
    alpha, beta, on = sphere(48, 64)
    img = build(alpha, beta)
    img[2:12, 2:12] = V_S
    return img, alpha, beta, on


@pytest.fixture
def files(tmp_path, scene):
    img, alpha, beta, on = scene
    exr = tmp_path / "cup.exr"
    write_image(exr, Image(img.astype(np.float32), encoding="linear", assumed=False),
                bit_depth="float")
    png = tmp_path / "cup.png"
    from showroom.colour.encoding import srgb_encode

    write_image(png, Image(srgb_encode(img)), bit_depth="uint16")
    mask = tmp_path / "mask.png"
    write_image(mask, np.repeat(on[..., None], 3, -1).astype(float), bit_depth="uint8")
    return {"exr": exr, "png": png, "mask": mask, "dir": tmp_path}


def test_separate_json_and_plots(files, scene, capsys):
    _, alpha, beta, on = scene
    plots = files["dir"] / "plots"
    assert main(["separate", str(files["exr"]), "--mask", str(files["mask"]), "--white-box",
                 "2,2,12,12", "--json", "--plots", str(plots)]) == 0
    d = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(d["illuminant"]["V_S"], V_S, atol=1e-6)  # float32 file
    assert "white patch" in d["illuminant"]["method"]
    r = d["regions"][0]
    np.testing.assert_allclose(r["V_B"], V_B, atol=1e-6)
    assert r["eta21"] == pytest.approx(0.6, abs=1e-5) and r["eta31"] == pytest.approx(0.4, abs=1e-5)
    names = sorted(p.name for p in plots.iterdir())
    assert names == ["alpha.exr", "alpha.png", "beta.exr", "beta.png", "body_scatter.png",
                     "separation.json"]
    import OpenImageIO as oiio  # the maps have one channel each: read them as stored

    a = np.asarray(oiio.ImageBuf(str(plots / "alpha.exr")).get_pixels())[..., 0]
    b = np.asarray(oiio.ImageBuf(str(plots / "beta.exr")).get_pixels())[..., 0]
    np.testing.assert_allclose(a[on], alpha[on], atol=1e-5)
    np.testing.assert_allclose(b[on], beta[on], atol=1e-5)
    assert json.loads((plots / "separation.json").read_text())["regions"][0]["R_B_pixels"] > 0


def test_separate_text_and_estimates(files, capsys):
    for extra in (["--illuminant-colour", "0.9,0.85,0.8"], ["--estimate", "max-rgb"], []):
        assert main(["separate", str(files["png"]), "--mask", str(files["mask"]), *extra]) == 0
        out = capsys.readouterr().out
        assert "V_B = (" in out and "η21" in out
    from showroom.synthesis.illuminant_colour import DEFAULT_ESTIMATE

    assert f"estimate: {DEFAULT_ESTIMATE}" in out  # the default estimate is named


def test_transfer_to_a_colour_keeps_encoding_depth_and_outside(files, scene, capsys):
    _, alpha, beta, on = scene
    out = files["dir"] / "blue.png"
    assert main(["transfer", str(files["png"]), "-o", str(out), "--body", "srgb:0.1,0.2,0.6",
                 "--mask", str(files["mask"]), "--white-box", "2,2,12,12", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    src, res = read_image(files["png"]), read_image(out)
    assert res.rgb.dtype == np.uint16 and res.encoding == "srgb"
    np.testing.assert_array_equal(res.rgb[~on], src.rgb[~on])
    # The body colour c (linear) as V_S shows it on the brightest body pixel, scaled by α/α_R.
    c = srgb_decode(np.array([0.1, 0.2, 0.6]))
    vs = np.asarray(rep["source"]["illuminant"]["V_S"])
    c_scene = c * vs / (vs @ [0.2126, 0.7152, 0.0722])
    alpha_R = rep["source"]["regions"][0]["alpha_R"]
    expected = alpha[..., None] / alpha_R * c_scene + beta[..., None] * vs
    ok = on & (expected.max(-1) < 1)
    np.testing.assert_allclose(res.linear_rgb()[ok], expected[ok], atol=2e-4)
    assert rep["region_pixels"] == on.sum()


def test_transfer_body_from_another_image(files, scene, tmp_path, capsys):
    _, alpha, beta, on = scene
    vb2 = np.array([0.2, 0.3, 0.5])
    tgt = build(alpha, beta, vb=vb2)
    tpath = tmp_path / "target.tif"
    write_image(tpath, Image(tgt.astype(np.float32), encoding="linear", assumed=False),
                bit_depth="float")
    out = tmp_path / "out.exr"
    assert main(["transfer", str(files["exr"]), "-o", str(out), "--body-from", str(tpath),
                 "--mask", str(files["mask"]), "--target-mask", str(files["mask"]),
                 "--illuminant-colour", "0.9,0.85,0.8", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    res = read_image(out).linear_rgb()
    a1 = rep["source"]["regions"][0]["alpha_R"]
    a2 = rep["target"]["regions"][0]["alpha_R"]
    expected = alpha[..., None] * (a2 / a1) * vb2 + beta[..., None] * V_S
    np.testing.assert_allclose(res[on], expected[on], atol=1e-5)


def test_transfer_several_regions(tmp_path, capsys):
    alpha, beta, on = sphere(48, 64)
    xx = np.mgrid[:48, :64][1]
    left = on & (xx < 32)
    vb_r = np.array([0.15, 0.35, 0.5])
    img = np.where(left[..., None], build(alpha, beta), build(alpha, beta, vb=vb_r))
    src = tmp_path / "two.exr"
    write_image(src, Image(img.astype(np.float32), encoding="linear", assumed=False),
                bit_depth="float")
    masks = []
    for name, m in (("l.png", left), ("r.png", on & ~left)):
        write_image(tmp_path / name, np.repeat(m[..., None], 3, -1).astype(float),
                    bit_depth="uint8")
        masks.append(str(tmp_path / name))
    out = tmp_path / "o.exr"
    assert main(["transfer", str(src), "-o", str(out), "--regions", *masks, "--body", "#aa3322",
                 "--body", "#2233aa", "--illuminant-colour", "0.9,0.85,0.8", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert len(rep["source"]["regions"]) == 2
    np.testing.assert_allclose(rep["source"]["regions"][1]["V_B"], vb_r, atol=1e-6)
    mask = tmp_path / "m.png"
    write_image(mask, np.repeat(on[..., None], 3, -1).astype(float), bit_depth="uint8")
    out2 = tmp_path / "auto.exr"
    assert main(["transfer", str(src), "-o", str(out2), "--mask", str(mask), "--regions", "auto",
                 "--body", "#aa3322", "--illuminant-colour", "0.9,0.85,0.8", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["segmentation"]["k"] == 2


@pytest.mark.parametrize(
    "args,message",
    [
        (["separate", "{exr}", "--white-box", "20,20,40,40", "--illuminant-colour", "1,1,1"],
         "not allowed with"),
        (["separate", "{exr}", "--white-box", "60,40,90,60"], "outside"),
        (["separate", "{clipped}", "--white-box", "2,2,12,12"], "clipped in all 100"),
        (["separate", "{grey}", "--illuminant-colour", "0.9,0.85,0.8"], "no body-colour pixels"),
        (["separate", "{exr}", "--estimate", "magic"], "choose one of"),
        (["separate", "{nan}"], "NaN"),
        (["separate", "{missing}"], "no such file"),
        (["transfer", "{exr}", "-o", "{out}", "--body", "lab:1,2"], "expected 3 numbers"),
        (["transfer", "{exr}", "-o", "{exr}", "--body", "#808080"], "overwrite"),
        (["transfer", "{exr}", "-o", "{out}", "--body", "#808080", "--body", "#102030"],
         "2 --body colours for 1 regions"),
        (["transfer", "{exr}", "-o", "{out}", "--body-from", "{grey}", "--illuminant-colour",
          "0.9,0.85,0.8"], "grey.exr: no body-colour pixels"),
        (["transfer", "{exr}", "-o", "{out}", "--body", "mean"], "--body-from"),
    ],
)
def test_bad_input_exits_2_with_one_line(files, scene, args, message):
    img, alpha, beta, on = scene
    d = files["dir"]
    clipped = img.copy()
    clipped[2:12, 2:12] = 1.0
    grey = build(alpha, beta, vb=V_S / V_S.sum())
    nan = img.astype(np.float32)
    nan[5, 5] = np.nan
    for name, arr in (("clipped", clipped), ("grey", grey), ("nan", nan)):
        write_image(d / f"{name}.exr", Image(arr.astype(np.float32), encoding="linear",
                                             assumed=False), bit_depth="float")
    subst = {"{exr}": files["exr"], "{out}": d / "never.png", "{clipped}": d / "clipped.exr",
             "{grey}": d / "grey.exr", "{nan}": d / "nan.exr", "{missing}": d / "none.png"}
    before = files["exr"].read_bytes()
    r = run_cli(*[subst.get(a, a) for a in args])
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (d / "never.png").exists()
    assert files["exr"].read_bytes() == before


def _illuminant_api():
    from showroom.synthesis import illuminant  # part of the package: a failure here is a bug

    return illuminant


def test_transfer_to_another_illuminant(files, scene, tmp_path, capsys):
    mod = _illuminant_api()
    _, alpha, beta, on = scene
    out = tmp_path / "a.exr"
    assert main(["transfer", str(files["exr"]), "-o", str(out), "--body", "lab:50,20,-30",
                 "--mask", str(files["mask"]), "--illuminant-colour", "0.9,0.85,0.8",
                 "--to", "A", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert "transform D65 → A" in rep["illuminant_route"]
    plain = tmp_path / "d65.exr"
    assert main(["transfer", str(files["exr"]), "-o", str(plain), "--body", "lab:50,20,-30",
                 "--mask", str(files["mask"]), "--illuminant-colour", "0.9,0.85,0.8"]) == 0
    capsys.readouterr()
    T = mod.transform_for("D65", "A", device="srgb")
    expected = np.clip(np.asarray(T.apply(read_image(plain).linear_rgb())), 0, None)
    np.testing.assert_allclose(read_image(out).linear_rgb(), expected, atol=1e-3)
    # the same transform from a file: V' = T_L·V on the synthesised image (6.12)
    tj = tmp_path / "T.json"
    mod.save_transform(T, tj)
    by_file = tmp_path / "file.exr"
    assert main(["transfer", str(files["exr"]), "-o", str(by_file), "--body", "lab:50,20,-30",
                 "--mask", str(files["mask"]), "--illuminant-colour", "0.9,0.85,0.8",
                 "--illuminant-transform", str(tj)]) == 0
    np.testing.assert_allclose(read_image(by_file).linear_rgb(), read_image(out).linear_rgb(),
                               atol=1e-6)


def test_transfer_spectral_route(files, scene, tmp_path, capsys):
    _illuminant_api()
    import colour

    _, alpha, beta, on = scene
    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["moderate red"]
    csv = tmp_path / "red.csv"
    csv.write_text("".join(f"{w:g},{v:.6f}\n" for w, v in zip(sd.wavelengths, sd.values)))
    out = tmp_path / "red_A.exr"
    assert main(["transfer", str(files["exr"]), "-o", str(out), "--body", f"spectrum:{csv}",
                 "--mask", str(files["mask"]), "--illuminant-colour", "0.9,0.85,0.8",
                 "--to", "A", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["illuminant_route"].startswith("spectral")
    # In the region: α/α_R·(D ⊙ V_A(R)) + β·V_S ⊙ W_A/W_D65, D the diagonal from the device's
    # D65 white (Y = 1) to the scene's white V_S/Y(V_S), W the perfect white's responses.
    from showroom.io.spectra import read_spectrum
    from showroom.synthesis.spectral import illuminant_response, reilluminate_reflectance

    w65, wa = (np.asarray(illuminant_response(i, "srgb")) for i in ("D65", "A"))
    _, v_a = reilluminate_reflectance(read_spectrum(csv), "D65", "A", "srgb")
    y = w65 @ [0.2126, 0.7152, 0.0722]
    D = (V_S / (V_S @ [0.2126, 0.7152, 0.0722])) / (w65 / y)
    alpha_R = rep["source"]["regions"][0]["alpha_R"]
    body_a = D * np.asarray(v_a) / y
    expected = alpha[..., None] / alpha_R * body_a + beta[..., None] * V_S * wa / w65
    np.testing.assert_allclose(read_image(out).linear_rgb()[on], expected[on], atol=2e-6)
