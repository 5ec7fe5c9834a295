"""Deterministic mesh generators for the project's own scenes: cups, cushions, a sofa, curtains,
a draped cloth, floor, walls and a flat test patch.

Every generator returns a :class:`trimesh.Trimesh` with per-vertex texture coordinates
(``mesh.visual.uv``, ``(n, 2)``) and smooth unit vertex normals (``mesh.vertex_normals``); the
same parameters give bit-identical arrays (no random numbers; only closed-form geometry).

Conventions (as in :mod:`showroom.model`): metres, right-handed, +Y up, the camera of a
scene usually on +Z; texture coordinates with the origin at the *bottom-left* of an image (OBJ,
OpenGL and trimesh), and proportional to arc length on the surface, divided by ``uv_length``
(default the object's largest dimension, so the coordinates lie in [0, 1] and a woven texture has
the same density on every face; a scene may pass ``uv_length = 1`` to every generator to get
coordinates in metres, the same density on every object).

Closed solids (cup, rounded box, cushion, sofa parts) are watertight once vertices at the same
position are merged (seams carry duplicated vertices because their texture coordinates differ),
wound counter-clockwise seen from outside (positive volume, outward normals).  Sheets (curtain,
drape, floor, wall, patch) are open surfaces whose normals point to the side meant to be seen;
a renderer should make their material two-sided.

The generators live by shape in :mod:`~showroom.assets.mesh_cup`,
:mod:`~showroom.assets.mesh_boxes` and :mod:`~showroom.assets.mesh_sheets` (shared assembly in
:mod:`~showroom.assets.mesh_build`); this module holds the registry and the mesh files and
re-exports every name.
"""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError, validate_choice
from ..io.atomic import atomic_path
from .mesh_boxes import SofaShape, cushion, rounded_box, sofa
from .mesh_cup import CupShape, cup
from .mesh_sheets import DrapeShape, curtain, drape, floor, patch, wall

__all__ = ["MESH_GENERATORS", "MESH_SHAPES", "generate_mesh", "generator_parameters",
           "write_mesh"]


# --- registry ------------------------------------------------------------------------------------

MESH_GENERATORS: dict[str, Callable] = {
    "cup": cup,
    "rounded_box": rounded_box,
    "cushion": cushion,
    "sofa": sofa,
    "curtain": curtain,
    "drape": drape,
    "floor": floor,
    "wall": wall,
    "patch": patch,
}


# Generators of many dimensions take them as one typed shape (a frozen dataclass); a scene file
# gives its fields by name, as it gives the other generators' keyword arguments.
MESH_SHAPES: dict[str, type] = {"cup": CupShape, "sofa": SofaShape, "drape": DrapeShape}


def generator_parameters(name: str) -> dict[str, object]:
    """The parameters of a generator (the fields of its shape, where it takes one) with their
    defaults."""
    key = _canonical(name)
    shape = MESH_SHAPES.get(key)
    if shape is not None:
        return {f.name: f.default for f in dataclasses.fields(shape)}
    return {k: p.default for k, p in inspect.signature(MESH_GENERATORS[key]).parameters.items()}


def _canonical(name: str) -> str:
    return validate_choice(name, MESH_GENERATORS, "mesh generator", fold=str)


def generate_mesh(name: str, **params):
    """Dispatch to a generator of :data:`MESH_GENERATORS` by name; an unknown name or parameter
    raises :class:`InputError` listing the choices."""
    key = _canonical(name)
    fn = MESH_GENERATORS[key]
    allowed = generator_parameters(key)
    unknown = [k for k in params if k not in allowed]
    if unknown:
        raise InputError(
            f"mesh generator {name!r} has no parameter {unknown[0]!r}; parameters: "
            f"{', '.join(f'{k}={v!r}' for k, v in allowed.items())}"
        )
    for k, v in params.items():
        default = allowed[k]
        if isinstance(default, bool) and not isinstance(v, bool):
            raise InputError(f"mesh generator {name!r}: {k} must be true or false")
        if isinstance(default, int) and not isinstance(default, bool) and isinstance(v, float):
            if not v.is_integer():
                raise InputError(f"mesh generator {name!r}: {k} must be a whole number")
            params[k] = int(v)
        if isinstance(default, float) and isinstance(v, int) and not isinstance(v, bool):
            params[k] = float(v)
    shape = MESH_SHAPES.get(key)
    return fn(shape(**params)) if shape is not None else fn(**params)


# --- files ---------------------------------------------------------------------------------------


def write_mesh(mesh, path: str | Path, uv_origin: str = "bottom-left") -> Path:
    """Write a mesh with its texture coordinates and vertex normals to PLY or OBJ (by suffix).

    PLY: binary little-endian, vertex properties ``x y z nx ny nz u v`` (float32; Mitsuba's PLY
    loader reads ``u, v``, as trimesh does) and ``vertex_indices`` (uchar count, int32).  OBJ:
    ``v``, ``vn``, ``vt`` and ``f v/vt/vn`` lines (one index per vertex for all three).  Written
    atomically.

    ``uv_origin`` is where the file's (0, 0) lies on the image: ``"bottom-left"`` (the OBJ
    convention, and this package's) or ``"top-left"`` (v written as 1 − v).  Mitsuba 3 works
    top-left: it flips an OBJ's ``vt`` on loading but takes a PLY's ``u, v`` as they are
    (measured with mitsuba 3.9), so a PLY meant for Mitsuba wants ``uv_origin="top-left"``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".ply", ".obj"):
        raise InputError("mesh files are written as .ply or .obj", path)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    n = np.asarray(mesh.vertex_normals, dtype=np.float64)
    uv = getattr(mesh.visual, "uv", None)
    if uv is None or len(uv) != len(v):
        raise InputError("the mesh has no per-vertex texture coordinates to write", path)
    uv = np.asarray(uv, dtype=np.float64)
    if uv_origin == "top-left":
        uv = np.stack([uv[:, 0], 1.0 - uv[:, 1]], 1)
    elif uv_origin != "bottom-left":
        raise InputError(f"uv_origin {uv_origin!r}; choose bottom-left or top-left")
    with atomic_path(path) as tmp:
        if suffix == ".ply":
            vert = np.empty(len(v), dtype=[(k, "<f4") for k in
                                           ("x", "y", "z", "nx", "ny", "nz", "u", "v")])
            for k, col in zip(("x", "y", "z"), v.T):
                vert[k] = col
            for k, col in zip(("nx", "ny", "nz"), n.T):
                vert[k] = col
            vert["u"], vert["v"] = uv[:, 0], uv[:, 1]
            face = np.empty(len(f), dtype=[("n", "u1"), ("i", "<i4", (3,))])
            face["n"] = 3
            face["i"] = f
            header = (
                "ply\nformat binary_little_endian 1.0\ncomment showroom.assets.meshes\n"
                f"element vertex {len(v)}\n"
                + "".join(f"property float {k}\n" for k in vert.dtype.names or ())
                + f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
            )
            with open(tmp, "wb") as fh:
                fh.write(header.encode("ascii"))
                fh.write(vert.tobytes())
                fh.write(face.tobytes())
        else:
            with open(tmp, "w", encoding="ascii") as fh:
                fh.write("# showroom.assets.meshes\n")
                fh.write("".join(f"v {a:.9g} {b:.9g} {c:.9g}\n" for a, b, c in v))
                fh.write("".join(f"vt {a:.9g} {b:.9g}\n" for a, b in uv))
                fh.write("".join(f"vn {a:.7g} {b:.7g} {c:.7g}\n" for a, b, c in n))
                g = f + 1
                fh.write("".join(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}\n" for a, b, c in g))
    return path

