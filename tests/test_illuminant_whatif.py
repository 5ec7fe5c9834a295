"""The what-if image transform (docs/whatif.md §Images): a 3×3 fitted to the reflectance prior's
predictions of an image's own colours, against colour-science's integration of held-out spectra."""

import json

import colour
import numpy as np
import pytest
from colour.quality.datasets import SDS_TCS

from showroom.app.cli import main
from showroom.errors import InputError
from showroom.io.images import Image, read_image, write_image
from showroom.synthesis.illuminant import (
    IlluminantTransform,
    fit_transform,
    image_transform,
    transform_for,
    validate_method,
)

SHADING = np.linspace(0.4, 1.0, 12)


def _truth(sd, light):
    """CIE XYZ (1964 10°, white Y = 1) of a reflectance under a CIE light, by colour-science."""
    cmfs = colour.MSDS_CMFS["CIE 1964 10 Degree Standard Observer"]
    return colour.sd_to_XYZ(sd, cmfs, colour.SDS_ILLUMINANTS[light], method="ASTM E308") / 100


def _lab(xyz, light):
    cmfs = colour.MSDS_CMFS["CIE 1964 10 Degree Standard Observer"]
    white = colour.sd_to_XYZ(colour.sd_ones(), cmfs, colour.SDS_ILLUMINANTS[light]) / 100
    return colour.XYZ_to_Lab(xyz / white[1], colour.XYZ_to_xy(white))


@pytest.mark.parametrize("light", ["A", "FL11"])
def test_held_out_swatches_beat_the_3x3(light):
    # The 14 CIE 13.3 test colour samples (not among the prior's training spectra), each a
    # shaded swatch image under D65; the relit pixels against the true colour times the shading.
    t3 = transform_for("D65", light, "xyz", "3x3", "colorchecker")
    e_what, e_3x3 = [], []
    for sd in SDS_TCS["CIE 1995"].values():
        x1, x2 = _truth(sd, "D65"), _truth(sd, light)
        img = x1 * SHADING[:, None]
        truth = _lab(x2 * SHADING[:, None], light)
        t = image_transform(img, "D65", light, "xyz")
        assert t.method == "whatif" and t.matrix.shape == (3, 3)
        e_what.append(colour.delta_E(_lab(t.apply(img), light), truth, method="CIE 2000").mean())
        e_3x3.append(colour.delta_E(_lab(t3.apply(img), light), truth, method="CIE 2000").mean())
    assert np.mean(e_what) < 0.85 * np.mean(e_3x3)
    assert np.mean(e_what) < 1.6


def test_shapes_dtypes_and_shading_scale_through():
    rng = np.random.default_rng(3)
    img = (rng.uniform(0.05, 0.8, (6, 5, 3))).astype(np.float32)
    t = image_transform(img, "D65", "A", "srgb")
    out = t.apply(img)
    assert out.shape == img.shape and out.dtype == np.float32
    assert np.allclose(t.apply(0.5 * img.astype(np.float64)), 0.5 * t.apply(img), atol=1e-6)
    mask = np.zeros(img.shape[:2], bool)
    mask[:2] = True
    assert image_transform(img, "D65", "A", "srgb", mask=mask).matrix.shape == (3, 3)
    with pytest.raises(InputError, match="mask"):
        image_transform(img, "D65", "A", "srgb", mask=mask[:1])
    with pytest.raises(InputError, match=r"\(\.\.\., 3\)"):
        image_transform(np.ones((4, 4, 4)), "D65", "A")
    with pytest.raises(InputError, match="no lit pixels"):
        image_transform(np.zeros((4, 4, 3)), "D65", "A")
    with pytest.raises(InputError, match="camera"):
        image_transform(img, "D65", "A", "Nikon 5100 (NPL)")


def test_one_colour_image_is_determined_and_json_round_trips():
    # One colour gives three equations of nine: the training pairs keep the fit determined.
    img = np.tile([0.3, 0.2, 0.1], (4, 4, 1)) * np.linspace(0.5, 1, 4)[:, None, None]
    t = image_transform(img, "D65", "FL11", "xyz2")
    assert np.all(np.isfinite(t.matrix)) and t.errors["in_sample"]["dE00"]["mean"] < 5
    back = IlluminantTransform.from_json(t.to_json())
    assert back.method == "whatif" and np.allclose(back.matrix, t.matrix)
    assert validate_method("what-if") == "whatif"
    # Without an image, the training colours stand for it.
    t0 = transform_for("D65", "A", "srgb", "whatif")
    assert t0.method == "whatif" and t0.training == "colorchecker"
    with pytest.raises(InputError, match="image_transform"):
        fit_transform(np.eye(3), np.eye(3), "whatif")


def test_cli_apply_refits_a_whatif_transform_to_the_image(tmp_path, capsys):
    rng = np.random.default_rng(5)
    lin = np.repeat(rng.uniform(0.05, 0.7, (4, 1, 3)), 8, axis=1) * np.linspace(0.4, 1, 8)[
        None, :, None]
    src = tmp_path / "in.exr"
    write_image(src, Image(lin.astype(np.float32), encoding="linear"))
    t = tmp_path / "w.json"
    assert main(["illuminant", "fit", "--to", "A", "--method", "whatif", "-o", str(t)]) == 0
    assert json.loads(t.read_text())["method"] == "whatif"
    out = tmp_path / "out.exr"
    capsys.readouterr()
    assert main(["illuminant", "apply", str(t), str(src), "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert any("reflectance prior" in n for n in report["notes"])
    want = image_transform(read_image(src).linear_rgb(), "D65", "A", "srgb").apply(
        read_image(src).linear_rgb())
    assert np.allclose(read_image(out).linear_rgb(), want, rtol=2e-3, atol=1e-4)  # half floats


def test_product_relight_route_takes_the_whatif_method():
    from showroom.validate.crossval_product import relight_render

    # A render's D65 XYZ (2°) of two held-out samples, shaded, its white at Y = 0.8.
    tcs = list(SDS_TCS["CIE 1995"].values())
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    x = np.array([colour.sd_to_XYZ(tcs[i], cmfs, colour.SDS_ILLUMINANTS["D65"]) / 100
                  for i in (8, 11)])
    xyz = 0.8 * x[:, None, :] * SHADING[None, :, None]
    got, how = relight_render(xyz, "A", "whatif", white_Y=0.8)
    want = image_transform(xyz, "D65", "A", "xyz2", white_Y=0.8).apply(xyz)
    assert got.shape == xyz.shape and np.allclose(got, want) and how.startswith("whatif")
    assert relight_render(xyz, "A")[1].startswith("3x3")
