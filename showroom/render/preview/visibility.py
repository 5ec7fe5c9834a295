"""Per-vertex visibility for the preview, traced once when a preview is built: what a rasteriser
with point-like lights cannot know about the scene's geometry.

For every vertex of every object but the ground (:meth:`PreviewLights._find_ground`), rays from
the vertex (nudged along its normal) against the scene's other meshes, traced by Mitsuba's ray
tracer (``Scene.ray_test``; geometry only, no shading):

* ``key``: the fraction of the area light's rectangle the vertex sees, each of 4 × 4 stratified
  points on it weighted by its form-factor kernel cosθ·cosθ'/d² (the soft shadow of a Lambertian
  rectangle as a path tracer's direct lighting has it); 1 without an area light;
* ``sky`` and ``ground``: the cosine-weighted fractions of the hemisphere about the normal whose
  rays escape upwards (the constant light) and downwards (the ground's bounce), 64 directions
  (a Hammersley set mapped by Malley's method, cosine-weighted), so that ``sky + ground`` is the
  vertex's ambient visibility (1 − its ambient occlusion) and, unoccluded, ``sky`` is the plane's
  view factor (1 + n·up)/2.

The exact mode's shader takes them as the vertex colour (``COLOR_0``: r key, g sky, b ground):
the key light's spots times ``key``; the ambient the visible sky and ground blended by ``sky`` and
``ground``, its occlusion the smaller of the occlusion map's and ``1 − sky − ground``, with the
multi-bounce correction (Jimenez et al. 2016) for the light bouncing inside it.  Interpolated
over each triangle: a vertex-resolution bake, so shadows finer than the mesh are softened.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ..mitsuba.variants import import_mitsuba, select_variant

log = logging.getLogger("showroom.render")

HEMISPHERE_RAYS = 64
LIGHT_SAMPLES = 4  # per side of the light's rectangle
# Rays start this far out along the normal, in mean lengths of the vertex's edges: a vertex
# normal is not its faces' normal, and rays at grazing angles from a faceted surface hit the
# neighbouring faces (the shadow-terminator problem), darkening every curved surface.
RAY_OFFSET = 0.5


def _hemisphere(n: int) -> np.ndarray:
    """``(n, 3)`` cosine-weighted directions about +Z: a Hammersley point set mapped to the
    hemisphere by Malley's method (Pharr et al., PBRT 3rd ed. §13.6.3)."""
    i = np.arange(n)
    u1 = (i + 0.5) / n
    bits = np.zeros(n)
    k, f = i.copy(), 0.5
    while np.any(k):
        bits += f * (k & 1)
        k >>= 1
        f *= 0.5
    r, phi = np.sqrt(u1), 2 * math.pi * bits
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0.0, 1 - u1))], -1)


