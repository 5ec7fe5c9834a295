"""A dressed product as GLB: one KHR_materials_variants variant per colourway whose base-colour
texture is exactly the texture file that was rendered.

A glTF product keeps its own document (every map, extension and node as authored) and gains one
material and one variant per colourway; a generated product or a scene file is written from the
scene model (:mod:`showroom.io.gltf.write`) with the product's own objects only —
never the studio stage.  A variant maps every primitive of the recoloured part to its
colourway's material and every other primitive to the material it had, so switching variants in
a viewer changes the part and nothing else.
"""

from __future__ import annotations

import copy
from pathlib import Path


from ...errors import InputError
from ..atomic import atomic_path
from .container import (
    SHEEN_EXT,
    VARIANTS_EXT,
    declare_extensions,
    fix_position_bounds,
    glb_from_file,
    validate_glb,
)
from .colourways import sheen_colour_for
from .export import set_variant_mapping, variant_mapping
from .read import load_gltf
from .write import glb_from_scene, texture_transform_from_uv

__all__ = ["write_product_glb", "gltf_material_labels", "factor_material"]

_TT_EXT = "KHR_texture_transform"


def gltf_material_labels(path, group: str) -> dict[str, int]:
    """Scene material name → glTF material index, named as :func:`showroom.io.gltf.to_model.gltf_import`
    names them (``group/name``, ``#k`` for repeated names, in index order)."""
    asset = load_gltf(path)
    needed = set()
    for p in asset.parts:
        needed.add(p.material)
        needed.update(p.variant_materials.values())
    labels: dict[str, int] = {}
    for i in sorted(needed, key=lambda v: -1 if v is None else v):
        base = "default" if i is None else asset.materials[i].name
        label, k = f"{group}/{base}", 1
        while label in labels:
            k += 1
            label = f"{group}/{base}#{k}"
        labels[label] = -1 if i is None else i
    return labels


def _product_document(setup):
    """``(Glb, index of the part's material, the variant the part starts in, notes)``: a glTF
    product's own document, or a scene's product objects (the studio floor left out) written as
    glTF (``notes``: what that writing changed, e.g. a dye outside sRGB clipped)."""
    scene = setup.scene
    if setup.kind == "gltf":
        glb = glb_from_file(Path(setup.gltf))
        fix_position_bounds(glb)
        labels = gltf_material_labels(setup.gltf, setup.name)
        part_index = labels.get(setup.part.split("@")[0])
        if part_index is None or part_index < 0:
            raise InputError(f"part {setup.part!r} has no glTF material to recolour", setup.gltf)
        start_variant = next((o.variant for o in scene.objects if o.name in setup.objects), None)
        return glb, part_index, start_variant, []
    floor = [o.name for o in scene.objects if o.name.endswith("studio-floor")]
    product = scene.without(*floor) if floor else scene
    notes: list[str] = []
    glb, _ = glb_from_scene(product, notes)
    names = [m.get("name") for m in glb.doc["materials"]]
    if setup.part not in names:
        raise InputError(f"part {setup.part!r} is not in the exported document")
    return glb, names.index(setup.part), None, notes


def _colourway_material(source: dict, info0: dict, texture: int, cw: str, uv_transform,
                        sheen_target) -> dict:
    """The part's material for one colourway: its base colour the colourway's texture (placed as
    the render placed it), the factor 1, sheen in the target's hue where the part has sheen."""
    mat = copy.deepcopy(source)
    mat["name"] = f"{source.get('name', 'part')} {cw}"
    info = copy.deepcopy(info0)
    info["index"] = texture
    tt = texture_transform_from_uv(uv_transform)
    ext = info.setdefault("extensions", {})
    ext.pop(_TT_EXT, None)
    if tt is not None:
        ext[_TT_EXT] = tt
    if not ext:
        info.pop("extensions")
    pbr = mat.setdefault("pbrMetallicRoughness", {})
    pbr["baseColorTexture"] = info
    # the texture is factor × the old texture, recoloured: the factor is 1 now
    alpha = float(pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])[3])
    pbr["baseColorFactor"] = [1.0, 1.0, 1.0, alpha]
    sheen = (mat.get("extensions") or {}).get(SHEEN_EXT)
    if sheen is not None and sheen_target is not None:
        strength = max(sheen.get("sheenColorFactor", [0.0, 0.0, 0.0]))
        sheen["sheenColorFactor"] = list(sheen_colour_for(strength, sheen_target))
    return mat


