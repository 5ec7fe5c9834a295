"""Meshes of a scene, loaded and cached: :func:`load_mesh` turns a mesh source of the model (a
:class:`~showroom.model.GeneratedMesh`, made by :mod:`showroom.assets.meshes`, or a
:class:`~showroom.model.MeshFile`, read through trimesh or, for a glTF part, through
:mod:`showroom.io.gltf.read`) into a ``trimesh.Trimesh``.
"""

from __future__ import annotations

import functools

from ..assets.meshes import generate_mesh
from ..errors import InputError
from ..model.geometry import GeneratedMesh, MeshFile
from .gltf.read import load_gltf

__all__ = ["load_mesh", "mesh_has_uv"]


def mesh_has_uv(mesh) -> bool:
    """Whether a trimesh mesh has one texture coordinate per vertex."""
    uv = getattr(getattr(mesh, "visual", None), "uv", None)
    return uv is not None and len(uv) == len(mesh.vertices)


@functools.lru_cache(maxsize=32)
def generated_mesh(spec: GeneratedMesh):
    return generate_mesh(spec.generator, **spec.kwargs())


@functools.lru_cache(maxsize=16)
def _file_mesh(path: str, mtime_ns: int, size: int):
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many kinds on a bad file
        raise InputError(f"not a readable mesh file ({type(exc).__name__}: {exc})",
                         path) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError("holds no triangles", path)
    return mesh


def load_mesh(spec):
    """A fresh ``trimesh.Trimesh`` (object space) for a :class:`GeneratedMesh` or
    :class:`MeshFile` (a glTF part with its node's world matrix baked in).  Cached; the copy
    returned may be modified."""
    if isinstance(spec, GeneratedMesh):
        return generated_mesh(spec).copy()
    if not isinstance(spec, MeshFile):
        raise InputError(f"not a mesh spec: {spec!r}")
    if spec.is_gltf:

        asset = load_gltf(spec.path)
        if spec.node is None:
            import trimesh

            return trimesh.util.concatenate([p.trimesh() for p in asset.parts])
        return asset.part(spec.node, spec.primitive).trimesh()
    if not spec.path.is_file():
        raise InputError("no such mesh file", spec.path)
    st = spec.path.stat()
    return _file_mesh(str(spec.path), st.st_mtime_ns, st.st_size).copy()


def spec_has_uv(spec) -> bool:
    if isinstance(spec, GeneratedMesh):
        return True  # every generator makes texture coordinates
    if spec.is_gltf:

        asset = load_gltf(spec.path)
        parts = asset.parts if spec.node is None else [asset.part(spec.node, spec.primitive)]
        return all(p.has_uv for p in parts)
    return mesh_has_uv(load_mesh(spec))
