"""A picked colour in the 3-D view of a glTF product, by the product flow's own stage.

The page's picked colour is made as ``showroom product`` makes a colourway: the product loaded
as the product flow loads it (:func:`~showroom.pipeline.load.load_product`) in the colourway on
show (``base``, one of its KHR_materials_variants variants; None: the file's default), its region
the product's own (``--regions auto``, docs/regions.md) or the numbered candidate the user pointed
at (``region``, as ``--region N``: :mod:`.region_pick`), the texture
:func:`~showroom.pipeline.texture.colourway_texture` and the GLB variant
:func:`~showroom.pipeline.texture.colourway_glb` (docs/architecture.md §Rendering: one texture
per colour).  A loaded product is kept (loading it and finding its region takes seconds).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

from ...colour.spectral import reflectance_to_Lab
from ...errors import InputError
from ...io.targets import parse_target
from ...pipeline.load import load_product
from ...pipeline.options import ProductOptions
from ...pipeline.texture import colourway_glb, setup_texture

__all__ = ["PICK_REGIONS", "pick_applies", "pick_setup", "pick_target", "pick_texture", "pick_glb"]

PICK_REGIONS = "auto"  # the product's own region, as `showroom product --regions auto`
_SETUPS: OrderedDict = OrderedDict()
_LOCK = threading.Lock()
_MAX_SETUPS = 6


def part_key(part: Any) -> str | None:
    """The product flow's ``--part`` for a catalogue part: its one object's name in the glTF
    file (the catalogue's group prefix left out); None where it has several (the flow's own
    choice: the one textured part)."""
    names = {o.split("/", 1)[-1] for o in part.objects}
    return next(iter(names)) if len(names) == 1 else None


def pick_applies(scene: Any, part: Any) -> bool:
    """Whether a part is dressed by the product flow's stage: its objects share one material
    and that material has a base-colour texture (else the colour is the material's factor,
    :func:`~showroom.io.gltf.export.build_colourways_glb`)."""
    materials = {scene.material_of(scene.object(o)).name for o in part.objects}
    if len(materials) != 1 or part_key(part) is None:
        return False
    return scene.materials[next(iter(materials))].base_colour is not None


def pick_setup(product: Any, part: Any, base: str | None, cache_dir: Path,
               region: int | None = None) -> Any:
    """The product flow's :class:`~showroom.pipeline.load.ProductSetup` of a glTF catalogue
    product's ``part`` in the variant ``base``, with the product's region (``region``: the
    candidate of that number, as ``--region N``); kept."""
    path = Path(product.path)
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, part_key(part), base, region)
    with _LOCK:
        if key in _SETUPS:
            _SETUPS.move_to_end(key)
            return _SETUPS[key]
    setup = load_product(path, Path(cache_dir), ProductOptions(
        part=part_key(part), regions=PICK_REGIONS if region is None else None, region=region,
        variant=base))
    with _LOCK:
        _SETUPS[key] = setup
        while len(_SETUPS) > _MAX_SETUPS:
            _SETUPS.popitem(last=False)
    return setup


def pick_target(choice: Any) -> Any:
    """The colour target of a picked colour (:class:`~.choices.ColourChoice`): its own text where
    it is a colour (``lab:``, ``lch:``, hex, ``srgb:``: the same target ``showroom product
    --colourway NAME=TEXT`` parses), a table dye as its CIELAB under D65, CIE 1964 10°."""
    try:
        return parse_target(choice.key)
    except InputError:
        if choice.dye is None:
            raise
    lab = reflectance_to_Lab(choice.dye.to_sd(), "D65", 10)
    return parse_target("lab:" + ",".join(f"{v:.3f}" for v in lab))


def pick_texture(catalogue: Any, product: Any, choice: Any, part: Any,
                 base: str | None = None, method: str | None = None,
                 region: int | None = None) -> Any:
    """The picked colour's texture (:class:`~showroom.pipeline.texture.ColourwayTexture`)."""
    setup = pick_setup(product, part, base, catalogue.cache_dir / "product", region)
    return setup_texture(setup, pick_target(choice), method)


def pick_glb(catalogue: Any, product: Any, choice: Any, part: Any, variant_name: str,
             base: str | None = None, method: str | None = None,
             region: int | None = None) -> tuple[bytes, list[str]]:
    """``(GLB bytes, variant names)``: the product with the picked colour as the variant
    ``variant_name`` over the colourway ``base``, in candidate ``region`` (None: auto)."""
    setup = pick_setup(product, part, base, catalogue.cache_dir / "product", region)
    target = pick_target(choice)
    return colourway_glb(setup, {variant_name: setup_texture(setup, target, method)},
                         {variant_name: target})
