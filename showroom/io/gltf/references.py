"""Every index a glTF 2.0 document holds, checked against the array it points into.

glTF objects refer to each other by index (glTF 2.0 §3.3.2: "an index into the top-level array").
pygltflib reads a negative or too-large index as it stands, and Python's lists take a negative
index from the end: ``"mesh": -1`` would silently draw the last mesh, and an index past the end
would fail deep in the reader with a traceback.  :func:`check_references` walks the document's
JSON once, before anything is read from it, and refuses the first index that is not a whole
number in ``[0, len(array))`` with one line naming where it sits.
"""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError

__all__ = ["check_references"]


def _bad(where: str, value, array: str, size: int, path) -> InputError:
    span = f"0–{size - 1}" if size else "none: the document has no " + array
    return InputError(f"{where} = {value!r} is not an index of {array} ({span})", path)


class _Checker:
    def __init__(self, doc: dict, path: Path | str | None):
        self.doc, self.path = doc, path

    def size(self, array: str) -> int:
        items = self.doc.get(array, [])
        return len(items) if isinstance(items, list) else 0

    def index(self, value, where: str, array: str, size: int | None = None) -> None:
        n = self.size(array) if size is None else size
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n:
            raise _bad(where, value, array, n, self.path)

    def indices(self, values, where: str, array: str) -> None:
        if values is None:
            return
        if not isinstance(values, list):
            raise InputError(f"{where} is not a list of indices", self.path)
        for k, v in enumerate(values):
            self.index(v, f"{where}[{k}]", array)

    def optional(self, obj: dict, key: str, where: str, array: str) -> None:
        if key in obj:
            self.index(obj[key], f"{where}.{key}", array)

    def textures_in(self, obj, where: str) -> None:
        # Every texture reference (glTF 2.0 §5.22 textureInfo): an object with "index" under a
        # key ending in "Texture", in a material and its extensions (sheen, clearcoat, …).
        if isinstance(obj, dict):
            for key, value in obj.items():
                at = f"{where}.{key}"
                if key.endswith("Texture") and isinstance(value, dict) and "index" in value:
                    self.index(value["index"], f"{at}.index", "textures")
                self.textures_in(value, at)
        elif isinstance(obj, list):
            for k, value in enumerate(obj):
                self.textures_in(value, f"{where}[{k}]")


def _objects(doc: dict, array: str):
    items = doc.get(array, [])
    if not isinstance(items, list):
        return []
    return [(k, o) for k, o in enumerate(items) if isinstance(o, dict)]


def check_references(doc: dict, path: Path | str | None = None) -> None:
    """Raise :class:`InputError` (naming ``path``) at the first index of the glTF JSON ``doc``
    that does not point into its array (module docstring)."""
    c = _Checker(doc, path)
    if "scene" in doc:
        c.index(doc["scene"], "scene", "scenes")
    for k, s in _objects(doc, "scenes"):
        c.indices(s.get("nodes"), f"scenes[{k}].nodes", "nodes")
    for k, n in _objects(doc, "nodes"):
        where = f"nodes[{k}]"
        c.indices(n.get("children"), f"{where}.children", "nodes")
        for key, array in (("mesh", "meshes"), ("camera", "cameras"), ("skin", "skins")):
            c.optional(n, key, where, array)
    variants = doc.get("extensions", {}).get("KHR_materials_variants", {}).get("variants", [])
    for k, m in _objects(doc, "meshes"):
        for j, p in enumerate(m.get("primitives") or []):
            if not isinstance(p, dict):
                continue
            where = f"meshes[{k}].primitives[{j}]"
            for name, value in (p.get("attributes") or {}).items():
                c.index(value, f"{where}.attributes.{name}", "accessors")
            c.optional(p, "indices", where, "accessors")
            c.optional(p, "material", where, "materials")
            for t, target in enumerate(p.get("targets") or []):
                for name, value in (target or {}).items():
                    c.index(value, f"{where}.targets[{t}].{name}", "accessors")
            mappings = (p.get("extensions") or {}).get("KHR_materials_variants", {})
            for q, mapping in enumerate(mappings.get("mappings") or []):
                at = f"{where}.extensions.KHR_materials_variants.mappings[{q}]"
                c.optional(mapping, "material", at, "materials")
                for v, value in enumerate(mapping.get("variants") or []):
                    c.index(value, f"{at}.variants[{v}]", "KHR_materials_variants variants",
                            len(variants) if isinstance(variants, list) else 0)
    for k, m in _objects(doc, "materials"):
        c.textures_in(m, f"materials[{k}]")
    for k, t in _objects(doc, "textures"):
        c.optional(t, "source", f"textures[{k}]", "images")
        c.optional(t, "sampler", f"textures[{k}]", "samplers")
    for k, im in _objects(doc, "images"):
        c.optional(im, "bufferView", f"images[{k}]", "bufferViews")
    for k, a in _objects(doc, "accessors"):
        c.optional(a, "bufferView", f"accessors[{k}]", "bufferViews")
        sparse = a.get("sparse")
        if isinstance(sparse, dict):
            for part in ("indices", "values"):
                if isinstance(sparse.get(part), dict):
                    c.optional(sparse[part], "bufferView", f"accessors[{k}].sparse.{part}",
                               "bufferViews")
    for k, v in _objects(doc, "bufferViews"):
        c.index(v.get("buffer"), f"bufferViews[{k}].buffer", "buffers")
    for k, s in _objects(doc, "skins"):
        c.indices(s.get("joints"), f"skins[{k}].joints", "nodes")
        c.optional(s, "skeleton", f"skins[{k}]", "nodes")
        c.optional(s, "inverseBindMatrices", f"skins[{k}]", "accessors")
    for k, a in _objects(doc, "animations"):
        samplers = a.get("samplers") or []
        for j, ch in enumerate(a.get("channels") or []):
            if not isinstance(ch, dict):
                continue
            c.index(ch.get("sampler"), f"animations[{k}].channels[{j}].sampler",
                    f"animations[{k}].samplers", len(samplers))
            target = ch.get("target") or {}
            c.optional(target, "node", f"animations[{k}].channels[{j}].target", "nodes")
        for j, s in enumerate(samplers):
            if isinstance(s, dict):
                c.index(s.get("input"), f"animations[{k}].samplers[{j}].input", "accessors")
                c.index(s.get("output"), f"animations[{k}].samplers[{j}].output", "accessors")
