"""glTF 2.0 binary (GLB) export of colourways: one KHR_materials_variants variant a colourway.

:func:`export_colourways` takes a product, either a scene file (TOML, :func:`load_scene`) or a
glTF/GLB file, and a list of colourways (:func:`load_colourways`), and writes one GLB in which
every colourway is a KHR_materials_variants variant (Khronos extension README) with its own
materials:

* a material with a base-colour texture gets a recoloured texture: the colour it shows,
  ``baseColorFactor × decode(texture)`` (glTF 2.0 §3.9.2, linear Rec. 709), is mapped to the
  target by the 2-D fabric mapping (:func:`showroom.texture.engine.recolour_image`, default
  method), embedded as an 8-bit sRGB PNG, with the factor set to 1;
* a material without one gets ``baseColorFactor`` = the target in linear sRGB (glTF base colour
  factors are linear, §3.9.2), clipped into the gamut with a note where it lies outside;
* KHR_materials_sheen ``sheenColorFactor`` is the colourway's sheen colour where it gives one,
  else derived from the target as ``showroom product`` derives it: on a textured material the
  source's sheen strength (its largest channel,
  :attr:`Sheen.strength <showroom.model.Sheen.strength>`) times the target's hue (the
  target divided by its largest channel); on a factor material (no base-colour texture) the
  source's own sheen colour with its hue moved as the base colour's moves, its strength kept
  (:func:`~showroom.io.gltf.colourways.sheen_colour_shifted`, docs/outputs.md §Factor parts).  A
  material without sheen gets it only where the colourway asks.

From a glTF source, geometry, other materials and existing variants are kept as they are (the
binary buffer is repacked: every buffer view 4-byte aligned, external buffers and images
embedded).  From a scene, every object becomes a node with one mesh (positions, normals, texture
coordinates, indices in one binary buffer) and every material a glTF material: the dye's colour
under D65 (CIE 1931 2°, the observer of sRGB, IEC 61966-2-1) as ``baseColorFactor``, a weave's α
map as a grey base-colour texture (the model's ``dye × α``: module docstring of
:mod:`showroom.model`), its normal map as ``normalTexture``, sheen with the β map as
``sheenColorTexture``, texture placements as KHR_texture_transform, fabric and diffuse bodies
without a specular lobe (KHR_materials_specular ``specularFactor`` 0, as the Mitsuba back-end's
``principled`` with ``specular`` 0), the camera as a glTF camera.  Lights are not exported (glTF
has no area lights; KHR_lights_punctual has none either).  A glTF product placed in a scene is
exported with the materials its objects have (the scene's variant); its own variants are not
carried over: export the GLB itself to keep them.

Colourways file (TOML or JSON)::

    [[colourways]]
    name = "Sage Velvet"
    base_variant = "Peacock Velvet"        # optional: start from that variant's materials
    [colourways.materials]
    "fabric Mystere Mango Velvet" = "lab:58,-16,12"              # a material: its target
    SheenChair_fabric = { target = "#5f7f6a", sheen = "#a0c0b0", sheen_roughness = 0.6 }

``materials`` keys name a material of the source (or a part: a glTF node primitive as
:func:`~showroom.io.gltf.read.load_gltf` names it, a scene object; a part key wins over its
material's name and applies to its mesh wherever the mesh is instanced); ``target`` any colour of
:func:`~showroom.io.targets.parse_target`; ``sheen`` a colour of the same syntax or ``[r, g, b]``
linear in 0–1.  JSON: ``{"colourways": [{"name": ..., "materials": {...}}]}`` or the bare list.

The parts live beside this module: the colourways file in :mod:`~showroom.io.gltf.colourways`,
the GLB container and its checks in :mod:`~showroom.io.gltf.container`, a scene written as glTF in
:mod:`~showroom.io.gltf.write`; this module adds the colourways to the document.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ...colour.difference import delta_E
from ...colour.encoding import srgb_decode, srgb_encode
from ...colour.spaces import linear_srgb_to_Lab
from ...colour.targets import ColourTarget
from ...errors import InputError
from ...model.scene import Scene
from ...texture.engine import recolour_image
from ...texture.mapping import validate_method
from ..atomic import atomic_path
from ..images import Image, read_mask
from ..scene_toml import load_scene
from .colourways import (
    ExportColourway,
    MaterialColour,
    load_colourways,
    parse_colourways,
    sheen_colour_shifted,
)
from .container import (
    SHEEN_EXT,
    VARIANTS_EXT,
    Glb,
    declare_extensions,
    decode_image,
    encode_png,
    fix_position_bounds,
    glb_from_file,
    validate_glb,
)
from .container import TRANSFORM_EXT as TRANSFORM_EXT
from .read import load_gltf
from .write import glb_from_scene

__all__ = ["ExportResult", "colourway_keys", "build_colourways_glb", "export_colourways",
           "variant_mapping", "set_variant_mapping"]

# A sheen added where the source had none: the scene model's default roughness (model.Sheen).
_DEFAULT_SHEEN_ROUGHNESS = 0.5


def _glb_parts(path: Path) -> dict:
    """(mesh, primitive) → the part names :func:`load_gltf` gives (every node instance)."""
    parts: dict = {}
    for p in load_gltf(path).parts:
        parts.setdefault((p.mesh, p.primitive), []).append(p.name)
    return parts


# --- colourways into the document ----------------------------------------------------------------


def _clipped_linear(target: ColourTarget, notes: list[str], what: str) -> np.ndarray:
    lin = np.asarray(target.linear_srgb(), dtype=np.float64)
    if np.any(lin < -1e-6) or np.any(lin > 1 + 1e-6):
        notes.append(f"{what}: target {target.text} lies outside the sRGB gamut "
                     f"(linear {np.round(lin, 4).tolist()}); clipped into it")
    return np.clip(lin, 0.0, 1.0)


def _linear_to_Lab(rgb) -> list[float]:
    return [round(float(v), 4) for v in linear_srgb_to_Lab(np.asarray(rgb, dtype=np.float64))]


def _recolour_texture(glb: Glb, info: dict, factor, target: ColourTarget, method, what: str,
                      record: dict, notes: list[str], mask=None) -> dict | None:
    """A new texture whose colour (factor × texture) has the target's mean inside ``mask`` (a
    texture-space bool array; None: everywhere), texels outside it as they were; None where the
    texture is constant (nothing to keep: the factor carries the colour)."""

    tex = glb.doc["textures"][info["index"]]
    if "source" not in tex:
        raise InputError(f"{what}: its base-colour texture has no PNG/JPEG source to recolour")
    mime, data = glb.image_bytes(tex["source"])
    colour, alpha = decode_image(data, mime, what)
    shown = srgb_decode(colour) * np.asarray(factor[:3], dtype=np.float64)
    # 16-bit sRGB codes: the fused recolouring kernels, and no banding in dark factors
    codes = np.rint(np.clip(srgb_encode(shown), 0, 1) * 65535).astype(np.uint16)
    if mask is not None and mask.shape != codes.shape[:2]:
        raise InputError(f"{what}: the mask is {mask.shape[1]}x{mask.shape[0]} but the "
                         f"base-colour texture is {codes.shape[1]}x{codes.shape[0]}")
    try:
        out, rep = recolour_image(Image(codes, "srgb", False), target, method, mask)
    except InputError as exc:
        if "constant" not in exc.message:
            raise InputError(f"{what}: {exc.message}") from None
        notes.append(f"{what}: its base-colour texture is uniform; the factor carries the colour")
        return None
    png, clipped = encode_png(out.rgb.astype(np.float64) / 65535, alpha)
    shown_out = srgb_decode(np.rint(out.rgb.astype(np.float64) / 257) / 255)
    mean = (shown_out[mask] if mask is not None else shown_out.reshape(-1, 3)).mean(0)
    t_lin = np.clip(target.linear_srgb(), 0, 1)
    record["texture"] = {
        "size": [int(colour.shape[1]), int(colour.shape[0])], "method": rep["method"],
        "mean_linear": [round(float(v), 6) for v in mean],
        "delta_E00_mean": round(float(delta_E(_linear_to_Lab(mean), _linear_to_Lab(t_lin),
                                              "CIE 2000")), 4),
        "clipped_pixels": int(rep["clipped_pixels"]) + int(clipped), "bytes": len(png)}
    notes.extend(f"{what}: {n}" for n in rep["notes"])
    image = glb.add_image(png, "image/png", f"{what} base colour")
    new = glb.add_texture(image, tex.get("sampler"), f"{what} base colour")
    return {**copy.deepcopy(info), "index": new}


def _recoloured_material(glb: Glb, source: dict, spec: MaterialColour, cw_name: str,
                         method, notes: list[str], mask=None) -> tuple[dict, dict]:
    name = f"{source.get('name', 'material')} ({cw_name})"
    mat = copy.deepcopy(source)
    mat["name"] = name
    pbr = mat.setdefault("pbrMetallicRoughness", {})
    factor = list(pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0]))
    t_lin = _clipped_linear(spec.target, notes, name)
    record = {"material": name, "from": source.get("name"), "target": spec.target.describe()}
    new_info = None
    if "baseColorTexture" in pbr:
        new_info = _recolour_texture(glb, pbr["baseColorTexture"], factor, spec.target, method,
                                     name, record, notes, mask)
    if new_info is not None:
        pbr["baseColorTexture"] = new_info
        pbr["baseColorFactor"] = [1.0, 1.0, 1.0, float(factor[3])]
        record["base_colour"] = "texture"
    else:
        pbr.pop("baseColorTexture", None)
        pbr["baseColorFactor"] = [*(float(v) for v in t_lin), float(factor[3])]
        record["base_colour"] = "factor"
    record["base_colour_factor"] = pbr["baseColorFactor"]
    ext = mat.setdefault("extensions", {})
    src_sheen = (source.get("extensions") or {}).get(SHEEN_EXT)
    sheen = None
    if spec.sheen is not None:
        sheen, how = np.asarray(spec.sheen), "colourway"
    elif src_sheen is not None and new_info is None:
        # a factor part: its own sheen moved to the new hue, as `showroom product` dresses it
        # (docs/outputs.md §Factor parts)
        sheen = np.asarray(sheen_colour_shifted(
            src_sheen.get("sheenColorFactor", [0.0, 0.0, 0.0]), factor[:3], t_lin))
        how = "the source's, moved to the target's hue"
    elif src_sheen is not None:  # the source's strength, the target's hue
        strength = max(src_sheen.get("sheenColorFactor", [0.0, 0.0, 0.0]))
        top = float(t_lin.max())
        sheen = strength * (t_lin / top if top > 0 else np.ones(3))
        how = "derived from the target"
    if sheen is not None:
        entry = dict(src_sheen or {"sheenRoughnessFactor": _DEFAULT_SHEEN_ROUGHNESS})
        entry["sheenColorFactor"] = [float(v) for v in np.clip(sheen, 0.0, 1.0)]
        if spec.sheen_roughness is not None:
            entry["sheenRoughnessFactor"] = spec.sheen_roughness
        ext[SHEEN_EXT] = entry
        record.update(sheen_colour=entry["sheenColorFactor"], sheen=how)
    if not ext:
        mat.pop("extensions")
    return mat, record


def variant_mapping(prim: dict) -> dict[int, int]:
    """A primitive's KHR_materials_variants mappings as variant index → material index."""
    entries = (prim.get("extensions") or {}).get(VARIANTS_EXT, {}).get("mappings", [])
    return {int(v): int(e["material"]) for e in entries for v in e.get("variants", [])}


