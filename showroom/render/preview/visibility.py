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
  view factor (1 + n·up)/2;
* ``lit ground``: where the scene has a ground and an area light, the same rays that reach the
  ground, each weighted by the light on the ground where it lands over the light at the ground's
  reference point (under the camera's target, where the shader's ground light is reckoned):
  one of the light's 4 × 4 points (stratified over the vertex's rays), its form-factor kernel
  and a shadow ray from the ground to it, so that the object's own shadow on the ground and the
  light's fall-off over it are the ground's (without it the ground a product sees was taken as
  lit as the reference point throughout: the clear-coated wicker's bounce of the key off the
  floor 23 % over the physical render's, the velvet sofa's 20 %; traced, the sofa's is within
  1 %); clipped to [0, 1]; equal to ``ground`` otherwise.

The exact mode's shader takes them as the vertex colour (``COLOR_0``: r key, g sky, b ground,
a lit ground): the key light's spots times ``key``; the ambient the visible sky and ground blended
by ``sky`` and ``ground`` (the ground's light from the area lights by ``lit ground``), its
occlusion the smaller of the occlusion map's and ``1 − sky − ground``, with the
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
                    light_samples: int = LIGHT_SAMPLES, chunk: int = 1 << 20,
                    ground_point=None) -> dict:
    """``{name: (V, 4) float32}`` vertex colours (key, sky, ground, lit ground) of ``objects``,
    a list of ``(name, world vertices (V, 3), world vertex normals (V, 3), faces, occludes)``:
    every object with ``occludes`` blocks rays; ``light`` the area light whose visibility is
    ``key`` (a :class:`~showroom.model.Light`, or None); ``ground_point`` a point of the ground
    plane (normal ``up``) where its light is reckoned (module docstring; None: the lit ground
    is the ground)."""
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
    lit = None
    if light is not None and ground_point is not None:
        lit = _LitGround(mi, scene, np.asarray(ground_point, np.float64), up, lpts, lnormal)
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
            res[sl, 3] = res[sl, 2] if lit is None else np.mean(
                lit.light_share(o, d.reshape(-1, 3), (~blocked & ~upward).reshape(-1))
                .reshape(-1, rays), axis=1)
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
        np.clip(res[:, 3], 0.0, 1.0, out=res[:, 3])
        out[name] = res
    return out


class _LitGround:
    """The key light on the ground where a vertex's rays meet it, relative to its light at the
    reference point (the ground's light in the shader, lights.py): the object's own shadow on
    the ground and the light's fall-off over it (module docstring)."""

    def __init__(self, mi, scene, point: np.ndarray, up: np.ndarray, lpts: np.ndarray,
                 lnormal: np.ndarray):
        self.mi, self.scene, self.lpts, self.lnormal = mi, scene, lpts, lnormal
        self.up = up / np.linalg.norm(up)
        self.height = float(point @ self.up)
        self.reference = float(self._kernel(point[None, :], None, every=True)[0])

    def _kernel(self, points: np.ndarray, which, every: bool = False) -> np.ndarray:
        """The form-factor kernel cosθ·cosθ'/d² from ``points`` on the ground to light sample
        ``which`` (one per point), or to every sample (``every``: summed per point)."""
        lp = self.lpts if every else self.lpts[which]
        to = (lp[None, :, :] - points[:, None, :]) if every else (lp - points)[:, None, :]
        dist = np.linalg.norm(to, axis=-1)
        w = to / np.maximum(dist, 1e-12)[..., None]
        k = np.maximum(w @ self.up, 0.0) * np.maximum(-(w @ self.lnormal), 0.0) / dist ** 2
        return k.sum(axis=1) if every else k[:, 0]

    def light_share(self, origins: np.ndarray, dirs: np.ndarray, ground: np.ndarray
                    ) -> np.ndarray:
        """Per ray: 0 where it does not reach the ground (``ground`` False), else the key's
        light at the point it meets the ground over the reference point's, estimated from one
        of the light's samples (the ray's index modulo their count: stratified over a
        vertex's rays) and a shadow ray to it."""
        out = np.zeros(len(dirs))
        idx = np.flatnonzero(ground)
        if not len(idx) or not self.reference > 0:
            return out
        o, d = origins[idx], dirs[idx]
        down = d @ self.up
        t = (self.height - o @ self.up) / np.where(down < -1e-9, down, -1e-9)
        keep = t > 0
        idx, o, d, t = idx[keep], o[keep], d[keep], t[keep]
        if not len(idx):  # every ray starts under the ground
            return out
        hit = o + t[:, None] * d
        which = idx % len(self.lpts)
        kernel = self._kernel(hit, which)
        to = self.lpts[which] - hit
        dist = np.linalg.norm(to, axis=1)
        # the ground is no occluder: a shadow ray may start on it
        shadow = _occluded(self.mi, self.scene, hit, to / np.maximum(dist, 1e-12)[:, None],
                           dist * (1 - 1e-4))
        out[idx] = len(self.lpts) * kernel * ~shadow / self.reference
        return out