def _map_variant(doc: dict, vi: int, start, part_index: int, material: int) -> None:
    """Variant ``vi``: every primitive of the part drawn in ``material``, every other primitive in
    the material it has (in the starting variant ``start``, if any)."""
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            mapping = variant_mapping(prim)
            now = mapping.get(start, prim.get("material")) if start is not None else \
                prim.get("material")
            if now == part_index:
                mapping[vi] = material
            elif now is not None:
                mapping[vi] = now
            set_variant_mapping(prim, mapping)


def factor_material(source: dict, cw: str, factor, sheen) -> dict:
    """The part's material for a colourway of a factor part (as :func:`write_product_glb` writes
    it): ``baseColorFactor`` the colourway's colour (linear sRGB, alpha kept),
    ``sheenColorFactor`` ``sheen`` where given; every map and other extension as authored."""
    mat = copy.deepcopy(source)
    mat["name"] = f"{source.get('name', 'part')} {cw}"
    pbr = mat.setdefault("pbrMetallicRoughness", {})
    alpha = float(pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])[3])
    pbr["baseColorFactor"] = [round(float(v), 6) for v in factor[:3]] + [alpha]
    own = (mat.get("extensions") or {}).get(SHEEN_EXT)
    if own is not None and sheen is not None:
        own["sheenColorFactor"] = [round(float(v), 6) for v in sheen[:3]]
    return mat


def _texture_slot(doc: dict, source: dict) -> tuple[dict, int | None]:
    """``(baseColorTexture info, sampler)`` a colourway's texture takes in the part's material:
    the material's own, or for an untextured part dressed in a photo a new slot."""
    info0 = source.get("pbrMetallicRoughness", {}).get("baseColorTexture")
    if info0 is not None:
        return info0, doc["textures"][info0["index"]].get("sampler")
    # linear filtering, mip-mapped, repeat (glTF 2.0 §3.8.4): the photo tiles
    doc.setdefault("samplers", []).append({"magFilter": 9729, "minFilter": 9987,
                                           "wrapS": 10497, "wrapT": 10497})
    return {"index": -1, "texCoord": 0}, len(doc["samplers"]) - 1


def write_product_glb(setup, textures: dict, path: Path, sheen_targets=None,
                      factors=None) -> dict:
    """Write ``setup``'s product (a :class:`showroom.pipeline.load.ProductSetup`) with one variant
    per entry of ``textures`` (colourway → PNG file) to ``path``; returns a report.
    ``sheen_targets`` (colourway → the target's XYZ under D65): a part with sheen gets its
    sheen colour in the target's hue, as the renders had it.  ``factors`` (colourway →
    ``(base colour factor, sheen colour or None)``, linear sRGB): colourways of a part whose
    colour is its material's factor, one variant each with those factors."""
    glb, part_index, start_variant, notes = _product_document(setup)
    doc = glb.doc
    root = doc.setdefault("extensions", {}).setdefault(VARIANTS_EXT, {"variants": []})
    variants = root.setdefault("variants", [])
    existing = [v.get("name") for v in variants]
    start = existing.index(start_variant) if start_variant in existing else None
    materials = doc["materials"]
    source = materials[part_index]
    made = {}
    for cw, (factor, sheen) in (factors or {}).items():
        name = cw if cw not in existing else f"{cw} (showroom)"
        variants.append({"name": name})
        materials.append(factor_material(source, cw, factor, sheen))
        made[cw] = {"variant": name, "material": len(materials) - 1, "texture": None,
                    "baseColorFactor": materials[-1]["pbrMetallicRoughness"]["baseColorFactor"]}
        _map_variant(doc, len(variants) - 1, start, part_index, len(materials) - 1)
    if textures:
        info0, sampler = _texture_slot(doc, source)
    for cw, png in textures.items():
        name = cw if cw not in existing else f"{cw} (showroom)"
        variants.append({"name": name})
        image = glb.add_image(Path(png).read_bytes(), "image/png", f"{cw} base colour")
        tex = glb.add_texture(image, sampler, f"{cw} base colour")
        target = sheen_targets.get(cw) if sheen_targets else None
        materials.append(_colourway_material(source, info0, tex, cw, setup.texture.uv_transform,
                                             target))
        made[cw] = {"variant": name, "material": len(materials) - 1, "texture": str(png)}
        _map_variant(doc, len(variants) - 1, start, part_index, len(materials) - 1)
    declare_extensions(doc)
    data = glb.to_bytes()
    problems = validate_glb(data)
    if problems:
        raise InputError(f"the product GLB fails a check: {problems[0]}")
    with atomic_path(path) as t:
        Path(t).write_bytes(data)
    return {"file": path.name, "bytes": len(data),
            "variants": [v["name"] for v in variants], "colourways": made, "notes": notes}
