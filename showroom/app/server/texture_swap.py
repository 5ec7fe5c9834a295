"""A picked colour for the page's swap into the GLB it has: a texture, with the region's work
kept (:func:`kept_region`, :func:`swap_codes`, :func:`preview_png`), or a factor part's material
values (:func:`view_factors`).

The page swaps a new colour's base-colour texture into the GLB it has (docs/web.md §Speed).
:func:`~showroom.pipeline.texture.colourway_texture` makes that texture from nothing each time:
on an 8-bit texture by the interreflection method, one pass over all its texels counts the
region's colours, the mapping is solved over those colours, and a second pass over all texels
looks each one's new codes up (:mod:`showroom.texture.fused_interreflection`).  Only the middle
step depends on the colour.  :class:`KeptRegion` keeps the rest for a loaded product: the
region's colours and their statistics (:class:`~showroom.texture.fused_interreflection.
RegionColours`, from the same count, so the same keys in the same order), each region texel's
index among them and its place in the texture.  A new colour is then the per-colour solve and
one gather and scatter over the region's texels alone, into a copy of the texture: the same
codes as :func:`~showroom.texture.engine.recolour_image` (the same arithmetic on the same
colours), so the same PNG bytes (tests/test_texture_swap.py).

:func:`preview_png` is the progressive swap's first picture: the new texture reduced
:data:`PREVIEW_FACTOR` times a side, each texel the mean in linear light of the block it stands
for (as a graphics card makes a mip level of an sRGB texture), a small PNG the page shows while
the full texture is encoded.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...colour.encoding import srgb_decode, srgb_encode
from ...errors import InputError
from ...io.gltf.container import Glb, decode_image, encode_png, read_gltf
from ...io.gltf.product import factor_material, gltf_material_labels
from ...io.gltf.read import load_gltf
from ...io.png import fast_png
from ...kernels.colour_table import counted_colours, scatter_codes
from ...kernels.reduce import block_means
from ...lru import LruCache
from ...pipeline.colourways import factor_colourway
from ...pipeline.load import shown_texture
from ...pipeline.texture import (
    REFERENCE_LIGHT,
    adapt_materials,
    adapted_linear,
    factor_spectrum,
    physical_shading,
    setup_texture,
)
from ...texture.fused_interreflection import (
    COLOUR_TABLE_MIN_PIXELS,
    RegionColours,
    region_colours,
    synthesise_region_colours,
)
from ...texture.mapping import validate_method
from .pick_view import (
    part_key,
    pick_applies,
    pick_setup,
    pick_source_material,
    pick_target,
    pick_texture,
)
from .viewer import PICK_VARIANT

__all__ = ["KeptRegion", "kept_region", "swap_codes", "preview_png", "PREVIEW_FACTOR",
           "view_texture", "texture_kept", "view_material", "view_factors"]

PREVIEW_FACTOR = 4  # the preview's side: a quarter of the texture's (2048² → 512²)
_TEXTURES: OrderedDict = OrderedDict()  # (product, part, colour, base, region, light) -> PNG
_TEXTURES_KEPT = 24
_TEXTURES_LOCK = threading.Lock()
_CODES: OrderedDict = OrderedDict()  # the same keys -> a new texture's codes (uint8)
_CODES_KEPT = 4
_PENDING: dict = {}  # key -> the Future of a full texture a preview started
_ENCODER = ThreadPoolExecutor(1, thread_name_prefix="showroom-texture")
_KEPT: OrderedDict = OrderedDict()  # id(setup) → (setup, KeptRegion or None)
_KEPT_MAX = 6
_KEPT_BUSY: dict = {}  # id(setup) → the lock of its kept work being made
_LOCK = threading.Lock()
_TABLE: list[np.ndarray] = []  # one table over all 2²⁴ colour keys, zero between swaps
_TABLE_LOCK = threading.Lock()
_FACTORS = LruCache(32)  # (product, part, colour, base, light) -> view_factors' answer


@dataclass(frozen=True)
class KeptRegion:
    """A loaded product's texture (``codes``, ``(H, W, 3)`` uint8, read-only) and its region's
    work kept (module docstring): ``colours``, the flat index of each region texel ``where`` and
    its colour's index among ``colours.keys`` ``which``."""
    codes: np.ndarray
    colours: RegionColours
    where: np.ndarray
    which: np.ndarray


