"""``showroom export SCENE|GLB --colourways FILE -o product.glb``: colourways as glTF variants.

Each colourway becomes a KHR_materials_variants variant with recoloured base-colour textures
(2-D fabric mapping, §6.3) or base colour factors, and sheen (KHR_materials_sheen); the file
format is described in :mod:`showroom.io.gltf.export`.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..io.gltf.colourways import load_colourways
from ..io.gltf.export import build_colourways_glb
from .common import add_json_argument, add_mapping_method_argument, check_output, print_json

log = logging.getLogger("showroom")


DESCRIPTION = """
Export a scene (TOML) or a glTF/GLB product with colourways as KHR_materials_variants variants:
base-colour textures recoloured by the 2-D mapping, base colour factors and sheen set from each
colourway's targets.
"""


def add_arguments(p) -> None:
    p.add_argument("source", metavar="SCENE|GLB", help="a scene file (.toml) or glTF (.glb/.gltf)")
    p.add_argument("--colourways", "-c", required=True, metavar="FILE",
                   help="colourways file (TOML or JSON): [[colourways]] name, base_variant, "
                   "materials = { MATERIAL = TARGET | { target, sheen, sheen_roughness } }")
    p.add_argument("-o", "--output", required=True, help="output .glb file")
    add_mapping_method_argument(p)
    p.add_argument("--assets", metavar="DIR",
                   help="generated-assets folder of a scene (default: the scene's [assets])")
    p.add_argument("--mask", metavar="MASK", help="recolour only this region of each "
                   "base-colour texture (a texture-space image of the texture's size; white = "
                   "recolour): an atlas holds more than the fabric")
    add_json_argument(p)


def run(args) -> int:

    out = Path(args.output)
    if out.suffix.lower() != ".glb":
        raise InputError("the output must be a .glb file", out)
    check_output(out, [args.source, args.colourways])
    if out.is_dir():
        raise InputError("is a folder; give a .glb file name", out)
    colourways = load_colourways(args.colourways)
    result = build_colourways_glb(args.source, colourways, method=args.method, mask=args.mask,
                                  assets_dir=args.assets)
    result.write(out, [args.source, args.colourways])
    report: dict[str, Any] = {**result.report, "output": str(out)}
    for note in report["notes"]:
        log.warning("%s", note)
    if args.json:
        print_json(report)
    else:
        made = sum(len(c["materials"]) for c in report["colourways"])
        print(f"{args.source} -> {out}: {len(report['new_variants'])} colourway(s) added "
              f"({', '.join(report['new_variants'])}), {made} material(s), "
              f"{len(report['variants'])} variant(s) in all, {report['bytes']} bytes")
    return 0
