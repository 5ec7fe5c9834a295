"""One texture per colour: the stage every view's colourway texture comes from.

:func:`colourway_texture` maps a product's texture (the part's texture as a viewer shows it,
:func:`~showroom.pipeline.load.shown_texture`) to a target inside the product's region and
encodes it as PNG.  ``showroom product`` (:func:`~showroom.pipeline.colourways.
recolour_textures`), the web page's 3-D view (the server's ``model.glb`` of a picked colour) and
the Python API (``showroom.colourway_texture``) all call it, so the same product, region, colour
and method give the same bytes in every view (docs/architecture.md §Rendering).

Under another light than D65 a WebGL viewer (RGB, lit by the studio's white) shows a material's
colour under that light only if its base colour carries it: :func:`adapted_linear` is the colour
a texel (linear sRGB, its colour under D65) has under a light, as the observer adapted to that
light sees it — each texel upsampled to the smooth spectrum the physical render gives it
(:func:`~showroom.render.preview.colour.texel_lut`, as the product flow's preview does), times
the light, then CAT02 from the light's white to D65 (CIE 159:2004; as the physical renders'
pictures are shown).  :func:`glb_under` applies it to every base colour (texture and factor) and
sheen colour of a GLB, so switching the light switches textures.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..colour.encoding import srgb_decode, srgb_encode
from ..colour.spaces import XYZ_to_linear_srgb, linear_srgb_to_XYZ
from ..io.gltf.container import Glb, decode_image, declare_extensions, encode_png, glb_from_file
from ..io.gltf.product import write_product_glb
from ..io.images import Image, write_image
from ..io.png import fast_png
from ..render.mitsuba.materials import remember_texture
from ..render.mitsuba.sheen import sheen_spectrum
from ..render.preview.colour import (
    albedo_rgb,
    apply_texel_lut,
    illuminant_rgb,
    spectrum_XYZ_1nm,
    texel_xyz_lut,
)
from ..render.preview.materials import remember_pixels
from ..texture.engine import recolour_image
from ..texture.mapping import validate_method
from .load import shown_texture

__all__ = ["ColourwayTexture", "colourway_texture", "setup_texture", "colourway_glb",
           "target_XYZ_D65", "REFERENCE_LIGHT", "adapted_linear", "factor_spectrum", "adapt_materials",
           "physical_shading", "glb_under", "view_glb"]

# The light a glTF's base colours mean (its linear sRGB, IEC 61966-2-1) and the studio's own.
REFERENCE_LIGHT = "D65"


@dataclass(frozen=True)
class ColourwayTexture:
    """A colourway's texture: the PNG bytes (``png``), the decoded image they hold (``image``),
    the mapping's report, the region it was made for (None: the whole texture) and, where the
    PNG holds the image's integer codes exactly (``codes``: colour then extra channels, as
    stored), those codes: what reading the file back would give, without reading it."""

    png: bytes = field(repr=False)
    image: Image = field(repr=False)
    report: dict
    region: np.ndarray | None = field(default=None, repr=False)
    codes: np.ndarray | None = field(default=None, repr=False)

    def write(self, path: Path) -> Path:
        """The PNG written to ``path``; where it holds ``codes``, the renderers' texture readers
        are told so (Mitsuba's and the preview's decode them from memory, not the file)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(self.png)
        if self.codes is not None:
            remember_texture(path, self.codes)
            remember_pixels(path, self.codes)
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
    depth = np.uint16 if texture.rgb.dtype != np.uint8 else np.uint8
    png, codes = _texture_png(new, depth)
    return ColourwayTexture(png, new, report, mask, codes)


