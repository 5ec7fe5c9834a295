"""The product of the product flow and its part: a GLB/glTF file, a scene file or a generated
product put on the studio stage, the part to dress, its texture and the recoloured region
(:func:`load_product`); the colourways as given (:func:`parse_colourways`); and what ``render``
and ``preview`` take (:func:`load_render_source`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..assets.products import GENERATED_PRODUCTS, generated_product
from ..colour.encoding import srgb_encode
from ..colour.spaces import XYZ_to_linear_srgb
from ..colour.spectral import reflectance_to_XYZ
from ..errors import InputError
from ..io.gltf.product import gltf_material_labels
from ..io.gltf.read import load_gltf
from ..io.bundled import user_cache_dir
from ..io.digest import gltf_files
from ..io.gltf.to_model import gltf_import
from ..io.images import Image, read_image, read_mask
from ..io.meshes import load_mesh, mesh_has_uv
from ..io.scene_toml import load_scene
from ..io.targets import parse_target
from ..lru import LruCache
from ..model.materials import Texture, uv_affine
from ..model.scene import Scene
from ..region.combine import auto_texture_region, gltf_part_labels, numbered_region
from ..synthesis.segmentation import segment_regions
from .disk_cache import cached
from .options import ProductOptions
from .studio import short_name, studio_stage

__all__ = ["ProductSetup", "load_product", "parse_colourways", "shown_texture",
           "load_render_source", "product_region", "readable_parts"]


@dataclass
class ProductSetup:
    """A product ready to dress: its scene (on the stage), the part's objects and material, the
    texture to recolour and where in it (``region``, texture space, top row first).  ``texture``
    None: the part's colour is its material's factor alone (glTF ``baseColorFactor``, no
    base-colour texture: the sofa's velvet), and a colourway is that colour (docs/outputs.md
    §Factor parts): the region is the whole part."""
    scene: Scene
    name: str
    source: str
    kind: str  # "gltf", "scene" or "generated"
    part: str  # the part's material name in the scene
    objects: list[str]
    texture: Texture | None
    region: np.ndarray | None = None
    region_source: str = "whole texture"
    gltf: Path | None = None
    variants: tuple = ()
    notes: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)
    # linear RGB the part's material multiplies its texture by (glTF baseColorFactor): the
    # colour a viewer sees is factor × texture, and that is what is recoloured
    factor: tuple = (1.0, 1.0, 1.0)
    photo: bool = False
    # the part's readable name (docs/regions.md §Parts: node, mesh, material and texture names)
    label: str = ""

    @property
    def factor_only(self) -> bool:
        """Whether the part's colour is its material's factor alone (no texture to recolour)."""
        return self.texture is None


# --- the product and its part --------------------------------------------------------------------


def part_names(scene, group_objects) -> dict[str, list[str]]:
    """Material name → the objects drawn in it, for the product's own objects."""
    out: dict[str, list[str]] = {}
    for o in scene.objects:
        if o.name in group_objects:
            out.setdefault(o.material, []).append(o.name)
    return out


def choose_part(scene, group_objects, part: str | None, label: str,
                readable: dict[str, str] | None = None) -> tuple[str, list[str]]:
    """The part's material and objects: by ``part`` (a material or object name, or its readable
    name in ``readable``, material → name), else the only textured part."""
    parts = part_names(scene, group_objects)
    readable = readable or {}
    textured = [m for m in parts if scene.materials[m].base_colour is not None]

    def named(m: str) -> str:
        r = readable.get(m)
        return f"{r} ({short_name(m)})" if r and r != short_name(m) else short_name(m)

    if part is None:
        if len(textured) == 1:
            return textured[0], parts[textured[0]]
        if not textured:
            return factor_part(scene, parts, label, named)
        raise InputError(f"has {len(textured)} textured parts; choose one with --part: "
                         f"{', '.join(named(m) for m in textured)}", label)
    for m, objs in parts.items():  # a material, by its full, short or readable name
        if part in (m, short_name(m)) or part.strip() == readable.get(m):
            return m, objs
    for m, objs in parts.items():  # an object (mesh) name
        for o in objs:
            if part in (o, short_name(o)):
                return m, [x for x in objs]
    choices = sorted({named(m) for m in parts}
                     | {short_name(o) for v in parts.values() for o in v})
    raise InputError(f"has no part {part!r}; parts: {', '.join(choices)}", label)