def _applies(setup: Any, method: str | None) -> bool:
    """Whether :func:`~showroom.texture.engine.recolour_image` takes the table of colours for
    the setup's texture: the interreflection method on 8-bit sRGB codes without extra channels,
    from :data:`COLOUR_TABLE_MIN_PIXELS` texels."""
    img = shown_texture(setup)
    h, w = img.shape
    return (validate_method(method).name == "interreflection" and img.extra is None
            and img.rgb.dtype == np.uint8 and img.encoding == "srgb"
            and COLOUR_TABLE_MIN_PIXELS <= h * w < 2**32 and setup.region is not None)


def kept_region(setup: Any, method: str | None = None) -> KeptRegion | None:
    """The :class:`KeptRegion` of a loaded product (a :class:`~showroom.pipeline.load.
    ProductSetup`), made once and kept for the last few setups; None where its texture does not
    take the table of colours (then :func:`~showroom.pipeline.texture.setup_texture` makes the
    texture)."""
    if method is not None and validate_method(method).name != validate_method(None).name:
        return None
    with _LOCK:
        busy = _KEPT_BUSY.setdefault(id(setup), threading.Lock())
    with busy:  # one making of a setup's kept work at a time: the others wait for it
        with _LOCK:
            hit = _KEPT.get(id(setup))
            if hit is not None and hit[0] is setup:
                _KEPT.move_to_end(id(setup))
                return hit[1]
        kept = _make(setup) if _applies(setup, method) else None
        with _LOCK:
            _keep(_KEPT, {id(setup): (setup, kept)}, _KEPT_MAX)
            for gone in set(_KEPT_BUSY) - set(_KEPT) - {id(setup)}:
                _KEPT_BUSY.pop(gone, None)
    return kept


def _make(setup: Any) -> KeptRegion:
    codes = np.asarray(shown_texture(setup).rgb)
    mask = np.asarray(setup.region, dtype=bool)
    with counted_colours(codes, mask) as (keys, cnt, table):
        colours = region_colours(keys.copy(), cnt.copy())
        where = np.flatnonzero(mask)
        flat = codes.reshape(-1, 3)[where].astype(np.int64)
        packed = flat[:, 0] | (flat[:, 1] << 8) | (flat[:, 2] << 16)
        table[colours.keys] = np.arange(len(colours.keys), dtype=np.uint32)
        which = table[packed].astype(np.int32)
    for a in (where, which):
        a.setflags(write=False)
    return KeptRegion(codes, colours, where, which)


def swap_codes(kept: KeptRegion, target: Any) -> np.ndarray:
    """``(H, W, 3)`` uint8: the texture recoloured to ``target`` (a
    :class:`~showroom.colour.targets.ColourTarget`) in the region, the texels outside kept."""
    keys = kept.colours.keys
    with _TABLE_LOCK:
        if not _TABLE:
            _TABLE.append(np.zeros(1 << 24, dtype=np.uint32))
        table = _TABLE[0]
        try:
            synthesise_region_colours(kept.colours, target, table)
            new = table[keys]
        finally:
            table[keys] = 0  # zero again where this wrote
    out = kept.codes.copy()
    scatter_codes(out.reshape(-1), kept.where, kept.which, new)
    return out


def preview_png(codes: np.ndarray, factor: int = PREVIEW_FACTOR) -> bytes:
    """PNG of ``codes`` ``(H, W, 3|4)`` uint8 reduced ``factor`` times a side: each texel the
    mean in linear light (IEC 61966-2-1 decoding) of its ``factor²`` block, alpha averaged as
    it is (:func:`~showroom.kernels.reduce.block_means`); edges that do not fill a block are
    cut."""
    means = block_means(codes, factor)
    out = np.rint(np.clip(srgb_encode(means[..., :3]), 0.0, 1.0) * 255).astype(np.uint8)
    if codes.shape[2] == 4:
        out = np.concatenate([out, np.rint(means[..., 3:]).astype(np.uint8)], axis=-1)
    return fast_png(out)


def _has_sheen(product, setup) -> bool:
    """Whether the picked part's glTF material has a sheen colour (KHR_materials_sheen): a
    picked colour changes it too (:func:`~showroom.io.gltf.colourways.sheen_colour_for`), which a
    texture alone does not carry."""
    index = gltf_material_labels(setup.gltf, setup.name).get(setup.part.split("@")[0])
    if index is None or index < 0:
        return False
    return load_gltf(product.path).materials[index].sheen_colour is not None


def texture_kept(product, part, choice, base: str | None, region: int | None, light,
                 preview: bool = False) -> bool:
    """Whether :func:`view_texture` has that texture (or its preview) kept."""
    key = (product.id, part.id, choice.key, base, region, light.key)
    with _TEXTURES_LOCK:
        return key in _TEXTURES or (preview and key + ("preview",) in _TEXTURES)


