"""Regions of a multi-coloured object by clustering (chapter §6.5, docs/architecture.md §Synthesis, step 7).

Each dye of an object gives its own body colour.  Clustering the chromaticity
``(r, g) = (R, G)/(R + G + B)`` (:func:`showroom.synthesis.illuminant_colour.kmeans_chromaticity`,
used where ``V_S`` is not yet known) splits one dye into its body pixels and its highlight tail,
which runs towards ``V_S``.  :func:`segment_regions` knows ``V_S`` and clusters instead the direction
of each pixel's component orthogonal to ``V_S`` (:func:`body_hue`), which (6.10) makes the same for
every pixel of one dye, highlights included, by the k-means of :mod:`.clustering` (the number of
dyes chosen by the silhouette).  It then fits one body colour per cluster and assigns every pixel
of the region to the cluster whose dichromatic plane ``span{V_B_k, V_S}`` is nearest (orthogonal
distance).  Pixels within :data:`MIN_HUE_ANGLE` of ``V_S`` (pure highlights, grey dyes) carry no
hue and follow the planes; a grey dye beside coloured ones needs a mask.  :func:`pair_regions`
pairs the regions of two images.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..shading import angle_to, separation_matrix
from .body_colour import estimate_body_colour, usable_pixels
from .clustering import kmeans_features
from .illuminant_colour import DARK_LEVEL, linear_clip_level

__all__ = [
    "MIN_HUE_ANGLE",
    "body_hue",
    "segment_regions",
    "pair_regions",
]

# Pixels closer than this to V_S (degrees) have too little body colour for a reliable hue.
MIN_HUE_ANGLE = 3.0


def body_hue(px, illuminant) -> tuple[np.ndarray, np.ndarray]:
    """The direction ``(N, 2)`` of each pixel's component orthogonal to ``V_S``, and its angle to
    ``V_S`` in degrees.

    For ``V = α·V_B + β·V_S`` the component orthogonal to ``V_S`` is ``α`` times that of ``V_B``:
    its direction depends on the dye alone, not on the shading or the highlight (the idea of the
    specular-free image of Tan & Ikeuchi 2005, here in the dichromatic plane).
    """
    s = np.asarray(illuminant, dtype=np.float64)
    s = s / np.linalg.norm(s)
    # An orthonormal basis (e1, e2) of the plane orthogonal to V_S.
    e1 = np.cross(s, [1.0, 0.0, 0.0] if abs(s[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(s, e1)
    v = np.asarray(px, dtype=np.float64)
    q = np.stack([v @ e1, v @ e2], axis=-1)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(n > 0, q / np.where(n > 0, n, 1.0), 0.0), angle_to(v, s)


def segment_regions(linear, illuminant, mask=None, k: int | str = "auto", k_max: int = 6,
                    clip_level: float | None = None, dark_level: float = DARK_LEVEL,
                    min_pixels: int = 30):
    """Split a region of an ``(H, W, 3)`` linear image into single-dye regions.

    Returns ``(masks, info)``: a list of boolean ``(H, W)`` masks (largest first, together
    covering ``mask``) and a JSON-ready description of the clustering.
    """
    v = np.asarray(linear)
    if v.ndim != 3 or v.shape[-1] != 3:
        raise InputError("segmentation needs an (H, W, 3) image")
    region = np.ones(v.shape[:2], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    px = v[region].astype(np.float64)
    s = np.asarray(illuminant, dtype=np.float64)
    clip = linear_clip_level("srgb") if clip_level is None else float(clip_level)
    ok = usable_pixels(px, clip, dark_level)
    hue, angle = body_hue(px, s)
    body = ok & (angle >= MIN_HUE_ANGLE)
    if body.sum() < min_pixels:
        raise InputError(f"only {int(body.sum())} pixels with a body colour to segment (of "
                         f"{len(px)}); choose a larger region or give region masks")
    labels, centres, info = kmeans_features(hue[body], k, k_max)
    info["features"] = ("direction of the component orthogonal to V_S (independent of shading "
                        "and highlights)")
    kk = len(centres)
    if kk == 1:
        return [region.copy()], info
    # One body colour per cluster, then every pixel to the plane span{V_B_j, V_S} nearest to it.
    residuals = np.empty((len(px), kk))
    bodies = []
    for j in range(kk):
        cluster = np.zeros(len(px), dtype=bool)
        cluster[np.flatnonzero(body)[labels == j]] = True
        try:
            b = estimate_body_colour(px, s, mask=cluster)
        except InputError as exc:
            raise InputError(f"region {j + 1} of {kk}: {exc}") from None
        bodies.append(b.V_B)
        P = separation_matrix(b.V_B, s)
        A = np.stack([b.V_B, s], axis=1)
        residuals[:, j] = np.linalg.norm(px - (px @ P.T) @ A.T, axis=1)
    assign = residuals.argmin(axis=1)
    masks = []
    for j in range(kk):
        m = np.zeros(v.shape[:2], dtype=bool)
        m[region] = assign == j
        masks.append(m)
    info["body_colours"] = [[float(c) for c in b] for b in bodies]
    info["pixels"] = [int(m.sum()) for m in masks]
    return masks, info


def pair_regions(source_masks, target_masks) -> tuple[list[int], str]:
    """Which target region gives each source region its body colour.

    Same image size: the pairing with the largest total overlap (Hungarian method, scipy's
    ``linear_sum_assignment``), as for colourways of one product photographed alike; otherwise by
    size, largest with largest.  Returns ``(order, rule)``: ``order[i]`` is the target region of
    source region ``i``.
    """
    n = len(source_masks)
    if len(target_masks) != n:
        raise InputError(f"{len(target_masks)} target regions for {n} source regions")
    if n == 1:
        return [0], "one region"
    if source_masks[0].shape == target_masks[0].shape:
        from scipy.optimize import linear_sum_assignment  # SciPy where it is used

        overlap = np.array([[np.count_nonzero(a & b) for b in target_masks] for a in source_masks])
        rows, cols = linear_sum_assignment(-overlap)
        order = [int(c) for _, c in sorted(zip(rows, cols))]
        return order, "by the largest overlap (same image size)"
    src = np.argsort([-m.sum() for m in source_masks], kind="stable")
    dst = np.argsort([-m.sum() for m in target_masks], kind="stable")
    order = [0] * n
    for a, b in zip(src, dst):
        order[int(a)] = int(b)
    return order, "by size, largest with largest"