def variant_materials(scene, objects) -> set[str]:
    """The materials ``objects`` are drawn in across the product's KHR_materials_variants
    variants (their own material included)."""
    out: set[str] = set()
    for name in objects:
        o = scene.object(name)
        out.add(o.material)
        out.update(o.variants.values())
    return out


def factor_part(scene, parts: dict[str, list[str]], label: str, named) -> tuple[str, list[str]]:
    """The part to dress of a product without a textured part: the one part whose material the
    product's variants change (its colourways are colours of that material: the fabric), else
    the one fabric (sheen) part."""
    changed = [m for m, objs in parts.items() if len(variant_materials(scene, objs)) > 1]
    fabric = [m for m in parts if scene.materials[m].kind == "fabric"]
    pick = changed if len(changed) == 1 else fabric if len(fabric) == 1 else []
    if pick:
        return pick[0], parts[pick[0]]
    which = changed or fabric or list(parts)
    raise InputError(f"has no textured part and {len(changed)} parts its variants recolour; "
                     f"choose one with --part: {', '.join(named(m) for m in which)}", label)




def uv_metres(scene, objects) -> float:
    """Metres of surface per unit of texture coordinate, from the meshes' areas:
    ``√(Σ 3-D area / Σ texture-space area)``."""
    area3, area2 = 0.0, 0.0
    for name in objects:
        obj = scene.object(name)
        mesh = load_mesh(obj.mesh)
        if not mesh_has_uv(mesh):
            raise InputError(f"part {name!r} has no texture coordinates: it cannot carry a "
                             "texture")
        v = np.asarray(mesh.vertices, dtype=np.float64)
        v = (np.c_[v, np.ones(len(v))] @ obj.matrix().T)[:, :3]
        f = np.asarray(mesh.faces)
        uv = np.asarray(mesh.visual.uv, dtype=np.float64)
        area3 += 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]],
                                               v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()
        e1, e2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
        area2 += 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()
    if not area2 > 0:
        raise InputError(f"part {objects[0]!r} has degenerate texture coordinates (zero area)")
    return math.sqrt(area3 / area2)


def load_product(product, assets: Path, options: ProductOptions = ProductOptions(), *,
                 aspect: float = 4 / 3) -> ProductSetup:
    """Resolve ``product`` (a path or a generated product's name) into a :class:`ProductSetup`,
    staged for pictures of width/height ``aspect``.  Of ``options`` the load reads ``part``;
    ``photo``, which replaces the part's texture, tiled every ``tile_size`` metres (default: once
    over the texture's own placement); ``mask`` (a file or a bool array), ``regions="auto"`` or
    ``region`` (a candidate's number as ``showroom regions`` prints it, docs/regions.md), which
    set the recoloured region in texture space; and ``variant``, the KHR_materials_variants
    variant of a glTF product to start from."""
    part, photo, tile_size = options.part, options.photo, options.tile_size
    mask, regions, region, variant = (options.mask, options.regions, options.region,
                                      options.variant)
    opened = _open_product(product, Path(assets), variant, aspect)
    scene, name, gltf, label = opened.scene, opened.name, opened.gltf, opened.label
    info = opened.info
    readable = readable_parts(gltf, name) if gltf is not None else {}
    picked = None
    if region is not None:
        if mask is not None or regions is not None:
            raise InputError("give one of --region, --region-mask and --regions")
        if gltf is None or photo is not None:
            raise InputError(f"--region {region}: the numbered regions of `showroom regions` "
                             "are those of a glTF product's own textures; give --region-mask "
                             "or --regions auto", label)
        picked = cached("numbered-region", _REGIONS, gltf_files(gltf),
                        {"number": int(region), "variant": variant},
                        lambda: numbered_region(gltf, int(region), variant=variant))
        part = part or _part_of_image(gltf, name, picked[0].image, picked[0].material)
    if photo is None:
        part_name, objs = choose_part(scene, opened.group_objects, part, label, readable)
        texture = scene.materials[part_name].base_colour
        if texture is None and (mask is not None or picked is not None):
            raise InputError(f"part {short_name(part_name)!r} has no texture: its colour is "
                             "its material's factor, and the region is the whole part; leave "
                             "out --region-mask and --region", label)
    else:
        photo = Path(photo)
        part_name, objs, texture = _photo_part(opened, part, photo, tile_size, readable)
        info["photo"] = str(photo)
        info["tile_size_m"] = tile_size
    if texture is not None:
        uv_metres(scene, objs)  # every part object must carry texture coordinates
    setup = ProductSetup(scene=scene, name=name, source=label, kind=opened.kind, part=part_name,
                         objects=list(objs), texture=texture, gltf=gltf,
                         variants=opened.variants, info=info, photo=photo is not None,
                         label=readable.get(part_name) or short_name(part_name))
    if photo is None:
        setup.factor = base_factor(setup)
    if texture is None:
        setup.region, setup.region_source = None, factor_region_text(scene, objs)
    else:
        setup.region, setup.region_source = product_region(setup, mask, regions, picked, variant)
    return setup


