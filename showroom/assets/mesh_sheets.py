"""Sheets (open surfaces): a flat test patch, walls, floors, a pleated curtain, a draped cloth.

Part of the mesh generators: :mod:`showroom.assets.meshes` gives their conventions and re-exports
every name.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from ..errors import InputError
from .mesh_build import (
    finish_mesh,
    grid_faces,
    require_count,
    require_positive,
    uv_length_for,
)

__all__ = ["patch", "wall", "floor", "curtain", "DrapeShape", "drape"]


def _sheet(x, y, z, uv, name: str):
    """A grid sheet from ``(rows, cols)`` coordinate arrays; faces counter-clockwise in (x, y)."""
    rows, cols = x.shape
    verts = np.stack([x, y, z], -1).reshape(-1, 3)
    faces = grid_faces(rows - 1, cols - 1)
    return finish_mesh(verts, faces, uv.reshape(-1, 2), closed=False, name=name)


def _plane(name: str, divisions: int, place, normal, uv_size=(1.0, 1.0), uv_length: float = 1.0):
    """A flat grid sheet of ``(divisions + 1)²`` vertices: ``place(gu, gv)`` gives their
    ``(x, y, z)`` from the grid's [0, 1]² coordinates, the UVs are ``(gu·u, gv·v) / uv_length``
    for ``uv_size = (u, v)``, every normal is ``normal``; faces counter-clockwise in (gu, gv)."""
    s = np.linspace(0.0, 1.0, divisions + 1)
    gu, gv = np.meshgrid(s, s)
    verts = np.stack(place(gu, gv), -1).reshape(-1, 3)
    uv = np.stack([gu * uv_size[0], gv * uv_size[1]], -1) / uv_length
    normals = np.tile(np.asarray(normal, dtype=np.float64), (gu.size, 1))
    return finish_mesh(verts, grid_faces(divisions, divisions), uv.reshape(-1, 2), closed=False,
                       name=name, normals=normals)


def patch(size: float = 1.0, divisions: int = 1):
    """A flat square ``size × size`` in the z = 0 plane, centred, facing +Z (the camera), UVs
    [0, 1]²: the renderer's colorimetry check (a head-on patch of known reflectance)."""
    require_positive("patch", size=size)
    require_count("patch", divisions=divisions)
    return _plane("patch", divisions,
                  lambda gu, gv: ((gu - 0.5) * size, (gv - 0.5) * size, np.zeros_like(gu)),
                  (0.0, 0.0, 1.0))


def _rectangle(name: str, sides: dict[str, float], divisions: int, uv_length: float | None,
               place, normal):
    """A flat ``a × b`` sheet (``sides``: the two lengths by their names, which the errors use)
    of :func:`_plane`, its UVs in lengths of ``uv_length`` (default the longer side)."""
    require_positive(name, **sides)
    require_count(name, divisions=divisions)
    a, b = sides.values()
    return _plane(name, divisions, place, normal, (a, b), uv_length_for(uv_length, name, a, b))


def wall(width: float = 4.0, height: float = 2.6, divisions: int = 4,
         uv_length: float | None = None):
    """A wall ``width`` (x, centred) × ``height`` (y from 0) in the z = 0 plane, facing +Z."""
    return _rectangle("wall", {"width": width, "height": height}, divisions, uv_length,
                      lambda gu, gv: ((gu - 0.5) * width, gv * height, np.zeros_like(gu)),
                      (0.0, 0.0, 1.0))


def floor(width: float = 4.0, depth: float = 4.0, divisions: int = 4,
          uv_length: float | None = None):
    """A floor ``width`` (x) × ``depth`` (z), centred, in the y = 0 plane, facing +Y."""
    # rows run towards −z so that the grid's counter-clockwise winding faces +y
    return _rectangle("floor", {"width": width, "depth": depth}, divisions, uv_length,
                      lambda gu, gv: ((gu - 0.5) * width, np.zeros_like(gu), (0.5 - gv) * depth),
                      (0.0, 1.0, 0.0))


