"""Geometry of the scene model: transforms, mesh sources and the objects that draw them.

A mesh source is a value (a generator and its parameters, or a file and a glTF part); the mesh
itself is read by :func:`showroom.io.meshes.load_mesh`.  Units: :mod:`showroom.model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Union

import numpy as np

from ..errors import InputError
from .checks import frozen, set_fields, vector

__all__ = ["Transform", "GeneratedMesh", "MeshFile", "MeshSpec", "Object"]


def _rotation(degrees) -> np.ndarray:
    """R = Rz·Ry·Rx: rotate about x, then y, then z (fixed axes), angles in degrees."""
    ax, ay, az = (math.radians(a) for a in degrees)
    cx, sx, cy, sy, cz, sz = (math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay),
                              math.cos(az), math.sin(az))
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class Transform:
    """Object to world: scale, then rotate (degrees about x, then y, then z, fixed axes), then
    translate: ``M = T·Rz·Ry·Rx·S``."""

    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self):
        s = self.scale
        if np.isscalar(s):
            s = (s, s, s)
        s = vector(s, 3, "scale")
        if any(x == 0 for x in s):
            raise InputError("scale must not be zero")
        set_fields(self, translate=vector(self.translate, 3, "translate"),
                   rotate=vector(self.rotate, 3, "rotate"), scale=s)

    def matrix(self) -> np.ndarray:
        """``(4, 4)`` object-to-world matrix."""
        m = np.eye(4)
        m[:3, :3] = _rotation(self.rotate) @ np.diag(self.scale)
        m[:3, 3] = self.translate
        return m

    @property
    def is_identity(self) -> bool:
        return self == Transform()


def _freeze_value(v):
    if isinstance(v, (list, tuple)):
        return tuple(_freeze_value(x) for x in v)
    return v


@dataclass(frozen=True, init=False)
class GeneratedMesh:
    """A mesh made by :mod:`showroom.assets.meshes`: ``generator`` (a name of
    :data:`~showroom.assets.meshes.MESH_GENERATORS`) and its keyword ``params``, given as a
    mapping or as pairs and kept as sorted pairs."""

    generator: str
    params: tuple[tuple[str, object], ...] = ()

    def __init__(self, generator: str,
                 params: Mapping[str, object] | Iterable[tuple[str, object]] = ()):
        p = params.items() if isinstance(params, Mapping) else params
        set_fields(self, generator=generator,
                   params=tuple(sorted((str(k), _freeze_value(v)) for k, v in p)))

    def kwargs(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.params}

    def describe(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params)
        return f"{self.generator}({args})"


@dataclass(frozen=True)
class MeshFile:
    """A mesh file (OBJ, PLY, STL, GLB/glTF…) read through trimesh; for glTF one primitive of
    one node: ``node`` and ``primitive`` indices, the node's world matrix baked into the mesh."""

    path: Path
    node: int | None = None
    primitive: int | None = None

    def __post_init__(self):
        set_fields(self, path=Path(self.path))
        if (self.node is None) != (self.primitive is None):
            raise InputError("a glTF part needs both node and primitive")

    @property
    def is_gltf(self) -> bool:
        return self.path.suffix.lower() in (".glb", ".gltf")

    def describe(self) -> str:
        part = f" node {self.node} primitive {self.primitive}" if self.node is not None else ""
        return f"{self.path.name}{part}"


MeshSpec = Union[GeneratedMesh, MeshFile]


@dataclass(frozen=True)
class Object:
    """Something drawn: a mesh with a material, placed by a transform.

    ``material`` names a material of the scene.  For a part of a glTF file: ``group`` is the name
    the scene file gave the whole file, ``variant`` the KHR_materials_variants variant selected
    (None: the file's default materials) and ``variants`` maps every variant name to this part's
    material name, ``""`` to the file's default one (empty for objects not from glTF).
    """

    name: str
    mesh: MeshSpec
    material: str
    transform: Transform = field(default_factory=Transform)
    variant: str | None = None
    variants: Mapping[str, str] = field(default_factory=dict)
    group: str | None = None

    def __post_init__(self):
        if not self.name:
            raise InputError("an object needs a name")
        if not isinstance(self.mesh, (GeneratedMesh, MeshFile)):
            raise InputError("an object's mesh must be a GeneratedMesh or a MeshFile")
        set_fields(self, variants=frozen(self.variants))

    def matrix(self) -> np.ndarray:
        return self.transform.matrix()
