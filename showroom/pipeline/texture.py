"""One texture per colour: the stage every view's colourway texture comes from.

:func:`colourway_texture` maps a product's texture (the part's texture as a viewer shows it,
:func:`~showroom.pipeline.load.shown_texture`) to a target inside the product's region and
encodes it as PNG.  ``showroom product`` (:func:`~showroom.pipeline.colourways.
recolour_textures`), the web page's 3-D view (the server's ``model.glb`` of a picked colour) and
the Python API (``showroom.colourway_texture``) all call it, so the same product, region, colour
and method give the same bytes in every view (docs/architecture.md §Rendering).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..colour.spaces import linear_srgb_to_XYZ
from ..io.gltf.product import write_product_glb
from ..io.images import Image, write_image
from ..texture.engine import recolour_image
from ..texture.mapping import validate_method
from .load import shown_texture

__all__ = ["ColourwayTexture", "colourway_texture", "setup_texture", "colourway_glb",
           "target_XYZ_D65"]


@dataclass(frozen=True)
class ColourwayTexture:
    """A colourway's texture: the PNG bytes (``png``), the decoded image they hold (``image``),
    the mapping's report and the region it was made for (None: the whole texture)."""

    png: bytes = field(repr=False)
    image: Image = field(repr=False)
    report: dict
    region: np.ndarray | None = field(default=None, repr=False)

    def write(self, path: Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(self.png)
        return path


def colourway_texture(texture: Image, region: np.ndarray | None, target: Any,
                      method: str | None) -> ColourwayTexture:
    """``texture`` (an :class:`~showroom.io.images.Image` in sRGB codes or linear floats)
    recoloured to ``target`` (a :class:`~showroom.colour.targets.ColourTarget`) by ``method``
    inside ``region`` (texture-space bool array, top row first; None: everywhere), texels outside
    it kept; PNG in sRGB, 16-bit unless the texture is 8-bit."""
    name = validate_method(method).name
    mask = None if region is None else np.asarray(region, dtype=bool)
    new, report = recolour_image(texture, target, name, mask)
    depth = "uint16" if texture.rgb.dtype != np.uint8 else "uint8"
    with tempfile.TemporaryDirectory(prefix="showroom-texture-") as folder:
        f = Path(folder) / "texture.png"
        write_image(f, new, bit_depth=depth, encoding="srgb")
        png = f.read_bytes()
    return ColourwayTexture(png, new, report, mask)


def setup_texture(setup: Any, target: Any, method: str | None) -> ColourwayTexture:
    """:func:`colourway_texture` of a loaded product (a :class:`~showroom.pipeline.load.
    ProductSetup`): its part's shown texture, its region."""
    return colourway_texture(shown_texture(setup), setup.region, target, method)


def target_XYZ_D65(target: Any) -> np.ndarray:
    """The XYZ (D65) a colourway's sheen takes its hue from: the target clipped to sRGB, as the
    product flow's renders and GLB have it."""
    return linear_srgb_to_XYZ(np.clip(target.linear_srgb(), 0, 1))


def colourway_glb(setup: Any, textures: dict, targets: dict) -> tuple[bytes, list[str]]:
    """``(GLB bytes, variant names)``: ``setup``'s product with one KHR_materials_variants
    variant per entry of ``textures`` (name → :class:`ColourwayTexture`), each starting from the
    colourway the setup shows (:func:`~showroom.io.gltf.product.write_product_glb`, as
    ``showroom product`` writes ``product.glb``); ``targets`` (name → ColourTarget) give the
    sheen its hue."""
    with tempfile.TemporaryDirectory(prefix="showroom-glb-") as folder:
        files = {name: tex.write(Path(folder) / f"{i}.png")
                 for i, (name, tex) in enumerate(textures.items())}
        out = Path(folder) / "product.glb"
        report = write_product_glb(setup, files, out, sheen_targets={
            name: target_XYZ_D65(t) for name, t in targets.items()})
        return out.read_bytes(), list(report["variants"])
