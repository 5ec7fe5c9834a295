"""Image commands on the renderer's own outputs (linear CIE XYZ EXR) and recolour's error figures.

The XYZ EXRs are written by the renderer's own writer (``showroom.render.mitsuba.render.
xyz_to_outputs``, the function ``showroom render`` uses); references come from colour-science
(the sRGB colourspace's matrices, CIELAB, CIEDE2000) and from the transform files themselves.
"""

from __future__ import annotations

import json
from pathlib import Path

import colour
import numpy as np
import pytest

from showroom.app.cli import main
from showroom.io.images import Image, read_image, write_image

ROOT = Path(__file__).resolve().parents[1]
SRGB = colour.RGB_COLOURSPACES["sRGB"]
M = np.asarray(SRGB.matrix_RGB_to_XYZ)  # linear sRGB → XYZ, D65 (IEC 61966-2-1)
D65 = SRGB.whitepoint


def lab_of_xyz(xyz):
    return colour.XYZ_to_Lab(xyz, D65)


def de00(a, b):
    return colour.delta_E(a, b, method="CIE 2000")


@pytest.fixture
def render_exr(tmp_path):
    """A textured XYZ "render": α·body in linear sRGB → XYZ, with a few colours outside sRGB."""
    from showroom.render.mitsuba.render import xyz_to_outputs

    rng = np.random.default_rng(10)
    alpha = np.clip(0.5 + 0.12 * rng.standard_normal((40, 56, 1)), 0.05, None)
    lin = alpha * np.array([0.42, 0.22, 0.12])
    xyz = lin @ M.T
    xyz[0, :4] = [0.05, 0.25, 0.02]  # a green outside sRGB (negative red)
    exr = tmp_path / "render.exr"
    xyz_to_outputs(xyz.astype(np.float32), exr, tmp_path / "render.png")
    return exr, xyz


def test_renderer_exr_reads_as_xyz(render_exr):
    exr, xyz = render_exr
    img = read_image(exr)
    assert img.encoding == "xyz" and not img.assumed
    np.testing.assert_allclose(img.xyz(), xyz, atol=1e-6)
    # linear sRGB through colour-science's own conversion, no chromatic adaptation
    ref = colour.XYZ_to_RGB(xyz, SRGB, chromatic_adaptation_transform=None, apply_cctf_encoding=False)
    np.testing.assert_allclose(img.linear_rgb(), ref, atol=2e-4)  # colour's 4-decimal matrix


def _fit(tmp_path, device):
    out = tmp_path / f"T_{device}.json"
    assert main(["illuminant", "fit", "--to", "A", "--device", device, "-o", str(out)]) == 0
    return out, np.asarray(json.loads(out.read_text())["matrix"])


def test_illuminant_apply_on_xyz_exr_with_an_xyz_transform(render_exr, tmp_path, capsys):
    exr, xyz = render_exr
    t_path, T = _fit(tmp_path, "xyz")
    capsys.readouterr()
    out = tmp_path / "A.exr"
    assert main(["illuminant", "apply", str(t_path), str(exr), "-o", str(out)]) == 0
    assert f"-> {out}" in capsys.readouterr().out  # says what it did
    got = read_image(out)
    assert got.encoding == "xyz"
    np.testing.assert_allclose(got.xyz(), xyz @ T.T, rtol=1e-5, atol=1e-6)  # float EXR


