"""Products the project generates: a cushion and a draped cloth dressed in a generated fabric.

Each is a mesh from :mod:`showroom.assets.meshes` (texture coordinates in metres of cloth, so a
texture tiles at a known physical size) with one fabric part whose base-colour texture is a
*photograph* of a generated fabric: a physical (spectral Mitsuba) render of a weave swatch of the
swatch board (``showroom/scenes/swatch-board.toml``: the weave's α map times a dye's reflectance, lit like
a scanner), head-on, encoded as sRGB.  Because the photograph is itself a render of a known
reflectance, every colourway of it has a physical truth.
"""

from __future__ import annotations

import logging
from pathlib import Path

from ..colour.encoding import srgb_encode
from ..errors import InputError
from ..io.bundled import scenes_dir
from ..io.images import write_image
from ..io.scene_toml import load_scene
from ..model.geometry import GeneratedMesh, Object
from ..model.materials import Material, Texture
from ..model.spectrum import Spectrum
from ..render.backends import render_scene
from ..validate.crossval_fabric import swatch_scene
from ..validate.scene_white import scene_light, to_device

__all__ = ["GENERATED_PRODUCTS", "generated_product", "fabric_photo"]

# name → (mesh generator, its parameters, the part's name, two-sided)
GENERATED_PRODUCTS: dict[str, tuple[str, dict[str, object], str, bool]] = {
    "cushion": ("cushion", {"width": 0.45, "height": 0.45, "thickness": 0.16,
                            "per_metre": 50.0, "uv_length": 1.0}, "cover", False),
    "drape": ("drape", {"size": 1.2, "radius": 0.3, "support": "sphere", "top": 0.9,
                        "floor_height": None, "resolution": 64, "uv_length": 1.0},
              "cloth", True),
}
# The generated photograph: weave and dye of the swatch board, its size and samples.
PHOTO_WEAVE, PHOTO_COLOURWAY = "twill", "madder"
PHOTO_SIZE, PHOTO_SPP = 192, 64


def fabric_photo(path: Path, *, weave: str = PHOTO_WEAVE, colourway: str = PHOTO_COLOURWAY,
                 size: int = PHOTO_SIZE, spp: int = PHOTO_SPP, seed: int = 0) -> dict:
    """Render the swatch ``WEAVE-COLOURWAY`` of the swatch board head-on (Mitsuba, spectral) and
    write it to ``path`` as a 16-bit sRGB PNG, the scene's white at 1: a fabric "photograph" of
    a known reflectance.  Returns what it was made from."""
    # The board's dyes are CIELAB recovered as spectra; that they are estimates is the board's
    # own business (it is the photograph's truth here), so its warnings are not repeated.
    logger = logging.getLogger("showroom")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        board = load_scene(scenes_dir() / "swatch-board.toml")
    finally:
        logger.setLevel(level)
    scene, material, centre, normal = swatch_scene(board, weave, colourway)
    light = scene_light(scene, point=centre, normal=normal)
    result = render_scene(scene, spp=spp, size=(size, size), seed=seed, progress=False)
    linear = to_device(result.xyz, light)
    write_image(path, srgb_encode(linear.clip(0.0, 1.0)), bit_depth="uint16", encoding="srgb")
    return {"weave": weave, "colourway": colourway, "dye": board.materials[material].dye.source,
            "size": size, "spp": spp, "render": "Mitsuba " + str(result.variant)}


def generated_product(name: str, folder: Path):
    """``(objects, materials, info)`` of generated product ``name``; its photograph is made in
    ``folder`` (kept and reused: the render is a few seconds)."""
    if name not in GENERATED_PRODUCTS:
        raise InputError(f"unknown product {name!r}; the project generates: "
                         f"{', '.join(GENERATED_PRODUCTS)} (or give a .glb, .gltf or .toml file)")
    generator, params, part, two_sided = GENERATED_PRODUCTS[name]
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    photo = folder / f"photo-{PHOTO_WEAVE}-{PHOTO_COLOURWAY}.png"
    info = {"photo": str(photo)}
    if not photo.is_file():
        info.update(fabric_photo(photo))
    # The photograph tiles every 8 cm of cloth (texture coordinates are metres of cloth).
    tex = Texture(photo, encoding="srgb", uv_transform=(12.5, 0.0, 0.0, 0.0, 12.5, 0.0))
    mat_name = f"{name}/{part}"
    # The dye is white (1): the photograph carries the colour, as a glTF base-colour map does.
    materials = {mat_name: Material(mat_name, "fabric", Spectrum.constant(1.0, name="white"),
                                    base_colour=tex, two_sided=two_sided)}
    objects = [Object(mat_name, GeneratedMesh(generator, params), mat_name, group=name)]
    return objects, materials, info