def set_variant_mapping(prim: dict, mapping: dict[int, int]) -> None:
    """Write ``mapping`` (variant index → material index) as the primitive's variant mappings."""
    by_material: dict[int, list[int]] = {}
    for v, m in sorted(mapping.items()):
        by_material.setdefault(m, []).append(v)
    if by_material:
        prim.setdefault("extensions", {})[VARIANTS_EXT] = {"mappings": [
            {"material": m, "variants": vs} for m, vs in sorted(by_material.items())]}


def _add_colourways(glb: Glb, colourways: Sequence[ExportColourway], parts: dict, method,
                    notes: list[str], mask=None) -> list[dict]:
    doc = glb.doc
    root = doc.setdefault("extensions", {}).setdefault(VARIANTS_EXT, {"variants": []})
    variants = root.setdefault("variants", [])
    existing = [v.get("name", f"variant{i}") for i, v in enumerate(variants)]
    original = list(existing)
    materials = doc.setdefault("materials", [])
    mat_names = [m.get("name") or f"material{i}" for i, m in enumerate(materials)]
    jobs = []
    for cw in colourways:
        if cw.name in existing:
            raise InputError(f"colourway {cw.name!r}: a variant of that name exists already")
        base = None
        if cw.base_variant is not None:
            if cw.base_variant not in original:
                raise InputError(f"colourway {cw.name!r}: base_variant {cw.base_variant!r} is not "
                                 f"a variant of the source; variants: "
                                 f"{', '.join(original) or '(none)'}")
            base = existing.index(cw.base_variant)
        variants.append({"name": cw.name})
        jobs.append((cw, base, len(variants) - 1))
        existing.append(cw.name)
    reports = []
    for cw, base, vi in jobs:
        made: dict = {}
        used: set[str] = set()
        created = []
        for mi, mesh in enumerate(doc.get("meshes", [])):
            for pj, prim in enumerate(mesh.get("primitives", [])):
                mapping = variant_mapping(prim)
                src = mapping.get(base, prim.get("material")) if base is not None else \
                    prim.get("material")
                names = [n for n in parts.get((mi, pj), []) if n in cw.materials]
                if len({id(cw.materials[n]) for n in names}) > 1:
                    raise InputError(f"colourway {cw.name!r}: parts {', '.join(names)} share one "
                                     "mesh and cannot differ in colour")
                key = names[0] if names else (
                    mat_names[src] if src is not None and mat_names[src] in cw.materials else None)
                if key is not None:
                    used.add(key)
                    if (src, key) not in made:
                        source = materials[src] if src is not None else {"name": "default"}
                        mat, record = _recoloured_material(glb, source, cw.materials[key],
                                                           cw.name, method, notes, mask)
                        materials.append(mat)
                        record["key"] = key
                        made[(src, key)] = len(materials) - 1
                        created.append(record)
                    mapping[vi] = made[(src, key)]
                elif src is not None:
                    mapping[vi] = src
                set_variant_mapping(prim, mapping)
        unused = [k for k in cw.materials if k not in used]
        if unused:
            choices = sorted(set(mat_names) | {n for v in parts.values() for n in v})
            raise InputError(f"colourway {cw.name!r}: no material or part {unused[0]!r}; "
                             f"choose one of: {', '.join(choices)}")
        reports.append({"name": cw.name, "base_variant": cw.base_variant, "materials": created})
    return reports


