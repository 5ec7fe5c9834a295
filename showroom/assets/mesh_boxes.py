"""Rounded boxes, cushions and a sofa built from them.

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
    finish_mesh,
    grid_faces,
    outward_normals,
    require_count,
    require_positive,
    uv_length_for,
)

__all__ = ["rounded_box", "cushion", "SofaShape", "sofa"]


def _axis_samples(half: float, radius: float, per_metre: float, round_steps: int) -> np.ndarray:
    """Face coordinates in [−half, half] for one box axis: the flat core evenly, the rounded zone
    of each end at even angles (x = core + r·tan θ, θ in [0, 45°]: the face's half of the
    90° arc)."""
    core = half - radius
    n_core = max(1, int(math.ceil(2 * core * per_metre))) if core > 1e-12 else 0
    mid = np.linspace(-core, core, n_core + 1) if n_core else np.array([0.0])
    if radius <= 0:
        return mid
    theta = np.linspace(0.0, math.pi / 4, round_steps + 1)[1:]
    ends = core + radius * np.tan(theta)
    ends[-1] = half  # exactly: the neighbouring face's plane (tan 45° is 0.999… in floating point)
    return np.concatenate([-ends[::-1], mid, ends])


def _rounded_box_parts(half, radius, per_metre, round_steps, uv_length, centre=(0, 0, 0),
                       puff: float = 0.0):
    """The six face grids of a box with rounded edges (the Minkowski sum of a smaller box and a
    sphere of ``radius``), as ``(vertices, faces, uv)`` of one closed shell."""
    half = np.asarray(half, dtype=np.float64)
    samples = [_axis_samples(float(h), radius, per_metre, round_steps) for h in half]
    core = half - radius
    verts, faces, uvs, offset = [], [], [], 0
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        sa, sb = samples[a], samples[b]
        for sign in (1.0, -1.0):
            gb, ga = np.meshgrid(sb, sa, indexing="ij")  # rows along b, columns along a
            p = np.empty(ga.shape + (3,))
            p[..., a], p[..., b], p[..., axis] = ga, gb, sign * half[axis]
            p = p.reshape(-1, 3)
            c = np.clip(p, -core, core)
            d = p - c
            if radius > 0:
                q = c + radius * d / np.linalg.norm(d, axis=1, keepdims=True)
            else:
                q = p
            f = grid_faces(len(sb) - 1, len(sa) - 1)
            f = outward_normals(q, f, np.zeros(3))
            # u, v: face-plane coordinates (arc length of the flat box), from the face's corner.
            t = np.stack([(ga.ravel() + half[a]), (gb.ravel() + half[b])], 1) / uv_length
            verts.append(q)
            faces.append(f + offset)
            uvs.append(t)
            offset += len(q)
    v = np.concatenate(verts)
    if puff:
        # A cushion's filling: the thickness (z) falls towards the rim, by up to ``puff``.
        rho2 = np.sqrt((v[:, 0] / half[0]) ** 4 + (v[:, 1] / half[1]) ** 4)
        v[:, 2] *= 1.0 - puff * np.clip(rho2, 0.0, 1.0)
    v = v + np.asarray(centre, dtype=np.float64)
    return v, np.concatenate(faces), np.concatenate(uvs)


def rounded_box(
    width: float = 1.0,
    height: float = 1.0,
    depth: float = 1.0,
    radius: float = 0.05,
    per_metre: float = 24.0,
    round_steps: int = 4,
    uv_length: float | None = None,
):
    """A box ``width × height × depth`` (x, y, z) centred at the origin, its edges and corners
    rounded with ``radius``; ``per_metre`` divisions of the flat parts, ``round_steps`` per face
    across each rounded edge."""
    require_positive("rounded_box", width=width, height=height, depth=depth, per_metre=per_metre)
    require_count("rounded_box", round_steps=round_steps)
    if not 0 <= radius <= 0.5 * min(width, height, depth):
        raise InputError("rounded_box: radius must lie between 0 and half the smallest side")
    L = uv_length_for(uv_length, "rounded_box", width, height, depth)
    v, f, t = _rounded_box_parts((width / 2, height / 2, depth / 2), radius, per_metre,
                                 round_steps, L)
    return finish_mesh(v, f, t, closed=True, name="rounded_box")




def cushion(
    width: float = 0.45,
    height: float = 0.45,
    thickness: float = 0.16,
    radius: float | None = None,
    puff: float = 0.45,
    per_metre: float = 60.0,
    round_steps: int = 6,
    uv_length: float | None = None,
):
    """A filled cushion ``width × height`` (x, y) and ``thickness`` (z) at its centre, centred at
    the origin: a rounded box (edge ``radius``, default 0.45 × thickness) whose thickness falls
    towards the rim by the fraction ``puff`` (0 = a box, 0.5 = half as thick at the edges)."""
    require_positive("cushion", width=width, height=height, thickness=thickness, per_metre=per_metre)
    require_count("cushion", round_steps=round_steps)
    if not 0 <= puff < 0.9:
        raise InputError("cushion: puff must lie in 0-0.9")
    r = 0.45 * thickness if radius is None else float(radius)
    if not 0 <= r <= 0.5 * min(width, height, thickness):
        raise InputError("cushion: radius must lie between 0 and half the thickness")
    L = uv_length_for(uv_length, "cushion", width, height)
    v, f, t = _rounded_box_parts((width / 2, height / 2, thickness / 2), r, per_metre,
                                 round_steps, L, puff=puff)
    return finish_mesh(v, f, t, closed=True, name="cushion")


@dataclass(frozen=True)
class SofaShape:
    """The shape of :func:`sofa`: metres, ``per_metre`` and ``round_steps`` the tessellation,
    ``uv_length`` as every generator's."""

    width: float = 2.0
    depth: float = 0.9
    height: float = 0.85
    seat_height: float = 0.42
    arm_width: float = 0.2
    arm_height: float = 0.62
    back_depth: float = 0.22
    seat_cushions: int = 2
    radius: float = 0.04
    per_metre: float = 20.0
    round_steps: int = 4
    uv_length: float | None = None


