"""Assembling the generators' meshes: grids of triangles, smooth normals across seams, outward
winding, the checks of their parameters.

Part of the mesh generators: :mod:`showroom.assets.meshes` gives their conventions and re-exports
every name.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError


def _trimesh():
    import trimesh  # ~0.1 s; only the functions that build meshes pay for it

    return trimesh


def grid_faces(nv: int, nu: int) -> np.ndarray:
    """Triangles of a ``(nv + 1) × (nu + 1)`` vertex grid (row-major), counter-clockwise when
    columns run along +x and rows along +y (normal +z)."""
    i, j = np.meshgrid(np.arange(nv), np.arange(nu), indexing="ij")
    a = (i * (nu + 1) + j).ravel()
    b, c = a + 1, a + (nu + 1)
    d = c + 1
    return np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.int64)


def _merged_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Smooth vertex normals computed across seams: on the mesh with coincident vertices merged
    (exact positions: seam vertices come from the same formulas), angle-weighted as trimesh does."""
    trimesh = _trimesh()
    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    merged = trimesh.Trimesh(unique, inverse[faces], process=False)
    return np.asarray(merged.vertex_normals)[inverse]


def finish_mesh(vertices, faces, uv, *, closed: bool, name: str, normals=None):
    """A Trimesh with UVs and unit vertex normals; a closed mesh is turned outward if needed."""
    trimesh = _trimesh()
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    if closed:
        probe = trimesh.Trimesh(vertices, faces, process=False)
        if probe.volume < 0:  # signed volume of the tetrahedra to the origin
            faces = faces[:, ::-1].copy()
    if normals is None:
        normals = _merged_normals(vertices, faces)
    normals = np.asarray(normals, dtype=np.float64)
    normals = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    mesh = trimesh.Trimesh(
        vertices, faces, vertex_normals=normals,
        visual=trimesh.visual.TextureVisuals(uv=uv), process=False,
    )
    mesh.metadata["name"] = name
    mesh.metadata["closed"] = bool(closed)
    return mesh


def concatenate_meshes(parts, *, closed: bool, name: str):
    """One mesh from several ``(vertices, faces, uv)`` parts (separate shells)."""
    vs, fs, uvs, offset = [], [], [], 0
    for v, f, t in parts:
        vs.append(v)
        fs.append(f + offset)
        uvs.append(t)
        offset += len(v)
    return finish_mesh(np.concatenate(vs), np.concatenate(fs), np.concatenate(uvs),
                   closed=closed, name=name)


def outward_normals(vertices, faces, centre) -> np.ndarray:
    """Faces of one shell wound so that their normals point away from ``centre``."""
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    if np.sum(np.einsum("ij,ij->i", n, tri.mean(axis=1) - centre)) < 0:
        return faces[:, ::-1].copy()
    return faces


def require_positive(name: str, **values) -> None:
    for key, v in values.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"{name}: {key} must be a positive number of metres, not {v!r}")


def require_count(name: str, **values) -> None:
    for key, v in values.items():
        if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 1 <= v <= 4096):
            raise InputError(f"{name}: {key} must be a whole number in 1-4096, not {v!r}")


def uv_length_for(uv_length, name: str, *dims: float) -> float:
    if uv_length is None:
        return float(max(dims))
    require_positive(name, uv_length=uv_length)
    return float(uv_length)