def view_texture(cat: Any, product, choice, part, base: str | None, region: int | None,
                 light, preview: bool = False) -> tuple[bytes, bool]:
    """``(PNG, whether it is the preview)``: the base-colour texture the 3-D view's GLB of
    ``choice`` gives its variant ``showroom pick`` (:func:`~.viewer.product_glb`): under D65 the
    PNG of :func:`~showroom.pipeline.texture.colourway_texture` itself (docs/architecture.md
    §Rendering: one texture per colour; made from the region's kept work, :func:`swap_codes`,
    where the texture takes it: the same bytes), under another light that
    texture as the observer adapted to the light sees it
    (:func:`~showroom.pipeline.texture.adapted_linear` with the pick's factor 1, encoded as
    :func:`~showroom.pipeline.texture.view_glb` encodes it); kept (the last
    :data:`_TEXTURES_KEPT`).  ``preview``: under D65 where the texture takes the region's kept
    work, the progressive swap's first picture instead (:func:`preview_png`; the full texture is
    then encoded at once in the background, for the page's next request; for the setup's first
    colour, before that work is kept, the texture is made from nothing, the same codes, and the
    work kept in the background for the next colours), else the texture itself (and False).  An :class:`InputError` where the GLB's pick is more than a
    texture (a part without a texture of its own, or with a sheen colour)."""
    if product.kind != "gltf" or not pick_applies(cat.scene(product.id), part):
        raise InputError("the part's colour is its material's factor, not a texture: "
                         "load model.glb")
    key = (product.id, part.id, choice.key, base, region, light.key)
    want = [key + ("preview",), key] if preview else [key]
    with _TEXTURES_LOCK:
        for k in want:
            if k in _TEXTURES:
                _TEXTURES.move_to_end(k)
                return _TEXTURES[k], k != key
        pending = None if preview else _PENDING.get(key)
    if pending is not None:  # the full texture a preview started
        return pending.result(), False
    setup = pick_setup(product, part, base, cat.cache_dir / "product", region)
    if _has_sheen(product, setup):
        raise InputError("the part has a sheen colour the pick changes too: load model.glb")
    kept = _kept_now(setup) if light.key == REFERENCE_LIGHT else None
    made: dict[tuple, bytes]
    if kept is None and preview and light.key == REFERENCE_LIGHT and _applies(setup, None):
        # the product's first colour: the region's work is not kept yet (1-2 s), so this colour
        # is made from nothing (the same codes, a fraction of that) and the work kept meanwhile
        # for the next colours
        tex = setup_texture(setup, pick_target(choice), None)
        codes = np.asarray(tex.image.rgb)
        codes.setflags(write=False)
        made = {key + ("preview",): preview_png(codes), key: tex.png}
        _ENCODER.submit(kept_region, setup)
    elif kept is not None:
        codes = _swap_codes(key, kept, pick_target(choice))
        if not preview:
            made = {key: fast_png(codes)}
        else:
            made = {key + ("preview",): preview_png(codes)}
            with _TEXTURES_LOCK:
                if key not in _PENDING and key not in _TEXTURES:
                    _PENDING[key] = _ENCODER.submit(_encode_full, key, codes)
    else:
        png = pick_texture(cat, product, choice, part, base, region=region).png
        if light.key != REFERENCE_LIGHT:
            codes, alpha = decode_image(png, "image/png", "the pick's texture")
            new = adapted_linear(srgb_decode(codes), light.spectrum,
                                 factor_spectrum((1.0, 1.0, 1.0)))
            png, _ = encode_png(np.clip(srgb_encode(np.clip(new, 0.0, 1.0)), 0.0, 1.0), alpha)
        made = {key: png}
    with _TEXTURES_LOCK:
        _keep(_TEXTURES, made, _TEXTURES_KEPT)
    shown = key + ("preview",) if key + ("preview",) in made else key
    return made[shown], shown != key


def view_material(cat: Any, product, part, base: str | None, region: int | None) -> int | None:
    """The glTF material (index) of the view's GLB without a pick whose copy, with
    :func:`view_texture`'s texture in its base-colour slot, is the pick's material of the GLB
    with the pick (:func:`~.pick_view.pick_source_material`): what the page copies to show a
    first colour without loading that GLB (docs/web.md §Speed); None where it cannot."""
    setup = pick_setup(product, part, base, cat.cache_dir / "product", region)
    return pick_source_material(setup)


