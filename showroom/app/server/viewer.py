"""The page's interactive 3-D view: products as GLB for a WebGL viewer in the browser.

The viewer is Google's ``<model-viewer>`` web component (three.js inside), installed from the npm
registry by ``scripts/setup.sh`` (``npm ci`` against the repository's ``package-lock.json``, a
fixed version) into ``node_modules/`` and served by the showroom itself under ``/vendor/`` —
nothing is fetched from a CDN, so the page works offline once set up.  Its Draco and Basis
decoders (only for compressed models) come from three.js's package in the same folder.

The viewer is an RGB rasteriser with an image-based light: the page lights it by the physical
studio's own emitters (``/api/studio-environment.hdr``, :mod:`showroom.pipeline.environment`),
the stage white at display white, with linear tone mapping, so that under D65 it shows what the
physical render shows (measured by benchmarks/bench_web_fidelity.py; it cannot show metamerism).
Under another light the GLB's base colours are the ones the materials show under it, as the
observer adapted to it sees them (:func:`~showroom.pipeline.texture.glb_under`): the studio
stays white on the page and the textures change.  The physical render (spectral, Mitsuba) stays
the colorimetric view.

:func:`product_glb` gives a product as one self-contained GLB whose KHR_materials_variants
variants are the product's own (a glTF's variants; a scene's colourways, as each object's
colourway dye in CIELAB, D65, CIE 1964 10°), so switching them in the browser needs no request,
and optionally a picked colour on a part as one more variant, :data:`PICK_VARIANT`, with the
project's recoloured textures (:func:`~showroom.io.gltf.export.build_colourways_glb`).
KHR_materials_sheen is kept (the viewer draws it: three.js's MeshPhysicalMaterial sheen).
"""

from __future__ import annotations

from pathlib import Path

from ...colour.spectral import reflectance_to_Lab
from ...io.gltf.container import declare_extensions, fix_position_bounds, glb_from_file
from ...io.gltf.export import build_colourways_glb
from ...io.gltf.write import glb_from_scene
from ...pipeline.texture import REFERENCE_LIGHT, view_glb
from .pick_view import part_key, pick_applies, pick_factor_glb, pick_glb
from .view_visibility import with_visibility

__all__ = ["NODE_MODULES", "VENDOR", "PICK_VARIANT", "vendor_dirs", "viewer_available",
           "product_glb"]

# showroom/app/server/viewer.py → the repository root's node_modules (scripts/setup.sh).
NODE_MODULES = Path(__file__).resolve().parents[3] / "node_modules"
# URL prefix → folder under node_modules.
VENDOR = {
    "model-viewer": "@google/model-viewer/dist",
    "draco": "three/examples/jsm/libs/draco/gltf",
    "basis": "three/examples/jsm/libs/basis",
}
VIEWER_FILE = "model-viewer.min.js"
PICK_VARIANT = "showroom pick"


def vendor_dirs(root: Path = NODE_MODULES) -> dict[str, Path]:
    return {name: Path(root) / sub for name, sub in VENDOR.items()}


def viewer_available(root: Path = NODE_MODULES) -> tuple[bool, str]:
    """Whether the viewer's script is installed, and if not what to run."""
    script = vendor_dirs(root)["model-viewer"] / VIEWER_FILE
    if script.is_file():
        return True, ""
    return False, ("the 3-D viewer is not installed here: run scripts/setup.sh (it runs "
                   "'npm ci' for the viewer)")


def _lab_text(spectrum) -> str:

    lab = reflectance_to_Lab(spectrum.to_sd(), "D65", 10)
    return "lab:" + ",".join(f"{v:.3f}" for v in lab)


def _scene_colourways(scene) -> list[dict]:
    """A scene's colourways as export colourways: each object that some colourway changes
    takes, in each colourway, its material's dye (CIELAB, D65, 10°) as its target (so a
    colourway equal to the file's own assignment is a variant too)."""
    ways = {name: scene.with_colourway(name) for name in scene.colourways}
    changed = {a.name for other in ways.values() for a, b in zip(scene.objects, other.objects)
               if a.material != b.material}
    out = []
    for name, other in ways.items():
        materials = {}
        for b in other.objects:
            dye = other.materials[b.material].dye if b.name in changed else None
            if dye is not None:
                materials[b.name] = _lab_text(dye)
        if materials:
            out.append({"name": name, "materials": materials})
    return out


def _plain_glb(product, scene) -> bytes:
    """The product with its own materials and variants, as one GLB (no colourway added)."""
    notes: list[str] = []
    if product.kind == "scene":
        glb, _ = glb_from_scene(scene, notes)
    else:
        glb = glb_from_file(Path(product.path))
        fix_position_bounds(glb)
    declare_extensions(glb.doc)
    return glb.to_bytes()


def product_glb(catalogue, product, choice=None, part=None, base: str | None = None,
                region: int | None = None, light=None) -> tuple[bytes, list[str]]:
    """``(GLB bytes, variant names)`` of ``product`` for the viewer under ``light`` (an
    :class:`~.choices.Illuminant`; None or D65: the colours as they are), shaded as the
    physical render shades it and every base colour adapted to the light
    (:func:`~showroom.pipeline.texture.view_glb`); a glTF product's primitives carry its traced
    visibility on the studio stage, for the page's shadows (:mod:`.view_visibility`)."""
    data, variants = _product_glb(catalogue, product, choice, part, base, region)
    adapt = light is not None and light.key != REFERENCE_LIGHT
    glb = view_glb(data, light.spectrum if adapt else None)
    if product.kind == "gltf":
        glb = with_visibility(glb, product.path, light.spectrum if adapt else None)
    return glb, variants


def _product_glb(catalogue, product, choice=None, part=None, base: str | None = None,
                 region: int | None = None) -> tuple[bytes, list[str]]:
    """``(GLB bytes, variant names)`` of ``product`` for the viewer (module docstring):
    ``choice`` a :class:`~.choices.ColourChoice` with its dye, put on ``part`` as
    :data:`PICK_VARIANT`; None (or not a dye) for the product's own variants only.  On a glTF
    product the pick starts from the variant ``base`` on show (None: the file's default) and is
    the product flow's texture in the product's region, or in the numbered candidate ``region``
    the user pointed at (:mod:`.pick_view`)."""
    scene = catalogue.scene(product.id)
    if choice is not None and choice.kind == "dye" and part is not None \
            and product.kind == "gltf" and pick_applies(scene, part):
        return pick_glb(catalogue, product, choice, part, PICK_VARIANT, base, region=region)
    if choice is not None and choice.kind == "dye" and part is not None \
            and product.kind == "gltf" and part_key(part) is not None:
        made = pick_factor_glb(catalogue, product, choice, part, PICK_VARIANT, base)
        if made is not None:  # a factor part: the product flow's factor stage
            return made
    colourways = _scene_colourways(scene) if product.kind == "scene" else []
    if choice is not None and choice.kind == "dye" and part is not None:
        # a colour text as it is (the visitor's own CIELAB, D65, 10°, or sRGB), a dye as its
        # CIELAB
        target = choice.key if choice.dye is None else _lab_text(choice.dye)
        # Keys: a glTF part by its name in the file (after the product's group), a scene object.
        keys = [o.split("/", 1)[1] if product.kind == "gltf" else o for o in part.objects]
        colourways.append({"name": PICK_VARIANT, "materials": {k: target for k in keys}})
    if not colourways:
        data = _plain_glb(product, scene)
        return data, list(product.variants)
    source = scene if product.kind == "scene" else product.path
    result = build_colourways_glb(source, colourways)
    return result.glb, list(result.variants)
