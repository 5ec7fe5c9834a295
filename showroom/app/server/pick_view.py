"""A picked colour in the 3-D view of a glTF product, by the product flow's own stage.

The page's picked colour is made as ``showroom product`` makes a colourway: the product loaded
as the product flow loads it (:func:`~showroom.pipeline.load.load_product`) in the colourway on
show (``base``, one of its KHR_materials_variants variants; None: the file's default), its region
the product's own (``--regions auto``, docs/regions.md) or the numbered candidate the user pointed
at (``region``, as ``--region N``: :mod:`.region_pick`), the texture
:func:`~showroom.pipeline.texture.colourway_texture` and the GLB variant
:func:`~showroom.pipeline.texture.colourway_glb` (docs/architecture.md §Rendering: one texture
per colour).  A loaded product is kept (loading it and finding its region takes seconds).

:func:`flow_scene` is the same for the pictures the server renders (the pyrender preview, the
physical jobs): a glTF product on the product flow's studio stage
(:func:`~showroom.pipeline.studio.studio_stage`, as ``showroom product`` renders it) in the
variant on show, a picked colour on a textured part as that texture
(:func:`~showroom.pipeline.colourways.scene_for`), on a part whose colour is a factor only (the
sofa's velvet) as the picked dye itself; a scene product in its own scene.
"""

from __future__ import annotations

import hashlib
import tempfile
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...colour.spectral import reflectance_to_Lab
from ...errors import InputError
from ...io.gltf.product import gltf_material_labels, write_product_glb
from ...io.gltf.read import load_gltf
from ...io.targets import parse_target
from ...pipeline.colourways import factor_colourway, scene_for
from ...pipeline.load import load_product
from ...pipeline.options import ProductOptions
from ...pipeline.studio import studio_scene
from ...pipeline.texture import colourway_glb, setup_texture, target_XYZ_D65
from .catalogue import apply_choice, recolour

__all__ = ["PICK_REGIONS", "part_key", "pick_applies", "pick_setup", "pick_target", "pick_texture", "pick_glb",
           "pick_source_material", "pick_factor_glb", "FlowScene", "flow_scene"]

PICK_REGIONS = "auto"  # the product's own region, as `showroom product --regions auto`
_SETUPS: OrderedDict = OrderedDict()
_LOCK = threading.Lock()
_MAX_SETUPS = 6
_BUSY: dict = {}  # a setup's key → the lock of its one load (a few keys per product)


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
        busy = _BUSY.setdefault(key, threading.Lock())
    with busy:  # one load of a key at a time: a request during the warm-up's waits for it
        with _LOCK:
            if key in _SETUPS:
                _SETUPS.move_to_end(key)
                return _SETUPS[key]
        setup = load_product(path, Path(cache_dir), ProductOptions(
            part=part_key(part), regions=PICK_REGIONS if region is None else None,
            region=region, variant=base))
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


def pick_factor_glb(catalogue: Any, product: Any, choice: Any, part: Any, variant_name: str,
                    base: str | None = None) -> tuple[bytes, list[str]] | None:
    """``(GLB bytes, variant names)`` of a glTF product whose picked part's colour is its
    material's factor (the sofa's velvet): the colour as the variant ``variant_name`` over the
    colourway ``base``, made by the product flow's own factor stage
    (:func:`~showroom.pipeline.colourways.factor_colourway`: the base-colour factor the target's
    linear sRGB clipped, the sheen moved to the new hue with its strength kept) and written as
    ``showroom product`` writes ``product.glb`` (:func:`~showroom.io.gltf.product.
    write_product_glb` with ``factors``): the same product, colour and part give the same
    material in both (docs/outputs.md §Factor parts).  None where the part has a texture."""
    setup = pick_setup(product, part, base, catalogue.cache_dir / "product")
    if not setup.factor_only:
        return None
    made = factor_colourway(setup, variant_name, pick_target(choice))
    with tempfile.TemporaryDirectory(prefix="showroom-pick-") as folder:
        out = Path(folder) / "product.glb"
        report = write_product_glb(setup, {}, out,
                                   factors={variant_name: (made["_factor"], made["_sheen"])})
        return out.read_bytes(), list(report["variants"])


