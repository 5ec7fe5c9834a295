"""Which pixels of a render show which object, and which texel of it: masks from the renderer.

A colour error is only meaningful over the pixels it is about: the recoloured part of a product,
or the region of its texture that was recoloured.  Thresholding colours to find them would mix the
error being measured into the mask, so the masks here come from the renderer's own geometry:
Mitsuba casts the camera's primary rays through ``k × k`` stratified positions in every pixel
(the render's own sensor, so the same projection, the same pixel grid) and records which shape
each ray hits first (occlusion by other objects included, either side of a surface) and the
texture coordinates there.  A pixel's *coverage* of a set of objects is the share of its rays that
hit one of them (a box filter: a mask edge is as anti-aliased as ``k`` allows); a *region* coverage
looks each hit's texture coordinates up in a texture-space mask (the recoloured region of an
atlas), through the texture's own placement (:func:`showroom.render.mitsuba.materials.uv_to_mitsuba`).
"""

from __future__ import annotations

import hashlib
import pickle
from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...lru import LruCache
from .materials import uv_to_mitsuba
from .scene import load_mitsuba_scene, translate_scene
from .variants import select_variant

__all__ = ["PixelHits", "primary_hits", "forget_hits", "coverage", "region_coverage"]


@dataclass(frozen=True)
class PixelHits:
    """The first hit of every primary ray: ``shape`` ``(H, W, k*k)`` index into ``names`` (−1
    for a miss), ``uv`` ``(H, W, k*k, 2)`` Mitsuba texture coordinates (top-left origin) at the
    hit, ``k`` rays a pixel side."""

    names: tuple[str, ...]
    shape: np.ndarray
    uv: np.ndarray
    k: int

    @property
    def size(self) -> tuple[int, int]:
        return int(self.shape.shape[1]), int(self.shape.shape[0])


# The hits of this process's last few scenes, by what determines them (the shapes' dict, the
# camera and film, k, the variant): a product's next run (a server's next job) casts no rays.
_HITS = LruCache(8)


def primary_hits(scene, size=None, *, k: int = 3, variant: str | None = None) -> PixelHits:
    """Cast ``k × k`` rays a pixel through ``scene``'s camera (a
    :class:`~showroom.model.Scene`) at ``size = (W, H)`` (default the scene's) and record
    what each ray hits first.  ``names`` are the scene's object names, in its order.  The
    hits of a scene whose shapes, camera and size were cast before in this process are those
    (read-only)."""
    k = int(k)
    if not 1 <= k <= 8:
        raise ValueError("k must lie in 1-8 rays a pixel side!")
    chosen = select_variant(variant)
    tr = translate_scene(scene, spp=1, size=size, importance=False)
    # what a ray meets first depends on the shapes (their files and placements, not their
    # materials) and the camera: the dict's exact bytes (its arrays and floats as they are; a
    # pickle that differs for the same content only misses the memo)
    shapes = {key: ({kk: vv for kk, vv in v.items() if kk != "bsdf"}
                    if key.startswith("shape_") and isinstance(v, dict) else v)
              for key, v in tr.scene_dict.items() if not key.startswith(("light_", "material_"))}
    key = (chosen, k, tuple(o.name for o in scene.objects),
           hashlib.sha256(pickle.dumps(shapes, protocol=4)).hexdigest())
    hits = _HITS.get(key)
    if hits is None:
        hits = _HITS.put(key, _cast(scene, tr, k, variant))
    return hits


def forget_hits() -> None:
    """Drop the kept hits (the next :func:`primary_hits` casts its rays)."""
    _HITS.clear()


