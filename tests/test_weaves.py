"""Procedural woven fabrics: weave matrices against their textbook definitions, the maps' scales
and invariants, the dyed swatches against colour-science, files and ``showroom assets``."""

import json

import numpy as np
import pytest

from showroom.assets.weave_surface import ALPHA_PNG_SCALE, normals_from_height, weave_maps
from showroom.assets.weave_patterns import WEAVES, float_lengths, weave_matrix
from showroom.assets.weaves import generate_assets, render_swatch
from showroom.errors import InputError

ALL_WEAVES = list(WEAVES) + ["twill:2/1", "twill:3/1", "satin:5/3", "satin:8/3", "rhomb:2/2/4"]
SMALL = dict(size=(64, 64), yarn_px=8.0)


def cyclic_runs(seq, value=1):
    """Lengths of the cyclic runs of ``value`` in a 0/1 sequence, written independently of the
    code under test: rotate to start just after a break, then split the string."""
    s = "".join(str(int(v)) for v in seq)
    other = str(1 - value)
    if other not in s:
        return [len(s)]
    k = s.index(other)
    s = s[k:] + s[:k]
    return [len(r) for r in s.split(other) if r]


# --- matrices ----------------------------------------------------------------------------------


def test_plain_is_the_textbook_tabby():
    np.testing.assert_array_equal(weave_matrix("plain"), [[1, 0], [0, 1]])


def test_two_two_twill_floats_and_diagonal():
    m = weave_matrix("twill")  # the default is 2/2
    assert m.shape == (4, 4)
    for line in list(m) + list(m.T):  # every pick and every end floats 2 over, 2 under
        assert cyclic_runs(line, 1) == [2] and cyclic_runs(line, 0) == [2]
    for i in range(4):  # the twill line: each pick is the one before moved by one end
        assert np.array_equal(m[(i + 1) % 4], np.roll(m[i], 1)) or np.array_equal(
            m[(i + 1) % 4], np.roll(m[i], -1))
    np.testing.assert_array_equal(float_lengths(m)[0], 2 * m)
    np.testing.assert_array_equal(float_lengths(m)[1], 2 * (1 - m))


def test_three_one_twill_is_warp_faced():
    m = weave_matrix("twill:3/1")
    assert m.shape == (4, 4) and m.sum() == 12
    for col in m.T:
        assert cyclic_runs(col, 1) == [3] and cyclic_runs(col, 0) == [1]


@pytest.mark.parametrize("pattern, move", [("satin", 2), ("satin:5/3", 3), ("satin:8/3", 3)])
def test_satin_one_isolated_stitch_per_pick_and_end(pattern, move):
    m = weave_matrix(pattern)
    n = m.shape[0]
    stitch = m == 0  # warp-faced: the weft shows at one point per pick and per end
    assert (stitch.sum(axis=0) == 1).all() and (stitch.sum(axis=1) == 1).all()
    cols = np.argmax(stitch, axis=1)
    assert all((cols[(i + 1) % n] - cols[i]) % n == move for i in range(n))
    for i, j in zip(*np.nonzero(stitch)):  # no two stitching points touch, wrap included
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di or dj:
                    assert not stitch[(i + di) % n, (j + dj) % n]


def test_five_end_satin_move_two_written_out():
    # Stitches of a 5-end satin, move 2: ends 0, 2, 4, 1, 3 on picks 0-4.
    expected = np.ones((5, 5), int)
    for pick, end in enumerate([0, 2, 4, 1, 3]):
        expected[pick, end] = 0
    np.testing.assert_array_equal(weave_matrix("satin"), expected)


def test_rhomb_is_a_twill_pointed_both_ways():
    m = weave_matrix("rhomb")  # 2/2 twill, point draft with a run of 6: repeat 10
    assert m.shape == (10, 10)
    twill = np.tile(weave_matrix("twill"), (2, 2))
    np.testing.assert_array_equal(m[:6, :6], twill[:6, :6])  # the straight run
    for k in range(1, 5):  # mirror symmetry about the points (end/pick 5, and 0 ≡ 10)
        np.testing.assert_array_equal(m[:, 5 - k], m[:, 5 + k])
        np.testing.assert_array_equal(m[5 - k, :], m[5 + k, :])
        np.testing.assert_array_equal(m[:, k], m[:, -k])


@pytest.mark.parametrize("pattern", ALL_WEAVES)
def test_every_yarn_interlaces(pattern):
    m = weave_matrix(pattern)
    for line in list(m) + list(m.T):
        assert 0 < line.sum() < line.size, "a yarn floats across the whole repeat"


@pytest.mark.parametrize("bad", ["tweed", "satin:6/2", "satin:4/1", "satin:5/1", "twill:2",
                                 "plain:1/1", "twill:0/2", "twill:40/40"])
def test_bad_weaves_are_input_errors(bad):
    with pytest.raises(InputError) as err:
        weave_matrix(bad)
    if bad == "tweed":
        for name in WEAVES:
            assert name in str(err.value)