def _texture_png(image: Image, depth) -> tuple[bytes, np.ndarray | None]:
    """PNG bytes of a recoloured texture in ``depth`` (uint8 or uint16), and the codes they
    hold where they are the image's own: stored codes by the fast writer
    (:func:`~showroom.io.png.fast_png`, a visitor waits for them), anything else (float data,
    several extra channels) by :func:`~showroom.io.images.write_image` (codes None)."""
    extra = image.extra
    if image.rgb.dtype == depth and image.encoding == "srgb" and (
            extra is None or (extra.shape[-1] == 1 and extra.dtype == depth)):
        codes = image.rgb if extra is None else np.concatenate([image.rgb, extra], -1)
        return fast_png(codes), codes
    with tempfile.TemporaryDirectory(prefix="showroom-texture-") as folder:
        f = Path(folder) / "texture.png"
        write_image(f, image, bit_depth=np.dtype(depth).name, encoding="srgb")
        return f.read_bytes(), None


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


def adapted_linear(linear: Any, spectrum: Any, dye: Any = None) -> np.ndarray:
    """Linear sRGB ``(..., 3)`` texels in [0, 1] (their colour under D65) → the linear sRGB
    they show under ``spectrum`` (a :class:`~showroom.model.spectrum.Spectrum`, white Y = 1)
    as an observer adapted to it sees it (module docstring); unclipped (out of the sRGB gamut
    a channel leaves [0, 1]).  ``dye``: a reflectance the texels multiply, as the physical
    render multiplies a glTF material's factor (recovered to a spectrum,
    :func:`factor_spectrum`) and its texture's upsampled texels.  Without Mitsuba (no
    spectral upsampling) each texel is multiplied by the light's RGB instead (a von Kries
    guess in sRGB)."""
    lin = np.asarray(linear, dtype=np.float64)
    lut = texel_xyz_lut(dye, spectrum)
    if lut is not None:
        under = apply_texel_lut(lut, lin).astype(np.float64).reshape(-1, 3)
    else:  # unadapted, white Y = 1
        white = illuminant_rgb(spectrum)
        own = np.ones(3) if dye is None else albedo_rgb(dye, spectrum, white=white)[0]
        under = linear_srgb_to_XYZ((np.clip(lin, 0.0, 1.0) * own * white).reshape(-1, 3))
    white_XYZ = spectrum_XYZ_1nm(None, spectrum)
    return XYZ_to_linear_srgb(under, white_XYZ[:2] / white_XYZ.sum()).reshape(lin.shape)


def factor_spectrum(factor: Any) -> Any:
    """A glTF colour factor (linear sRGB) as the physical render takes it: constant where the
    channels are equal, else a smooth reflectance recovered from it (Jakob & Hanika 2019,
    D65), as io/gltf/to_model.py recovers a base colour's dye."""
    return sheen_spectrum(tuple(float(v) for v in np.asarray(factor, np.float64)[:3]))


def _adapted_colour(values: Any, spectrum: Any) -> list[float]:
    """A colour factor adapted (:func:`adapted_linear` of white texels in its dye), clipped to
    [0, 1] as glTF requires."""
    rgb = np.clip(adapted_linear(np.ones(3), spectrum, factor_spectrum(values)), 0.0, 1.0)
    return [round(float(v), 6) for v in rgb]


class _AdaptedTextures:
    """New images of a GLB's colour textures under a light, one per (texture, factor)."""

    def __init__(self, glb: Glb, spectrum: Any):
        self.glb, self.spectrum = glb, spectrum
        self.made: dict[tuple, int] = {}

    def texture(self, index: int, factor: Any) -> int:
        """The index of texture ``index`` × ``factor`` (linear RGB, its dye) adapted, as a new
        texture with the same sampler (alpha kept)."""
        key = (index, tuple(float(v) for v in factor[:3]))
        if key not in self.made:
            doc = self.glb.doc
            tex = doc["textures"][index]
            mime, data = self.glb.image_bytes(tex["source"])
            codes, alpha = decode_image(data, mime, f"image {tex['source']}")
            new = adapted_linear(srgb_decode(codes), self.spectrum, factor_spectrum(key[1]))
            png, _ = encode_png(np.clip(srgb_encode(np.clip(new, 0.0, 1.0)), 0.0, 1.0), alpha)
            image = self.glb.add_image(png, "image/png", f"{tex.get('name') or index} adapted")
            self.made[key] = self.glb.add_texture(image, tex.get("sampler"))
        return self.made[key]


