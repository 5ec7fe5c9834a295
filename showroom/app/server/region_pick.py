"""Picking by pointing: the numbered candidate region under a point of a glTF product's texture.

The page's 3-D view reports the texture coordinate under a click (three.js's hit ``uv``: glTF
texture coordinates, origin at the image's top left, glTF 2.0 §3.7.2.1); this module answers
which of the product's candidate regions (:func:`~showroom.region.combine.find_regions`, in the
variant on show, numbered as ``showroom regions`` numbers them, docs/regions.md) holds that
texel, and draws the region highlighted on the part's texture for the viewer to show before a
colour is applied.  The candidates of a product and variant are kept (finding them takes
seconds).

Of the candidates holding the texel, the answer is the first of: one the automatic choice takes
(the fabric a colourway dyes), the product's colourway region, the smallest texture region
(one colour and material inside whole UV charts), the whole part.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import InputError
from ...io.gltf.container import encode_png
from ...io.gltf.product import gltf_material_labels
from ...io.gltf.read import load_gltf
from ...io.digest import gltf_files
from ...pipeline.disk_cache import cached
from ...region.combine import Candidate, ProductRegions, find_regions

__all__ = ["HIGHLIGHT", "product_regions", "part_image", "texel_of", "region_at",
           "region_answer", "highlight_png"]

# The highlight: the region's texels mixed half-way with this sRGB-encoded colour, the rest of
# the texture dimmed to this share, so that the region stands out on any fabric colour.
HIGHLIGHT = (1.0, 0.85, 0.0)
_MIX = 0.55
_DIM = 0.35
# The highlight texture's longest side (texels): what the viewer needs to show the region.
_HIGHLIGHT_SIZE = 1024
_REGIONS: OrderedDict = OrderedDict()
_PNGS: OrderedDict = OrderedDict()
_LOCK = threading.Lock()
_MAX_REGIONS = 4
_MAX_PNGS = 16
# Preference among candidates holding the texel (module docstring); lower is first.
_KIND_ORDER = {"variants": 1, "texture": 2, "part": 3}


def _key(path: Path, base: str | None) -> tuple:
    return (str(path.resolve()), path.stat().st_mtime_ns, base)


def product_regions(path: Path | str, base: str | None = None) -> ProductRegions:
    """The candidate regions of the glTF product ``path`` in the variant ``base`` (None: the
    file's default); kept per file and variant, and on disk by the files' content
    (:mod:`showroom.pipeline.disk_cache`)."""
    path = Path(path)
    key = _key(path, base)
    with _LOCK:
        if key in _REGIONS:
            _REGIONS.move_to_end(key)
            return _REGIONS[key]
    # 15-25 s on two cores: kept on disk by content as well (the server's warm-up fills it)
    regions = cached("find-regions", "showroom.region.combine", gltf_files(path),
                     {"variant": base}, lambda: find_regions(path, variant=base))
    with _LOCK:
        _REGIONS[key] = regions
        while len(_REGIONS) > _MAX_REGIONS:
            _REGIONS.popitem(last=False)
    return regions


def part_image(path: Path | str, regions: ProductRegions, material: str | None,
               base: str | None = None) -> int:
    """The glTF image (index) of the base-colour texture a part is drawn with in the variant
    ``base``: ``material`` the part's scene material (``group/name`` as
    :func:`~showroom.io.gltf.product.gltf_material_labels` names it; None: the one texture the
    candidates lie in)."""
    images = sorted({c.image for c in regions.candidates if c.image is not None})
    asset = load_gltf(path)
    if material is not None:
        names = {k.split("/", 1)[-1]: i for k, i in gltf_material_labels(path, "g").items()}
        index = names.get(material.split("/", 1)[-1], -1)
        if index >= 0:
            for p in asset.parts:
                if p.material == index and base is not None:
                    index = p.variant_materials.get(base, index)
                    break
            ref = asset.materials[index].base_colour_texture
            if ref is not None:
                return ref.image
    if len(images) == 1:
        return images[0]
    raise InputError("the part has no texture the regions lie in; choose a textured part",
                     Path(path))


def texel_of(u: float, v: float, shape: tuple[int, int]) -> tuple[int, int]:
    """``(column, row)`` of the texel holding texture coordinate ``(u, v)`` in an image of
    ``shape`` (rows, columns), repeated as glTF's default sampler repeats it (REPEAT wrapping,
    glTF 2.0 §5.26)."""
    h, w = shape
    x = int(math.floor((u - math.floor(u)) * w)) % w
    y = int(math.floor((v - math.floor(v)) * h)) % h
    return x, y


def region_at(regions: ProductRegions, image: int, x: int, y: int) -> Candidate | None:
    """The candidate under texel ``(x, y)`` of image ``image`` (module docstring), None where
    no candidate holds it."""
    holding = [c for c in regions.candidates if c.image == image and c.mask is not None
               and c.mask[y, x]]
    if not holding:
        return None
    return min(holding, key=lambda c: (c.number not in regions.auto,
                                       _KIND_ORDER.get(c.kind, 4), c.share or 1.0, c.number))


def region_answer(regions: ProductRegions, cand: Candidate | None, texel: tuple[int, int],
                  image: int) -> dict:
    """The JSON answer for a point: the candidate's number, readable part, share of the atlas,
    whether it is fabric and why, and whether the automatic choice takes it."""
    out: dict[str, Any] = {"texel": list(texel), "image": image}
    if cand is None:
        return {**out, "number": None, "label": None, "fabric": False,
                "reason": "no region holds this point (texture padding)"}
    verdict = "fabric" if cand.fabric else "not fabric"
    auto = cand.number in regions.auto
    return {**out, "number": cand.number, "label": cand.label, "kind": cand.kind,
            "parts": list(cand.parts), "material": cand.material,
            "share": None if cand.share is None else round(cand.share, 5),
            "fabric": cand.fabric, "auto": auto, "why": cand.why,
            "reason": f"region {cand.number} ({cand.label}): {verdict}, {cand.why}"
                      + ("; the automatic choice" if auto else "")}


def _downsample_mask(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """``mask`` at ``shape`` (nearest texel centre)."""
    rows = (np.arange(shape[0]) + 0.5) * mask.shape[0] / shape[0]
    cols = (np.arange(shape[1]) + 0.5) * mask.shape[1] / shape[1]
    return mask[rows.astype(int)[:, None], cols.astype(int)[None, :]]


def highlight_png(path: Path | str, regions: ProductRegions, number: int, base: str | None = None) -> bytes:
    """PNG of candidate ``number``'s texture (as the variant ``base`` shows it) with the region
    mixed towards :data:`HIGHLIGHT` and the rest dimmed; kept."""
    key = (_key(Path(path), base), number)
    with _LOCK:
        if key in _PNGS:
            _PNGS.move_to_end(key)
            return _PNGS[key]
    cand = regions.candidate(number)
    if cand.mask is None or cand.image is None or cand.image not in regions.atlases:
        raise InputError(f"region {number} ({cand.label}) is a part without a texture: nothing "
                         "to highlight in texture space", Path(path))
    texture = np.asarray(regions.atlases[cand.image].texture, dtype=np.float64)[..., :3]
    scale = min(1.0, _HIGHLIGHT_SIZE / max(texture.shape[:2]))
    if scale < 1.0:
        texture = texture[::int(round(1 / scale)), ::int(round(1 / scale))]
    inside = _downsample_mask(cand.mask, texture.shape[:2])
    out = texture * _DIM
    out[inside] = (1 - _MIX) * texture[inside] + _MIX * np.asarray(HIGHLIGHT)
    png, _ = encode_png(out)
    with _LOCK:
        _PNGS[key] = png
        while len(_PNGS) > _MAX_PNGS:
            _PNGS.popitem(last=False)
    return png