def factor_region_text(scene, objects) -> str:
    """How a run names the region of a part whose colour is its material's factor."""
    n = len(variant_materials(scene, objects))
    because = (f" (the material the product's {n} variants change)" if n > 1 else "")
    return f"the whole part: its colour is its material's factor{because}"


@dataclass
class _OpenedProduct:
    """A product's scene before a part is chosen: ``kind`` ``gltf``, ``scene`` or
    ``generated``; ``label`` how messages name it; ``group_objects`` its objects."""
    scene: Any
    name: str
    label: str
    kind: str
    group_objects: list
    gltf: Path | None = None
    variants: tuple = ()
    info: dict = field(default_factory=dict)


def _open_product(product, assets: Path, variant: str | None, aspect: float) -> _OpenedProduct:
    """The scene of a glTF/GLB file (staged in the studio), a scene file or a generated
    product's name."""
    text = str(product)
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix in (".glb", ".gltf"):
        if not path.is_file():
            raise InputError("no such glTF/GLB file", path)
        name = slug(path.stem)
        asset = load_gltf(path)
        variants = tuple(asset.variants)
        if variant is not None and variant not in variants:
            raise InputError(f"has no variant {variant!r}; variants: "
                             f"{', '.join(variants) or '(none)'}", path)
        objects, materials = gltf_import(path, variant, group=name, cache_dir=assets / "gltf")
        scene = studio_stage(objects, materials, name, assets, aspect=aspect)
        return _OpenedProduct(scene, name, str(path), "gltf", [o.name for o in objects],
                              gltf=path, variants=variants)
    if suffix == ".toml":
        scene = load_scene(path)
        if variant is not None:
            raise InputError("--variant is for glTF products; a scene file has colourways", path)
        return _OpenedProduct(scene, slug(scene.name or path.stem), str(path), "scene",
                              scene.object_names())
    if text in GENERATED_PRODUCTS:
        objects, materials, info = generated_product(text, assets / "products")
        scene = studio_stage(objects, materials, text, assets, aspect=aspect)
        return _OpenedProduct(scene, text, text, "generated", [o.name for o in objects],
                              info=info)
    if path.exists() or suffix:
        raise InputError(f"unsupported product {suffix or '(no suffix)'}; give a .glb, .gltf "
                         f"or .toml file, or one of: {', '.join(GENERATED_PRODUCTS)}", path)
    raise InputError(f"unknown product {text!r}; give a .glb, .gltf or .toml file, or one "
                     f"of: {', '.join(GENERATED_PRODUCTS)}")


