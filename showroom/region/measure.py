"""What a recolouring did against the region it was meant for (docs/regions.md §Checks).

The product report checks intent, not self-consistency: given the original texture, the
recoloured one and the region mask, :func:`region_change` says how many texels changed outside
the region (the goal is none), how far they moved, what share of the atlas the region covers,
and whether the region spans more than one material (material-map values) or colour cluster
(k-means of its CIELAB colours, clusters within 12 ΔE*ab one colour, as for the candidates),
which is worth a warning: a region that takes a white sole along with a knit is not the fabric.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from ..colour.difference import delta_E
from ..colour.spaces import srgb_to_Lab
from ..kernels.ciede2000 import delta_E00_codes
from .combine import merge_close_colours
from .texture_cues import colour_clusters

__all__ = ["RegionChange", "region_change", "texel_de00", "colour_cluster_count",
           "forget_colour_clusters", "CHANGED_DE00"]

# A texel changed where the recolouring moved it by more than this CIEDE2000 (half the
# textile tolerance of 0.6–1.0 CIELAB units for solid colours; 8-bit rounding moves a texel by
# well under it).
CHANGED_DE00 = 0.5
# Material-map values (roughness, metalness) further apart than this are two materials.
MATERIAL_STEP = 0.1
# A second colour cluster or material counts where it holds at least this share of the region.
SPAN_SHARE = 0.02
# The colour clusters are counted on at most about this many texels of the region (evenly strided).
_CLUSTER_SAMPLES = 100_000
_CLUSTER_COUNTS: dict[bytes, int] = {}  # colour_cluster_count's, by sample digest


@dataclass(frozen=True)
class RegionChange:
    """The measurements of :func:`region_change`."""

    texels: int
    region_texels: int
    share_of_atlas: float
    changed_outside: int
    changed_outside_share: float  # of the texels outside the region
    outside_p99_de00: float
    outside_max_de00: float
    changed_inside_share: float
    colour_clusters: int
    materials: int | None
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {k: (round(v, 6) if isinstance(v, float) else v)
                for k, v in self.__dict__.items()}


def _count_materials(values: np.ndarray) -> int:
    """Distinct material-map values among ``(N, 2)`` roughness/metalness pairs: greedy groups
    ``MATERIAL_STEP`` wide, counting those holding ``SPAN_SHARE`` of the texels."""
    q = np.round(np.asarray(values, np.float64) / MATERIAL_STEP).astype(np.int64)
    keys, counts = np.unique(q, axis=0, return_counts=True)
    order = np.argsort(-counts)
    groups: list[tuple[np.ndarray, int]] = []
    for i in order:
        for g, (k, n) in enumerate(groups):
            if np.all(np.abs(keys[i] - k) <= 1):
                groups[g] = (k, n + int(counts[i]))
                break
        else:
            groups.append((keys[i], int(counts[i])))
    return sum(1 for _, n in groups if n >= SPAN_SHARE * len(q))


def colour_cluster_count(rgb: np.ndarray) -> int:
    """The colour clusters among sRGB-encoded texels ``(N, 3)`` holding ``SPAN_SHARE`` of them
    (k-means of their CIELAB on at most ``_CLUSTER_SAMPLES``, evenly strided, clusters within
    12 ΔE*ab one colour).  The k-means is seeded, so its count is kept per distinct sample (a
    product run checks every colourway against the same original region): the next colourway's
    check skips it (:func:`forget_colour_clusters` empties the memory)."""
    sample = np.ascontiguousarray(rgb[:: max(1, len(rgb) // _CLUSTER_SAMPLES)], np.float64)
    if not sample.size:
        return 0
    key = hashlib.blake2b(sample.tobytes(), digest_size=16).digest() + bytes(str(sample.shape),
                                                                             "ascii")
    if key not in _CLUSTER_COUNTS:
        labels, centres, _ = colour_clusters(srgb_to_Lab(sample))
        counts = np.bincount(merge_close_colours(labels, centres))
        while len(_CLUSTER_COUNTS) >= 8:  # a few regions at a time
            _CLUSTER_COUNTS.pop(next(iter(_CLUSTER_COUNTS)))
        _CLUSTER_COUNTS[key] = int(np.count_nonzero(counts >= SPAN_SHARE * len(labels)))
    return _CLUSTER_COUNTS[key]


def forget_colour_clusters() -> None:
    """Empty :func:`colour_cluster_count`'s memory (a benchmark's cold start)."""
    _CLUSTER_COUNTS.clear()


def texel_de00(a: np.ndarray, b: np.ndarray, *, fused: bool = True) -> np.ndarray:
    """CIEDE2000 (CIE 142-2001) between sRGB-encoded float texels ``(N, 3)`` (D65 CIELAB);
    exactly 0 where a texel is unchanged.  Textures of 8-bit codes (values ``k/255``, what
    glTF's PNG and JPEG textures hold) go through the fused kernel
    (:mod:`showroom.kernels.ciede2000`, equal to colour-science's to ~1e-10 relative); others,
    or all with ``fused=False``, through colour-science where they differ; ``uint8`` codes
    themselves go to the fused kernel as they are."""
    if fused and a.dtype == np.uint8 and b.dtype == np.uint8:
        return delta_E00_codes(a, b)
    ca, cb = np.rint(a * 255.0), np.rint(b * 255.0)
    if fused and all(c.size == 0 or (c.min() >= 0 and c.max() <= 255
                                     and np.array_equal(c / 255.0, x))
                     for c, x in ((ca, a), (cb, b))):
        return delta_E00_codes(ca.astype(np.uint8), cb.astype(np.uint8))
    # an unchanged texel's ΔE00 is exactly 0 (the same CIELAB), and a recolouring leaves most
    # of an atlas as it was
    differ = np.any(a != b, axis=-1)
    de = np.zeros(len(a))
    if differ.any():
        de[differ] = np.asarray(delta_E(srgb_to_Lab(a[differ]), srgb_to_Lab(b[differ]),
                                        "CIE 2000"), np.float64)
    return de


def region_change(original: np.ndarray, recoloured: np.ndarray, mask: np.ndarray, *,
                  materials: np.ndarray | None = None, used: np.ndarray | None = None,
                  ) -> RegionChange:
    """Measure a recolouring against its region.

    ``original`` and ``recoloured``: sRGB-encoded float ``(H, W, 3)``, or both their 8-bit
    codes (``uint8``: measured without converting the atlas to floats); ``mask``: the region
    ``(H, W)``; ``materials``: optional ``(H, W, 2)`` roughness and metalness
    (:func:`~showroom.region.texture_cues.material_values`); ``used``: optional texels a
    triangle covers (the share of the atlas and the counts are then of those only).  ΔE00 is
    CIEDE2000 (CIE 142-2001) between the two textures' CIELAB values (D65 sRGB)."""
    codes = np.asarray(original).dtype == np.uint8 and np.asarray(recoloured).dtype == np.uint8
    a = np.asarray(original) if codes else np.asarray(original, np.float64)
    b = np.asarray(recoloured) if codes else np.asarray(recoloured, np.float64)
    m = np.asarray(mask, bool)
    if a.shape != b.shape or a.shape[:2] != m.shape:
        raise ValueError(f"original {a.shape}, recoloured {b.shape} and mask {m.shape} differ")
    if used is None:  # every texel: views, not copies of the atlas
        sel = np.ones(m.shape, bool)
        a_sel, b_sel, inside = a.reshape(-1, 3), b.reshape(-1, 3), m.reshape(-1)
    else:
        sel = np.asarray(used, bool)
        a_sel, b_sel, inside = a[sel], b[sel], m[sel]
    de = texel_de00(a_sel, b_sel)
    out_de = de[~inside]
    changed_out = int(np.count_nonzero(out_de > CHANGED_DE00))
    n_out = max(int(out_de.size), 1)
    k = colour_cluster_count(a_sel[inside] / 255.0 if codes else a_sel[inside])
    n_mat = None
    if materials is not None and inside.any():
        n_mat = _count_materials(np.asarray(materials)[sel][inside])
    warnings = []
    if changed_out:
        warnings.append(f"{changed_out} texels ({100 * changed_out / n_out:.2f} %) outside the "
                        f"region changed by more than {CHANGED_DE00} ΔE00")
    if k > 1:
        warnings.append(f"the region spans {k} colour clusters: it may take more than the "
                        "fabric")
    if n_mat is not None and n_mat > 1:
        warnings.append(f"the region spans {n_mat} materials (roughness/metalness values)")
    return RegionChange(
        texels=int(sel.sum()), region_texels=int(inside.sum()),
        share_of_atlas=float(inside.sum()) / max(int(sel.sum()), 1),
        changed_outside=changed_out, changed_outside_share=changed_out / n_out,
        outside_p99_de00=float(np.percentile(out_de, 99)) if out_de.size else 0.0,
        outside_max_de00=float(out_de.max()) if out_de.size else 0.0,
        changed_inside_share=float(np.count_nonzero(de[inside] > CHANGED_DE00))
        / max(int(inside.sum()), 1),
        colour_clusters=k, materials=n_mat, warnings=warnings)
