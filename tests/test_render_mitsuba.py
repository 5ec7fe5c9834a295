"""Mitsuba back-end: variant choice, spectra as Mitsuba dicts, the dye plugin and the renderer's
own colorimetry (docs/architecture.md §Cross-validation, flat patches).

Render tests are marked slow (each a second or two) and skip where Mitsuba or its LLVM variant is
not available.  Reference numbers come from colour-science (``colour.sd_to_XYZ``), from the
analytic answer of the flat-patch scene (a diffuse patch in uniform radiance L returns R·L), and
from hand counts written out below.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from showroom.errors import InputError
from showroom.render.mitsuba import variants as setup
from showroom.render.mitsuba.spectra import (
    MITSUBA_RANGE,
    illuminant_dict,
    emitter_samples,
    luminance_weight,
    reflectance_dict,
    spectrum_dict,
    validate_spectrum,
)

ROOT = Path(__file__).resolve().parents[1]


# --- import discipline ----------------------------------------------------------------------------


def test_importing_render_does_not_import_mitsuba():
    code = (
        "import sys, showroom, showroom.render, showroom.render.mitsuba.variants, "
        "showroom.render.mitsuba.spectra, showroom.render.mitsuba.dye, "
        "showroom.render.mitsuba.render\n"
        "bad = [m for m in ('mitsuba', 'drjit', 'colour') if m in sys.modules]\n"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == ""


# --- libLLVM discovery ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, version",
    [
        ("libLLVM-15.so.1", 15),  # Debian 12's default
        ("libLLVM-14.0.6.so.1", 14),
        ("libLLVM-19.so", 19),
        ("libLLVM.so.19.1", 19),  # Debian's libllvm19 package
        ("libLLVM.so", None),
        ("libLLVMSupport.a", None),
    ],
)
def test_libllvm_version_from_name(name, version):
    assert setup.libllvm_version(Path("/usr/lib/x86_64-linux-gnu") / name) == version


def test_find_libllvm_takes_the_newest_at_least_16(tmp_path):
    multiarch, versioned = tmp_path / "multiarch", tmp_path / "llvm-18" / "lib"
    multiarch.mkdir()
    versioned.mkdir(parents=True)
    for name in ("libLLVM-15.so.1", "libLLVM-14.so", "libLLVM-17.so.1"):
        (multiarch / name).write_bytes(b"")
    (versioned / "libLLVM.so.18.1").write_bytes(b"")
    dirs = (str(multiarch), str(tmp_path / "llvm-*" / "lib"))
    assert setup.find_libllvm(dirs=dirs) == versioned / "libLLVM.so.18.1"
    assert setup.find_libllvm(min_version=19, dirs=dirs) is None
    (multiarch / "libLLVM-17.so.1").unlink()
    (versioned / "libLLVM.so.18.1").unlink()
    assert setup.find_libllvm(dirs=dirs) is None  # only 14 and 15 left: both too old


def test_configure_libllvm_keeps_the_users_choice(monkeypatch):
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", "/opt/llvm/libLLVM-18.so")
    monkeypatch.setattr(setup, "find_libllvm", lambda *a, **k: Path("/x/libLLVM-19.so"))
    assert setup.configure_libllvm() == "/opt/llvm/libLLVM-18.so"


def test_configure_libllvm_sets_the_found_library(monkeypatch):
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", "")  # restored to its real state afterwards
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH")
    monkeypatch.setattr(setup, "find_libllvm", lambda *a, **k: Path("/x/libLLVM.so.19.1"))
    assert setup.configure_libllvm() == "/x/libLLVM.so.19.1"
    import os

    assert os.environ["DRJIT_LIBLLVM_PATH"] == "/x/libLLVM.so.19.1"


def test_llvm_with_libllvm_15_is_refused(monkeypatch, tmp_path):
    lib = tmp_path / "libLLVM-15.so.1"
    lib.write_bytes(b"")
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(lib))
    ok, why = setup._llvm_usable()
    assert not ok and "15" in why and ">= 16" in why


# --- variant choice (monkeypatched back-ends) -----------------------------------------------------

ALL = ["scalar_rgb", "scalar_spectral", "llvm_ad_rgb", "llvm_ad_spectral", "cuda_ad_spectral"]


def _fake_backends(monkeypatch, cuda: bool, llvm: bool, compiled=ALL):
    monkeypatch.setattr(setup, "_compiled_variants", lambda: list(compiled))
    monkeypatch.setattr(setup, "configure_libllvm", lambda: None)
    monkeypatch.setitem(setup._BACKEND_CHECKS, "cuda",
                        lambda: (cuda, "" if cuda else "no CUDA device"))
    monkeypatch.setitem(setup._BACKEND_CHECKS, "llvm",
                        lambda: (llvm, "" if llvm else "no libLLVM >= 16 found"))


@pytest.mark.parametrize(
    "cuda, llvm, expected",
    [
        (True, True, "cuda_ad_spectral"),
        (False, True, "llvm_ad_spectral"),
        (False, False, "scalar_spectral"),
    ],
)
def test_choose_variant_falls_back_in_order(monkeypatch, cuda, llvm, expected):
    _fake_backends(monkeypatch, cuda, llvm)
    variant, why = setup.choose_variant()
    assert variant == expected
    if expected == "scalar_spectral":
        assert "no CUDA device" in why and "libLLVM" in why


def test_choose_variant_skips_variants_not_compiled(monkeypatch):
    _fake_backends(monkeypatch, True, True, compiled=["scalar_spectral", "llvm_ad_spectral"])
    assert setup.choose_variant()[0] == "llvm_ad_spectral"


def test_requested_variant_not_available_lists_the_available(monkeypatch):
    _fake_backends(monkeypatch, cuda=False, llvm=True)
    with pytest.raises(InputError) as err:
        setup.choose_variant("cuda_ad_spectral")
    msg = str(err.value)
    assert "no CUDA device" in msg and "llvm_ad_spectral" in msg and "scalar_spectral" in msg
    assert "cuda_ad_spectral," not in msg.split("available:")[1]
    with pytest.raises(InputError, match="not compiled"):
        setup.choose_variant("metal_ad_spectral")
    with pytest.raises(InputError, match="spectrally") as err:
        setup.choose_variant("llvm_ad_rgb")
    assert "scalar_rgb" not in str(err.value)


def test_scalar_fallback_logs_a_warning(monkeypatch, caplog):
    _fake_backends(monkeypatch, cuda=False, llvm=False)

    class FakeMitsuba:
        current = None

        def variant(self):
            return self.current

        def set_variant(self, v):
            self.current = v

    fake = FakeMitsuba()
    monkeypatch.setattr(setup, "import_mitsuba", lambda: fake)
    monkeypatch.setattr(setup, "_chosen", {})
    monkeypatch.setattr(setup, "register_plugins", lambda: None)  # the name variants calls
    with caplog.at_level("WARNING", logger="showroom.render"):
        assert setup.select_variant() == "scalar_spectral"
    assert fake.current == "scalar_spectral"
    assert any("scalar_spectral" in r.message and "libLLVM" in r.message for r in caplog.records)


# --- spectra → Mitsuba dicts ----------------------------------------------------------------------


def test_regular_spectrum_is_extended_on_its_own_grid():
    w = np.arange(380.0, 781.0, 5.0)
    v = np.linspace(0.2, 0.6, w.size)
    d = spectrum_dict(w, v)
    assert d["type"] == "regular"
    assert (d["wavelength_min"], d["wavelength_max"]) == MITSUBA_RANGE
    values = np.array([float(x) for x in d["values"].split(",")])
    # 360–830 nm in 5 nm steps is 95 samples; 4 repeated in front (360–375), 10 behind (785–830).
    assert values.size == 95
    np.testing.assert_allclose(values[:5], 0.2)
    np.testing.assert_allclose(values[-11:], 0.6)
    np.testing.assert_allclose(values[4:-10], v, rtol=1e-8)
    assert v[0] == 0.2  # the caller's array is untouched


def test_irregular_spectrum_keeps_its_samples():
    w = np.array([400.0, 450.0, 460.0, 700.0])
    v = np.array([0.1, 0.5, 0.4, 0.9])
    d = spectrum_dict(w, v)
    assert d["type"] == "irregular"
    ws = [float(x) for x in d["wavelengths"].split(",")]
    vs = [float(x) for x in d["values"].split(",")]
    assert ws == [360.0, 400.0, 450.0, 460.0, 700.0, 830.0]
    assert vs == [0.1, 0.1, 0.5, 0.4, 0.9, 0.9]


@pytest.mark.parametrize(
    "w, v, match",
    [
        ([300.0, 400.0, 500.0], [0.1, 0.2, 0.3], "outside Mitsuba's 360-830"),
        ([400.0, 500.0, 900.0], [0.1, 0.2, 0.3], "outside Mitsuba's 360-830"),
        ([400.0, 500.0, 600.0], [0.1, np.nan, 0.3], "NaN"),
        ([400.0, np.nan, 600.0], [0.1, 0.2, 0.3], "NaN"),
        ([400.0, 500.0, 500.0], [0.1, 0.2, 0.3], "increase"),
        ([400.0], [0.1], "two samples"),
        ([400.0, 500.0], [0.1, -0.2], "negative"),
    ],
)
def test_bad_spectra_raise_input_error(w, v, match):
    with pytest.raises(InputError, match=match):
        spectrum_dict(w, v)


def test_reflectance_above_one_is_refused_with_a_hint():
    with pytest.raises(InputError, match="percent"):
        reflectance_dict([400.0, 500.0, 600.0], [10.0, 50.0, 90.0])


def test_trim_cuts_at_the_range_ends():
    w, v = validate_spectrum([300.0, 400.0, 900.0], [0.0, 1.0, 6.0], trim=True)
    # 360 lies 60 % of the way from 300 to 400; 830 is 430/500 of the way from 400 to 900.
    np.testing.assert_allclose(w, [360.0, 400.0, 830.0])
    np.testing.assert_allclose(v, [0.6, 1.0, 1.0 + 5.0 * 430 / 500])


def test_unknown_illuminant_lists_the_choices():
    with pytest.raises(InputError, match="D65"):
        illuminant_dict("D66")


def test_illuminant_luminance_matches_colour_science():
    import colour

    # colour-science's own integration of S·ȳ (k = 1) over the 1 nm observer, with the
    # illuminant brought to 1 nm by linear interpolation as Mitsuba sees it.
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    for name in ("A", "D65", "FL11"):
        sd = colour.SDS_ILLUMINANTS[name].copy()
        sd.interpolator = colour.LinearInterpolator
        sd.extrapolator_kwargs = {"method": "Constant", "left": None, "right": None}
        sd = sd.align(cmfs.shape)
        ref = colour.sd_to_XYZ(sd, cmfs, method="Integration", k=1)[1] / np.sum(cmfs.values[:, 1])
        assert luminance_weight(sd.wavelengths, sd.values) == pytest.approx(ref, rel=2e-3)
        w, v = emitter_samples(name, intensity=2.5)
        assert luminance_weight(w, v) == pytest.approx(2.5, rel=1e-9)
        assert w[0] >= 360 and w[-1] <= 830


def test_fl11_reaches_mitsuba_at_5nm():
    import colour

    d = illuminant_dict("FL11")
    values = np.array([float(x) for x in d["values"].split(",")])
    assert d["type"] == "regular" and values.size == 95  # 360–830 nm every 5 nm
    sd = colour.SDS_ILLUMINANTS["FL11"]
    # The 611 nm europium line: the tabulated peak at 610 nm is kept, not smoothed away.
    i = int((610 - 360) / 5)
    ratio = sd[610] / sd[600]
    assert values[i] / values[i - 2] == pytest.approx(ratio, rel=1e-6)


# --- the dye dict (no render) ---------------------------------------------------------------------


def test_dye_texture_dict_resamples_irregular_to_1nm():
    from showroom.render.mitsuba.dye import dye_texture_dict

    d = dye_texture_dict([400.0, 500.0, 600.5], [0.2, 0.4, 0.8], alpha=0.5)
    values = np.array([float(x) for x in d["values"].split(",")])
    assert d["type"] == "showroom_dye" and d["alpha"] == 0.5
    assert (d["wavelength_min"], d["wavelength_max"], values.size) == (360.0, 830.0, 471)
    assert values[450 - 360] == pytest.approx(0.3)  # halfway between 400 and 500 nm
    with pytest.raises(InputError, match="alpha map"):
        dye_texture_dict([400.0, 500.0], [0.2, 0.4], alpha=np.ones((2, 2, 3)))


# --- outputs (no render) --------------------------------------------------------------------------


def test_xyz_outputs_exr_and_png(tmp_path):
    import colour
    import OpenImageIO as oiio

    from showroom.render.mitsuba.render import xyz_to_outputs

    cs = colour.RGB_COLOURSPACES["sRGB"]
    white = cs.matrix_RGB_to_XYZ.sum(axis=1)  # linear sRGB (1, 1, 1)
    red = cs.matrix_RGB_to_XYZ @ np.array([0.5, 0.0, 0.0])
    xyz = np.array([[white, red]], dtype=np.float32)
    out = xyz_to_outputs(xyz, tmp_path / "x.exr", tmp_path / "x.png")
    assert out["png_clipped"] == 0
    inp = oiio.ImageInput.open(str(tmp_path / "x.exr"))
    assert tuple(inp.spec().channelnames) == ("X", "Y", "Z")
    assert inp.spec().get_string_attribute("compression") == "none"  # float noise: stored as is
    np.testing.assert_array_equal(inp.read_image("float"), xyz)
    inp.close()
    inp = oiio.ImageInput.open(str(tmp_path / "x.png"))
    png = inp.read_image("uint8")
    inp.close()
    # sRGB encoding of 0.5 by colour-science: 0.7354 → 188 of 255.
    enc = round(float(colour.cctf_encoding(0.5, "sRGB")) * 255)
    np.testing.assert_array_equal(png[0], [[255, 255, 255], [enc, 0, 0]])
    assert not list(tmp_path.glob(".*"))  # no temporary files left


# --- renders --------------------------------------------------------------------------------------



@pytest.mark.slow
def test_patch_check_colorchecker_under_a_d65_fl11(llvm):
    from showroom.render.mitsuba.patches import patch_check

    result = patch_check(("A", "D65", "FL11"))
    assert result["variant"] == "llvm_ad_spectral"
    for ill, entry in result["illuminants"].items():
        assert len(entry["patches"]) == 24
        assert entry["max_dE00"] <= 0.5, (ill, entry["patches"])
        # A perfect white renders at colour-science's white of the illuminant (Y = 1): the
        # absolute scale of the module's convention.
        np.testing.assert_allclose(entry["white_XYZ"], entry["white_XYZ_reference"], rtol=3e-3)
    assert result["max_dE00"] <= 0.5


@pytest.mark.slow
def test_patch_check_hdrfilm_and_10_degree_observer(llvm):
    from showroom.render.mitsuba.patches import patch_check

    hdr = patch_check(("A", "D65"), spp=64, film="hdrfilm", importance=False)
    assert hdr["max_dE00"] <= 0.5
    ten = patch_check(("D65",), spp=64, observer=10)
    assert ten["observer"] == "CIE 1964 10 Degree Standard Observer"
    assert ten["max_dE00"] <= 0.5


def _patches(reflectances, illuminant="FL11", spp=64, size=8):
    from showroom.render.mitsuba.patches import patch_means, patch_scene_dict
    from showroom.render.mitsuba.render import render_xyz

    scene = patch_scene_dict(reflectances, illuminant, size=size, spp=spp)
    return patch_means(render_xyz(scene, spp, progress=False), len(reflectances), size)


@pytest.mark.slow
def test_dye_plugin_matches_plain_reflectance_and_colour_science(llvm):
    import colour

    from showroom.colour.spaces import XYZ_to_Lab
    from showroom.colour.difference import delta_E
    from showroom.colour.spectral import reflectance_to_XYZ
    from showroom.colour.cie import whitepoint_xy
    from showroom.render.mitsuba.dye import dye_texture_dict

    cc = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    sds = [cc[k] for k in ("red", "yellow", "blue", "neutral 5 (.70 D)")]
    plain = _patches([reflectance_dict(sd) for sd in sds])
    dye = _patches([dye_texture_dict(sd.wavelengths, sd.values) for sd in sds])
    # Same seed, same wavelengths, same linear interpolation: equal up to float32 rounding.
    np.testing.assert_allclose(dye, plain, rtol=1e-4)
    ref = np.array([reflectance_to_XYZ(sd, "FL11", 2) for sd in sds])
    wp = whitepoint_xy("FL11", 2)
    assert delta_E(XYZ_to_Lab(dye, wp), XYZ_to_Lab(ref, wp)).max() <= 0.5


@pytest.mark.slow
def test_dye_alpha_scales_luminance(llvm):
    import colour

    from showroom.render.mitsuba.dye import dye_texture_dict

    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["orange"]
    half = np.full((8, 8), 0.5)
    xyz = _patches(
        [
            dye_texture_dict(sd.wavelengths, sd.values),
            dye_texture_dict(sd.wavelengths, sd.values, alpha=0.5),
            dye_texture_dict(sd.wavelengths, sd.values, alpha=half),
        ],
        "D65",
    )
    # α multiplies R(λ) at every wavelength: X, Y and Z all halve (the patches lie in different
    # pixels, so they see different wavelength samples: equal within that noise).
    np.testing.assert_allclose(xyz[1] / xyz[0], 0.5, rtol=2e-3)
    np.testing.assert_allclose(xyz[2] / xyz[0], 0.5, rtol=2e-3)
    assert half[0, 0] == 0.5  # the caller's map is untouched


@pytest.mark.slow
def test_dye_alpha_map_varies_across_the_patch(llvm):
    import colour

    from showroom.render.mitsuba.dye import dye_texture_dict
    from showroom.render.mitsuba.patches import patch_scene_dict
    from showroom.render.mitsuba.render import render_xyz

    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["white 9.5 (.05 D)"]
    alpha = np.ones((8, 8))
    alpha[:, :4] = 0.25  # the left half of the image darker
    scene = patch_scene_dict([dye_texture_dict(sd.wavelengths, sd.values, alpha)], "D65",
                             size=8, spp=16)
    y = render_xyz(scene, 16, progress=False)[..., 1]
    # Columns well inside each half (bilinear filtering blends the texels next to the edge).
    inner = sorted([y[:, 1:3].mean(), y[:, 5:7].mean()])
    assert inner[0] / inner[1] == pytest.approx(0.25, rel=0.02)


@pytest.mark.slow
def test_directional_light_unit_irradiance_gives_white_y_1(llvm):
    from showroom.render.mitsuba.render import look_at, render_xyz, xyz_film_dict

    # A white Lambertian patch facing a directional light of irradiance E (luminance weight 1)
    # returns radiance E/π; the reflectance-factor scale (×π) makes it Y = 1.
    scene = {
        "type": "scene",
        "integrator": {"type": "direct"},
        "sun": {"type": "directional", "direction": [0, 0, -1],
                "irradiance": illuminant_dict("D65", 1.0)},
        "patch": {"type": "rectangle", "bsdf": {"type": "diffuse",
                                                  "reflectance": {"type": "uniform",
                                                                  "value": 1.0}}},
        "camera": {"type": "orthographic",
                   "to_world": look_at([0, 0, 5], [0, 0, 0], [0, 1, 0]) @ np.diag([.5, .5, 1, 1]),
                   "film": xyz_film_dict(4, 4, rfilter="box", importance="D65"),
                   "sampler": {"type": "multijitter", "sample_count": 64}},
    }
    xyz = render_xyz(scene, 64, progress=False).reshape(-1, 3).mean(0)
    # D65's white under the 2° observer (colour-science: 0.95047, 1, 1.08883).
    np.testing.assert_allclose(xyz, [0.95047, 1.0, 1.08883], rtol=5e-3)
    assert math.isclose(float(xyz[1]), 1.0, rel_tol=2e-3)


@pytest.mark.slow
def test_seeds_and_passes(llvm):
    import colour

    from showroom.render.mitsuba.patches import patch_scene_dict
    from showroom.render.mitsuba.render import render_xyz

    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["purple"]
    scene = patch_scene_dict([reflectance_dict(sd)], "FL11", size=4, spp=16,
                             sampler="independent", importance=False)
    a = render_xyz(scene, 16, seed=3, progress=False)
    b = render_xyz(scene, 16, seed=3, progress=False)
    c = render_xyz(scene, 16, seed=4, progress=False)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # 64 spp in passes of 16 (4 × 4 px × 16 = 256 samples a pass): the same mean within noise.
    one = render_xyz(scene, 256, seed=5, progress=False)
    many = render_xyz(scene, 256, seed=5, progress=True, pass_samples=256)
    assert not np.array_equal(one, many)  # the passes really ran with their own seeds
    np.testing.assert_allclose(many.mean((0, 1)), one.mean((0, 1)), rtol=0.03)


@pytest.mark.slow
def test_bitmaps_are_fresh_at_each_load(llvm):
    import mitsuba as mi

    from showroom.render.mitsuba.render import load_scene

    rgb = np.full((4, 4, 3), 0.5, dtype=np.float32)
    rgb[..., 0] = 0.8
    bitmap = mi.Bitmap(rgb)
    texture = {"type": "bitmap", "bitmap": bitmap}
    for _ in range(2):
        load_scene(texture)
    # A spectral variant rewrites a bitmap it is given in place (docs/architecture.md §Rendering); ours are copies.
    np.testing.assert_array_equal(np.array(bitmap), rgb)
    from_array = {"type": "bitmap", "bitmap": rgb}
    load_scene(from_array)
    np.testing.assert_array_equal(from_array["bitmap"], rgb)


@pytest.mark.slow
def test_dye_plugin_in_scalar_variant(llvm):
    import colour

    from showroom.render.mitsuba.dye import dye_texture_dict

    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["green"]
    try:
        setup.select_variant("scalar_spectral")
        scalar = _patches([dye_texture_dict(sd.wavelengths, sd.values, alpha=0.5)], "D65",
                          spp=16, size=4)
    finally:
        setup.select_variant("llvm_ad_spectral")
    vector = _patches([dye_texture_dict(sd.wavelengths, sd.values, alpha=0.5)], "D65",
                      spp=16, size=4)
    np.testing.assert_allclose(scalar, vector, rtol=0.02)