def _cast(scene, tr, k: int, variant: str | None) -> PixelHits:
    """:func:`primary_hits` of the translated ``tr``, its rays cast."""
    import drjit as dr
    import mitsuba as mi

    d = {key: v for key, v in tr.scene_dict.items() if not key.startswith("light_")}
    # Shapes only: materials are irrelevant to which surface a ray meets first.  Each shape gets
    # a BSDF of its own value: Mitsuba (≥ 3.7) merges meshes whose BSDFs are equal into one
    # shape, which would make them indistinguishable here.
    for i, (key, v) in enumerate(list(d.items())):
        if key.startswith("shape_"):
            d[key] = {**v, "bsdf": {"type": "diffuse", "reflectance": 0.5 + 1e-4 * i}}
    d = {key: v for key, v in d.items() if not key.startswith("material_")}
    loaded = load_mitsuba_scene(d, variant)
    sensor = loaded.sensors()[0]
    w, h = (int(x) for x in sensor.film().crop_size())
    ys, xs = np.mgrid[0:h * k, 0:w * k]
    u = ((xs + 0.5) / (w * k)).ravel()
    v = ((ys + 0.5) / (h * k)).ravel()
    ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(u, v), mi.Point2f(0.5, 0.5))
    si = loaded.ray_intersect(ray)
    ids = np.asarray(dr.reinterpret_array(mi.UInt32, si.shape)).astype(np.int64)
    valid = np.asarray(si.is_valid(), dtype=bool)
    uv = np.stack([np.asarray(si.uv.x), np.asarray(si.uv.y)], axis=-1).astype(np.float64)
    index = np.full(ids.shape, -1, dtype=np.int32)
    by_id = {}
    for s in loaded.shapes():
        sid = int(np.asarray(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(s)))[0])
        by_id[sid] = s.id()
    keys = [f"shape_{i:03d}" for i in range(len(scene.objects))]
    for sid, key in by_id.items():
        if key in keys:
            index[(ids == sid) & valid] = keys.index(key)

    def tiles(a):  # (h·k, w·k, ...) → (h, w, k·k, ...)
        rest = a.shape[2:]
        a = a.reshape(h, k, w, k, *rest).swapaxes(1, 2)
        return a.reshape(h, w, k * k, *rest)

    shape, uv = tiles(index.reshape(h * k, w * k)), tiles(uv.reshape(h * k, w * k, 2))
    for a in (shape, uv):
        a.flags.writeable = False
    return PixelHits(tuple(o.name for o in scene.objects), shape, uv, k)


def _selected(hits: PixelHits, objects) -> np.ndarray:
    wanted = [i for i, n in enumerate(hits.names) if n in set(objects)]
    if not wanted:
        raise InputError(f"no object of {sorted(objects)} is in the scene; objects: "
                         f"{', '.join(hits.names)}")
    # a table of the objects' indices (the last entry, for -1, none: no object hit), indexed
    # by every ray's: one gather, where np.isin compared the rays with each object in turn
    table = np.zeros(len(hits.names) + 1, dtype=bool)
    table[wanted] = True
    return table[hits.shape]


def coverage(hits: PixelHits, objects) -> np.ndarray:
    """``(H, W)`` float: the share of each pixel's rays that meet one of ``objects`` first."""
    return _selected(hits, objects).mean(axis=-1)


def region_coverage(hits: PixelHits, objects, mask: np.ndarray, uv_transform=None) -> np.ndarray:
    """``(H, W)`` float: the share of each pixel's rays that meet one of ``objects`` at a texel
    where the texture-space ``mask`` ``(h, w)`` (bool, top row first, as images are stored) is
    set.  ``uv_transform`` the texture's 2×3 placement in the model's bottom-left coordinates
    (:class:`~showroom.model.Texture`), applied with wrap-around as the renderer repeats
    the texture."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2 or mask.size == 0:
        raise ValueError("mask must be (h, w) bool!")
    sel = _selected(hits, objects)
    uv = hits.uv[sel]
    if uv_transform is not None:
        m = uv_to_mitsuba(uv_transform)
        uv = uv @ m[:2, :2].T + m[:2, 2]
    th, tw = mask.shape
    col = np.floor(np.mod(uv[:, 0], 1.0) * tw).astype(np.int64) % tw
    row = np.floor(np.mod(uv[:, 1], 1.0) * th).astype(np.int64) % th
    inside = np.zeros(sel.shape, dtype=bool)
    inside[sel] = mask[row, col]
    return inside.mean(axis=-1)