# --- the public calls ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ExportResult:
    """A GLB in memory (``glb``), its variant names (existing ones first) and a JSON-ready
    ``report`` (per colourway the materials made, targets, texture mean colours and ΔE00)."""

    glb: bytes = field(repr=False)
    variants: tuple[str, ...]
    report: dict

    def write(self, path: str | Path, inputs: Sequence = ()) -> Path:
        """Write atomically to ``path``, refusing to overwrite any of ``inputs``."""
        path = Path(path)
        for i in inputs:
            i = Path(i)
            if path.resolve() == i.resolve() or (
                    path.exists() and i.exists() and os.path.samefile(path, i)):
                raise InputError("output would overwrite an input; choose another path", path)
        with atomic_path(path) as tmp:
            Path(tmp).write_bytes(self.glb)
        return path


def colourway_keys(source, *, assets_dir: str | Path | None = None) -> dict:
    """What a colourway of ``source`` (as :func:`build_colourways_glb` takes it) may name:
    ``{"materials": [...], "parts": [...], "variants": [...]}`` (materials some part uses, in
    file order; parts as :func:`~showroom.io.gltf.read.load_gltf` or the scene names them;
    existing variants, possible ``base_variant`` values)."""
    if not isinstance(source, Scene) and Path(source).suffix.lower() in (".glb", ".gltf"):

        asset = load_gltf(source)
        used = {p.material for p in asset.parts} | {
            m for p in asset.parts for m in p.variant_materials.values()}
        return {"materials": [m.name for m in asset.materials if m.index in used],
                "parts": [p.name for p in asset.parts], "variants": list(asset.variants)}
    if not isinstance(source, Scene):

        source = load_scene(source, assets_dir=assets_dir)
    return {"materials": list(source.used_materials()),
            "parts": source.object_names(), "variants": []}


