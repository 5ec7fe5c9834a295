"""``showroom preview SCENE -o OUT.png``: a real-time pyrender preview (not colorimetric)."""

from __future__ import annotations

import logging
import time
from pathlib import Path

from ..errors import InputError
from ..io.spectrum_syntax import scene_under
from ..pipeline.load import load_render_source
from ..render.preview import (
    DEFAULT_COLOUR_MODE,
    Preview,
    PreviewUnavailable,
    configure_environment,
    have_display,
    open_viewer,
    write_preview_png,
)
from ..render.preview.colour import PREVIEW_NOTE
from .common import add_json_argument, check_output, parse_size, print_json

log = logging.getLogger("showroom")

DESCRIPTION = f"""
Render a scene file with pyrender (OpenGL; headless through EGL) to an sRGB PNG, or open an
interactive window where a display exists. A {PREVIEW_NOTE}.
"""


def add_arguments(p) -> None:
    p.add_argument("scene", metavar="SCENE", help="scene file (TOML), e.g. showroom/scenes/living-room.toml, or a GLB/glTF "
                   "product (put on the studio stage, the camera framed on it)")
    p.add_argument("-o", "--output", help="output PNG (required unless --interactive)")
    p.add_argument("--illuminant", metavar="NAME", help="light every lamp with this "
                   "illuminant, keeping intensities: a CIE name (A, D65, FL11, LED-B3, ...) or an "
                   "SPD file (one: a preview is one picture)")
    p.add_argument("--size", metavar="WxH", help="WxH in pixels (default: the scene's render size)")
    p.add_argument("--colourway", help="apply a colourway of the scene file (for a GLB/glTF "
                   "product: one of its KHR_materials_variants variants)")
    p.add_argument("--interactive", action="store_true",
                   help="open pyrender's viewer window (needs a display)")
    p.add_argument("--colour", default=None, metavar="MODE",
                   help="colour handling: exact (default), gamma or raw (pyrender uncorrected)")
    p.add_argument("--shadows", action="store_true", help="pyrender shadow maps (hard, slower)")
    p.add_argument("--no-normal-maps", action="store_true", help="skip the weaves' normal maps")
    p.add_argument("--samples", type=int, default=4, help="multisampling: 0, 2, 4 or 8 (default 4)")
    p.add_argument("--exposure", type=float, default=1.0, help="scale every light (default 1)")
    add_json_argument(p)



def _scene(args):

    size = parse_size(args.size) if args.size else None
    scene, _ = load_render_source(args.scene, colourway=args.colourway, size=size)
    if args.illuminant:
        scene = scene_under(scene, args.illuminant, base_dir=Path.cwd())
    if args.size:
        scene = scene.with_size(*parse_size(args.size))
    return scene


def run(args) -> int:

    colour = args.colour or DEFAULT_COLOUR_MODE
    if args.interactive:
        if not have_display():  # before any work: the one line the user needs
            raise PreviewUnavailable("no display for --interactive (DISPLAY is not set); "
                                     "use -o OUT.png for a headless preview")
        configure_environment(interactive=True)
        scene = _scene(args)
        open_viewer(scene, colour=colour, shadows=args.shadows,
                    normal_maps=not args.no_normal_maps, samples=args.samples,
                    exposure=args.exposure)
        return 0
    if not args.output:
        raise InputError("give -o OUT.png (or --interactive where a display exists)")

    out = check_output(args.output, [args.scene])
    if out.suffix.lower() != ".png":
        raise InputError("a preview is written as PNG; give -o NAME.png", out)
    configure_environment(interactive=False)
    if args.size:
        parse_size(args.size)  # a bad size fails before the scene loads
    scene = _scene(args)

    t0 = time.perf_counter()
    with Preview(scene, colour=colour, shadows=args.shadows, normal_maps=not args.no_normal_maps,
                 samples=args.samples, exposure=args.exposure) as preview:
        t1 = time.perf_counter()
        image = preview.render()
        t2 = time.perf_counter()
        info = preview.info()
    write_preview_png(out, image, info)
    info.update(scene=str(args.scene), output=str(out), build_s=round(t1 - t0, 3),
                frame_s=round(t2 - t1, 3), colourway=scene.colourway)
    for note in info["notes"]:
        log.info("%s", note)
    if args.json:
        print_json(info)
    else:
        w, h = info["size"]
        print(f"{args.scene} -> {out}: {w}x{h} preview (pyrender, colour mode {info['colour_mode']}"
              f", materials under {info['reference_illuminant']}) in {t2 - t0:.2f} s")
        print(f"note: {info['note']}")
        print(f"note: {info['error_note']}")
        if info["materials_clipped_to_srgb"]:
            print("note: outside the sRGB gamut under this light, clipped: "
                  + ", ".join(info["materials_clipped_to_srgb"]))
    return 0
