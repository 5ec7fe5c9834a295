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
sofa's velvet) as the product flow's factor stage dresses it (:func:`factor_pick`: the material
``showroom product`` writes into ``product.glb`` for that colour, and the page's factor swap
sets); a scene product in its own scene.  :func:`dressed_materials` gives a kept preview the
materials a further colour dresses, made the same way.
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

__all__ = ["PICK_REGIONS", "part_key", "pick_applies", "pick_setup", "pick_target", "pick_texture",
           "pick_glb", "pick_source_material", "pick_factor_glb", "factor_pick", "FlowScene",
           "flow_scene", "dressed_materials"]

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


def _one_material(scene: Any, part: Any) -> Any:
    """The part's one material where the product flow can take it as its ``--part`` (one
    object, so one material); None otherwise."""
    materials = {scene.material_of(scene.object(o)).name for o in part.objects}
    if len(materials) != 1 or part_key(part) is None:
        return None
    return scene.materials[next(iter(materials))]


def pick_applies(scene: Any, part: Any) -> bool:
    """Whether a part is dressed by the product flow's texture stage: its objects share one
    material and that material has a base-colour texture (else the colour is the material's
    factor: :func:`factor_pick`)."""
    material = _one_material(scene, part)
    return material is not None and material.base_colour is not None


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


def factor_pick(catalogue: Any, product: Any, choice: Any, part: Any,
                base: str | None = None) -> Any:
    """The material a picked colour dresses a glTF product's factor part in (its colour the
    material's base-colour factor, no texture: the sofa's velvet), made by the product flow's
    own factor stage as ``showroom product`` makes a colourway: the kept setup of the part in
    the variant ``base`` (:func:`pick_setup`),
    :func:`~showroom.pipeline.colourways.factor_colourway` (the factor the target's linear sRGB
    clipped, drawn as the dye a glTF factor is drawn in; the sheen moved to the new hue with its
    strength kept) and :func:`~showroom.pipeline.colourways.scene_for` — the base-colour factor
    and sheen colour ``product.glb`` and the page's factor swap hold for that colour
    (docs/outputs.md §Factor parts).  None where the part is not one (a scene product, a
    texture, a part of several materials) or the colour is not a dye."""
    if product.kind != "gltf" or choice.kind != "dye" or part is None:
        return None
    material = _one_material(catalogue.scene(product.id), part)
    if material is None or material.base_colour is not None:
        return None
    setup = pick_setup(product, part, base, catalogue.cache_dir / "product")
    if not setup.factor_only:
        return None
    made = factor_colourway(setup, "pick", pick_target(choice))
    dressed = scene_for(setup, None, "pick", None, made)
    return dressed.material_of(dressed.object(setup.objects[0]))


@dataclass(frozen=True)
class FlowScene:
    """A product as the visitor picked it, staged as the product flow stages it: the scene, the
    scene's objects of the picked part (named as in this scene), the materials a dye was put
    on (for an image-space recolour; empty where the part took a texture) and ``dye``, the
    spectrum the part is drawn in where a dye is its colour (None: a texture, or no pick)."""
    scene: Any
    objects: tuple[str, ...]
    dyed: tuple[str, ...] = ()
    dye: Any = None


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
        return FlowScene(scene, tuple(part.objects) if part is not None else (), tuple(dyed),
                         choice.dye if dyed else None)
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
    factor = factor_pick(catalogue, product, choice, part, base)
    if factor is not None:  # a factor part: the product flow's factor stage
        scene = scene.with_materials(factor)
        for o in objects:
            scene = scene.with_material(o, factor.name)
        return FlowScene(scene, objects, (factor.name,), factor.dye)
    if choice.kind == "dye":  # several materials: each takes the dye as its colour
        scene, dyed = recolour(scene, list(objects), choice.dye, catalogue.alpha_dir)
        return FlowScene(scene, objects, tuple(dyed), choice.dye)
    return FlowScene(scene, objects)


def dressed_materials(catalogue: Any, product: Any, choice: Any, part: Any,
                      base: str | None = None) -> dict[str, Any]:
    """Name → material of each material a picked dye dresses, as :func:`flow_scene` dresses it
    (the names of its :attr:`FlowScene.dyed`, the same for every colour of a product, part and
    base), without staging the scene: a kept preview recolours them in image space."""
    factor = factor_pick(catalogue, product, choice, part, base)
    if factor is not None:
        return {factor.name: factor}
    scene = catalogue.scene(product.id)
    if product.kind == "gltf" and base is not None:
        scene = scene.with_gltf_variant(product.group, base)
    scene, dyed = recolour(scene, list(part.objects), choice.dye, catalogue.alpha_dir)
    return {name: scene.materials[name] for name in dyed}
