"""A colourway × illuminant grid of physical renders: where the time goes, the old way (every cell
translated and loaded afresh) against one :class:`~showroom.render.mitsuba.session.MitsubaSession`
(one load; colourway textures and light spectra written through ``mi.traverse``), in one run.

Each product (the generated cushion; the real MaterialsVariantsShoe where ../shared/data has it)
is dressed in 2 colourways (the 2-D mapping of its texture, made once before the timing) and
rendered under D65, A and FL11 as ``showroom product`` does: per cell the scene edit, the
translation (``build``), ``load`` (or the session's update, with the spectral upsampling of a new
texture in ``upsample``), ``mi.render`` split by Dr.Jit's kernel history into ``compile`` and
``sampling`` (the rest: Mitsuba's own tracing, the film's development included), a second seed for
the noise floor (``--seeds 2``, the product's default) and the EXR + PNG writes.  The figure of
merit is ``grid_total / Σ sampling``: 1 would be nothing but Mitsuba's sampling.

The session runs first, so that it pays the kernel's compilation and the old way finds it in
Dr.Jit's cache: the comparison leans towards the old way.  Other agents share these 2 cores: the
load average is printed.

Run: .venv/bin/python benchmarks/bench_render_grid.py [--size 128] [--spp 16] [--seeds 2]
     [--products cushion,shoe] [--results NAME]   (writes benchmarks/results/NAME.json,
     default render_grid)
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from common import bench_parser, load_average, shared, write_results
from showroom.io.spectrum_syntax import scene_under

COLOURWAYS = ["navy=lab:25,2,-25", "sage=#8fa382"]
ILLUMINANTS = ["D65", "A", "FL11"]
PHASES = ("scene", "build", "load", "upsample", "compile", "sampling", "convert", "write")
SHOE = ("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")


def prepare(product, size: int, folder: Path):
    """The product on the stage and its colourways' textures (not timed: the 2-D mapping)."""
    from showroom.pipeline.load import cache_root, load_product, parse_colourways
    from showroom.pipeline.colourways import recolour_textures
    from showroom.texture.mapping import validate_method

    setup = load_product(product, cache_root(), aspect=1.0)
    method = validate_method(None).name
    textures = recolour_textures(setup, parse_colourways(COLOURWAYS), method, folder)
    return setup, textures


def run_grid(setup, textures, size: int, spp: int, seeds: int, folder: Path, *,
             session: bool) -> dict:
    """Render every cell; per-phase seconds summed over the grid, and the wall time."""
    from showroom.pipeline.colourways import scene_for
    from showroom.render.backends import render_scene
    from showroom.render.mitsuba.render import xyz_to_outputs
    from showroom.render.mitsuba.session import MitsubaSession
    from showroom.validate.scene_white import scene_light

    sess = MitsubaSession() if session else None
    forget_caches()  # each way pays the decoding of the product's textures
    phases = dict.fromkeys(PHASES, 0.0)
    cells = []
    t_all = time.perf_counter()
    for cw, info in textures.items():
        for ill in ILLUMINANTS:
            if not session:
                forget_caches(files=False)  # the old way translated every material every cell
            t = time.perf_counter()
            scene = scene_under(scene_for(setup, info["_path"], cw, None, info).with_render(
                width=size, height=size, spp=spp, seed=0), ill)
            white = scene_light(scene).white_xy
            phases["scene"] += time.perf_counter() - t
            r = render_scene(scene, progress=False, more_seeds=tuple(range(1, seeds)),
                               session=sess)
            tm = r.timings
            up = float(r.extra.get("upsample_s", 0.0))
            phases["build"] += tm["build"]
            phases["load"] += tm["load"] - up
            phases["upsample"] += up
            phases["compile"] += tm["compile"]
            phases["sampling"] += tm["render"] - tm["compile"]
            phases["convert"] += tm["convert"]
            t = time.perf_counter()
            stem = f"{'after' if session else 'before'}_{cw}_{ill}"
            xyz_to_outputs(r.xyz, folder / f"{stem}.exr", folder / f"{stem}.png",
                           illuminant_xy=white)
            phases["write"] += time.perf_counter() - t
            cells.append({"colourway": cw, "illuminant": ill, "load": r.extra["load"],
                          "render_s": round(tm["render"], 3),
                          "compile_s": round(tm["compile"], 3)})
    total = time.perf_counter() - t_all
    out = {"grid_total_s": total, "phases_s": phases,
           "ratio_total_to_sampling": total / phases["sampling"], "cells": cells}
    if sess is not None:
        out["session"] = {k: v for k, v in sess.stats.items() if k != "reload_reasons"}
        sess.close()
    return out