def _parse_glb(data: bytes) -> Glb:
    with tempfile.TemporaryDirectory(prefix="showroom-glb-") as folder:
        f = Path(folder) / "in.glb"
        f.write_bytes(data)
        return glb_from_file(f)


def adapt_materials(glb: Glb, spectrum: Any) -> None:
    """Every material's base colour (``baseColorFactor`` × ``baseColorTexture``) and sheen
    colour (KHR_materials_sheen) of ``glb``, in place, as they show under ``spectrum`` to an
    observer adapted to it (:func:`adapted_linear`; module docstring), the materials of every
    variant; a texture's factor is baked into its adapted copy (the upsampling is not linear in
    the factor)."""
    made = _AdaptedTextures(glb, spectrum)
    for m in glb.doc.get("materials", []):
        pbr = m.setdefault("pbrMetallicRoughness", {})
        factor = list(pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0]))
        info = pbr.get("baseColorTexture")
        if info is None:
            pbr["baseColorFactor"] = _adapted_colour(factor, spectrum) + factor[3:]
        else:
            info["index"] = made.texture(info["index"], factor)
            pbr["baseColorFactor"] = [1.0, 1.0, 1.0, float(factor[3]) if len(factor) > 3 else 1.0]
        sheen = m.get("extensions", {}).get("KHR_materials_sheen")
        if sheen is not None:
            colour = list(sheen.get("sheenColorFactor", [0.0, 0.0, 0.0]))
            tex = sheen.get("sheenColorTexture")
            if tex is None:
                sheen["sheenColorFactor"] = _adapted_colour(colour, spectrum)
            else:
                tex["index"] = made.texture(tex["index"], colour)
                sheen["sheenColorFactor"] = [1.0, 1.0, 1.0]


def physical_shading(doc: dict) -> None:
    """A glTF document, in place, lit and shaded as the physical render lights and shades it:
    only the studio's emitters light the product (the file's own KHR_lights_punctual lights,
    which the physical render does not read and a WebGL viewer adds to its environment, are
    taken out: the sofa's key light made the page 12 L* lighter), and a cloth (a material
    with KHR_materials_sheen) is a diffuse base under its sheen with no specular lobe
    (render/mitsuba/scene.py does not read KHR_materials_specular; a WebGL viewer would add
    its default 4 % dielectric reflection), so its KHR_materials_specular is
    ``specularFactor`` 0, as io/gltf/write.py writes cloth."""
    for node in doc.get("nodes", []):
        ext = node.get("extensions", {})
        ext.pop("KHR_lights_punctual", None)
        if not ext:
            node.pop("extensions", None)
    top = doc.get("extensions", {})
    top.pop("KHR_lights_punctual", None)
    if "extensions" in doc and not top:
        doc.pop("extensions")
    for key in ("extensionsUsed", "extensionsRequired"):
        if key in doc:
            doc[key] = [e for e in doc[key] if e != "KHR_lights_punctual"]
    for m in doc.get("materials", []):
        ext = m.get("extensions", {})
        if "KHR_materials_sheen" in ext:
            ext["KHR_materials_specular"] = {"specularFactor": 0.0}


def glb_under(data: bytes, spectrum: Any) -> bytes:
    """A GLB with every base and sheen colour adapted to ``spectrum``
    (:func:`adapt_materials`)."""
    glb = _parse_glb(data)
    adapt_materials(glb, spectrum)
    declare_extensions(glb.doc)
    return glb.to_bytes()


def view_glb(data: bytes, spectrum: Any = None) -> bytes:
    """A GLB as the page's WebGL view shows it: shaded as the physical render shades it
    (:func:`physical_shading`) and, for a light other than D65 (``spectrum``; None: D65), its
    colours adapted to that light (:func:`adapt_materials`)."""
    glb = _parse_glb(data)
    physical_shading(glb.doc)
    if spectrum is not None:
        adapt_materials(glb, spectrum)
    declare_extensions(glb.doc)
    return glb.to_bytes()