def _kept_now(setup: Any) -> KeptRegion | None:
    """The setup's :class:`KeptRegion` where it is made (or is being made: waited for), None
    where it is not yet asked for (:func:`view_texture` then makes its first colour from
    nothing) or the texture does not take it."""
    with _LOCK:
        hit = _KEPT.get(id(setup))
        busy = _KEPT_BUSY.get(id(setup))
    if hit is not None and hit[0] is setup:
        return hit[1]
    if busy is None:
        return None
    return kept_region(setup)


def _encode_full(key: tuple, codes: np.ndarray) -> bytes:
    """The full texture of a preview's colour, kept as :func:`view_texture` keeps it."""
    try:
        png = fast_png(codes)
        with _TEXTURES_LOCK:
            _keep(_TEXTURES, {key: png}, _TEXTURES_KEPT)
        return png
    finally:
        with _TEXTURES_LOCK:
            _PENDING.pop(key, None)


def _swap_codes(key: tuple, kept, target) -> np.ndarray:
    """The new texture's codes (:func:`~.texture_swap.swap_codes`), kept for the last few
    colours: the progressive swap's preview and its full texture are two requests."""
    with _TEXTURES_LOCK:
        if key in _CODES:
            return _CODES[key]
    codes = swap_codes(kept, target)
    codes.setflags(write=False)
    with _TEXTURES_LOCK:
        _keep(_CODES, {key: codes}, _CODES_KEPT)
    return codes


def _keep(store: OrderedDict, items: dict, most: int) -> None:
    """``items`` into ``store``, its oldest entries dropped beyond ``most`` (its lock held)."""
    store.update(items)
    while len(store) > most:
        store.popitem(last=False)


def view_factors(cat: Any, product, choice, part, base: str | None, light) -> dict:
    """A picked colour on a factor part as the page sets it on the GLB it has (module
    docstring): ``{"material": the glTF material (index) of the view's GLB without a pick whose
    copy is the pick's material, "set": {field: value}}``, each field a dotted path in the
    glTF material (``pbrMetallicRoughness.baseColorFactor``,
    ``extensions.KHR_materials_sheen.sheenColorFactor``) whose value in the pick's material of
    ``model.glb`` (the same query) differs from the copied material's; kept.  An
    :class:`InputError` where the part's colour is a texture or the swap cannot give what the
    GLB gives (the page then swaps ``texture.png`` or loads ``model.glb``)."""
    key = (product.id, part.id, choice.key, base, light.key)
    hit = _FACTORS.get(key)
    if hit is not None:
        return hit
    if product.kind != "gltf" or part_key(part) is None:
        raise InputError("the part is not one glTF material: load model.glb")
    setup = pick_setup(product, part, base, cat.cache_dir / "product")
    if not setup.factor_only:
        raise InputError("the part's colour is a texture: swap texture.png")
    index = gltf_material_labels(setup.gltf, setup.name).get(setup.part.split("@")[0])
    if index is None or index < 0:
        raise InputError("the part has no glTF material of its own: load model.glb")
    own = read_gltf(setup.gltf).json["materials"][index]
    made = factor_colourway(setup, PICK_VARIANT, pick_target(choice))
    # the pick's material as the product flow writes it (write_product_glb) and as the view's
    # GLB shows it (view_glb); the fields it changes found before the light's adaptation,
    # which maps each material's values alone (the part's own need not be adapted too)
    pick = factor_material(own, PICK_VARIANT, made["_factor"], made["_sheen"])
    was, now = _fields(own), _fields(pick)
    if set(was) - set(now) - {"name"}:
        raise InputError("the pick's material lacks a field of the part's: load model.glb")
    doc = {"materials": [pick]}
    physical_shading(doc)
    if light.key != REFERENCE_LIGHT:
        if _colour_texture(pick):
            raise InputError("the part has a colour texture the light changes: load model.glb")
        adapt_materials(Glb(doc), light.spectrum)
    shown = _fields(doc["materials"][0])
    changed = {k: shown[k] for k, v in now.items() if k != "name" and was.get(k) != v}
    return _FACTORS.put(key, {"material": index, "set": changed})


def _colour_texture(material: dict) -> bool:
    """Whether a glTF material has a colour texture (base colour or sheen colour), which a
    light's adaptation makes anew (:func:`~showroom.pipeline.texture.adapt_materials`)."""
    sheen = material.get("extensions", {}).get("KHR_materials_sheen", {})
    return ("baseColorTexture" in material.get("pbrMetallicRoughness", {})
            or "sheenColorTexture" in sheen)


def _fields(value: dict, prefix: str = "") -> dict:
    """A glTF material's values by dotted path (an object's members; a list is one value)."""
    out: dict = {}
    for k, v in value.items():
        if isinstance(v, dict):
            out.update(_fields(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out