def forget_caches(files: bool = True) -> None:
    """Drop the translation's kept materials, normal maps and upsampled textures (and, with
    ``files``, the decoded texture files)."""
    from showroom.render.mitsuba import materials as mitsuba_materials
    from showroom.render.mitsuba import session as mitsuba_session

    mitsuba_materials.forget_materials(files=files)
    mitsuba_session.forget_upsampled()


def upsampling_alone(setup) -> float:
    """Seconds Mitsuba takes to upsample the part's texture once (what every fresh load pays for
    it, inside ``load``): a bitmap plugin of its pixels, loaded alone."""
    import mitsuba as mi
    import numpy as np

    from showroom.io.images import read_image
    from showroom.render.mitsuba.variants import select_variant

    select_variant(None)
    lin = np.ascontiguousarray(read_image(setup.texture.path).linear_rgb(), dtype=np.float32)
    t = time.perf_counter()
    tex = mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(lin), "raw": False})
    mi.traverse(tex)["data"].numpy()
    return time.perf_counter() - t


def main() -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--seeds", type=int, default=2, help="renders per cell (2: the noise floor)")
    ap.add_argument("--products", default="cushion,shoe")
    ap.add_argument("--results", default="render_grid",
                    help="benchmarks/results/NAME.json (default render_grid)")
    args = ap.parse_args()
    figures = {"size": args.size, "spp": args.spp, "seeds": args.seeds,
               "colourways": [c.split("=")[0] for c in COLOURWAYS], "illuminants": ILLUMINANTS,
               "load_average_start": load_average(), "products": {}}
    print(f"grid 2 colourways x 3 illuminants, {args.size}x{args.size}, {args.spp} spp, "
          f"{args.seeds} seed(s) per cell; load {load_average()}")
    from showroom.render.mitsuba.scene import register_scene_plugins
    from showroom.render.mitsuba.variants import select_variant

    t = time.perf_counter()  # once per process, in neither grid: Mitsuba's import, the variant
    figures["variant"] = select_variant(None)
    register_scene_plugins()
    figures["setup_s"] = time.perf_counter() - t
    for name in args.products.split(","):
        product = name
        if name == "shoe":
            product = shared(*SHOE)
            if product is None:
                print("shoe: ../shared/data absent, skipped")
                continue
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            setup, textures = prepare(product, args.size, folder / "textures")
            after = run_grid(setup, textures, args.size, args.spp, args.seeds, folder,
                             session=True)
            before = run_grid(setup, textures, args.size, args.spp, args.seeds, folder,
                              session=False)
            up = upsampling_alone(setup)
        entry = {"before": before, "after": after, "upsample_one_texture_s": up,
                 "speedup_grid": before["grid_total_s"] / after["grid_total_s"]}
        figures["products"][name] = entry
        print(f"\n{name}: texture {Path(setup.texture.path).name}, Mitsuba upsamples it in "
              f"{up:.2f} s per load")
        print(f"  {'phase':<10s} {'before s':>9s} {'after s':>9s}")
        for k in PHASES:
            print(f"  {k:<10s} {before['phases_s'][k]:9.2f} {after['phases_s'][k]:9.2f}")
        print(f"  {'total':<10s} {before['grid_total_s']:9.2f} {after['grid_total_s']:9.2f}")
        print(f"  grid_total / sum(sampling): before {before['ratio_total_to_sampling']:.2f}, "
              f"after {after['ratio_total_to_sampling']:.2f} (goal <= 1.2); grid "
              f"{entry['speedup_grid']:.2f}x faster; session {after.get('session')}")
    write_results(args.results, {**figures, "load_average_end": load_average()}, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
