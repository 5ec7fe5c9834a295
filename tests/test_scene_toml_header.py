"""The header a written scene file carries names the function that wrote it, where it lives."""

from __future__ import annotations

import importlib

from showroom.model.lights import Camera, Light
from showroom.model.geometry import GeneratedMesh, Object
from showroom.model.materials import Material
from showroom.model.scene import Scene
from showroom.model.spectrum import Spectrum
from showroom.io.scene_toml import scene_to_toml
from showroom.io.spectrum_syntax import illuminant_spectrum


def test_scene_file_header_names_the_writer_that_exists():
    scene = Scene(objects=(Object("patch", GeneratedMesh("patch"), "m"),),
                  materials={"m": Material("m", "plastic", Spectrum.constant(0.5))},
                  lights=(Light("sky", "constant", illuminant_spectrum("D65")),),
                  camera=Camera(position=(0.0, 0.0, 2.0)))
    first = scene_to_toml(scene).splitlines()[0]
    assert first.startswith("# written by ")
    module, _, name = first.removeprefix("# written by ").rpartition(".")
    # the module named defines the function itself (not a re-export of it)
    assert getattr(importlib.import_module(module), name).__module__ == module
    assert name == "scene_to_toml"