def _photo_part(opened: _OpenedProduct, part: str | None, photo: Path, tile_size, readable):
    """``(part, its objects, texture)`` of a photograph put on a part: the named ``part``, else
    the one textured part, else the one fabric part; tiled every ``tile_size`` metres or
    placed as the part's own texture was."""
    scene, group_objects, label = opened.scene, opened.group_objects, opened.label
    parts = part_names(scene, group_objects)
    if part is None and len(parts) > 1:
        # the photo goes on the one textured part, else the one fabric (sheen) part
        textured = [m for m in parts if scene.materials[m].base_colour is not None]
        fabric = [m for m in parts if scene.materials[m].kind == "fabric"]
        pick = textured if len(textured) == 1 else fabric if len(fabric) == 1 else []
        if not pick:
            raise InputError(f"has {len(parts)} parts; choose one with --part: "
                             f"{', '.join(readable.get(m) or short_name(m) for m in parts)}",
                             label)
        part = short_name(pick[0])
    part_name, objs = (choose_part(scene, group_objects, part, label, readable)
                       if part is not None
                       or len(parts) > 1 else next(iter(parts.items())))
    read_image(photo)  # refuse an unreadable photograph before any work
    old = scene.materials[part_name].base_colour
    if tile_size is not None:
        if not (tile_size > 0 and math.isfinite(tile_size)):
            raise InputError(f"--tile-size {tile_size}: must be a positive length in metres")
        repeats = uv_metres(scene, objs) / float(tile_size)
        placement = uv_affine((repeats, repeats))
    else:
        placement = old.uv_transform if old is not None else (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    return part_name, objs, Texture(photo, encoding="srgb", uv_transform=placement)


def product_region(setup: ProductSetup, mask, regions: str | None, picked, variant: str | None):
    """``(region, source)`` of a loaded product: the numbered candidate ``picked``
    (``(Candidate, reason)`` of :func:`~showroom.region.combine.numbered_region`), the
    combined region of a glTF product's own cues (``regions="auto"``, docs/regions.md; the
    default for a glTF product's own texture), or :func:`choose_region`'s (a mask, a
    segmentation, the whole texture: ``regions="whole"``, the default otherwise)."""
    own = setup.kind == "gltf" and not setup.photo and mask is None
    gltf = setup.gltf if own else None  # the product's own glTF file, whose cues count
    index = -1 if gltf is None else gltf_material_labels(gltf, setup.name).get(setup.part, -1)
    if picked is not None:
        cand, why = picked
        ref = (None if gltf is None or index < 0
               else load_gltf(gltf).materials[index].base_colour_texture)
        if ref is None or ref.image != cand.image:
            raise InputError(f"--region {cand.number} ({cand.label}) lies in another texture "
                             f"than part {setup.label!r}'s; leave out --part or choose another "
                             "region", setup.source)
        return cand.mask, why
    if regions is None and gltf is not None:
        # A glTF product's own texture is an atlas (knit, sole, trims): the whole of it is
        # rarely what a colourway means, so its own cues choose (docs/regions.md).
        regions = "auto"
    if regions == "auto" and gltf is not None:  # 15-25 s on two cores: kept on disk by content
        return cached("auto-region", _REGIONS, gltf_files(gltf),
                      {"material": index, "variant": variant},
                      lambda: auto_texture_region(gltf, index, variant=variant))
    return choose_region(setup.texture, mask, regions)


_REGIONS = "showroom.region.combine"  # what the cached region steps run


def readable_parts(gltf: Path, group: str) -> dict[str, str]:
    """Scene material (``group/name``) → the readable name of the glTF part drawn in it
    (docs/regions.md §Parts)."""
    names_of = gltf_part_labels(gltf)
    return {m: names_of[i] for m, i in gltf_material_labels(gltf, group).items()
            if i in names_of}


def _part_of_image(gltf: Path, group: str, image: int, material: str) -> str | None:
    """The scene material (``group/name``) of a glTF material named ``material`` whose
    base-colour texture is image ``image``: the part a numbered region lies in."""
    mats = load_gltf(gltf).materials
    for label, i in gltf_material_labels(gltf, group).items():
        ref = mats[i].base_colour_texture if i >= 0 else None
        if ref is not None and ref.image == image and mats[i].name == material:
            return label
    return None


def base_factor(setup: ProductSetup) -> tuple:
    """The linear RGB that multiplies the part's texture: a glTF material's baseColorFactor, a
    scene material's dye as linear sRGB under D65 (1 for a white dye)."""
    if setup.kind == "gltf" and setup.gltf is not None:  # a glTF product has its file
        i = gltf_material_labels(setup.gltf, setup.name).get(setup.part, -1)
        if i >= 0:
            return tuple(float(v) for v in load_gltf(setup.gltf).materials[i].
                         base_colour_factor[:3])
        return (1.0, 1.0, 1.0)

    dye = setup.scene.materials[setup.part].dye
    if np.allclose(dye.values, 1.0):
        return (1.0, 1.0, 1.0)
    return tuple(float(v) for v in np.clip(XYZ_to_linear_srgb(
        reflectance_to_XYZ(dye.to_sd(), "D65", 2)), 0.0, 1.0))


def shown_texture(setup: ProductSetup):
    """The part's texture as a viewer shows it: factor × texture (an
    :class:`~showroom.io.images.Image`; the file itself where the factor is 1).  The last few
    are kept while their file stays the same (its size and modification time): every colour a
    visitor picks starts from it.  Its arrays are read-only."""
    if setup.texture is None:
        raise InputError(f"part {setup.label!r} has no texture to recolour: its colour is its "
                         "material's factor", setup.source)
    path = Path(setup.texture.path)
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, tuple(float(v) for v in setup.factor))
    hit = _SHOWN.get(key)
    if hit is not None:
        return hit
    img = read_image(path, grey=True)
    f = np.asarray(setup.factor, dtype=np.float64)
    if not np.allclose(f, 1.0):
        shown = np.clip(np.asarray(img.linear_rgb(), np.float64) * f, 0.0, 1.0)
        img = Image(np.rint(srgb_encode(shown) * 65535).astype(np.uint16), "srgb", False)
    for a in (img.rgb, img.extra):
        if isinstance(a, np.ndarray):
            a.setflags(write=False)
    return _SHOWN.put(key, img)