def curtain(
    width: float = 1.2,
    height: float = 2.4,
    pleats: int = 8,
    depth: float = 0.09,
    flare: float = 0.4,
    per_pleat: int = 16,
    rows: int = 32,
    uv_length: float | None = None,
):
    """A curtain: a sheet ``width`` (x, centred) × ``height`` (y from 0) in z ≈ 0, folded into
    ``pleats`` sinusoidal pleats ``depth`` deep (front to back) at the heading, opening up by
    ``flare`` towards the hem (depth × (1 + flare) at the bottom), facing +Z.

    ``u`` is arc length across the folds (the cloth's own width, so the weave is not stretched
    by the folding), ``v`` the height, both over ``uv_length`` (default the flat cloth's larger
    side).
    """
    require_positive("curtain", width=width, height=height, depth=depth)
    require_count("curtain", pleats=pleats, per_pleat=per_pleat, rows=rows)
    if not 0 <= flare <= 3:
        raise InputError("curtain: flare must lie in 0-3")
    cols = pleats * per_pleat
    s = np.linspace(0.0, 1.0, cols + 1)
    t = np.linspace(0.0, 1.0, rows + 1)
    gs, gt = np.meshgrid(s, t)  # rows = height
    x = (gs - 0.5) * width
    amp = 0.5 * depth * (1.0 + flare * (1.0 - gt))
    z = amp * np.sin(2 * np.pi * pleats * gs)
    y = gt * height
    # arc length along each row (cloth width used by the folds)
    seg = np.hypot(np.diff(x, axis=1), np.diff(z, axis=1))
    arc = np.concatenate([np.zeros((rows + 1, 1)), np.cumsum(seg, axis=1)], axis=1)
    flat_width = float(arc[:, -1].max())
    L = uv_length_for(uv_length, "curtain", flat_width, height)
    uv = np.stack([arc, y], -1) / L
    return _sheet(x, y, z, uv, "curtain")


def _hanging_profile(e_max: float, psi0: float, hang: float):
    """The hanging cloth's radius and height gained, ``(e, Δr, Δy)``, as functions of the length
    ``e`` beyond contact (up to ``e_max``): it leaves at angle ``psi0`` and turns towards the
    vertical, ψ(e) = π/2 − (π/2 − ψ₀)·exp(−e/hang), integrated by the trapezoidal rule."""
    e = np.linspace(0.0, max(e_max, 1e-6), 4097)
    psi = 0.5 * np.pi - (0.5 * np.pi - psi0) * np.exp(-e / hang)
    de = np.diff(e)
    dr = np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(psi[1:]) + np.cos(psi[:-1])) * de)])
    dy = np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(psi[1:]) + np.sin(psi[:-1])) * de)])
    return e, dr, dy


@dataclass(frozen=True)
class DrapeShape:
    """The shape of :func:`drape`: metres and degrees, ``resolution`` grid cells a side,
    ``uv_length`` as every generator's."""

    size: float = 1.6
    radius: float = 0.4
    support: str = "disc"
    top: float = 0.72
    contact: float = 55.0
    hang: float = 0.08
    folds: int = 9
    floor_height: float | None = 0.0
    resolution: int = 96
    uv_length: float | None = None