def pick_source_material(setup: Any) -> int | None:
    """The glTF material index (in the product's own file, the view's GLB without a pick) whose
    copy with the pick's texture in its base-colour slot is the pick's material in
    :func:`pick_glb` (:func:`~showroom.io.gltf.product.write_product_glb` copies the part's
    material in the variant on show, its base-colour factor set to 1 and, where it has sheen,
    its sheen colour changed), so that the page can make the variant ``showroom pick`` itself
    from the GLB it has: the part's material where its factor is already 1 and it has no sheen
    colour; None otherwise (the page then loads the pick's GLB)."""
    if setup.gltf is None or setup.texture is None:
        return None
    index = gltf_material_labels(setup.gltf, setup.name).get(setup.part.split("@")[0])
    if index is None or index < 0:
        return None
    mat = load_gltf(setup.gltf).materials[index]
    if mat.sheen_colour is not None or tuple(mat.base_colour_factor[:3]) != (1.0, 1.0, 1.0):
        return None
    return index


@dataclass(frozen=True)
class FlowScene:
    """A product as the visitor picked it, staged as the product flow stages it: the scene, the
    scene's objects of the picked part (named as in this scene), and the materials a dye was
    put on as a factor (for an image-space recolour; empty where the part took a texture)."""
    scene: Any
    objects: tuple[str, ...]
    dyed: tuple[str, ...] = ()


def flow_scene(catalogue: Any, product: Any, choice: Any, part: Any, base: str | None = None,
               aspect: float = 4 / 3, region: int | None = None) -> FlowScene:
    """A catalogue product as the visitor picked it (module docstring): a glTF product on the
    product flow's stage, a scene product in its own scene (its file is its stage,
    :func:`~.catalogue.apply_choice`).  ``choice`` a :class:`~.choices.ColourChoice` (its dye
    recovered), ``base`` the variant a picked colour goes over (None: the file's default),
    ``aspect`` the pictures' width / height (the stage's camera frames the product for it; a
    picked texture's stage is the kept setup's, 4:3), ``region`` the numbered candidate a picked
    texture dyes (None: the product's own region; a factor part has none: its whole material)."""
    if product.kind != "gltf":
        scene, dyed = apply_choice(catalogue.scene(product.id), product, choice, part,
                                   catalogue.alpha_dir)
        return FlowScene(scene, tuple(part.objects) if part is not None else (), tuple(dyed))
    path = Path(product.path)
    if choice.kind == "dye" and pick_applies(catalogue.scene(product.id), part):
        setup = pick_setup(product, part, base, catalogue.cache_dir / "product", region)
        target = pick_target(choice)
        made = setup_texture(setup, target, None)
        folder = catalogue.cache_dir / "product" / "textures"
        folder.mkdir(parents=True, exist_ok=True)
        tex = made.write(folder / f"{hashlib.sha1(made.png).hexdigest()[:20]}.png")
        scene = scene_for(setup, tex, "pick", None, {"target_XYZ_D65": target_XYZ_D65(target)})
        return FlowScene(scene, tuple(setup.objects))
    name = product.group
    scene, _ = studio_scene(path, name, catalogue.cache_dir / "product", aspect=aspect)
    variant = choice.variant if choice.kind == "variant" else base
    if variant is not None:
        scene = scene.with_gltf_variant(name, variant)
    objects = tuple(part.objects) if part is not None else ()
    if choice.kind == "dye":  # a part without a texture of its own: the dye is its colour
        scene, dyed = recolour(scene, list(objects), choice.dye, catalogue.alpha_dir)
        return FlowScene(scene, objects, tuple(dyed))
    return FlowScene(scene, objects)