_SHOWN = LruCache(4)  # decoded textures (a 2048² 16-bit one: 25 MB)


def slug(text: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-") or "product"


def choose_region(texture, mask, regions):
    """The recoloured region of the texture: a mask (file or array), the largest region of an
    automatic segmentation, or the whole texture (None)."""
    if mask is not None and regions is not None:
        raise InputError("give --region-mask or --regions, not both")
    if mask is None and regions in (None, "whole"):
        return None, "whole texture"
    img = read_image(texture.path, grey=True)
    h, w = img.shape[0], img.shape[1]
    if mask is not None:
        if isinstance(mask, np.ndarray):
            m = mask.astype(bool)
            label = "mask (array)"
        else:
            m = read_mask(mask)
            label = f"mask {Path(mask).name}"
        if m.shape != (h, w):
            raise InputError(f"mask is {m.shape[1]}x{m.shape[0]} but the texture "
                             f"{Path(texture.path).name} is {w}x{h}", mask if not isinstance(
                                 mask, np.ndarray) else None)
        if not m.any():
            raise InputError("mask selects no texel", None if isinstance(mask, np.ndarray)
                             else mask)
        return m, label
    if regions != "auto":
        raise InputError(f"--regions {regions!r}: 'auto' or 'whole' (or give --region-mask)")

    # V_S: the photograph's white (an sRGB picture's light is neutral in linear sRGB)
    masks, _ = segment_regions(img.linear_rgb(), np.ones(3) / math.sqrt(3))
    biggest = max(masks, key=lambda m: int(np.count_nonzero(m)))
    return np.asarray(biggest, dtype=bool), (f"largest of {len(masks)} automatic regions "
                                             "(k-means on the body-colour direction)")


def parse_colourways(items) -> dict:
    """``["navy=lab:25,2,-25", ...]`` or ``{"navy": "lab:..."}`` → ``{name: ColourTarget}``."""
    if isinstance(items, dict):
        pairs = list(items.items())
    else:
        pairs = []
        for item in items:
            if "=" not in item:
                raise InputError(f"--colourway {item!r}: expected NAME=COLOUR, e.g. "
                                 "navy=lab:25,2,-25")
            k, v = item.split("=", 1)
            pairs.append((k.strip(), v.strip()))
    out = {}
    for k, v in pairs:
        if not k or slug(k) != k:
            raise InputError(f"colourway name {k!r}: use letters, digits, '.', '_' or '-'")
        if k in out:
            raise InputError(f"colourway {k!r} is given twice")
        if k == "original":
            raise InputError("colourway name 'original' is reserved for the product as it is")
        out[k] = v if not isinstance(v, str) else parse_target(v)
        if out[k].is_mean:
            raise InputError(f"colourway {k!r}: 'mean' is the texture's own colour; give a "
                             "colour")
    return out


def cache_root() -> Path:
    """Where a product run caches its generated and imported assets (the user's cache)."""
    return user_cache_dir()


def load_render_source(path, *, colourway: str | None = None, size=None, assets=None):
    """What ``render`` and ``preview`` take: a scene file as it stands (``colourway`` one of its
    colourways), or a GLB/glTF product on the studio stage framed for ``size`` (``colourway`` a
    KHR_materials_variants variant).  Returns ``(scene, product objects)``."""
    p = Path(path)
    if p.suffix.lower() in (".glb", ".gltf"):
        if not p.is_file():
            raise InputError("no such glTF/GLB file", p)
        aspect = size[0] / size[1] if size else 4 / 3
        asset = load_gltf(p)
        if colourway is not None and colourway not in asset.variants:
            raise InputError(f"has no variant {colourway!r}; variants: "
                             f"{', '.join(asset.variants) or '(none)'}", p)
        root = Path(assets) if assets is not None else cache_root()
        name = slug(p.stem)
        objects, materials = gltf_import(p, colourway, group=name, cache_dir=root / "gltf")
        scene = studio_stage(objects, materials, name, root, aspect=aspect)
        if size:
            scene = scene.with_size(*size)
        return scene, [o.name for o in objects]

    scene = load_scene(p)
    if colourway is not None:
        scene = scene.with_colourway(colourway)
    return scene, scene.object_names()