def drape(shape: DrapeShape = DrapeShape()):
    """A square cloth ``size × size`` draped over a round table (``support = "disc"``: flat top of
    ``radius`` at height ``top``) or over a ball (``"sphere"``: its top at ``top``, the cloth in
    contact up to ``contact`` degrees from the pole), centred on the Y axis, its top side up.

    An analytic drape: in contact with the support the cloth keeps its lengths; beyond the
    contact line each radial line of the cloth leaves tangentially and turns towards the vertical
    with a characteristic length ``hang`` (ψ(e) = π/2 − (π/2 − ψ₀)·exp(−e/hang), e the length
    beyond contact).  The ring of cloth at flat radius d then lies on a circle of radius r < d;
    its excess length buckles into ``folds`` radial folds of amplitude A = (2r/n)·√(d/r − 1),
    from length conservation of r + A·sin(nφ) (arc ≈ 2πr·(1 + (nA/2r)²)).  Cloth below
    ``floor_height`` (None: no floor) spreads out on the floor.  ``uv`` is the flat cloth's own
    coordinates over ``uv_length`` (default ``size``: [0, 1]²).
    """
    (size, radius, support, top, contact, hang, folds, floor_height, resolution, uv_length) = (
        shape.size, shape.radius, shape.support, shape.top, shape.contact, shape.hang,
        shape.folds, shape.floor_height, shape.resolution, shape.uv_length)
    require_positive("drape", size=size, radius=radius, top=top, hang=hang)
    require_count("drape", folds=folds, resolution=resolution)
    if support not in ("disc", "sphere"):
        raise InputError(f"drape: unknown support {support!r}; choose one of: disc, sphere")
    if support == "sphere" and not 5.0 <= contact <= 90.0:
        raise InputError("drape: contact must lie in 5-90 degrees")
    s = np.linspace(0.0, 1.0, resolution + 1)
    gu, gv = np.meshgrid(s, s)
    cx, cy = (gu - 0.5) * size, (gv - 0.5) * size  # flat cloth: cy runs towards −z
    d = np.hypot(cx, cy)
    phi = np.arctan2(-cy, cx)  # azimuth in the x–z plane (z = −cy)
    if support == "disc":
        d_contact, r_contact, y_contact, psi0 = radius, radius, top, 0.0
        centre_y = float("nan")  # no sphere: unused
    else:
        th = math.radians(contact)
        centre_y = top - radius
        d_contact = radius * th
        r_contact, y_contact, psi0 = radius * math.sin(th), centre_y + radius * math.cos(th), th
    e, dr, dy = _hanging_profile(float(d.max() - d_contact) + 1e-9, psi0, hang)
    inside = d <= d_contact
    r = np.empty_like(d)
    y = np.empty_like(d)
    if support == "disc":
        r[inside], y[inside] = d[inside], top
    else:
        ang = d[inside] / radius
        r[inside] = radius * np.sin(ang)
        y[inside] = centre_y + radius * np.cos(ang)
    ex = d[~inside] - d_contact
    r[~inside] = r_contact + np.interp(ex, e, dr)
    y[~inside] = y_contact - np.interp(ex, e, dy)
    # folds in the hanging part, ramped in over one hang length so the top stays smooth
    ramp = np.where(inside, 0.0, 1.0 - np.exp(-np.maximum(d - d_contact, 0.0) / hang))
    excess = np.maximum(d / np.maximum(r, 1e-9) - 1.0, 0.0)
    amp = (2.0 * r / folds) * np.sqrt(excess) * ramp
    amp = np.minimum(amp, 0.5 * np.pi * r / folds)  # keep neighbouring folds apart
    r = r + amp * np.sin(folds * phi)
    if floor_height is not None:
        below = np.maximum(floor_height + 1e-3 - y, 0.0)
        y = y + below
        r = r + below  # the length that would pass the floor lies out on it
    x = r * np.cos(phi)
    z = r * np.sin(phi)
    uv = np.stack([gu, gv], -1) * (size / uv_length_for(uv_length, "drape", size))
    verts = np.stack([x, y, z], -1).reshape(-1, 3)
    faces = grid_faces(resolution, resolution)
    # The grid maps (cx, cy) → (x, −z) near the centre, so its faces are counter-clockwise seen
    # from +y, like the floor's: the top of the cloth faces up.
    return finish_mesh(verts, faces, uv.reshape(-1, 2), closed=False, name="drape")
