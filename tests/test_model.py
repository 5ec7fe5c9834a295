"""The scene model holds values only (docs/architecture.md §Layers): building one reads no file, and
lighting a scene by name goes through the I/O layer.

The normalisation a named illuminant gets is checked against colour-science's own tables (CIE 1931
2° ȳ and CIE A at 1 nm), not against the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from showroom.model.geometry import GeneratedMesh, MeshFile, Object
from showroom.model.lights import Camera, Light
from showroom.model.materials import Material, Texture
from showroom.model.scene import Scene
from showroom.model.spectrum import Spectrum
from showroom.io.spectrum_syntax import scene_under


def _scene(tmp_path, mesh=None) -> Scene:
    missing = tmp_path / "nowhere"
    material = Material("m", "fabric", Spectrum.constant(0.5),
                        alpha=Texture(missing / "alpha.png", "linear", 2.0))
    return Scene(objects=(Object("o", mesh or GeneratedMesh("patch"), "m"),),
                 materials={"m": material},
                 lights=(Light("sky", "constant", Spectrum.constant(1.0)),),
                 camera=Camera(position=(0.0, 0.0, 2.0)), path=missing / "scene.toml")


def test_values_read_no_file(tmp_path):
    """A mesh file and a texture that do not exist make valid values: nothing is opened."""
    scene = _scene(tmp_path, MeshFile(tmp_path / "nowhere" / "chair.glb", 0, 0))
    assert scene.objects[0].mesh.is_gltf
    assert not (tmp_path / "nowhere").exists()
    for name in ("load", "load_mesh", "to_dict"):
        assert not hasattr(scene.objects[0].mesh, name) and not hasattr(scene.objects[0], name)
    assert not hasattr(scene, "to_dict")


def test_with_illuminant_takes_a_spectrum(tmp_path):
    scene = _scene(tmp_path)
    with pytest.raises(TypeError, match="scene_under"):
        scene.with_illuminant("A")
    flat = Spectrum.constant(2.0, name="flat")
    lit = scene.with_illuminant(flat)
    assert lit.lights[0].spectrum is flat and lit.lights[0].illuminant == "flat"
    assert lit.lights[0].intensity == scene.lights[0].intensity


def test_scene_under_a_name_is_that_illuminant_normalised(tmp_path):
    import colour

    lit = scene_under(_scene(tmp_path), "A")
    s = lit.lights[0].spectrum
    assert lit.lights[0].illuminant == "A"
    wl = np.arange(360.0, 831.0)
    ybar = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(
        colour.SpectralShape(360, 830, 1)).values[:, 1]
    a = colour.SDS_ILLUMINANTS["A"].copy().align(colour.SpectralShape(360, 830, 1)).values
    # ∫S ȳ dλ / ∫ȳ dλ = 1 (the scene model's light normalisation), and the shape is CIE A's
    assert np.sum(s(wl) * ybar) / np.sum(ybar) == pytest.approx(1.0, rel=1e-9)
    ratio = s(wl) / a
    assert np.ptp(ratio) / np.mean(ratio) < 1e-9


def test_scene_under_a_spectrum_normalises_it(tmp_path):
    import colour

    raw = Spectrum(np.arange(360.0, 831.0, 10.0), np.linspace(1.0, 3.0, 48), name="ramp")
    lit = scene_under(_scene(tmp_path), raw)
    wl = np.arange(360.0, 831.0)
    ybar = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(
        colour.SpectralShape(360, 830, 1)).values[:, 1]
    s = lit.lights[0].spectrum
    assert lit.lights[0].illuminant == "ramp"
    assert np.sum(s(wl) * ybar) / np.sum(ybar) == pytest.approx(1.0, rel=1e-9)
    np.testing.assert_allclose(s.values / raw.values, s.values[0] / raw.values[0], rtol=1e-12)
