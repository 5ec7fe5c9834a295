"""A cup: a surface of revolution (a filleted profile turned on a lathe) with a handle.

Part of the mesh generators: :mod:`showroom.assets.meshes` gives their conventions and re-exports
every name.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from ..errors import InputError
from .mesh_build import (
    concatenate_meshes,
    grid_faces,
    require_count,
    require_positive,
)

__all__ = ["CupShape", "cup"]


def _fillet_polyline(points, radii, line_step: float, arc_step_deg: float) -> np.ndarray:
    """A polyline ``(k, 2)`` with each inner corner rounded by a circular arc of its radius
    (clipped to fit half of each neighbouring segment), sampled densely: straight parts every
    ``line_step``, arcs every ``arc_step_deg`` degrees."""
    p = np.asarray(points, dtype=np.float64)
    pieces = [p[:1]]
    start = p[0]
    for k in range(1, len(p) - 1):
        d1 = p[k] - p[k - 1]
        d2 = p[k + 1] - p[k]
        l1, l2 = np.linalg.norm(d1), np.linalg.norm(d2)
        d1, d2 = d1 / l1, d2 / l2
        turn = math.acos(float(np.clip(d1 @ d2, -1.0, 1.0)))
        r = float(radii[k - 1])
        if turn < 1e-9 or r <= 0:
            t1 = t2 = p[k]
            arc = p[k][None]
        else:
            dist = r * math.tan(turn / 2)
            limit = 0.5 * min(l1, l2)
            if dist > limit:  # clip the radius to the room the segments leave
                dist, r = limit, limit / math.tan(turn / 2)
            t1, t2 = p[k] - d1 * dist, p[k] + d2 * dist
            side = 1.0 if (d1[0] * d2[1] - d1[1] * d2[0]) > 0 else -1.0
            normal = side * np.array([-d1[1], d1[0]])
            centre = t1 + r * normal
            a0 = math.atan2(*(t1 - centre)[::-1])
            n_arc = max(2, int(math.ceil(math.degrees(turn) / arc_step_deg)))
            angles = a0 + side * np.linspace(0.0, turn, n_arc + 1)
            arc = centre + r * np.stack([np.cos(angles), np.sin(angles)], 1)
        n_line = max(1, int(math.ceil(np.linalg.norm(t1 - start) / line_step)))
        pieces.append(start + (t1 - start) * (np.arange(1, n_line + 1) / n_line)[:, None])
        pieces.append(arc[1:] if np.allclose(arc[0], t1) and len(arc) > 1 else arc)
        start = t2
    end = p[-1]
    n_line = max(1, int(math.ceil(np.linalg.norm(end - start) / line_step)))
    pieces.append(start + (end - start) * (np.arange(1, n_line + 1) / n_line)[:, None])
    out = np.concatenate(pieces)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-12])
    return out[keep]


def _lathe(profile: np.ndarray, segments: int):
    """Revolve a profile ``(k, 2)`` of ``(radius, height)`` points about +Y.

    The profile starts and ends on the axis (radius 0); those poles are closed by fans of single
    triangles so that no triangle is degenerate.  ``u`` = angle / 2π, ``v`` = arc length along the
    profile / its length.
    """
    r, y = profile[:, 0], profile[:, 1]
    k = len(profile)
    seg = np.linalg.norm(np.diff(profile, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)]) / seg.sum()
    theta = np.linspace(0.0, 2 * np.pi, segments + 1)
    # (x, z) = (r cos θ, −r sin θ): counter-clockwise seen from +Y.
    x = r[:, None] * np.cos(theta)[None, :]
    z = -r[:, None] * np.sin(theta)[None, :]
    verts = np.stack([x, np.broadcast_to(y[:, None], x.shape), z], -1).reshape(-1, 3)
    uv = np.stack(np.broadcast_arrays((theta / (2 * np.pi))[None, :], s[:, None]), -1)
    uv = uv.reshape(-1, 2).copy()
    # Pole vertices sit at the middle of their segment in u (a common UV-sphere convention).
    n = segments + 1
    for row in (0, k - 1):
        uv[row * n : row * n + segments, 0] = (np.arange(segments) + 0.5) / segments
    faces = grid_faces(k - 1, segments)
    a = faces.reshape(2, k - 1, segments, 3)
    keep_lower = np.ones((k - 1, segments), bool)
    keep_upper = np.ones((k - 1, segments), bool)
    # First row: a, b are on the pole: drop (a, b, d), keep (a, d, c); last row: c, d on the pole.
    keep_lower[0] = False
    keep_upper[-1] = False
    faces = np.concatenate([a[0][keep_lower], a[1][keep_upper]])
    return verts, faces, uv


def _tube_along_arc(centre, radius, angle0, angle1, tube_radius, n_along, n_around):
    """A closed tube (capped at both ends) of circular cross-section along an arc in the XY
    plane: ``centre + radius·(cos φ, sin φ, 0)`` for φ in [angle0, angle1]."""
    phi = np.linspace(angle0, angle1, n_along + 1)
    psi = np.linspace(0.0, 2 * np.pi, n_around + 1)
    radial = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], -1)
    axis_pts = np.asarray(centre)[None, :] + radius * radial
    binormal = np.array([0.0, 0.0, 1.0])
    ring = (np.cos(psi)[None, :, None] * radial[:, None, :]
            + np.sin(psi)[None, :, None] * binormal[None, None, :])
    verts = (axis_pts[:, None, :] + tube_radius * ring).reshape(-1, 3)
    uv = np.stack(np.broadcast_arrays((psi / (2 * np.pi))[None, :],
                                      np.linspace(0, 1, n_along + 1)[:, None]), -1).reshape(-1, 2)
    faces = grid_faces(n_along, n_around)
    # caps: a fan from each end's centre
    ends = []
    base = len(verts)
    cap_v, cap_uv = [], []
    for e, row in enumerate((0, n_along)):
        cap_v.append(axis_pts[row])
        cap_uv.append([0.5, float(row / n_along)])
        ring_idx = row * (n_around + 1) + np.arange(n_around)
        ends.append(np.stack([np.full(n_around, base + e), ring_idx, ring_idx + 1], 1))
    verts = np.concatenate([verts, np.asarray(cap_v)])
    uv = np.concatenate([uv, np.asarray(cap_uv)])
    # each cap wound to agree with the wall (shared edges run opposite ways), then the whole
    # shell turned outward by its signed volume
    caps = [_cap_agreeing(faces, c) for c in ends]
    faces = np.concatenate([faces, *caps])
    if _signed_volume(verts, faces) < 0:
        faces = faces[:, ::-1].copy()
    return verts, faces, uv


def _signed_volume(vertices, faces) -> float:
    """Volume enclosed by a closed shell, positive when wound counter-clockwise from outside
    (the sum of signed tetrahedra to the origin)."""
    tri = vertices[faces]
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def _cap_agreeing(wall: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """``cap`` wound so that each edge it shares with ``wall`` runs the opposite way (manifold)."""
    wall_edges = {(int(a), int(b)) for f in wall for a, b in ((f[0], f[1]), (f[1], f[2]),
                                                              (f[2], f[0]))}
    f = cap[0]
    for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
        if (int(a), int(b)) in wall_edges:
            return cap[:, ::-1].copy()
        if (int(b), int(a)) in wall_edges:
            return cap
    return cap


@dataclass(frozen=True)
class CupShape:
    """The shape of :func:`cup`: metres, ``segments`` around the axis, the handle's size where
    ``handle``."""

    height: float = 0.09
    radius_top: float = 0.04
    radius_bottom: float = 0.028
    wall: float = 0.0025
    base: float = 0.004
    lip: float = 0.0015
    fillet: float = 0.004
    segments: int = 64
    handle: bool = False
    handle_height: float = 0.05
    handle_reach: float = 0.022
    handle_thickness: float = 0.007


def cup(shape: CupShape = CupShape()):
    """A plastic tumbler (the chapter's cups): a tapered, hollow surface of revolution.

    The lathe profile runs from the centre of the underside out to the bottom edge (rounded by
    ``fillet``), up the tapered outer wall, over a rounded rim rolled outward by ``lip``, down
    the inner wall (``wall`` thick) to the inner bottom (``base`` thick).  The cup stands on
    y = 0 with its axis along +Y.  ``handle`` adds a C-shaped closed tube whose ends are buried in
    the wall (a second shell).  About ``270 × segments`` triangles (17k at 64).
    """
    (height, radius_top, radius_bottom, wall, base, lip, fillet, segments, handle,
     handle_height, handle_reach, handle_thickness) = (
        shape.height, shape.radius_top, shape.radius_bottom, shape.wall, shape.base,
        shape.lip, shape.fillet, shape.segments, shape.handle, shape.handle_height,
        shape.handle_reach, shape.handle_thickness)
    require_positive("cup", height=height, radius_top=radius_top, radius_bottom=radius_bottom,
              wall=wall, base=base, fillet=fillet)
    require_count("cup", segments=segments)
    if lip < 0 or not math.isfinite(lip):
        raise InputError(f"cup: lip must be zero or a positive number of metres, not {lip!r}")
    if wall >= 0.5 * min(radius_top, radius_bottom) or base >= 0.5 * height:
        raise InputError("cup: the wall must be thinner than half the radius, the base than half "
                         "the height")
    if segments < 8:
        raise InputError("cup: segments must be at least 8")
    taper = math.atan2(radius_top - radius_bottom, height)
    t_h = wall / math.cos(taper)  # horizontal wall thickness of the tapered wall

    def rw(y):  # outer radius at height y
        return radius_bottom + (radius_top - radius_bottom) * y / height

    corners = [(0.0, 0.0), (radius_bottom, 0.0)]
    radii = [fillet]
    if lip > 0:
        corners += [(rw(height - 2 * lip), height - 2 * lip), (radius_top + lip, height)]
        radii += [lip, 0.5 * (wall + lip)]
    else:
        corners += [(radius_top, height)]
        radii += [0.5 * wall]
    corners += [(radius_top - t_h, height), (rw(base) - t_h, base), (0.0, base)]  # wall parallel
    radii += [0.5 * wall, max(fillet - wall, 0.5 * fillet)]
    profile = _fillet_polyline(corners, radii, line_step=height / 40, arc_step_deg=12.0)
    verts, faces, uv = _lathe(profile, segments)
    parts = [(verts, faces, uv)]
    if handle:
        require_positive("cup", handle_height=handle_height, handle_reach=handle_reach,
                  handle_thickness=handle_thickness)
        yc = 0.55 * height
        hr = 0.5 * handle_height
        a = math.radians(110.0)
        xc = rw(yc) - 0.5 * wall + handle_reach - hr  # outer extent rw + handle_reach
        xc = max(xc, rw(yc) - 0.5 * wall - hr * math.cos(a))
        hv, hf, huv = _tube_along_arc((xc, yc, 0.0), hr, -a, a, 0.5 * handle_thickness,
                                      n_along=40, n_around=16)
        if _signed_volume(verts, faces) < 0:
            parts[0] = (verts, faces[:, ::-1].copy(), uv)
        parts.append((hv, hf, huv))
    return concatenate_meshes(parts, closed=True, name="cup")
