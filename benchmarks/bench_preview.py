"""pyrender preview speed and colour (docs/architecture.md §Rendering): the living room at 1280×720.

a. Frames per second of ``showroom/scenes/living-room.toml`` (79k triangles, five woven fabrics with α and
   normal maps, sheen, traced visibility, two area lights as spots, ambient fill) in the
   preview's settings, and the latency from a colour change (the sofa's dye replaced) to the
   new frame in hand as a numpy array; goal ≤ 150 ms here.  Two paths: :meth:`Preview.recolour`
   (the default: the sofa's layer frames weighted in linear light on its pixels,
   :mod:`showroom.render.preview.update`; its largest difference from a new GPU frame of the same
   state is reported, and the one-off cost of the layers, five to seven frames, beside it) and
   :meth:`Preview.set_dye` + :meth:`Preview.render` (a uniform changed, a new GPU frame, no
   rebuild).  Where a frame's time goes: a profile of two frames (pyrender's draw loop, whose GL
   calls block on the software rasteriser's queue, the wait for the rest of it and the
   read-back, the CPU's sRGB encoding).  Baseline in the same run: a frame of the same size and settings with the same
   lights and no objects (clear, resolve and read-back: the floor of any frame), so the ratios
   travel between machines.  Rounds interleave the measurements; each figure is the median
   over rounds.
b. The preview's colour error against Mitsuba on the diffuse patch board
   (:func:`~showroom.render.preview.accuracy.measure_preview_error`, ColorChecker under D65), per
   colour mode, beside the 8-bit sRGB floor.
c. On real scenes: CIEDE2000 between the mean colour of each object in the preview and in a
   Mitsuba render (pixels where the preview's segmentation says the object is, eroded by 2 px):
   the swatch board (320×320: woven α and normal maps, head-on) and the living room (320×180:
   how the light approximations, missing interreflection and shadows show on fabrics).

Run: .venv/bin/python benchmarks/bench_preview.py [--json FILE] [--rounds 8] [--size 1280x720]
[--no-colour] [--no-compare]
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from common import bench_parser, write_results

from showroom.render.preview import Preview, configure_environment
from showroom.io.meshes import load_mesh

ROOT = Path(__file__).resolve().parents[1]
LIVING_ROOM = ROOT / "showroom" / "scenes" / "living-room.toml"
SWATCH_BOARD = ROOT / "showroom" / "scenes" / "swatch-board.toml"
SETTINGS = {
    "default (normal maps, 4x MSAA)": {},
    "fast (no normal maps, no MSAA)": {"normal_maps": False, "samples": 0},
    "default + shadow maps": {"shadows": True},
}


def frame_profile(preview, frames: int = 2) -> dict:
    """Where a frame's time goes (cProfile over ``frames`` frames): pyrender's draw loop (its
    scene traversal, program binding and uniform uploads in Python, and the GL calls, which
    block while the software rasteriser's queue is full), the wait for the rest of the
    rasterising and the read-back at the framebuffer read, and the CPU's sRGB encoding."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.enable()
    for _ in range(frames):
        preview.render()
    prof.disable()
    stats = pstats.Stats(prof).stats
    def cum(name):
        return sum(v[3] for k, v in stats.items() if k[2] == name)
    total = max(v[3] for k, v in stats.items() if k[2] == "render") / frames  # the outermost
    read = cum("_read_main_framebuffer") / frames
    forward = cum("_forward_pass") / frames
    encode = cum("encode_pixels") / frames
    return {"frame_s": round(total, 4), "framebuffer_wait_and_readback_s": round(read, 4),
            "draw_loop_s": round(forward - read, 4), "srgb_encode_s": round(encode, 4),
            "other_s": round(total - forward - encode, 4)}


def speed(scene, width: int, height: int, rounds: int, settings: dict) -> dict:
    from showroom.io.spectrum_syntax import reflectance_spectrum

    dyes = [reflectance_spectrum(t) for t in ("colorchecker:red", "colorchecker:blue sky",
                                              "lab:32,4,-32", "colorchecker:black 2 (1.5 D)",
                                              "colorchecker:yellow")]
    empty_scene = replace(scene, objects=())
    t = time.perf_counter()
    room = Preview(scene, width, height, **settings)
    build = time.perf_counter() - t
    empty = Preview(empty_scene, width, height, **settings)
    try:
        t = time.perf_counter()
        first = room.render()
        first_s = time.perf_counter() - t
        empty.render()
        mask = room.object_mask("sofa")
        t = time.perf_counter()
        room.prepare_recolour("sofa-twill")  # the sofa's layer frames, once per view
        layers_s = time.perf_counter() - t
        profile = frame_profile(room)
        frame, change, quick, blank, changed, diff, fell_back = [], [], [], [], [], [], 0
        for k in range(rounds):
            t = time.perf_counter()
            room.render()
            frame.append(time.perf_counter() - t)
            t = time.perf_counter()
            room.set_dye("sofa-twill", dyes[k % len(dyes)])
            img = room.render()
            change.append(time.perf_counter() - t)
            changed.append(float(np.abs(img[mask].astype(int) - first[mask]).mean()))
            t = time.perf_counter()
            fast = room.recolour("sofa-twill", dyes[(k + 1) % len(dyes)])
            quick.append(time.perf_counter() - t)
            fell_back += room.recolour_fell_back
            diff.append(np.abs(fast.astype(int) - room.render()))
            t = time.perf_counter()
            empty.render()
            blank.append(time.perf_counter() - t)
    finally:
        room.close()
        empty.close()
    f, c, q, b = (float(np.median(x)) for x in (frame, change, quick, blank))
    d = np.max(diff, axis=0).max(axis=-1)
    return {
        "build_s": round(build, 3), "first_frame_s": round(first_s, 3),
        "frame_s": round(f, 4), "fps": round(1.0 / f, 2),
        "colour_change_latency_s": round(q, 4), "latency_goal_met": q <= 0.150,
        "colour_change_path": "Preview.recolour (image space from the layer frames)",
        "layers_once_per_view_s": round(layers_s, 3),
        "recolour_vs_frame_max_code": int(d.max()),
        "recolour_fell_back_rounds": int(fell_back),
        "recolour_vs_frame_pixels_over_1": int(np.count_nonzero(d > 1)),
        "gpu_colour_change_latency_s": round(c, 4),
        "gpu_change_over_recolour": round(c / q, 1),
        "empty_frame_s": round(b, 4),
        "frame_over_empty": round(f / b, 2), "gpu_change_over_empty": round(c / b, 2),
        "recolour_over_empty": round(q / b, 3),
        "sofa_pixels_changed_mean_code": round(float(np.mean(changed)), 1),
        "frame_profile": profile,
    }


def compare_with_mitsuba(scene, width: int = 320, height: int = 180, spp: int = 64) -> dict:
    from scipy.ndimage import binary_erosion

    from showroom.colour.spaces import XYZ_to_Lab, linear_srgb_to_XYZ
    from showroom.colour.difference import delta_E
    from showroom.render.backends import render_scene
    from showroom.render.preview.colour import srgb8_to_linear

    scene = scene.with_size(width, height)
    ref = render_scene(scene, spp=spp, progress=False)
    with Preview(scene) as p:
        img = p.render()
        masks = {o.name: p.object_mask(o.name) for o in scene.objects}
    xyz_p = linear_srgb_to_XYZ(srgb8_to_linear(img))
    out = {}
    for name, mask in masks.items():
        m = binary_erosion(mask, iterations=2)
        if m.sum() < 20:
            continue
        a, b = XYZ_to_Lab(xyz_p[m].mean(0)), XYZ_to_Lab(ref.xyz[m].mean(0))
        out[name] = {"dE00": round(float(delta_E(a, b, "CIE 2000")), 2),
                     "Y_preview": round(float(xyz_p[m][:, 1].mean()), 3),
                     "Y_mitsuba": round(float(ref.xyz[m][:, 1].mean()), 3), "pixels": int(m.sum())}
    return {"size": [width, height], "spp": ref.spp, "variant": ref.variant, "objects": out}


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--no-colour", action="store_true", help="skip the patch-board ΔE00")
    ap.add_argument("--no-compare", action="store_true", help="skip the Mitsuba comparison")
    args = ap.parse_args(argv)
    configure_environment()
    from showroom.io.scene_toml import load_scene

    w, h = (int(v) for v in args.size.lower().split("x"))
    scene = load_scene(LIVING_ROOM)
    tris = sum(len(load_mesh(o.mesh).faces) for o in scene.objects)
    results: dict = {"scene": "living-room", "size": [w, h], "triangles": tris,
                     "rounds": args.rounds, "speed": {}}
    print(f"living room, {w}x{h}, {tris} triangles, median of {args.rounds} interleaved rounds")
    for label, settings in SETTINGS.items():
        r = speed(scene, w, h, args.rounds, settings)
        results["speed"][label] = r
        pf = r["frame_profile"]
        print(f"  {label}: {r['fps']:.1f} fps ({1000 * r['frame_s']:.0f} ms, "
              f"{r['frame_over_empty']:.1f}x an empty frame of {1000 * r['empty_frame_s']:.0f} ms)"
              f"; colour change -> frame {1000 * r['colour_change_latency_s']:.1f} ms by "
              f"recolour ({r['recolour_over_empty']:.3f}x empty; goal 150 ms "
              f"{'met' if r['latency_goal_met'] else 'missed'}; vs a new frame max "
              f"{r['recolour_vs_frame_max_code']} code values, "
              f"{r['recolour_vs_frame_pixels_over_1']} pixels over 1; "
              f"{r['recolour_fell_back_rounds']} rounds fell back to a frame; layers once "
              f"{r['layers_once_per_view_s']:.1f} s); by a new GPU frame "
              f"{1000 * r['gpu_colour_change_latency_s']:.0f} ms "
              f"({r['gpu_change_over_recolour']}x recolour); first frame "
              f"{r['first_frame_s']:.2f} s, build {r['build_s']:.2f} s")
        print(f"    a frame: pyrender's draw loop (Python and GL calls) "
              f"{1000 * pf['draw_loop_s']:.0f} ms, wait for the rasteriser and read-back "
              f"{1000 * pf['framebuffer_wait_and_readback_s']:.0f} ms, "
              f"sRGB encode {1000 * pf['srgb_encode_s']:.0f} ms, other "
              f"{1000 * pf['other_s']:.0f} ms")
    if not args.no_colour:
        from showroom.render.preview.accuracy import measure_preview_error

        e = measure_preview_error(spp=256)
        results["colour_error"] = e
        print(f"patch board vs {e['reference']} (ΔE00 of patch means; outside sRGB: "
              f"{', '.join(e['outside_srgb']) or 'none'}):")
        for k in ("colour_science", "srgb8_floor", "exact", "gamma", "raw"):
            v = e[k]
            extra = (f", in gamut max {v['max_dE00_in_gamut']:.2f}"
                     if v.get("max_dE00_in_gamut") is not None else "")
            print(f"  {k:15s} mean {v['mean_dE00']:.2f}  max {v['max_dE00']:.2f}{extra}")
    if not args.no_compare:
        for key, sc, size in (("swatch_board", load_scene(SWATCH_BOARD), (320, 320)),
                              ("living_room", scene, (320, 180))):
            c = compare_with_mitsuba(sc, *size)
            results[f"{key}_vs_mitsuba"] = c
            de = np.array([v["dE00"] for v in c["objects"].values()])
            print(f"{key} {size[0]}x{size[1]}, per-object mean colour, preview vs Mitsuba "
                  f"{c['variant']} {c['spp']} spp: mean ΔE00 {de.mean():.2f}, median "
                  f"{np.median(de):.2f}, max {de.max():.2f}")
            for name, v in c["objects"].items():
                print(f"  {name:15s} ΔE00 {v['dE00']:5.2f}   Y {v['Y_preview']:.3f} vs "
                      f"{v['Y_mitsuba']:.3f}")
    write_results("preview", results, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
