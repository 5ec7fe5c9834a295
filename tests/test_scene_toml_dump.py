"""A scene written back out (:func:`showroom.io.scene_toml.dump_scene`) reads back to equal materials,
and its header names the function that wrote it, where it lives.

Every field of :class:`~showroom.model.Material` (and of the textures and sheen it holds)
survives load → dump → load: one material built by hand that uses each of them, and the materials
glTF products import (metallic-roughness and occlusion maps, TEXCOORD_1, the glTF BRDF), where the
products are present in ../shared/data.  The reference is the material before the trip; the file
in between is read with tomllib, not with the code under test.
"""

from __future__ import annotations

import dataclasses
import importlib
import tomllib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

from showroom.errors import InputError
from showroom.model.lights import Camera, Light
from showroom.model.geometry import GeneratedMesh, Object
from showroom.model.materials import Material, Sheen, Texture, uv_affine
from showroom.model.scene import Scene
from showroom.model.spectrum import Spectrum
from showroom.io.scene_toml import dump_scene, load_scene, scene_to_toml
from showroom.io.gltf.to_model import gltf_materials
from showroom.io.spectrum_syntax import illuminant_spectrum

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def _png(path: Path, channels: int, value: int) -> Path:
    data = np.full((4, 4, channels), value, dtype=np.uint8).squeeze()
    PILImage.fromarray(data).save(path)
    return path


def _scene_of(material: Material) -> Scene:
    """The material on a generated patch (a mesh with texture coordinates), under D65."""
    return Scene(objects=(Object("patch", GeneratedMesh("patch"), material.name),),
                 materials={material.name: material},
                 lights=(Light("sky", "constant", illuminant_spectrum("D65")),),
                 camera=Camera(position=(0.0, 0.0, 2.0)))


def _round_trip(material: Material, folder: Path) -> tuple[Material, dict]:
    path = dump_scene(_scene_of(material), folder / "scene.toml")
    written = tomllib.loads(path.read_text(encoding="utf-8"))["materials"][material.name]
    again = load_scene(path, assets_dir=folder / "assets")
    return again.materials[material.name], written


def _every_field(folder: Path) -> Material:
    """A material that sets every field away from its default."""
    rot = uv_affine((2.0, 3.0), (0.25, 0.5), 30.0)
    dye = Spectrum(np.arange(380.0, 781.0, 10.0), np.linspace(0.05, 0.8, 41), name="rising",
                   source="lab:60,20,40", estimated=True)
    return Material(
        name="every field",
        kind="fabric",
        dye=dye,
        base_colour=Texture(_png(folder / "base.png", 3, 180), "srgb", 0.9, rot),
        alpha=Texture(_png(folder / "alpha.png", 1, 128), "linear", 2.0),
        normal=Texture(_png(folder / "normal.png", 3, 128), "linear", 0.6),
        sheen=Sheen((0.3, 0.2, 0.1), 0.7,
                    texture=Texture(_png(folder / "sheen.png", 3, 200), "srgb"),
                    roughness_texture=Texture(_png(folder / "sheen_r.png", 4, 90), "linear",
                                              1.0, rot, texcoord=1)),
        ior=1.5,
        roughness=0.25,
        metallic=0.3,
        two_sided=True,
        metallic_roughness=Texture(_png(folder / "mr.png", 3, 100), "linear"),
        occlusion=Texture(_png(folder / "ao.png", 3, 220), "linear", 0.8, texcoord=1),
        brdf="gltf",
    )


def test_every_material_field_survives_the_round_trip(tmp_path):
    material = _every_field(tmp_path)
    defaults = Material("d", "fabric", Spectrum.constant(0.5))
    unset = [f.name for f in dataclasses.fields(Material)
             if f.name not in ("name", "kind") and getattr(material, f.name) == getattr(defaults,
                                                                                      f.name)]
    assert unset == [], "the test material leaves fields at their defaults"
    again, written = _round_trip(material, tmp_path)
    assert again == material
    # the file itself, as tomllib reads it
    assert written["brdf"] == "gltf"
    assert written["occlusion"]["texcoord"] == 1 and written["occlusion"]["factor"] == 0.8
    assert written["metallic_roughness"]["encoding"] == "linear"
    assert written["sheen"]["roughness_texture"]["texcoord"] == 1
    assert "texcoord" not in written["base_colour"]  # the default set is not written


def test_the_defaults_are_not_written(tmp_path):
    """A material of the project's own (layered coat, TEXCOORD_0) writes the keys it always did."""
    material = Material("plain", "plastic", Spectrum.constant(0.4),
                        base_colour=Texture(_png(tmp_path / "b.png", 3, 50), "srgb"))
    again, written = _round_trip(material, tmp_path)
    assert again == material
    assert "brdf" not in written and "texcoord" not in written["base_colour"]


@pytest.mark.parametrize("product", [
    ("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf"),
    ("sheen-chair", "SheenChair.glb"),
], ids=lambda p: p[0])
def test_gltf_materials_survive_the_round_trip(tmp_path, product):
    path = SHARED_DATA.joinpath(*product)
    if not path.is_file():
        pytest.skip(f"real data not present: ../shared/data/{'/'.join(product)}")
    materials = gltf_materials(path, cache_dir=tmp_path / "images")
    used = {role for m in materials.values() for role, t in m.textures().items()}
    assert {"metallic_roughness", "occlusion"} & used  # what these products are here for
    for name, material in materials.items():
        assert material.brdf == "gltf"
        folder = tmp_path / f"trip{len(list(tmp_path.iterdir()))}"
        folder.mkdir()
        again, _ = _round_trip(material, folder)
        assert again == material, name


@pytest.mark.parametrize("key, value, field, match", [
    ("brdf", '"phong"', "materials.m.brdf", r"unknown brdf model 'phong'; choose one of: layered"),
    ("occlusion", '{ path = "ao.png", texcoord = 2 }', "materials.m.occlusion.texcoord",
     r"expected 0 or 1"),
])
def test_new_keys_are_checked_where_they_are(tmp_path, key, value, field, match):
    _png(tmp_path / "ao.png", 3, 200)
    text = (f'[materials.m]\nkind = "plastic"\ndye = "constant:0.5"\n{key} = {value}\n\n'
            '[[objects]]\nname = "p"\nmesh = {{ generator = "patch" }}\nmaterial = "m"\n\n'
            '[[lights]]\nkind = "constant"\n\n[camera]\nposition = [0, 0, 2]\n').replace(
                "{{", "{").replace("}}", "}")
    path = tmp_path / "scene.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=f"{path}:4: {field}: {match}"):
        load_scene(path, assets_dir=tmp_path / "assets")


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