def test_illuminant_apply_on_xyz_exr_with_an_srgb_transform(render_exr, tmp_path, capsys):
    """The srgb device is linear sRGB with a fixed white balance: XYZ → M⁻¹ → T → M → XYZ."""
    exr, xyz = render_exr
    t_path, T = _fit(tmp_path, "srgb")
    out = tmp_path / "A2.exr"
    capsys.readouterr()
    assert main(["illuminant", "apply", str(t_path), str(exr), "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["device"] == "srgb"
    expected = (xyz @ np.linalg.inv(M).T) @ T.T @ M.T
    np.testing.assert_allclose(read_image(out).xyz(), expected, rtol=1e-5, atol=1e-6)


def test_srgb_photo_with_a_2_degree_xyz_transform(tmp_path, textured, capsys):
    src = tmp_path / "photo.png"
    write_image(src, Image(textured), bit_depth="uint16")
    t_path, T = _fit(tmp_path, "xyz2")
    out = tmp_path / "photoA.png"
    assert main(["illuminant", "apply", str(t_path), str(src), "-o", str(out)]) == 0
    lin = colour.cctf_decoding(read_image(src).float_rgb(), "sRGB")
    expected = colour.cctf_encoding(np.clip(lin @ M.T @ T.T @ np.linalg.inv(M).T, 0, 1), "sRGB")
    assert np.abs(read_image(out).float_rgb() - expected).max() < 1.5 / 65535


def test_recolour_xyz_exr_keeps_xyz_and_hits_the_target(render_exr, tmp_path, capsys):
    exr, xyz = render_exr
    out = tmp_path / "navy.exr"
    capsys.readouterr()
    assert main(["recolour", str(exr), "-t", "lab:30,5,-30,D65,2", "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    got = read_image(out)
    assert got.encoding == "xyz" and got.extra is None
    mean_lab = lab_of_xyz(got.xyz().reshape(-1, 3).mean(axis=0))
    assert de00(mean_lab, [30, 5, -30]) < 0.05
    assert report["error"]["mean_dE00"] == pytest.approx(de00(mean_lab, [30, 5, -30]), abs=2e-3)
    png = tmp_path / "navy.png"  # any other format: sRGB
    assert main(["recolour", str(exr), "-t", "lab:30,5,-30,D65,2", "-o", str(png)]) == 0
    assert read_image(png).encoding == "srgb"


def test_compare_xyz_renders_keeps_colours_outside_srgb(render_exr, tmp_path, capsys):
    from showroom.render.mitsuba.render import xyz_to_outputs

    exr, xyz = render_exr
    other = xyz * np.array([1.0, 1.02, 0.97])
    b = tmp_path / "b.exr"
    xyz_to_outputs(other.astype(np.float32), b)
    capsys.readouterr()
    assert main(["compare", str(exr), str(b), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    white = colour.XYZ_to_xy(M.sum(axis=1))  # the sRGB matrix's own white, as compare uses
    ref = de00(colour.XYZ_to_Lab(xyz.astype(np.float32), white),
               colour.XYZ_to_Lab(other.astype(np.float32), white))
    assert report["dE00"]["mean"] == pytest.approx(float(ref.mean()), rel=1e-4)
    assert report["dE00"]["max"] == pytest.approx(float(ref.max()), rel=1e-4)


def test_separate_and_transfer_on_xyz_exr(render_exr, tmp_path, capsys):
    exr, xyz = render_exr
    capsys.readouterr()
    assert main(["separate", str(exr), "--illuminant-colour", "1,1,1", "--json"]) == 0
    sep = json.loads(capsys.readouterr().out)
    vb = np.asarray(sep["regions"][0]["V_B"])
    body = np.array([0.42, 0.22, 0.12])
    np.testing.assert_allclose(vb / vb.sum(), body / body.sum(), atol=2e-3)  # the body colour
    mask = np.zeros((40, 56, 3))
    mask[:, 28:] = 1
    write_image(tmp_path / "m.png", mask, bit_depth="uint8")
    out = tmp_path / "t.exr"
    assert main(["transfer", str(exr), "--illuminant-colour", "1,1,1", "--mask",
                 str(tmp_path / "m.png"), "--body", "#3355aa", "-o", str(out)]) == 0
    got = read_image(out)
    assert got.encoding == "xyz"
    np.testing.assert_array_equal(got.rgb[:, :28], read_image(exr).rgb[:, :28])  # outside: kept
    assert not np.allclose(got.rgb[:, 28:], read_image(exr).rgb[:, 28:])


# --- recolour's error figures ----------------------------------------------------------------


@pytest.fixture
def fabric(tmp_path, textured):
    p = tmp_path / "fabric.png"
    write_image(p, Image(textured), bit_depth="uint8")
    return p


def _region_mean_lab(path, mask=None):
    v = colour.cctf_decoding(read_image(path).float_rgb(), "sRGB")
    v = v[mask] if mask is not None else v.reshape(-1, 3)
    return lab_of_xyz(M @ v.mean(axis=0))


def test_recolour_reports_mean_dE00_against_colour_science(fabric, tmp_path, capsys):
    for method, tol in (("additive", None), ("interreflection", 0.05)):
        out = tmp_path / f"{method}.png"
        capsys.readouterr()
        assert main(["recolour", str(fabric), "-t", "lab:35,30,-35,D65,2", "-m", method, "-o",
                     str(out), "--json"]) == 0
        report = json.loads(capsys.readouterr().out)
        ref = float(de00(_region_mean_lab(out), [35, 30, -35]))
        assert report["error"]["mean_dE00"] == pytest.approx(ref, abs=2e-3)
        if tol is not None:  # the linear-mean method hits the target mean
            assert ref < tol
        else:  # the encoded-space method misses it: the figure is not a constant
            assert ref > 0.1
        assert report["clipped_pixels"] >= 0 and report["region_pixels"] == 48 * 64


def test_recolour_reports_the_benchmark_figures(fabric, tmp_path, capsys):
    """The printed accuracy is the benchmark's own output (benchmarks/results)."""
    results = ROOT / "benchmarks" / "results" / "mapping_quality.json"
    figures = json.loads(results.read_text())["figures"]
    out = tmp_path / "o.png"
    capsys.readouterr()
    assert main(["recolour", str(fabric), "-t", "lab:50,10,10", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    wicker = figures["self_reproduction"]["wicker"]["interreflection"]
    shoe = figures["cross_colour"]["Beach→Midnight"]["interreflection"]
    assert (f"method interreflection: measured {wicker:.2f} ΔE*ab wicker self-reproduction, "
            f"{shoe:.2f} shoe Beach→Midnight") in text
    assert "mean ΔE00" in text and "pixels clipped" in text
    assert main(["recolour", str(fabric), "-t", "lab:50,10,10", "-m", "scaled", "-o",
                 str(tmp_path / "s.png"), "--json"]) == 0
    acc = json.loads(capsys.readouterr().out)["measured_accuracy"]
    assert acc["wicker_self_reproduction"] == pytest.approx(
        figures["self_reproduction"]["wicker"]["scaled"], abs=1e-4)
    for pair, row in figures["cross_colour"].items():
        assert acc["shoe_cross_colour"][pair] == pytest.approx(row["scaled"], abs=1e-4)


def test_several_targets_make_colourways(fabric, tmp_path, capsys):
    out = tmp_path / "cw"
    capsys.readouterr()
    assert main(["recolour", str(fabric), "-t", "navy=lab:25,2,-25,D65,2", "-t",
                 "sage=lab:62,-12,10,D65,2", "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [r["colourway"] for r in report["images"]] == ["navy", "sage"]
    assert sorted(f.name for f in out.iterdir()) == ["fabric_navy.png", "fabric_sage.png"]
    for name, lab in (("navy", [25, 2, -25]), ("sage", [62, -12, 10])):
        assert de00(_region_mean_lab(out / f"fabric_{name}.png"), lab) < 0.1


def test_float_path_reports_the_ridge_note(tmp_path, capsys):
    """The EXR (float) path says, in the report, that the ridge was raised, as the integer path."""
    from showroom.colour.encoding import srgb_encode

    rng = np.random.default_rng(7)
    g = rng.uniform(0.3, 1.2, (60, 80))
    m = np.where(rng.random((60, 80)) < 0.15, rng.uniform(-1.5, -0.5, (60, 80)),
                 rng.uniform(0.8, 1.3, (60, 80)))
    V = np.clip(g[..., None] * np.array([0.55, 0.35, 0.3]) ** m[..., None], 1e-3, 1)
    exr, png = tmp_path / "v.exr", tmp_path / "v.png"
    write_image(exr, Image(V.astype(np.float32), encoding="linear", assumed=False),
                bit_depth="float")
    write_image(png, Image(srgb_encode(V)), bit_depth="uint8")
    for src in (exr, png):
        capsys.readouterr()
        assert main(["recolour", str(src), "-t", "srgb:0.1,0.05,0.38", "-o",
                     str(tmp_path / f"o{src.suffix}"), "--json"]) == 0
        report = json.loads(capsys.readouterr().out)
        assert any("ridge raised" in n for n in report["notes"]), (src, report["notes"])


def test_transfer_counts_clipped_pixels_of_the_region(tmp_path, capsys):
    """With an illuminant transform, pixels outside the region are clipped too; the region's count
    never exceeds the region, and the others are counted apart (checked against the transform)."""
    from showroom.synthesis.illuminant import transform_for

    rng = np.random.default_rng(3)
    a = np.clip(0.6 + 0.2 * rng.standard_normal((30, 40, 1)), 0.05, 1.2)
    lin = a * np.array([0.5, 0.3, 0.2])
    lin[:, 20:] = 0.97  # a white outside the region: under A its red goes over 1
    src = tmp_path / "s.exr"
    write_image(src, Image(lin.astype(np.float32), encoding="linear", assumed=False),
                bit_depth="float")
    png = tmp_path / "s.png"
    write_image(png, Image(colour.cctf_encoding(np.clip(lin, 0, 1), "sRGB")), bit_depth="uint8")
    mask = np.zeros((30, 40, 3))
    mask[:, :20] = 1
    write_image(tmp_path / "m.png", mask, bit_depth="uint8")
    capsys.readouterr()
    assert main(["transfer", str(png), "--illuminant-colour", "1,1,1", "--mask",
                 str(tmp_path / "m.png"), "--body", "#c04020", "--to", "A", "-o",
                 str(tmp_path / "o.png"), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["region_pixels"] == 600 and 0 <= rep["clipped_pixels"] <= 600
    t = transform_for("D65", "A", device="srgb")
    outside = t.apply(read_image(png).linear_rgb()[:, 20:])
    assert rep["clipped_outside_regions"] == int(((outside < 0) | (outside > 1)).any(-1).sum())
    assert rep["clipped_outside_regions"] == 600


def test_analyse_prints_the_mean_as_a_target(fabric, capsys):
    from showroom.io.targets import parse_target

    assert main(["analyse", str(fabric), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    target = parse_target(d["mean_target"])  # what --target takes, decimals and all
    np.testing.assert_allclose(target.srgb(), [d["mean"][k] / 255 for k in "RGB"], atol=1e-4)
    enc = read_image(fabric).float_rgb().reshape(-1, 3).mean(axis=0)
    np.testing.assert_allclose(target.srgb(), enc, atol=1e-4)


@pytest.mark.slow
def test_a_real_tiny_render_goes_through_the_image_commands(llvm, tmp_path, capsys):
    """``showroom render`` → its XYZ EXR → illuminant apply (xyz2: the render's 2° observer),
    recolour and compare, all through the command line."""
    stem = tmp_path / "cups"
    assert main(["render", str(ROOT / "showroom" / "scenes" / "cups.toml"), "-o", str(stem), "--size",
                 "24x16", "--spp", "4"]) == 0
    exr = stem.with_suffix(".exr")
    src = read_image(exr)
    assert src.encoding == "xyz" and not src.assumed
    t_path, T = _fit(tmp_path, "xyz2")
    out = tmp_path / "cupsA.exr"
    capsys.readouterr()
    assert main(["illuminant", "apply", str(t_path), str(exr), "-o", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["device"] == "xyz2"
    np.testing.assert_allclose(read_image(out).xyz(), src.xyz() @ T.T, rtol=1e-5, atol=1e-6)
    assert main(["recolour", str(exr), "-t", "lab:40,20,-20", "-o", str(tmp_path / "r.exr")]) == 0
    assert read_image(tmp_path / "r.exr").encoding == "xyz"
    capsys.readouterr()
    assert main(["compare", str(exr), str(exr), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["dE00"]["max"] == 0