def sofa(shape: SofaShape = SofaShape()):
    """A sofa of rounded boxes: a base, a back, two arms and ``seat_cushions`` puffed seat
    cushions, standing on y = 0, centred in x, the seat facing +Z.  Separate closed shells that
    touch and overlap (as upholstery parts do) but share no faces; 27k triangles at the
    defaults."""
    (width, depth, height, seat_height, arm_width, arm_height, back_depth, seat_cushions,
     radius, per_metre, round_steps, uv_length) = (
        shape.width, shape.depth, shape.height, shape.seat_height, shape.arm_width,
        shape.arm_height, shape.back_depth, shape.seat_cushions, shape.radius,
        shape.per_metre, shape.round_steps, shape.uv_length)
    require_positive("sofa", width=width, depth=depth, height=height, seat_height=seat_height,
              arm_width=arm_width, arm_height=arm_height, back_depth=back_depth,
              per_metre=per_metre)
    require_count("sofa", round_steps=round_steps)
    if not (isinstance(seat_cushions, int) and 0 <= seat_cushions <= 6):
        raise InputError("sofa: seat_cushions must be a whole number in 0-6")
    if not (seat_height < arm_height <= height and 2 * arm_width < width and back_depth < depth):
        raise InputError("sofa: need seat_height < arm_height <= height, two arms narrower "
                         "than the sofa and a back shallower than it")
    L = uv_length_for(uv_length, "sofa", width, depth, height)
    base_h = seat_height - (0.12 if seat_cushions else 0.0)
    parts = []

    def box(w, h, d, centre, puff=0.0, r=radius):
        r = min(r, 0.5 * min(w, h, d))
        parts.append(_rounded_box_parts((w / 2, h / 2, d / 2), r, per_metre, round_steps, L,
                                        centre=centre, puff=puff))

    inner = width - 2 * arm_width
    lift = 0.03  # base and back stand clear of the floor: no coplanar faces between parts
    # the base and the back sit between the arms, overlapping them by 1 cm
    box(inner + 0.02, base_h - lift, depth - back_depth + 0.02,
        (0.0, lift + (base_h - lift) / 2, back_depth / 2 - 0.005))
    box(inner + 0.02, height - lift, back_depth,
        (0.0, lift + (height - lift) / 2, -depth / 2 + back_depth / 2 + 0.005))
    for side in (-1.0, 1.0):
        box(arm_width, arm_height, depth, (side * (width - arm_width) / 2, arm_height / 2, 0.0))
    if seat_cushions:
        cw = inner / seat_cushions
        cd = depth - back_depth
        for k in range(seat_cushions):
            x = -inner / 2 + (k + 0.5) * cw
            # a seat cushion lies flat: build it with its thickness along z, then turn it
            v, f, t = _rounded_box_parts((cw / 2 - 0.005, cd / 2 - 0.005, 0.065), 0.05,
                                         per_metre, round_steps, L, puff=0.3)
            v = np.stack([v[:, 0] + x, v[:, 2] + base_h + 0.06, -v[:, 1] + back_depth / 2], 1)
            f = outward_normals(v, f, np.array([x, base_h + 0.06, back_depth / 2]))
            parts.append((v, f, t))
    return concatenate_meshes(parts, closed=True, name="sofa")
