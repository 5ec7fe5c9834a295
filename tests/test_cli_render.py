"""``showroom render``: outputs (EXR in X, Y, Z; a readable sRGB PNG), the illuminant switch
against colour-science's white points, the JSON report, and bad input: exit status 2, one line,
no partial output.

Renders are a few dozen pixels at a few samples per pixel; they skip where Mitsuba's LLVM variant
is not available (bad-input cases that fail before rendering run everywhere).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from scene_texts import patch_scene_toml
from showroom.app.cli import main
from showroom.errors import InputError

import colour

CIE_2 = "CIE 1931 2 Degree Standard Observer"

# Three head-on patches (white, red, blue) in a constant D65 light of radiance 1/π: a white
# diffuser at Y = 1.  Image 48 × 36: the patches' centres at pixels (12, 18), (24, 18), (36, 18).
SCENE = patch_scene_toml(width=48, height=36, spp=16)


@pytest.fixture(autouse=True)
def mesh_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("SHOWROOM_MESH_CACHE", str(tmp_path_factory.getbasetemp() / "meshes"))


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "patches.toml"
    path.write_text(SCENE)
    return path



def _read(path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    data = inp.read_image(0, 0, 0, spec.nchannels, spec.format)
    inp.close()
    return tuple(spec.channelnames), np.asarray(data)


def _centre(xyz, x, y=18, half=2):
    return xyz[y - half:y + half, x - half:x + half].reshape(-1, 3).astype(np.float64).mean(0)


def _files(folder):
    return sorted(p.name for p in folder.rglob("*") if p.is_file()) if folder.exists() else []


# --- outputs --------------------------------------------------------------------------------------


@pytest.mark.slow
def test_render_writes_xyz_exr_and_srgb_png_in_out(llvm, scene_file, tmp_path, monkeypatch,
                                                   capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["render", str(scene_file), "--spp", "36"]) == 0
    out = capsys.readouterr().out
    assert "llvm_ad_spectral" in out and "time:" in out
    assert _files(tmp_path / "out") == ["patches.exr", "patches.png"]  # and no temporaries
    names, xyz = _read(tmp_path / "out" / "patches.exr")
    assert names == ("X", "Y", "Z") and xyz.dtype == np.float32 and xyz.shape == (36, 48, 3)
    # The white patch at colour-science's XYZ of the white 9.5 reflectance under D65 (Y ≈ 0.9).
    ref = colour.sd_to_XYZ(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["white 9.5 (.05 D)"],
                           colour.MSDS_CMFS[CIE_2], colour.SDS_ILLUMINANTS["D65"]) / 100
    np.testing.assert_allclose(_centre(xyz, 12), ref, rtol=0.03)
    names, png = _read(tmp_path / "out" / "patches.png")
    assert names == ("R", "G", "B") and png.dtype == np.uint8 and png.shape == (36, 48, 3)
    r, g, b = _centre(png, 24)
    assert r > 2 * g and r > 2 * b  # the red patch is red on screen
    r, g, b = _centre(png, 36)
    assert b > r and b > g


@pytest.mark.slow
def test_illuminant_a_moves_the_white_to_as_chromaticity(llvm, scene_file, tmp_path):
    xy = {}
    for ill in ("D65", "A"):
        stem = tmp_path / f"white-{ill}"
        assert main(["render", str(scene_file), "-o", str(stem), "--illuminant", ill,
                     "--spp", "16"]) == 0
        _, xyz = _read(stem.with_suffix(".exr"))
        xy[ill] = colour.XYZ_to_xy(_centre(xyz, 12))
    # The white 9.5 patch is nearly neutral: its chromaticity is the illuminant's, as
    # colour-science tabulates it (CIE 1931 2°: A at (0.44757, 0.40745)).
    for ill in ("D65", "A"):
        np.testing.assert_allclose(xy[ill], colour.CCS_ILLUMINANTS[CIE_2][ill], atol=3e-3)


@pytest.mark.slow
def test_adapt_shows_the_white_under_a_as_neutral(llvm, scene_file, tmp_path):
    rgb = {}
    for adapt in (False, True):
        stem = tmp_path / f"a-{adapt}"
        args = ["render", str(scene_file), "-o", str(stem), "--illuminant", "A", "--spp", "16",
                "--exposure", "0.9"]
        assert main(args + (["--adapt"] if adapt else [])) == 0
        rgb[adapt] = _centre(_read(stem.with_suffix(".png"))[1], 12)
    # Unadapted, A's white is orange on an sRGB (D65) display; CAT02-adapted to D65 it is grey.
    r, g, b = rgb[False]
    assert r > g > b and r - b > 60
    r, g, b = rgb[True]
    assert max(r, g, b) - min(r, g, b) < 8


@pytest.mark.slow
def test_json_report_and_options(llvm, scene_file, tmp_path, capsys):
    stem = tmp_path / "res.png"  # a suffix is dropped: res.exr and res.png
    assert main(["render", str(scene_file), "-o", str(stem), "--size", "24x18", "--spp", "5",
                 "--colourway", "all-red", "--seed", "3", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["variant"] == "llvm_ad_spectral" and report["backend"] == "mitsuba"
    assert (report["width"], report["height"], report["seed"]) == (24, 18, 3)
    assert report["spp"] == 6  # multijitter strata: 2 × 3
    assert report["colourway"] == "all-red"
    assert report["outputs"]["exr"] == str(tmp_path / "res.exr")
    assert set(report["timings_s"]) >= {"build", "load", "render", "write", "total"}
    assert 0 <= report["overhead_share"] <= 1
    _, xyz = _read(tmp_path / "res.exr")
    assert xyz.shape == (18, 24, 3)
    # all-red: the left patch is red now (x well above the white's 0.31).
    assert colour.XYZ_to_xy(_centre(xyz, 6, 9, 1))[0] > 0.45


def test_outputs_are_both_or_neither(scene_file, tmp_path, monkeypatch):
    from showroom.app import cmd_render

    stem = tmp_path / "pair"
    for suffix in (".exr", ".png"):  # an earlier render's files stay as they were
        stem.with_suffix(suffix).write_bytes(b"old")

    def half_done(xyz, exr_path, png_path, **kwargs):
        exr_path.write_bytes(b"exr written")
        raise InputError("disk full", png_path)

    monkeypatch.setattr(cmd_render, "xyz_to_outputs", half_done)  # the name write_outputs calls
    with pytest.raises(InputError, match="disk full"):
        cmd_render.write_outputs(np.zeros((2, 2, 3), np.float32), stem)
    assert stem.with_suffix(".exr").read_bytes() == b"old"
    assert stem.with_suffix(".png").read_bytes() == b"old"
    assert _files(tmp_path) == ["pair.exr", "pair.png", "patches.toml"]


# --- bad input ------------------------------------------------------------------------------------


def _broken(old: str, new: str) -> str:
    assert old in SCENE
    return SCENE.replace(old, new, 1)


BAD_SCENES = {
    "malformed TOML": (_broken("[camera]", "[camera"), "malformed TOML"),
    "missing mesh": (_broken('mesh = { generator = "patch", size = 0.08 }\n\n[[objects]]\n'
                             'name = "red"',
                             'mesh = "nothere.ply"\n\n[[objects]]\nname = "red"'),
                     "no such mesh file"),
    "missing texture": (_broken('dye = "colorchecker:red"',
                                'dye = "colorchecker:red"\nalpha = "nothere.png"'),
                        "no such texture"),
    "NaN spectrum": (_broken('dye = "colorchecker:red"',
                             "dye = { wavelengths = [400.0, 500.0, 600.0], "
                             "values = [0.5, nan, 0.5] }"), "NaN"),
    "outside 360-830 nm": (_broken('dye = "colorchecker:red"',
                                   "dye = { wavelengths = [300.0, 500.0, 900.0], "
                                   "values = [0.5, 0.5, 0.5] }"), "outside 360-830 nm"),
}
BAD_OPTIONS = {
    "unknown illuminant": (["--illuminant", "D66"], "unknown illuminant 'D66'; choose one of: "),
    "bad size": (["--size", "12by3"], "expected WIDTHxHEIGHT"),
    "zero spp": (["--spp", "0"], "must be at least 1"),
    "unknown colourway": (["--colourway", "tartan"], "unknown colourway 'tartan'"),
    "not spectral": (["--mitsuba-variant", "scalar_rgb"], "renders spectrally"),
}


def _assert_refused(capsys, rc, needle, out_dir):
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("showroom render: error:"), err
    assert needle in err[0], err[0]
    assert "Traceback" not in err[0]
    assert _files(out_dir) == []
    return err[0]


@pytest.mark.parametrize("case", list(BAD_SCENES))
def test_bad_scene_exits_2_with_one_line_and_no_output(case, tmp_path, capsys):
    text, needle = BAD_SCENES[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    rc = main(["render", str(path), "-o", str(tmp_path / "out" / "bad")])
    line = _assert_refused(capsys, rc, needle, tmp_path / "out")
    assert "bad.toml" in line  # the scene file is named (with its line, for scene-file errors)


@pytest.mark.parametrize("case", list(BAD_OPTIONS))
def test_bad_option_exits_2_with_one_line_and_no_output(case, scene_file, tmp_path, capsys):
    args, needle = BAD_OPTIONS[case]
    if case == "not spectral":
        import mitsuba  # noqa: F401 - a hard dependency: a broken install fails here
    rc = main(["render", str(scene_file), "-o", str(tmp_path / "out" / "x"), *args])
    _assert_refused(capsys, rc, needle, tmp_path / "out")


def test_unknown_illuminant_lists_the_cie_choices(scene_file, tmp_path, capsys):
    rc = main(["render", str(scene_file), "-o", str(tmp_path / "x"), "--illuminant", "D66"])
    err = capsys.readouterr().err
    assert rc == 2
    for name in ("A", "D50", "D65", "FL11"):
        assert f" {name}," in err


def test_an_output_onto_an_input_is_refused(tmp_path, capsys):
    tex = tmp_path / "tex.png"
    import OpenImageIO as oiio

    out = oiio.ImageOutput.create(str(tex))
    out.open(str(tex), oiio.ImageSpec(2, 2, 3, "uint8"))
    out.write_image(np.full((2, 2, 3), 128, np.uint8))
    out.close()
    path = tmp_path / "s.toml"
    path.write_text(_broken('dye = "colorchecker:red"', 'dye = "colorchecker:red"\n'
                            'alpha = "tex.png"'))
    before = tex.read_bytes()
    rc = main(["render", str(path), "-o", str(tmp_path / "tex")])
    err = capsys.readouterr().err
    assert rc == 2 and "overwrite an input" in err
    assert tex.read_bytes() == before and not (tmp_path / "tex.exr").exists()