def _as_colourways(colourways) -> tuple[ExportColourway, ...]:
    if isinstance(colourways, (str, Path)):
        return load_colourways(colourways)
    if isinstance(colourways, (list, tuple)) and colourways and all(
            isinstance(c, ExportColourway) for c in colourways):
        return tuple(colourways)
    return parse_colourways(colourways, allow_files=False)


def build_colourways_glb(source, colourways, *, method: str | None = None,
                         assets_dir: str | Path | None = None, mask=None) -> ExportResult:
    """The GLB of ``source`` with one KHR_materials_variants variant per colourway.

    ``source``: a scene file (``.toml``), a glTF/GLB file, or a loaded
    :class:`~showroom.model.Scene`; ``colourways``: a colourways file, parsed data (a list
    or ``{"colourways": [...]}``, spectrum files refused) or :class:`ExportColourway` objects;
    ``method`` the 2-D mapping method (default :data:`~showroom.texture.mapping.DEFAULT_METHOD`);
    ``assets_dir`` the generated-assets folder of a scene (as :func:`load_scene`'s);
    ``mask`` a texture-space bool array (or an image file) of the region to recolour in every
    recoloured base-colour texture (an atlas holds more than the fabric: soles, laces, labels).
    """

    method = validate_method(method).name
    cws = _as_colourways(colourways)
    notes: list[str] = []
    if isinstance(source, Scene):
        glb, parts = glb_from_scene(source, notes)
        label = str(source.path or source.name)
    else:
        path = Path(source)
        suffix = path.suffix.lower()
        if suffix == ".toml":

            glb, parts = glb_from_scene(load_scene(path, assets_dir=assets_dir), notes)
        elif suffix in (".glb", ".gltf"):
            if not path.is_file():
                raise InputError("no such glTF/GLB file", path)
            glb = glb_from_file(path)  # first: it refuses URIs outside the file's folder
            parts = _glb_parts(path)
            fix_position_bounds(glb)
        else:
            raise InputError(f"unsupported source {suffix or '(none)'}; give a scene (.toml) or "
                             "a glTF file (.glb, .gltf)", path)
        label = str(path)
    try:
        if mask is not None and not isinstance(mask, np.ndarray):

            mask = read_mask(mask)
        reports = _add_colourways(glb, cws, parts, method, notes,
                                  None if mask is None else np.asarray(mask, dtype=bool))
    except InputError as exc:
        raise exc if isinstance(source, Scene) else exc.with_path(label)
    declare_extensions(glb.doc)
    data = glb.to_bytes()
    problems = validate_glb(data)
    if problems:
        raise InputError(f"the GLB made from it fails a check: {problems[0]}", label)
    variants = tuple(v["name"] for v in glb.doc["extensions"][VARIANTS_EXT]["variants"])
    report = {"source": label, "variants": list(variants),
              "new_variants": [c.name for c in cws], "method": method, "colourways": reports,
              "bytes": len(data), "extensions_used": glb.doc["extensionsUsed"],
              "checks": "showroom structural checks passed (validate_glb); the Khronos glTF "
                        "validator was not run", "notes": notes}
    return ExportResult(data, variants, report)


def export_colourways(source, colourways, out_path: str | Path, *, method: str | None = None,
                      assets_dir: str | Path | None = None) -> Path:
    """Write the GLB of :func:`build_colourways_glb` to ``out_path`` atomically (never over the
    source or the colourways file); returns the path."""
    result = build_colourways_glb(source, colourways, method=method, assets_dir=assets_dir)
    inputs = [p for p in (source, colourways) if isinstance(p, (str, Path))]
    return result.write(out_path, inputs)
