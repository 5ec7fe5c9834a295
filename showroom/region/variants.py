"""The product's own colourways as a cue (docs/regions.md §Variants).

Where a glTF carries KHR_materials_variants, its variants are colourways a designer made: the
texels that differ between the variants' base-colour textures are the dyeable material, and
those every variant keeps (a white sole, black trims) are not.  A part whose material differs
between variants but has no texture (a sofa's fabric given as a colour factor) is dyeable as a
whole.
"""

from __future__ import annotations

import numpy as np

from ..colour.spaces import srgb_to_Lab

__all__ = ["DIFFERENCE_DE", "variant_difference", "varying_parts"]

# Two variants' texels differ where their CIELAB ΔE*ab exceeds this: well above the 8-bit and
# JPEG noise of identical texels (≈ 1–2 ΔE*ab on the shoe's textures) and below the smallest
# deliberate colour change between colourways.
DIFFERENCE_DE = 8.0


def variant_difference(textures, threshold: float = DIFFERENCE_DE) -> np.ndarray:
    """Texels ``(H, W)`` where any two of the ``textures`` (sRGB-encoded float ``(H, W, 3)``,
    one per variant, all of one shape) differ by more than ``threshold`` ΔE*ab (CIE 1976,
    D65 sRGB white).  Fewer than two textures: no texel differs."""
    textures = [np.asarray(t, dtype=np.float64) for t in textures]
    if not textures:
        raise ValueError("no textures to compare")
    shape = textures[0].shape
    if any(t.shape != shape for t in textures):
        raise ValueError("the variants' textures differ in size")
    differ = np.zeros(shape[:2], bool)
    labs = [srgb_to_Lab(t) for t in textures]
    for i in range(len(labs)):
        for j in range(i + 1, len(labs)):
            differ |= np.sqrt(((labs[i] - labs[j]) ** 2).sum(-1)) > threshold
    return differ


def varying_parts(part_materials: dict[str, dict[str, int]], default: dict[str, int | None],
                  ) -> dict[str, bool]:
    """Part name → whether its material changes between variants: ``part_materials`` maps each
    part to its variant → material mapping, ``default`` to its material without a variant."""
    out = {}
    for name, mapping in part_materials.items():
        mats = set(mapping.values()) | {default.get(name)}  # the default is a colourway too
        out[name] = len(mats - {None}) > 1
    return out
