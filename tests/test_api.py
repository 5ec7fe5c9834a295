"""The public API: ``import showroom`` and the main operations as functions.

References come from outside the code: colour-science's sRGB transfer function and matrix, a
synthetic dichromatic image built from known V_B and V_S, colour-science's chromatic adaptation,
colour-science's XYZ of a ColorChecker reflectance for a physical render, and pygltflib reading the
exported GLB.
"""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys

import colour
import numpy as np
import pytest

import showroom
from scene_texts import patch_scene_toml
from showroom.errors import ShowroomError
from showroom.io.images import Image, write_image

CIE_2 = "CIE 1931 2 Degree Standard Observer"
# Relative luminance of linear sRGB: the Y row of colour-science's sRGB → XYZ matrix.
Y_ROW = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ)[1]


def test_import_is_light_and_lists_the_operations():
    code = ("import sys, showroom\n"
            "heavy = [m for m in ('numpy', 'colour', 'mitsuba', 'pyrender', 'fastapi', 'dask',"
            " 'showroom.texture', 'showroom.render') if m in sys.modules]\n"
            "print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    for name in ("recolour", "separate", "transfer", "fit_illuminant_transform",
                 "apply_illuminant_transform", "render_scene", "preview_scene", "crossval",
                 "export"):
        assert name in showroom.__all__


def test_functions_survive_importing_the_subpackages():
    import showroom.render.backends  # noqa: F401 - binds showroom.render to the subpackage
    import showroom.model  # noqa: F401

    assert callable(showroom.render_scene) and callable(showroom.preview_scene)


@pytest.mark.parametrize("name", [n for n in showroom.__all__ if n != "__version__"])
def test_every_public_function_is_typed_and_documented(name):
    fn = getattr(showroom, name)
    sig = inspect.signature(fn)
    missing = [p for p, v in sig.parameters.items() if v.annotation is inspect.Parameter.empty]
    assert missing == [] and sig.return_annotation is not inspect.Signature.empty
    doc = inspect.getdoc(fn) or ""
    assert "Parameters\n----------" in doc and "Returns\n-------" in doc  # numpydoc


def _fabric(rng, h=24, w=32):
    y = 0.45 + 0.2 * np.sin(np.linspace(0, 9, w))[None, :] * np.cos(np.linspace(0, 7, h))[:, None]
    rgb = np.clip(np.array([0.55, 0.42, 0.35]) * (y[..., None] / 0.45)
                  + 0.01 * rng.standard_normal((h, w, 3)), 0, 1)
    return Image(np.rint(rgb * 255).astype(np.uint8), "srgb", assumed=False)


def test_recolour_linear_is_alpha_times_target(rng, tmp_path):
    img = _fabric(rng)
    path = tmp_path / "fabric.png"
    write_image(path, img)
    out, report = showroom.recolour(path, "srgb:40,90,160", "linear")
    assert out.rgb.dtype == np.uint8 and out.shape == img.shape and report["method"] == "linear"
    # U = α·S with α = Y/mean(Y) in linear light (β = 0 of the dichromatic model), by
    # colour-science's sRGB decoding and luminance row.
    lin = colour.cctf_decoding(img.rgb / 255.0, "sRGB")
    y = lin @ Y_ROW
    s = colour.cctf_decoding(np.array([40, 90, 160]) / 255.0, "sRGB")
    want = colour.cctf_encoding(np.clip((y / y.mean())[..., None] * s, 0, 1), "sRGB") * 255
    assert np.abs(out.rgb.astype(float) - want).max() <= 1.0 + 1e-9


def _dichromatic(rng):
    """``α·V_B + β·V_S`` with known terms: a matte ramp and a highlight spot."""
    h, w = 32, 32
    yy, xx = np.mgrid[0:h, 0:w]
    alpha = 0.2 + 0.6 * xx / (w - 1)
    beta = 0.3 * np.exp(-((xx - 20) ** 2 + (yy - 12) ** 2) / 18.0)
    v_b = np.array([0.6, 0.25, 0.15])
    v_s = np.array([1.0, 0.95, 0.85])
    img = alpha[..., None] * v_b + beta[..., None] * v_s
    return img, v_b, v_s


def test_separate_recovers_the_body_chromaticity(rng):
    img, v_b, v_s = _dichromatic(rng)
    sep = showroom.separate(img, illuminant_colour=v_s)
    got = sep.regions[0].body.V_B
    np.testing.assert_allclose(got / got.sum(), v_b / v_b.sum(), atol=1e-6)
    np.testing.assert_allclose(sep.V_S, v_s)


def test_transfer_gives_the_matte_pixels_the_new_chromaticity(rng):
    img, _, v_s = _dichromatic(rng)
    out, report = showroom.transfer(img, "#2a6f3b", illuminant_colour=v_s)
    assert out.shape == img.shape
    # the report's count of pixels outside [0, 1], recounted from the image it describes
    assert report["out_of_range_pixels"] == int(((out < 0) | (out > 1)).any(axis=-1).sum())
    # A matte pixel (β = 0, far from the highlight) is α·c⊙V_S/Y(V_S) for the target's linear
    # sRGB c (colour-science): its chromaticity is that of c⊙V_S.
    c = colour.cctf_decoding(colour.notation.HEX_to_RGB("#2a6f3b"), "sRGB") * v_s
    px = out[30, 2]
    np.testing.assert_allclose(px / px.sum(), c / c.sum(), atol=1e-6)