def _frames(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent and bitangent of unit normals ``n`` (Duff et al. 2017, "Building an
    orthonormal basis, revisited")."""
    s = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (s + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1 + s * n[:, 0] ** 2 * a, s * b, -s * n[:, 0]], -1)
    bt = np.stack([b, s + n[:, 1] ** 2 * a, -n[:, 1]], -1)
    return t, bt


def _edge_length(v: np.ndarray, faces) -> np.ndarray:
    """Mean length of the edges at each vertex (the median edge where a vertex has none)."""
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    a, b = f.reshape(-1), np.roll(f, -1, axis=1).reshape(-1)
    length = np.linalg.norm(v[a] - v[b], axis=1)
    total, count = np.zeros(len(v)), np.zeros(len(v))
    for idx in (a, b):
        np.add.at(total, idx, length)
        np.add.at(count, idx, 1.0)
    fallback = float(np.median(length)) if len(length) else 0.0
    return np.where(count > 0, total / np.maximum(count, 1.0), fallback)


def _mitsuba_scene(meshes):
    """A Mitsuba scene of the ``(vertices, faces)`` world-space meshes (geometry only)."""
    mi = import_mitsuba()
    if mi.variant() is None:  # any variant traces geometry; the process's own is kept
        select_variant(None)
    shapes = {"type": "scene"}
    for k, (v, f) in enumerate(meshes):
        mesh = mi.Mesh(f"occluder{k}", len(v), len(f))
        params = mi.traverse(mesh)
        params["vertex_positions"] = mi.Float(np.ascontiguousarray(v, np.float32).ravel())
        params["faces"] = mi.UInt32(np.ascontiguousarray(f, np.uint32).ravel())
        params.update()
        shapes[f"m{k}"] = mesh
    return mi, mi.load_dict(shapes)


def _occluded(mi, scene, origins: np.ndarray, dirs: np.ndarray, maxt=None) -> np.ndarray:
    o = mi.Point3f(*(np.ascontiguousarray(origins[:, j], np.float32) for j in range(3)))
    d = mi.Vector3f(*(np.ascontiguousarray(dirs[:, j], np.float32) for j in range(3)))
    ray = mi.Ray3f(o, d) if maxt is None else mi.Ray3f(o, d, mi.Float(maxt.astype(np.float32)))
    return np.asarray(scene.ray_test(ray), dtype=bool)


def bake_visibility(objects, light=None, *, up=(0.0, 1.0, 0.0), rays: int = HEMISPHERE_RAYS,
                    light_samples: int = LIGHT_SAMPLES, chunk: int = 1 << 20) -> dict:
    """``{name: (V, 4) float32}`` vertex colours (key, sky, ground, 1) of ``objects``, a list of
    ``(name, world vertices (V, 3), world vertex normals (V, 3), faces, occludes)``: every
    object with ``occludes`` blocks rays; ``light`` the area light whose visibility is
    ``key`` (a :class:`~showroom.model.Light`, or None)."""
    occluders = [(v, f) for _, v, _, f, occ in objects if occ and len(f)]
    if not occluders:
        return {}
    mi, scene = _mitsuba_scene(occluders)
    up = np.asarray(up, dtype=np.float64)
    local = _hemisphere(rays)
    if light is not None:
        m = light.to_world()
        g = (np.arange(light_samples) + 0.5) / light_samples * 2 - 1
        pts = np.array([(x, y, 0.0, 1.0) for x in g for y in g]) @ m.T
        lpts, lnormal = pts[:, :3], np.asarray(light.normal, dtype=np.float64)
    out = {}
    for name, v, nrm, faces, _ in objects:
        v = np.asarray(v, np.float64)
        n = np.asarray(nrm, np.float64)
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        t, bt = _frames(n)
        origin = v + RAY_OFFSET * _edge_length(v, faces)[:, None] * n
        res = np.ones((len(v), 4), np.float32)
        step = max(1, chunk // rays)
        for a in range(0, len(v), step):
            sl = slice(a, a + step)
            d = (local[None, :, 0:1] * t[sl, None] + local[None, :, 1:2] * bt[sl, None]
                 + local[None, :, 2:3] * n[sl, None])
            o = np.repeat(origin[sl], rays, axis=0)
            blocked = _occluded(mi, scene, o, d.reshape(-1, 3)).reshape(-1, rays)
            upward = (d @ up) > 0
            res[sl, 1] = np.mean(~blocked & upward, axis=1)
            res[sl, 2] = np.mean(~blocked & ~upward, axis=1)
        if light is not None:
            k = len(lpts)
            to = lpts[None, :, :] - origin[:, None, :]
            dist = np.linalg.norm(to, axis=-1)
            w = to / dist[..., None]
            weight = (np.maximum(np.einsum("vkj,vj->vk", w, n), 0.0)
                      * np.maximum(-(w @ lnormal), 0.0) / dist ** 2)
            blocked = _occluded(mi, scene, np.repeat(origin, k, axis=0), w.reshape(-1, 3),
                                (dist.reshape(-1) * (1 - 1e-4))).reshape(-1, k)
            total = weight.sum(axis=1)
            seen = (weight * ~blocked).sum(axis=1)
            res[:, 0] = np.where(total > 0, seen / np.where(total > 0, total, 1.0), 1.0)
        out[name] = res
    return out
