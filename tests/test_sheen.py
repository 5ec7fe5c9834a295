"""The Charlie sheen (KHR_materials_sheen; Estevez & Kulla 2017) in NumPy, as a Mitsuba BSDF and in
the preview's shader.

References from outside the code under test: the distribution's normalisation (∫D cosθh dω = 1,
the paper's eq. 2 by construction), Dassault Systèmes' Enterprise PBR 2021x curve fit of the same
BRDF's directional albedo, E(μ, α) = 0.65584461 (1 − μ)³ + 1 / (4.16526551 +
exp(−7.97291361 √α + 6.33516894)), Helmholtz reciprocity and energy conservation (a white furnace),
and for the renderers the closed form of a flat patch lit by a directional light.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from showroom.render.mitsuba import sheen as ms
from showroom.render.preview import configure_environment

configure_environment()


def _dspbr_fit(mu, alpha):
    c = 1.0 - mu
    return 0.65584461 * c ** 3 + 1.0 / (4.16526551 + np.exp(-7.97291361 * np.sqrt(alpha)
                                                             + 6.33516894))


def test_charlie_distribution_is_normalised():
    t = (np.arange(4000) + 0.5) * (0.5 * math.pi / 4000)
    for r in (0.3, 0.6, 1.0):
        d = ms.charlie_D(np.cos(t), r * r)
        total = 2 * math.pi * np.sum(d * np.cos(t) * np.sin(t)) * (0.5 * math.pi / 4000)
        assert total == pytest.approx(1.0, abs=2e-3)


def test_directional_albedo_against_the_enterprise_pbr_fit():
    errors = []
    for r in np.linspace(0.3, 1.0, 8):
        for mu in np.linspace(0.05, 1.0, 12):
            errors.append(ms.albedo_lookup(mu, r) - _dspbr_fit(mu, r * r))
    errors = np.abs(errors)
    # the fit is a coarse one (a cubic in 1 − μ plus a constant); without the shadowing term
    # the albedo would be twice as large near normal incidence
    assert errors.mean() < 0.04 and errors.max() < 0.15
    # the table against a finer quadrature
    assert ms.albedo_lookup(0.5, 0.6) == pytest.approx(ms.directional_albedo(0.5, 0.6, n=256),
                                                       abs=3e-3)


def test_albedo_is_at_most_one_and_falls_towards_normal_incidence():
    table = ms.albedo_table()
    assert table.min() >= 0 and table.max() <= 1
    # r ≥ 0.2 (every glTF sample): E decreases with μ (a grazing lobe)
    rows = table[7:]
    assert np.all(np.diff(rows[:, 4:], axis=1) <= 1e-6)


def test_numpy_brdf_is_reciprocal(rng):
    v = rng.standard_normal((500, 2, 3))
    v[..., 2] = np.abs(v[..., 2])
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    a = ms.sheen_brdf(v[:, 0], v[:, 1], 0.6)
    b = ms.sheen_brdf(v[:, 1], v[:, 0], 0.6)
    np.testing.assert_allclose(a, b, rtol=1e-12)


# --- the Mitsuba plugin ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mi():
    from showroom.errors import InputError
    from showroom.render.mitsuba import variants as setup

    setup.configure_libllvm()
    try:
        setup.select_variant("llvm_ad_spectral")
    except InputError as exc:
        pytest.skip(f"llvm_ad_spectral not available: {exc}")
    import mitsuba

    from showroom.render.mitsuba.scene import register_scene_plugins

    register_scene_plugins()
    return mitsuba


def _si(mi, mu, wavelength=550.0):
    import drjit as dr

    si = dr.zeros(mi.SurfaceInteraction3f)
    si.wi = mi.Vector3f(float(math.sqrt(1 - mu * mu)), 0.0, float(mu))
    si.wavelengths = mi.Spectrum(wavelength)
    return si


def _albedo(mi, bsdf, mu, n=100_000, seed=0):
    """Directional albedo of ``bsdf`` at μ by its own sampling and by uniform sampling of eval."""
    import drjit as dr

    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, n)
    ctx = mi.BSDFContext()
    si = _si(mi, mu)
    _, w = bsdf.sample(ctx, si, sampler.next_1d(), sampler.next_2d())
    d = mi.warp.square_to_uniform_hemisphere(sampler.next_2d())
    e = bsdf.eval(ctx, si, d)
    return float(dr.mean(w[0])[0]), float(dr.mean(e[0])[0]) * 2 * math.pi


def test_the_albedo_table_is_made_for_a_sheen_bsdf_not_for_the_plugin(mi):
    """Every render registers the plugin; only a scene with sheen needs the table (a second or
    two of quadrature), so a plain BSDF loads without making it and a sheen BSDF makes it."""
    ms.albedo_table.cache_clear()
    mi.load_dict({"type": "diffuse", "reflectance": 0.5})
    assert ms.albedo_table.cache_info().currsize == 0
    mi.load_dict({"type": "showroom_sheen", "sheen_roughness": 0.5, "sheen_weight": 1.0,
                  "base": {"type": "diffuse", "reflectance": 0.5}})
    assert ms.albedo_table.cache_info().currsize == 1


def test_plugin_albedo_matches_the_table_by_sampling_and_by_eval(mi):
    for r in (0.3, 0.8):
        bsdf = mi.load_dict({"type": "showroom_sheen", "sheen_roughness": r, "sheen_weight": 1.0,
                             "base": {"type": "diffuse", "reflectance": 0.0}})
        for mu in (0.2, 0.7):
            sampled, uniform = _albedo(mi, bsdf, mu)
            assert sampled == pytest.approx(ms.albedo_lookup(mu, r), abs=0.01)
            assert uniform == pytest.approx(ms.albedo_lookup(mu, r), abs=0.01)


def test_white_furnace_sheen_over_a_white_base_keeps_energy(mi):
    for r in (0.3, 0.6, 1.0):
        bsdf = mi.load_dict({"type": "showroom_sheen", "sheen_roughness": r, "sheen_weight": 1.0,
                             "base": {"type": "diffuse", "reflectance": 1.0}})
        for mu in (0.1, 0.5, 0.95):
            sampled, _ = _albedo(mi, bsdf, mu, seed=3)
            # the layer cannot exceed 1 (the min() of the albedo scaling loses a little)
            assert 0.5 < sampled <= 1.0 + 0.01


def test_plugin_is_reciprocal(mi, rng):
    bsdf = mi.load_dict({"type": "showroom_sheen", "sheen_roughness": 0.6, "sheen_weight": 0.8,
                         "base": {"type": "diffuse", "reflectance": 0.4}})
    ctx = mi.BSDFContext()
    v = rng.standard_normal((64, 2, 3))
    v[..., 2] = np.abs(v[..., 2]) + 0.05
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    f = []
    for a, b in ((0, 1), (1, 0)):
        si = _si(mi, 0.5)
        si.wi = mi.Vector3f(v[:, a, 0], v[:, a, 1], v[:, a, 2])
        wo = mi.Vector3f(v[:, b, 0], v[:, b, 1], v[:, b, 2])
        f.append(np.asarray(bsdf.eval(ctx, si, wo)[0]) / v[:, b, 2])  # eval holds cosθo
    np.testing.assert_allclose(f[0], f[1], rtol=2e-4)


def test_a_sheen_colour_is_spectral(mi):
    """Navy's sheen colour (0.05, 0.17, 0.5) is recovered to a blue spectrum: the grazing sheen
    of a black base reflects more at 450 nm than at 600 nm."""
    spec = ms.sheen_spectrum((0.05, 0.17, 0.5))
    assert spec(450.0) > 3 * spec(600.0)
    from showroom.render.mitsuba.spectra import spectrum_dict

    bsdf = mi.load_dict({"type": "showroom_sheen", "sheen_roughness": 0.6, "sheen_weight": 0.5,
                         "sheen_colour": spectrum_dict(spec.wavelengths, spec.values),
                         "base": {"type": "diffuse", "reflectance": 0.01}})
    ctx = mi.BSDFContext()
    wo = mi.Vector3f(0.0, math.sqrt(1 - 0.04), 0.2)  # grazing, across the plane of incidence
    blue = bsdf.eval(ctx, _si(mi, 0.2, 450.0), wo)[0]
    red = bsdf.eval(ctx, _si(mi, 0.2, 600.0), wo)[0]
    assert float(blue[0]) > 3 * float(red[0])


# --- a flat patch under a directional light: both renderers against the closed form -------------


def _patch_scene(theta_deg: float, sheen=(1.0, 1.0, 1.0), roughness=0.6, dye=0.3):
    from showroom.model.lights import Camera, Light, Render
    from showroom.model.geometry import GeneratedMesh, Object
    from showroom.model.materials import Material, Sheen
    from showroom.model.scene import Scene
    from showroom.model.spectrum import Spectrum
    from showroom.io.spectrum_syntax import illuminant_spectrum

    t = math.radians(theta_deg)
    mat = Material("velvet", "fabric", Spectrum.constant(dye),
                   sheen=Sheen(colour=sheen, roughness=roughness))
    light = Light("sun", "directional", illuminant_spectrum("D65"), 1.0, "D65",
                  direction=(-math.sin(t), 0.0, -math.cos(t)))
    cam = Camera(position=(0.0, 0.0, 40.0), target=(0.0, 0.0, 0.0), fov=1.2)
    return Scene(objects=(Object("patch", GeneratedMesh("patch", {"size": 2.0}), "velvet"),),
                 materials={"velvet": mat}, lights=(light,), camera=cam,
                 render=Render(width=16, height=16, spp=16))


def _closed_form_Y(theta_deg, roughness=0.6, dye=0.3, weight=1.0):
    """Y of the patch seen head-on (μo = 1) under irradiance 1 at θ: π·cosθ·f, white sheen."""
    t = math.radians(theta_deg)
    wo, wi = np.array([0.0, 0.0, 1.0]), np.array([math.sin(t), 0.0, math.cos(t)])
    sheen = ms.sheen_brdf(wo, wi, roughness)
    scale = float(ms.albedo_scaling(1.0, math.cos(t), weight, roughness))
    return math.pi * math.cos(t) * (dye / math.pi * scale + weight * sheen)


@pytest.mark.parametrize("theta", [0.0, 75.0])
def test_both_renderers_match_the_closed_form_on_a_patch(mi, theta):
    from showroom.colour.spaces import linear_srgb_to_XYZ
    from showroom.render.backends import render_scene
    from showroom.render.preview import preview_available
    from showroom.render.preview.colour import srgb8_to_linear

    scene = _patch_scene(theta)
    expected = _closed_form_Y(theta)
    xyz = render_scene(scene, backend="mitsuba", progress=False).xyz
    assert float(xyz[4:12, 4:12, 1].mean()) == pytest.approx(expected, rel=0.02)
    ok, why = preview_available()
    if not ok:
        pytest.skip(f"no off-screen OpenGL for the preview: {why}")
    from showroom.render.preview import Preview

    with Preview(scene) as p:
        img = p.render()
    y = linear_srgb_to_XYZ(srgb8_to_linear(img[4:12, 4:12]).mean(axis=(0, 1)))[1]
    assert y == pytest.approx(expected, rel=0.03, abs=0.004)


# --- GlamVelvetSofa's five variants against the Khronos reference screenshot ----------------------

SHARED_DATA = __import__("pathlib").Path(__file__).resolve().parents[2] / "shared" / "data"
# Fabric regions of screenshot_variants.jpg (x0, x1, y0, y1), one per sofa, clear of overlaps.
_BOXES = {"Black": (30, 190, 80, 125), "Champagne": (110, 300, 190, 240),
          "Gray": (200, 330, 275, 325), "Navy": (290, 500, 375, 430),
          "Pale Pink": (390, 700, 470, 530)}


def _lch(lab):
    return lab[0], math.hypot(lab[1], lab[2]), math.degrees(math.atan2(lab[2], lab[1])) % 360


def _hue_diff(a, b):
    return abs((a - b + 180) % 360 - 180)


@pytest.mark.slow
def test_velvet_sofa_variants_look_as_the_khronos_reference(mi, tmp_path):
    glb, shot = SHARED_DATA / "glam-velvet-sofa" / "GlamVelvetSofa.glb", \
        SHARED_DATA / "glam-velvet-sofa" / "screenshot_variants.jpg"
    if not glb.is_file() or not shot.is_file():
        pytest.skip("real data not present: ../shared/data/glam-velvet-sofa")
    from showroom.render.preview import preview_available

    ok, why = preview_available()
    if not ok:
        pytest.skip(f"the fabric mask needs the preview's segmentation: {why}")
    import OpenImageIO as oiio

    from showroom.pipeline.studio import studio_scene
    from showroom.colour.spaces import XYZ_to_Lab, linear_srgb_to_XYZ
    from showroom.colour.encoding import srgb_decode
    from showroom.render.backends import render_scene
    from showroom.render.preview import Preview

    img = np.asarray(oiio.ImageBuf(str(shot)).get_pixels(oiio.FLOAT))[..., :3]
    reference = {}
    for name, (x0, x1, y0, y1) in _BOXES.items():
        lin = srgb_decode(img[y0:y1, x0:x1].reshape(-1, 3).astype(np.float64))
        reference[name] = _lch(XYZ_to_Lab(linear_srgb_to_XYZ(lin.mean(axis=0))))
    scene, variants = studio_scene(glb, "sofa", tmp_path)
    scene = scene.with_render(width=64, height=48, spp=16)
    with Preview(scene) as p:
        fabric = p.object_mask("sofa/GlamVelvetSofa_fabric")
    ours = {}
    for v in variants:
        xyz = render_scene(scene.with_gltf_variant("sofa", v), progress=False).xyz
        ours[v] = _lch(XYZ_to_Lab(xyz[fabric].mean(axis=0)))
    assert ours["Navy"][1] > 10 and _hue_diff(ours["Navy"][2], 270) < 30  # clearly blue
    assert ours["Gray"][1] < 4  # neutral grey
    assert ours["Black"][0] < 25 and ours["Black"][0] == min(v[0] for v in ours.values())
    for v in ("Navy", "Pale Pink", "Champagne"):  # hue and chroma as the reference shows
        assert _hue_diff(ours[v][2], reference[v][2]) < 20, v
        assert 0.6 < ours[v][1] / reference[v][1] < 1.6, v
    # lightness order as the reference: black < navy < champagne < gray < pale pink
    order = sorted(ours, key=lambda v: ours[v][0])
    assert order == sorted(reference, key=lambda v: reference[v][0])


def _velvet_ball(sheen: bool):
    from showroom.model.lights import Camera, Light, Render
    from showroom.model.geometry import GeneratedMesh, Object
    from showroom.model.materials import Material, Sheen
    from showroom.model.scene import Scene
    from showroom.model.spectrum import Spectrum
    from showroom.io.spectrum_syntax import illuminant_spectrum

    mat = Material("navy", "fabric", Spectrum.constant(0.01), brdf="gltf",
                   sheen=Sheen((0.05, 0.17, 0.5), 0.6) if sheen else None)
    ball = GeneratedMesh("rounded_box", {"width": 1.0, "height": 1.0, "depth": 1.0,
                                         "radius": 0.5, "round_steps": 24})
    light = Light("key", "directional", illuminant_spectrum("D65"), 1.0, "D65",
                  direction=(0.0, 0.0, -1.0))  # from the camera: the rim is grazing both ways
    return Scene(objects=(Object("ball", ball, "navy"),), materials={"navy": mat},
                 lights=(light,), camera=Camera((0.0, 0.0, 30.0), fov=2.4),
                 render=Render(width=48, height=48, spp=32))


@pytest.mark.parametrize("backend", ["mitsuba", "pyrender"])
def test_velvet_has_a_bright_grazing_rim(mi, backend):
    """A navy velvet ball lit from the camera: its rim (grazing view and light) is brighter than
    its centre with the sheen; a matte body is darkest there (Lambert's cosine)."""
    from showroom.render.backends import render_scene

    if backend == "pyrender":
        from showroom.render.preview import preview_available

        ok, why = preview_available()
        if not ok:
            pytest.skip(f"no off-screen OpenGL for the preview: {why}")
    yy, xx = np.mgrid[0:48, 0:48]
    r = np.hypot(xx + 0.5 - 24, yy + 0.5 - 24) / 19.1  # radius 0.5 / (30 tan 1.2°) × 24 px
    centre, rim = r < 0.4, (r > 0.8) & (r < 0.92)
    ratio = {}
    for sheen in (True, False):
        y = render_scene(_velvet_ball(sheen), backend=backend, progress=False).xyz[..., 1]
        ratio[sheen] = float(y[rim].mean() / y[centre].mean())
    assert ratio[True] > 1.5 and ratio[False] < 0.8