def test_illuminant_transform_cat_is_colour_sciences_von_kries():
    t = showroom.fit_illuminant_transform("D65", "A", device="xyz", method="cat")
    xyz = np.array([[0.4, 0.3, 0.2], [0.1, 0.5, 0.7]])
    # ``xyz`` is the textile device, CIE 1964 10°; the whites from colour-science's tabulated
    # chromaticities of the two illuminants.
    ccs = colour.CCS_ILLUMINANTS["CIE 1964 10 Degree Standard Observer"]
    w_d65, w_a = colour.xy_to_XYZ(ccs["D65"]), colour.xy_to_XYZ(ccs["A"])
    m = colour.adaptation.matrix_chromatic_adaptation_VonKries(w_d65, w_a, "CAT02")
    got = showroom.apply_illuminant_transform(t, xyz)
    np.testing.assert_allclose(got, xyz @ m.T, rtol=2e-3)
    assert got.dtype == np.float64
    assert showroom.apply_illuminant_transform(t, xyz.astype(np.float32)).dtype == np.float32


def test_programmer_errors_are_type_and_value_errors(rng):
    with pytest.raises(TypeError, match="image must be a showroom.io.Image or a path"):
        showroom.recolour(42, "lab:50,0,0")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="target must be a colour string"):
        showroom.recolour(_fabric(rng), (50, 0, 0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"mask must be \(24, 32\)"):
        showroom.recolour(_fabric(rng), "lab:50,0,0", mask=np.ones((3, 3), bool))
    with pytest.raises(ValueError, match=r"\(H, W, 3\) array"):
        showroom.separate(np.zeros((4, 4)))
    with pytest.raises(TypeError, match="linear float values"):
        showroom.separate(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(ValueError, match="three linear values"):
        showroom.separate(np.ones((4, 4, 3)), illuminant_colour=(1.0, 1.0))
    with pytest.raises(TypeError, match="degree must be an integer"):
        showroom.fit_illuminant_transform(degree=2.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="size must be"):
        showroom.render_scene("scene.toml", size="64x64")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="size must be positive"):
        showroom.preview_scene("scene.toml", size=(0, 4))
    with pytest.raises(TypeError, match="unknown crossval setting"):
        showroom.crossval(spp_per_pixel=4)
    with pytest.raises(TypeError, match="scene must be"):
        showroom.render_scene(3.0)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="colourways must be"):
        showroom.export("a.toml", 7, "b.glb")  # type: ignore[arg-type]


def test_user_input_errors_stay_showroom_errors(tmp_path):
    with pytest.raises(ShowroomError, match="missing.png"):
        showroom.recolour(tmp_path / "missing.png", "lab:50,0,0")
    with pytest.raises(ShowroomError, match="unknown mapping method"):
        showroom.recolour(Image(np.full((4, 4, 3), 128, np.uint8)), "lab:50,0,0", "nope")
    with pytest.raises(ShowroomError, match="unknown illuminant transform"):
        showroom.fit_illuminant_transform(method="nope")


def test_export_writes_a_glb_pygltflib_reads(tmp_path, monkeypatch):
    import pygltflib

    monkeypatch.setenv("SHOWROOM_MESH_CACHE", str(tmp_path / "meshes"))
    scene = tmp_path / "patches.toml"
    scene.write_text(patch_scene_toml(16, 12, 4))
    out = showroom.export(scene, [{"name": "Rose", "materials": {"white": "#c04060"}}],
                          tmp_path / "patches.glb")
    gltf = pygltflib.GLTF2().load_binary(str(out))
    variants = gltf.extensions["KHR_materials_variants"]["variants"]
    assert [v["name"] for v in variants] == ["Rose"]



@pytest.mark.slow
def test_render_white_patch_is_colour_sciences_xyz(llvm, tmp_path, monkeypatch):
    monkeypatch.setenv("SHOWROOM_MESH_CACHE", str(tmp_path / "meshes"))
    scene = tmp_path / "patches.toml"
    scene.write_text(patch_scene_toml(48, 36, 16))
    result = showroom.render_scene(scene, spp=16, variant=llvm)
    assert result.xyz.shape == (36, 48, 3) and result.colorimetric
    ref = colour.sd_to_XYZ(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["white 9.5 (.05 D)"],
                           colour.MSDS_CMFS[CIE_2], colour.SDS_ILLUMINANTS["D65"]) / 100
    centre = result.xyz[16:20, 10:14].reshape(-1, 3).astype(np.float64).mean(0)
    np.testing.assert_allclose(centre, ref, rtol=0.03)


@pytest.mark.slow
def test_preview_says_it_is_not_colorimetric(tmp_path):
    # In its own process: once EGL's Mesa has loaded its libLLVM, Dr.Jit's LLVM back-end is no
    # longer chosen in that process, which would change the variant of every later render test.
    scene = tmp_path / "patches.toml"
    scene.write_text(patch_scene_toml(48, 36, 1))
    code = (
        "import json, sys, showroom\n"
        "from showroom.render.preview import preview_available\n"
        "ok, why = preview_available()\n"
        "if not ok:\n"
        "    print(json.dumps({'skip': why})); sys.exit(0)\n"
        f"r = showroom.preview_scene({str(scene)!r}, size=(48, 36))\n"
        "x, _, z = r.xyz[16:20, 22:26].reshape(-1, 3).mean(0)\n"
        "print(json.dumps({'shape': list(r.xyz.shape), 'colorimetric': r.colorimetric,"
        " 'x_over_z': float(x / z)}))\n")
    env = {**os.environ, "SHOWROOM_MESH_CACHE": str(tmp_path / "meshes")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    if "skip" in got:
        pytest.skip(f"no off-screen OpenGL for the preview: {got['skip']}")
    assert got["shape"] == [36, 48, 3] and got["colorimetric"] is False
    assert got["x_over_z"] > 2  # the red patch (centre pixel 24, 18) is red