# --- maps --------------------------------------------------------------------------------------


@pytest.mark.parametrize("pattern", list(WEAVES))
def test_maps_shapes_scales_and_determinism(pattern):
    a = weave_maps(pattern, seed=3, **SMALL)
    b = weave_maps(pattern, seed=3, **SMALL)
    c = weave_maps(pattern, seed=4, **SMALL)
    assert a.height.shape == a.alpha.shape == a.beta.shape == (64, 64)
    assert a.normal.shape == (64, 64, 3)
    for name in ("height", "normal", "alpha", "beta", "layer"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.alpha, c.alpha) and not np.array_equal(a.height, c.height)
    assert 0 <= a.height.min() and a.height.max() <= 1
    assert 0 <= a.beta.min() and a.beta.max() <= 1
    assert a.alpha.mean() == pytest.approx(1.0, abs=1e-9)  # documented scale: mean α = 1
    assert 0 <= a.alpha.min() and a.alpha.max() < ALPHA_PNG_SCALE
    # The interstices are dark, and darker than the yarns (occlusion, no yarn there).
    assert a.alpha[a.layer == 0].mean() < 0.5 * a.alpha[a.layer > 0].mean()
    # A whole number of repeats: pitch × yarns = size.
    assert a.repeats[1] * a.matrix.shape[1] * a.pitch[1] == pytest.approx(64)


def test_maps_tile_without_a_seam():
    m = weave_maps("twill", size=(96, 128), yarn_px=8.0)
    for arr in (m.height, m.alpha):
        inside = np.abs(np.diff(arr, axis=1)).mean()
        seam = np.abs(arr[:, 0] - arr[:, -1]).mean()
        assert seam < 1.5 * inside
        inside = np.abs(np.diff(arr, axis=0)).mean()
        seam = np.abs(arr[0] - arr[-1]).mean()
        assert seam < 1.5 * inside


def test_normals_flat_and_analytic():
    np.testing.assert_allclose(normals_from_height(np.full((8, 8), 0.3), 5.0),
                               np.broadcast_to([0, 0, 1], (8, 8, 3)))
    # z = s·sin(2πx/W): the periodic central difference is s·sin(2π/W)·cos(2πx/W) exactly.
    w, s = 32, 4.0
    x = np.arange(w)
    h = np.broadcast_to(np.sin(2 * np.pi * x / w), (6, w))
    slope = s * np.sin(2 * np.pi / w) * np.cos(2 * np.pi * x / w)
    expected = np.stack([-slope, 0 * slope, np.ones(w)], -1) / np.sqrt(1 + slope**2)[:, None]
    np.testing.assert_allclose(normals_from_height(h, s)[3], expected, atol=1e-12)
    # Height rising down the image tilts the normal towards the top: +Y (glTF/OpenGL).
    assert (normals_from_height(h.T.copy(), s)[:, 3, 1] * np.cos(2 * np.pi * x / w) >= -1e-12).all()


@pytest.mark.parametrize("pattern", list(WEAVES))
def test_weave_normals_unit_and_up_where_flat(pattern):
    m = weave_maps(pattern, **SMALL)
    np.testing.assert_allclose(np.linalg.norm(m.normal, axis=-1), 1.0, atol=1e-12)
    assert (m.normal[..., 2] > 0).all()
    # Interior pixels against np.gradient of z = strength·height: n = (−z_x, +z_row, 1)/‖·‖.
    gy, gx = (g[1:-1, 1:-1] for g in np.gradient(m.height * m.normal_strength))
    want = np.stack([-gx, gy, np.ones_like(gx)], -1) / np.sqrt(1 + gx**2 + gy**2)[..., None]
    np.testing.assert_allclose(m.normal[1:-1, 1:-1], want, atol=1e-12)
    flat = np.hypot(gx, gy) < 0.05  # crests of the yarns: the normal points up
    assert flat.sum() > 10 and (m.normal[1:-1, 1:-1][flat][:, 2] > 0.9987).all()


# --- swatches ----------------------------------------------------------------------------------


