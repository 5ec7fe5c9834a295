"""The preview's traced vertex visibility (showroom.render.preview.visibility) against closed
forms: the view factor from a differential area to a parallel coaxial disc, R²/(R² + h²)
(Howell's catalogue of radiation configuration factors), the view factor of an unobstructed plane's
sky, (1 + cos β)/2 for a normal tilted β from the zenith, and by symmetry a rectangle light half
hidden by a shelf over half of it; then the shoe's collar in the preview against the physical
render (its inside is hidden from most of the sky)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from showroom.render.preview import configure_environment

configure_environment()

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def _disc(radius: float, height: float, n: int = 96):
    """A disc of ``radius`` at ``height`` over the origin, facing down: ``(vertices, faces)``."""
    t = np.linspace(0, 2 * math.pi, n, endpoint=False)
    v = np.concatenate([[[0.0, height, 0.0]],
                        np.stack([radius * np.cos(t), np.full(n, height), radius * np.sin(t)], 1)])
    f = np.array([[0, 1 + (k + 1) % n, 1 + k] for k in range(n)])
    return v, f


def _receiver(normal=(0.0, 1.0, 0.0)):
    """One vertex at the origin with ``normal``, on a tiny triangle facing that way."""
    n0 = np.asarray(normal, float)
    t = np.cross(n0, [0.0, 0.0, 1.0])
    t /= np.linalg.norm(t)
    b = np.cross(n0, t)
    v = np.array([[0.0, 0.0, 0.0], 1e-3 * t, 1e-3 * b])
    f = np.array([[0, 1, 2]]) if np.dot(np.cross(v[1], v[2]), n0) > 0 else np.array([[0, 2, 1]])
    return v, np.tile(n0, (3, 1)), f


@pytest.mark.parametrize("ratio", [0.5, 1.0, 2.0])
def test_sky_under_a_disc_is_one_minus_the_disc_view_factor(llvm, ratio):
    from showroom.render.preview.visibility import bake_visibility

    h = 1.0
    r = ratio * h
    dv, df = _disc(r, h)
    rv, rn, rf = _receiver()
    out = bake_visibility([("receiver", rv, rn, rf, False),
                           ("disc", dv, -np.tile([0.0, 1.0, 0.0], (len(dv), 1)), df, True)])
    sky = float(out["receiver"][0, 1])
    expected = 1 - r * r / (r * r + h * h)
    # 64 cosine-weighted directions and a 96-gon for the disc
    assert sky == pytest.approx(expected, abs=0.03)
    assert out["receiver"][0, 2] == pytest.approx(0.0, abs=1e-6)  # the upper hemisphere only


@pytest.mark.parametrize("beta", [0.0, 60.0, 90.0, 135.0])
def test_an_unobstructed_plane_sees_the_sky_by_its_view_factor(llvm, beta):
    from showroom.render.preview.visibility import bake_visibility

    b = math.radians(beta)
    rv, rn, rf = _receiver((math.sin(b), math.cos(b), 0.0))
    out = bake_visibility([("receiver", rv, rn, rf, True)])["receiver"][0]
    assert out[1] == pytest.approx((1 + math.cos(b)) / 2, abs=0.04)
    assert out[1] + out[2] == pytest.approx(1.0, abs=1e-6)
    assert out[0] == 1.0  # no light given: the key is unshadowed


def test_a_shelf_over_half_the_light_hides_half_of_it(llvm):
    from showroom.render.preview.visibility import bake_visibility
    from showroom.model.lights import Light
    from showroom.io.spectrum_syntax import illuminant_spectrum

    light = Light("key", "area", illuminant_spectrum("D65"), 1.0, "D65", (0.0, 4.0, 0.0),
                  (0.0, 0.0, 0.0), (2.0, 2.0))
    # A shelf halfway up over x < 0: the rays to the light's half x < 0 cross it.
    shelf = np.array([[-5.0, 2.0, -5.0], [0.0, 2.0, -5.0], [0.0, 2.0, 5.0], [-5.0, 2.0, 5.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    rv, rn, rf = _receiver()
    out = bake_visibility([("receiver", rv, rn, rf, False),
                           ("shelf", shelf, np.tile([0.0, -1.0, 0.0], (4, 1)), faces, True)],
                          light)
    assert out["receiver"][0, 0] == pytest.approx(0.5, abs=0.02)
    out = bake_visibility([("receiver", rv, rn, rf, True)], light)
    assert out["receiver"][0, 0] == pytest.approx(1.0)


@pytest.mark.slow
def test_the_shoes_collar_is_dark_inside_as_in_the_physical_render(llvm, tmp_path):
    """The inside of the shoe's collar sees little of the sky: traced, the preview's dark lining
    is within a few L* of the physical render's; untraced it was lit by the whole sky (~10 L*
    lighter)."""
    from showroom.render.preview import preview_available

    ok, why = preview_available()
    if not ok:
        pytest.skip(f"no off-screen OpenGL for the preview: {why}")
    gltf = SHARED_DATA / "materials-variants-shoe" / "glTF" / "MaterialsVariantsShoe.gltf"
    if not gltf.is_file():
        pytest.skip("real data not present: ../shared/data/materials-variants-shoe")
    from showroom.pipeline.studio import studio_scene
    from showroom.colour.spaces import XYZ_to_Lab
    from showroom.render.backends import render_scene

    scene, _ = studio_scene(gltf, "shoe", tmp_path)
    scene = scene.with_render(width=64, height=48, spp=64, seed=0)
    phys = np.asarray(render_scene(scene, backend="mitsuba", progress=False).xyz, np.float64)
    white = float(np.percentile(phys[..., 1], 99))
    lab = {}
    for vis in (True, False):
        prev = render_scene(scene, backend="pyrender", progress=False, visibility=vis).xyz
        lab[vis] = XYZ_to_Lab(np.asarray(prev, np.float64) / white)
    lp = XYZ_to_Lab(phys / white)
    dark = (lp[..., 0] < 30) & (lab[True][..., 0] > 0)  # the lining (the floor is light)
    assert dark.sum() > 20
    traced = float(np.mean(lab[True][..., 0][dark] - lp[..., 0][dark]))
    plain = float(np.mean(lab[False][..., 0][dark] - lp[..., 0][dark]))
    assert abs(traced) < 3.0
    assert plain > traced + 4.0


# --- velvet under uniform light -----------------------------------------------------------------


def _sky_patch(dye: float, roughness: float):
    from showroom.model.lights import Camera, Light, Render
    from showroom.model.geometry import GeneratedMesh, Object
    from showroom.model.materials import Material, Sheen
    from showroom.model.scene import Scene
    from showroom.model.spectrum import Spectrum
    from showroom.io.spectrum_syntax import illuminant_spectrum

    mat = Material("velvet", "fabric", Spectrum.constant(dye),
                   sheen=Sheen(colour=(1.0, 1.0, 1.0), roughness=roughness))
    # A constant light of 1/π: a white diffuser under it shows Y = 1.
    sky = Light("sky", "constant", illuminant_spectrum("D65"), 1.0 / math.pi, "D65")
    cam = Camera(position=(0.0, 0.0, 40.0), target=(0.0, 0.0, 0.0), fov=1.2)
    return Scene(objects=(Object("patch", GeneratedMesh("patch", {"size": 2.0}), "velvet"),),
                 materials={"velvet": mat}, lights=(sky,), camera=cam,
                 render=Render(width=16, height=16, spp=64))


@pytest.mark.parametrize("roughness", [0.5, 0.8])
def test_velvet_under_a_uniform_sky_in_both_renderers(llvm, roughness):
    """A velvet patch seen head-on under uniform light reflects dye·S + E(1): the sheen's
    albedo E and the base scaled by KHR_materials_sheen's min(1 − E(μo), 1 − E(μi)) averaged
    over the sky (S, integrated here from showroom.render.mitsuba.sheen's scaling, the physical
    renderer's).  The view-side factor 1 − E(1) alone would make the base ~15 % too bright."""
    from showroom.colour.spaces import linear_srgb_to_XYZ
    from showroom.render.mitsuba import sheen as ms
    from showroom.render.backends import render_scene
    from showroom.render.preview import Preview, preview_available
    from showroom.render.preview.colour import srgb8_to_linear

    dye = 0.3
    mu = np.linspace(0.0, 1.0, 4001)
    s = 2.0 * np.trapezoid(ms.albedo_scaling(1.0, mu, 1.0, roughness) * mu, mu)
    expected = dye * s + float(ms.albedo_lookup(np.array([1.0]), np.array([roughness]))[0])
    scene = _sky_patch(dye, roughness)
    xyz = render_scene(scene, backend="mitsuba", progress=False).xyz
    assert float(xyz[4:12, 4:12, 1].mean()) == pytest.approx(expected, rel=0.02)
    ok, why = preview_available()
    if not ok:
        pytest.skip(f"no off-screen OpenGL for the preview: {why}")
    with Preview(scene) as p:
        img = p.render()
    y = linear_srgb_to_XYZ(srgb8_to_linear(img[4:12, 4:12]).mean(axis=(0, 1)))[1]
    assert y == pytest.approx(expected, rel=0.03)
    view_side_only = dye * (1 - (expected - dye * s)) + (expected - dye * s)
    assert abs(view_side_only - expected) > 0.06 * expected  # the test can tell them apart


# --- the traced visibility between the samples of a thin triangle --------------------------------


def _sliver_scene(tmp_path, dye: float):
    """A 2 × 2 patch facing the camera made of 400 upright strips (two triangles each) a
    twentieth of a pixel wide in a 16 × 16 frame, under uniform light of 1/π (a white diffuser
    shows Y = 1); ``(scene, object name, vertex count)``."""
    import trimesh

    from showroom.io.spectrum_syntax import illuminant_spectrum
    from showroom.model.geometry import MeshFile, Object
    from showroom.model.lights import Camera, Light, Render
    from showroom.model.materials import Material
    from showroom.model.scene import Scene
    from showroom.model.spectrum import Spectrum

    n = 400
    x = np.linspace(-1.0, 1.0, n + 1)
    v = np.concatenate([np.stack([x, np.full(n + 1, -1.0), np.zeros(n + 1)], 1),
                        np.stack([x, np.full(n + 1, 1.0), np.zeros(n + 1)], 1)])
    k = np.arange(n)
    f = np.concatenate([np.stack([k, k + 1, n + 1 + k + 1], 1),
                        np.stack([k, n + 1 + k + 1, n + 1 + k], 1)])
    path = tmp_path / "strips.ply"
    trimesh.Trimesh(v, f, process=False).export(path)
    sky = Light("sky", "constant", illuminant_spectrum("D65"), 1.0 / math.pi, "D65")
    cam = Camera(position=(0.0, 0.0, 40.0), target=(0.0, 0.0, 0.0), fov=2.0)
    mat = Material("dark", "fabric", Spectrum.constant(dye))
    scene = Scene(objects=(Object("strips", MeshFile(path), "dark"),),
                  materials={"dark": mat}, lights=(sky,), camera=cam,
                  render=Render(width=16, height=16, spp=1))
    return scene, "strips", len(v)


@pytest.mark.parametrize("dye", [0.03, 0.3])
def test_occluded_sky_never_lights_a_surface_more_than_the_open_sky(tmp_path, dye):
    """Every vertex sees between none and all of the sky, so no pixel of a diffuse patch under
    uniform light shows more than the dye's own albedo (Y = dye, the open sky's).  With
    multisampling a pixel whose centre lies outside a sliver triangle was given the vertex
    visibility extrapolated there (far outside [0, 1]), and the occlusion fit of a negative
    occlusion lit a dark dye up to hundreds of times its albedo (the navy shoe's bright spot at a
    UV seam)."""
    from conftest import require_preview

    require_preview()
    from showroom.colour.spaces import linear_srgb_to_XYZ
    from showroom.render.preview import Preview

    scene, name, nv = _sliver_scene(tmp_path, dye)
    vis = np.ones((nv, 4), np.float32)
    vis[:, 1] = np.tile(np.arange(nv // 2) % 2, 2)  # the sky seen from every other column
    vis[:, 2] = 0.0  # no ground
    with Preview(scene, traced={name: vis}) as p:
        y = linear_srgb_to_XYZ(p.linear())[..., 1]
    with Preview(scene, traced={name: np.ones((nv, 4), np.float32)}) as p:
        y_open = linear_srgb_to_XYZ(p.linear())[..., 1]
    assert float(np.median(y_open)) == pytest.approx(dye, rel=0.02)
    assert float(y.max()) <= dye * 1.001
    assert float(y.mean()) < 0.9 * dye  # half the vertices see no sky: the patch is darker


# --- the ground's light as the object sees it -----------------------------------------------------


@pytest.mark.parametrize("shelf, lit", [(False, 1.0), (True, 0.5)])
def test_the_lit_ground_a_vertex_sees_has_the_objects_shadow_on_it(llvm, shelf, lit):
    """A vertex 1 m over the ground facing down sees nothing but ground (ground view factor 1);
    under a distant light that lights the ground evenly the ground it sees is as lit as the
    reference point under it (lit ground 1), and with an opaque shelf over x < 0 between the
    light and the ground half of what it sees (by symmetry) is in the shelf's shadow: 0.5.
    The preview's ambient from below took the whole ground as lit as the reference point (the
    clear-coated wicker's bounce of the key off the floor 23 % over the physical render's)."""
    from showroom.io.spectrum_syntax import illuminant_spectrum
    from showroom.model.lights import Light
    from showroom.render.preview.visibility import bake_visibility

    light = Light("key", "area", illuminant_spectrum("D65"), 1.0, "D65", (0.0, 1000.0, 0.0),
                  (0.0, 0.0, 0.0), (200.0, 200.0))
    rv, rn, rf = _receiver((0.0, -1.0, 0.0))
    objects = [("receiver", rv + [0.0, 1.0, 0.0], rn, rf, not shelf)]  # one occluder at least
    if shelf:
        s = np.array([[-50.0, 2.0, -50.0], [0.0, 2.0, -50.0], [0.0, 2.0, 50.0],
                      [-50.0, 2.0, 50.0]])
        objects.append(("shelf", s, np.tile([0.0, -1.0, 0.0], (4, 1)),
                        np.array([[0, 1, 2], [0, 2, 3]]), True))
    out = bake_visibility(objects, light, rays=1024,
                          ground_point=(0.0, 0.0, 0.0))["receiver"][0]
    assert out[2] == pytest.approx(1.0)  # all ground
    assert out[3] == pytest.approx(lit, abs=0.04)
    # without a ground point the lit ground is the ground
    plain = bake_visibility(objects, light)["receiver"][0]
    assert plain[3] == plain[2]


# --- a normal map's highlights at any picture size ------------------------------------------------


def _bumpy_plastic(tmp_path, size: int):
    """A 2 × 2 black plastic patch (GGX α 0.04: its light all specular) with a normal map of
    random tilts (σ ≈ 20°, a texel each: 256²) seen head-on, lit by a rectangle near the mirror
    direction."""
    from showroom.io.images import write_image
    from showroom.io.spectrum_syntax import illuminant_spectrum
    from showroom.model.geometry import GeneratedMesh, Object
    from showroom.model.lights import Camera, Light, Render
    from showroom.model.materials import Material, Texture
    from showroom.model.scene import Scene
    from showroom.model.spectrum import Spectrum

    path = tmp_path / "bumps.png"
    if not path.exists():
        rng = np.random.default_rng(1)
        t = rng.normal(0.0, 0.35, (256, 256, 2))
        n = np.concatenate([t, np.ones((256, 256, 1))], -1)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        write_image(path, np.rint((n + 1.0) * 0.5 * 255.0).astype(np.uint8))
    mat = Material("bumpy", "plastic", Spectrum.constant(0.001), roughness=0.04,
                   normal=Texture(path, "linear"))
    key = Light("key", "area", illuminant_spectrum("D65"), 4.0, "D65", (0.0, 1.2, 6.0),
                (0.0, 0.0, 0.0), (0.6, 0.6))
    cam = Camera(position=(0.0, -1.2, 6.0), target=(0.0, 0.0, 0.0), fov=12.0)
    return Scene(objects=(Object("patch", GeneratedMesh("patch", {"size": 2.0}), "bumpy"),),
                 materials={"bumpy": mat}, lights=(key,), camera=cam,
                 render=Render(width=size, height=size, spp=1))


def test_a_normal_maps_highlights_do_not_change_with_the_picture_size(tmp_path):
    """The mean light of a bumpy glossy patch is the surface's, whatever the picture's size:
    the GPU's mip-maps average the normal map (a shorter normal where its texels differ), and
    the specular lobe of that average is widened by their spread (Toksvig 2005) instead of
    taking the shortened normal as it is, which dimmed the highlights the more the smaller the
    picture (the clear-coated wicker's key light 15 % brighter at 240 × 180 than at 96 × 72)."""
    from conftest import require_preview

    require_preview()
    from showroom.colour.spaces import linear_srgb_to_XYZ
    from showroom.render.preview import Preview

    means = []
    for size in (24, 192):
        scene = _bumpy_plastic(tmp_path, size)
        with Preview(scene, visibility=False) as p:
            y = linear_srgb_to_XYZ(p.linear())[..., 1]
            mask = p.object_mask("patch")
        inner = mask.copy()
        inner[[0, -1], :] = inner[:, [0, -1]] = False  # no silhouette pixels
        means.append(float(y[inner].mean()))
    assert means[0] > 0.0
    # measured 192 px over 24 px: 0.83 (the shortened normal in the lobe: 4.5)
    assert means[1] == pytest.approx(means[0], rel=0.25)
