"""Scenes: TOML scene files → a validated, renderer-neutral model; meshes and glTF products.

``load_scene(path)`` reads a scene file (format: ``showroom/scenes/README.md``) into a
:class:`~showroom.scene.model.Scene` of objects, materials (dye spectra, weave textures, sheen,
plastic coats), lights (CIE illuminants, normalised), camera and render settings, which the
back-ends in :mod:`showroom.render` translate.  trimesh, pygltflib and colour-science are
imported only by the functions that need them.
"""

from .model import (
    LIGHT_KINDS,
    MATERIAL_KINDS,
    VISIBLE_NM,
    Camera,
    Colourway,
    GeneratedMesh,
    Light,
    Material,
    MeshFile,
    Object,
    Render,
    Scene,
    Sheen,
    Spectrum,
    Texture,
    Transform,
    uv_affine,
)
from .load import (
    SceneError,
    dump_scene,
    load_mesh,
    load_scene,
    mesh_has_uv,
    scene_to_dict,
    scene_to_toml,
    weave_textures,
)

__all__ = [
    "LIGHT_KINDS",
    "MATERIAL_KINDS",
    "VISIBLE_NM",
    "Camera",
    "Colourway",
    "GeneratedMesh",
    "Light",
    "Material",
    "MeshFile",
    "Object",
    "Render",
    "Scene",
    "SceneError",
    "Sheen",
    "Spectrum",
    "Texture",
    "Transform",
    "uv_affine",
    "dump_scene",
    "load_mesh",
    "load_scene",
    "mesh_has_uv",
    "scene_to_dict",
    "scene_to_toml",
    "weave_textures",
]
