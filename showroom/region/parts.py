"""glTF parts and materials as a cue, and their readable names (docs/regions.md §Parts).

Where a product separates its materials (a sofa's legs, a chair's frame, each their own glTF
material), the part is the region.  Whether a part is fabric is read from what its material
says: KHR_materials_sheen is the glTF extension for cloth; the names a designer gave the node,
mesh and material (``fabric``, ``velvet``, ``knit`` … or ``wood``, ``metal``, ``leg`` …); a
metallic material without a texture is metal.

:func:`part_label` is the one place a part gets the name a user reads
(``Shoe · diffuseBeach.jpg``, ``fabric · Mystere Mango Velvet · image2.png``): from the node,
mesh and material names and the file name of the texture it uses, never only an exporter's
internal id such as ``phong1SG``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["PartInfo", "part_label", "common_name_prefix", "internal_id", "material_says", "FABRIC_WORDS",
           "NOT_FABRIC_WORDS"]

FABRIC_WORDS = ("fabric", "velvet", "knit", "cloth", "textile", "wool", "cotton", "linen",
                "silk", "denim", "canvas", "felt", "upholster", "tweed", "jersey", "mesh",
                "weave", "woven", "yarn", "cushion", "suede", "chenille", "boucle")
NOT_FABRIC_WORDS = ("wood", "metal", "leg", "feet", "foot", "frame", "label", "rubber",
                    "sole", "plastic", "glass", "chrome", "steel", "brass", "iron", "alumin",
                    "gold", "silver", "stone", "marble", "ceramic", "screw", "button")

# Exporters' default names: Maya shading groups (phong1SG, lambert2SG, blinn3SG), Blender's
# Material.001, numbered materials (material_3, Material #12), three.js' untitled ones.
_INTERNAL = re.compile(r"^(?:(?:phong|lambert|blinn|standardsurface|aistandard)\d*sg"
                       r"|material(?:[ _.#-]*\d+)?|mat[ _.#-]*\d+|untitled(?:[ _.#-]*\d+)?"
                       r"|defaultmaterial|default|initialshadinggroup|node[ _]?\d+"
                       r"|mesh[ _]?\d+|primitive[ _]?\d+|object[ _]?\d+)$", re.IGNORECASE)


def internal_id(name: str | None) -> bool:
    """Whether ``name`` is an exporter's default id rather than a name a designer chose."""
    return not name or bool(_INTERNAL.match(name.strip()))


@dataclass(frozen=True)
class PartInfo:
    """What names a part: its glTF node, mesh, material and base-colour texture file."""

    node: str | None
    mesh: str | None
    material: str | None
    texture: str | None


def _strip_prefix(token: str, prefixes) -> str:
    low = token.lower()
    for p in prefixes:
        if p and low.startswith(p.lower()) and len(token) > len(p):
            rest = token[len(p):].lstrip(" _-.:")
            if rest:
                return rest
    return token


def part_label(info: PartInfo, common_prefix: str = "") -> str:
    """A part's readable name: node, mesh, material and texture names joined by `` · ``,
    each once, exporters' ids left out where a real name exists, ``common_prefix`` (the name
    every part of the product starts with, e.g. ``SheenChair_``) dropped."""
    tokens: list[str] = []
    for raw in (info.node, info.mesh, info.material):
        if raw is None or internal_id(raw):
            continue
        t = raw.strip()
        t = _strip_prefix(t, [common_prefix])
        t = _strip_prefix(t, tokens)  # "fabric Mystere Mango Velvet" after "fabric"
        if t and not any(t.lower() == s.lower() or t.lower() in s.lower() for s in tokens):
            tokens.append(t)
    if not tokens:  # nothing but ids: keep the most specific one rather than nothing
        ids = [n for n in (info.node, info.mesh, info.material) if n]
        tokens = ids[:1] or ["part"]
    if info.texture:
        tokens.append(info.texture)
    return " · ".join(tokens)


def common_name_prefix(names) -> str:
    """The leading ``Word_`` (up to a separator) every one of ``names`` shares, or ``""``."""
    names = [n for n in names if n]
    if len(names) < 2:
        return ""
    first = names[0]
    k = 0
    while k < len(first) and all(len(n) > k and n[k] == first[k] for n in names):
        k += 1
    head = first[:k]
    cut = max(head.rfind(c) for c in "_- .:")
    return head[: cut + 1] if cut >= 0 else ""


def material_says(names, *, sheen: bool, metallic: float, textured: bool,
                  common_prefix: str = "") -> tuple[bool | None, str]:
    """What a material's own description says about fabric: ``(True | False | None, why)``;
    None where it says nothing either way (then the texture decides).  ``common_prefix`` (the
    product's name every part starts with, ``GlamVelvetSofa_``) is no description of a part;
    a word naming something else (``legs``, ``frame``) outranks a fabric word."""
    words = " ".join(_strip_prefix(n, [common_prefix]).lower() for n in names if n)
    if sheen:
        return True, "its material has KHR_materials_sheen (glTF's cloth extension)"
    for w in NOT_FABRIC_WORDS:
        if w in words:
            return False, f"named as not fabric ({w!r})"
    for w in FABRIC_WORDS:
        if w in words:
            return True, f"named as fabric ({w!r})"
    if metallic >= 0.5 and not textured:
        return False, f"metallic {metallic:g} without a texture: metal"
    return None, "its material names say nothing of its kind"
