"""UV charts (islands) of a mesh, rasterised to texel labels (docs/regions.md §Charts).

A chart is a set of triangles connected through shared texture coordinates: glTF splits a
vertex wherever its texture coordinate jumps (a seam), so two triangles that share a texture
coordinate lie on one piece of the layout.  Rasterised into the texture, every texel a triangle
covers carries its chart's number (0: no triangle, the padding an artist bleeds colour into).
A region made of whole charts (or of parts of charts) never crosses a chart boundary into
another material.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["uv_islands", "rasterise_charts", "extend_to_padding", "chart_majority"]

# Texture coordinates equal to this many digits are one point of the layout (welds the
# duplicates a glTF exporter makes for split normals, which are not seams).
_WELD_DIGITS = 6


def uv_islands(uv: np.ndarray, faces: np.ndarray) -> tuple[int, np.ndarray]:
    """``(n, labels)``: the islands of a triangle mesh's UV layout, ``labels[f]`` in ``0..n-1``
    for each face, from the connected components of faces sharing a texture coordinate."""
    uv = np.asarray(uv, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    _, weld = np.unique(np.round(uv, _WELD_DIGITS), axis=0, return_inverse=True)
    weld = weld.ravel()
    nv = int(weld.max()) + 1 if weld.size else 0
    f = weld[faces]
    rows = np.r_[f[:, 0], f[:, 1], f[:, 2]]
    cols = np.r_[f[:, 1], f[:, 2], f[:, 0]]
    graph = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(nv, nv))
    n, vertex_island = connected_components(graph, directed=False)
    used = np.unique(vertex_island[f[:, 0]], return_inverse=True)[1].ravel()
    return int(used.max()) + 1 if used.size else 0, used


def rasterise_charts(uv: np.ndarray, faces: np.ndarray, shape: tuple[int, int],
                     labels: np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
    """Texel labels ``(H, W)`` int32 of a mesh's triangles in texture space: ``labels[f] + 1``
    where face ``f`` covers the texel centre, 0 elsewhere.

    ``uv`` has a bottom-left origin (:class:`~showroom.io.gltf.read.GltfPart`), so
    texture row ``r`` (top first) holds ``v = 1 − (r + ½)/H``.  A face whose texture
    coordinates lie in another repeat of a tiling texture is wrapped into ``[0, 1)`` by the
    integer part of its centroid.  Edges are inclusive, so neighbouring faces leave no crack;
    ``out`` (a label image of the same shape) is drawn into, for several parts of one texture.
    """
    h, w = int(shape[0]), int(shape[1])
    uv = np.asarray(uv, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if labels is None:
        labels = uv_islands(uv, faces)[1]
    img = np.zeros((h, w), np.int32) if out is None else out
    tri = uv[faces]  # (F, 3, 2)
    tri = tri - np.floor(tri.mean(axis=1, keepdims=True))  # wrap each face into [0, 1)
    x = tri[..., 0] * w - 0.5  # texel-centre coordinates
    y = (1.0 - tri[..., 1]) * h - 0.5
    x0 = np.clip(np.ceil(x.min(1) - 1e-9), 0, w - 1).astype(np.int64)
    x1 = np.clip(np.floor(x.max(1) + 1e-9), 0, w - 1).astype(np.int64)
    y0 = np.clip(np.ceil(y.min(1) - 1e-9), 0, h - 1).astype(np.int64)
    y1 = np.clip(np.floor(y.max(1) + 1e-9), 0, h - 1).astype(np.int64)
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    for k in np.flatnonzero((np.abs(area) > 1e-12) & (x1 >= x0) & (y1 >= y0)):
        gx, gy = np.meshgrid(np.arange(x0[k], x1[k] + 1), np.arange(y0[k], y1[k] + 1))
        xs, ys = x[k], y[k]
        inside = np.ones(gx.shape, bool)
        s = np.sign(area[k])
        for i, j in ((0, 1), (1, 2), (2, 0)):  # edge functions (inclusive, either winding)
            e = (xs[j] - xs[i]) * (gy - ys[i]) - (ys[j] - ys[i]) * (gx - xs[i])
            inside &= s * e >= -1e-9 * abs(area[k])
        img[gy[inside], gx[inside]] = int(labels[k]) + 1
    return img


def extend_to_padding(mask: np.ndarray, charts: np.ndarray) -> np.ndarray:
    """``mask`` (decided on the texels a triangle covers) carried into the padding: every
    texel no triangle covers takes the value of the nearest covered texel, as an artist's
    edge padding (and a texture's mip-maps) take their colour from the nearest chart."""
    used = charts > 0
    if used.all() or not used.any():
        return np.asarray(mask, bool) & used if not used.any() else np.asarray(mask, bool)
    _, (iy, ix) = distance_transform_edt(~used, return_indices=True)
    return np.asarray(mask, bool)[iy, ix]


def chart_majority(mask: np.ndarray, charts: np.ndarray, share: float = 0.5) -> np.ndarray:
    """The charts of which more than ``share`` of the texels are in ``mask``, as a texel
    mask: a region snapped to whole charts."""
    n = int(charts.max()) + 1
    total = np.bincount(charts.ravel(), minlength=n)
    inside = np.bincount(charts.ravel(), weights=np.asarray(mask, bool).ravel(), minlength=n)
    keep = inside > share * np.maximum(total, 1)
    keep[0] = False
    return keep[charts]
