"""Mitsuba back-end speed: LLVM against scalar, and the dye texture against a plain bitmap.

a. ``llvm_ad_spectral`` against ``scalar_spectral`` on Mitsuba's Cornell box (``mi.cornell_box()``,
   path tracer, max depth 8) at 128×128 and a few spp: samples per second and the ratio, warm
   (best of interleaved rounds) and for the first render (which includes LLVM's JIT compilation,
   unless Dr.Jit's kernel cache in ~/.drjit already holds the kernel).
b. The ``showroom_dye`` Python texture (α bitmap × tabulated reflectance, evaluated at the ray's
   wavelengths) against Mitsuba's native RGB ``bitmap`` texture (spectrally upsampled) of the same
   size on the Cornell box's white surfaces, in the LLVM variant; also the dye without α and a
   native ``regular`` spectrum.  Paths of fixed length (depth 4, no Russian roulette), so that the
   albedo does not change the work; times are the best of three interleaved warm renders.

Ratios are measured in one run on one machine.  Run: .venv/bin/python benchmarks/bench_render.py
[--json FILE] [--size 128] [--spp 16]
"""

from __future__ import annotations

import sys
import time

import numpy as np
from common import bench_parser, write_results

from showroom.render.mitsuba.dye import dye_texture_dict
from showroom.render.mitsuba.render import load_scene
from showroom.render.mitsuba.variants import available_variants, select_variant
from showroom.render.mitsuba.spectra import reflectance_dict


def cornell(size: int, spp: int, white_reflectance=None, fixed_depth=None) -> dict:
    """Mitsuba's Cornell box; ``fixed_depth`` turns Russian roulette off so that every path has
    the same length whatever the albedo (a fair cost comparison between textures)."""
    import mitsuba as mi

    scene = mi.cornell_box()
    if fixed_depth is not None:
        scene["integrator"] = {"type": "path", "max_depth": fixed_depth, "rr_depth": 10_000}
    scene["sensor"]["film"]["width"] = scene["sensor"]["film"]["height"] = size
    scene["sensor"]["sampler"] = {"type": "independent", "sample_count": spp}
    if white_reflectance is not None:
        scene["white"] = {"type": "diffuse", "reflectance": white_reflectance}
    return scene


def speedup(size: int, spp: int, rounds: int = 2) -> dict:
    import mitsuba as mi

    variants = ("scalar_spectral", "llvm_ad_spectral")
    samples = size * size * spp
    scenes, first, warm = {}, {}, {v: float("inf") for v in variants}
    for v in variants:
        select_variant(v)
        scenes[v] = load_scene(cornell(size, spp))
        t = time.perf_counter()
        np.asarray(mi.render(scenes[v], spp=spp, seed=0))
        first[v] = time.perf_counter() - t
    # Interleaved rounds (switching variants is cheap once both are loaded).
    for _ in range(rounds):
        for v in variants:
            select_variant(v)
            t = time.perf_counter()
            np.asarray(mi.render(scenes[v], spp=spp, seed=1))
            warm[v] = min(warm[v], time.perf_counter() - t)
    out = {
        v: {"first_s": first[v], "warm_s": warm[v], "Msamples_per_s": samples / warm[v] / 1e6}
        for v in variants
    }
    out["llvm_over_scalar_warm"] = warm["scalar_spectral"] / warm["llvm_ad_spectral"]
    out["llvm_over_scalar_first"] = first["scalar_spectral"] / first["llvm_ad_spectral"]
    return out


def texture_cost(size: int, spp: int, tex: int = 256) -> dict:
    import colour

    select_variant("llvm_ad_spectral")
    rng = np.random.default_rng(1)
    rgb = (0.2 + 0.6 * rng.random((tex, tex, 3))).astype(np.float32)
    alpha = (0.5 + 0.5 * rng.random((tex, tex))).astype(np.float32)
    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["yellow"]
    cases = {
        "bitmap (RGB, upsampled)": {"type": "bitmap", "bitmap": rgb, "filter_type": "bilinear"},
        "showroom_dye (alpha bitmap)": dye_texture_dict(sd.wavelengths, sd.values, alpha),
        "showroom_dye (no alpha)": dye_texture_dict(sd.wavelengths, sd.values),
        "regular spectrum (native)": reflectance_dict(sd),
    }
    import mitsuba as mi

    scenes = {name: load_scene(cornell(size, spp, t, fixed_depth=4)) for name, t in cases.items()}
    out = {name: float("inf") for name in cases}
    for name, scene in scenes.items():  # warm-up: JIT compilation
        np.asarray(mi.render(scene, spp=spp, seed=0))
    # Interleaved rounds, so that a busy neighbour on the machine slows every case alike.
    for _ in range(3):
        for name, scene in scenes.items():
            t = time.perf_counter()
            np.asarray(mi.render(scene, spp=spp, seed=1))
            out[name] = min(out[name], time.perf_counter() - t)
    base = out["bitmap (RGB, upsampled)"]
    return {"seconds": out, "ratio_to_bitmap": {k: v / base for k, v in out.items()}}


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args(argv)
    have = available_variants()
    if "llvm_ad_spectral" not in have or "scalar_spectral" not in have:
        print(f"needs llvm_ad_spectral and scalar_spectral; available: {have}", file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    a = speedup(args.size, args.spp)
    print(f"a. Cornell box {args.size}x{args.size}, {args.spp} spp, path tracer (depth 8)")
    for v in ("scalar_spectral", "llvm_ad_spectral"):
        r = a[v]
        print(f"   {v:<18s} first {r['first_s']:6.2f} s   warm {r['warm_s']:6.3f} s   "
              f"{r['Msamples_per_s']:6.2f} Msamples/s")
    print(f"   LLVM / scalar speed-up: {a['llvm_over_scalar_warm']:.2f}x warm, "
          f"{a['llvm_over_scalar_first']:.2f}x including LLVM's JIT compilation")
    b = texture_cost(args.size, 4 * args.spp)
    print(f"b. texture cost on the Cornell box's white surfaces, llvm_ad_spectral, "
          f"{4 * args.spp} spp, fixed depth 4 (best warm render)")
    for name, sec in b["seconds"].items():
        print(f"   {name:<28s} {sec:6.3f} s   {b['ratio_to_bitmap'][name]:5.2f}x the bitmap")
    print(f"total {time.perf_counter() - t0:.1f} s")
    write_results("render", {"speedup": a, "texture": b, "size": args.size, "spp": args.spp},
                  also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