def test_swatch_without_interreflection_is_alpha_times_dye_encoded():
    import colour

    m = weave_maps("satin", **SMALL)
    dye = np.array([0.43, 0.027, 0.030])
    got = render_swatch(m, dye, interreflection=0.0)
    want = colour.cctf_encoding(np.clip(m.alpha[..., None] * dye, 0, 1), function="sRGB")
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_interreflection_saturates_crevices_by_the_stated_power():
    m = weave_maps("twill", **SMALL)
    dye, kappa = np.array([0.43, 0.027, 0.030]), 0.25
    import colour

    lin = colour.cctf_decoding(render_swatch(m, dye, interreflection=kappa), function="sRGB")
    a = m.alpha
    sel = (lin > 1e-4).all(-1) & (lin < 0.999).all(-1)  # not clipped
    # V_n = g·c_n·D_n^m, m = 1 + κ(1 − α)⁺: log(R/G) − m·log(D_R/D_G) is the same everywhere.
    mm = 1 + kappa * np.clip(1 - a, 0, 1)
    resid = np.log(lin[..., 0] / lin[..., 1]) - mm * np.log(dye[0] / dye[1])
    assert np.ptp(resid[sel]) < 1e-9
    crevice, crest = sel & (a < 0.4), sel & (a > 1.0)
    ratio = lambda s: np.log(lin[s][:, 0] / lin[s][:, 1]).mean()  # noqa: E731
    assert ratio(crevice) > ratio(crest) + 0.1  # redder in the crevices
    # Luminance still follows α up to one constant.
    y = lin @ np.array([0.2126, 0.7152, 0.0722])
    assert np.ptp(y[sel] / a[sel]) / np.mean(y[sel] / a[sel]) < 0.08


def test_swatch_file_mean_is_dye_times_mean_alpha(tmp_path):
    """Read back from the 8-bit files: mean linear colour within 0.05 ΔE*ab of dye × mean(α)."""
    import colour

    from showroom.io.targets import parse_target
    from showroom.io.images import read_image

    written = generate_assets(tmp_path, size=128, seed=1, weaves=["twill", "plain"])
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    for stem in ("twill", "plain"):
        maps = weave_maps(stem, (128, 128), yarn_px=12.0, seed=1)
        for cw, text in (("madder", "lab:40,52,30"), ("indigo", "lab:32,4,-32")):
            assert manifest["colourways"][cw]["Lab"] == [float(v) for v in text[4:].split(",")]
            image = read_image(tmp_path / manifest["weaves"][stem]["files"]["swatches"][cw])
            assert image.rgb.dtype == np.uint8 and image.encoding == "srgb"
            mean = colour.cctf_decoding(image.float_rgb(), function="sRGB").reshape(-1, 3).mean(0)
            want = parse_target(text).linear_srgb() * maps.alpha.mean()
            lab = [colour.XYZ_to_Lab(colour.RGB_to_XYZ(v, "sRGB")) for v in (mean, want)]
            assert colour.delta_E(*lab, method="CIE 1976") < 0.05
    assert tmp_path / "manifest.json" in written


# --- files and the command ---------------------------------------------------------------------


def test_files_written_readable_and_byte_identical(tmp_path):
    from showroom.io.images import read_image

    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    files = generate_assets(a, size=32, seed=5)
    generate_assets(b, size=32, seed=5)
    generate_assets(c, size=32, seed=6)
    manifest = json.loads((a / "manifest.json").read_text())
    assert manifest["seed"] == 5 and set(manifest["weaves"]) == set(WEAVES)
    assert sorted(manifest["files"]) == sorted(p.name for p in files if p.suffix == ".png")
    assert len(files) == 4 * (4 + 4) + 1 and not list(a.glob(".*"))  # nothing left staged
    for p in files:
        assert p.read_bytes() == (b / p.name).read_bytes(), p.name
    assert (a / "twill_alpha.png").read_bytes() != (c / "twill_alpha.png").read_bytes()
    maps = weave_maps("twill", (32, 32), yarn_px=12.0, seed=5)
    height = read_image(a / "twill_height.png")
    assert height.rgb.dtype == np.uint16
    np.testing.assert_allclose(height.float_rgb()[..., 1], maps.height, atol=0.5 / 65535 + 1e-12)
    alpha = read_image(a / "twill_alpha.png").float_rgb()[..., 0] * ALPHA_PNG_SCALE
    np.testing.assert_allclose(alpha, maps.alpha, atol=ALPHA_PNG_SCALE / 65535)
    normal = read_image(a / "twill_normal.png")
    assert normal.rgb.dtype == np.uint8
    np.testing.assert_allclose(normal.float_rgb() * 2 - 1, maps.normal, atol=1.01 / 255)


def test_bad_colourway_writes_nothing(tmp_path):
    with pytest.raises(InputError):
        generate_assets(tmp_path / "x", size=16, colourways={"bad": "lab:50,0"})
    with pytest.raises(InputError):
        generate_assets(tmp_path / "y", size=16, weaves=["twill", "twill:2/2"])
    assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())
    assert not (tmp_path / "y").exists()


def test_cli_assets(tmp_path, capsys):
    from showroom.app.cli import main

    out = tmp_path / "gen"
    assert main(["assets", "-o", str(out), "--size", "24", "--seed", "2"]) == 0
    printed = capsys.readouterr().out
    assert "manifest.json" in printed and "33 files" in printed
    assert json.loads((out / "manifest.json").read_text())["seed"] == 2
    assert main(["assets", "-o", str(out), "--size", "24", "--weave", "tweed"]) == 2
    assert "unknown weave" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main(["assets", "-o", str(tmp_path / "file"), "--size", "24"]) == 2
