"""The product run's region check on the real shoe: :func:`showroom.region.measure.region_change`
through the fused CIEDE2000 kernel (:mod:`showroom.kernels.ciede2000`) against the same function
through colour-science (``texel_de00(fused=False)``, the route it took before), in one process,
on the shoe's 2048² base-colour textures (../shared/data/materials-variants-shoe).

Cases: Beach recoloured navy (``lab:25,2,-25``, the project's default mapping) inside the knit
(the texels the shoe's own colourways change, ``shoe_cases.truth_mask``), the check a product
run makes; and Beach against Midnight, a whole colourway of the product's own.  Per case: the
best wall time of each route, their ratio, the largest difference of any texel's ΔE00 and of the
report's numbers between the routes (the fused route's first call, and a further colourway
against the same region, whose colour clusters ``colour_cluster_count`` keeps); and the ΔE00 step alone (``texel_de00``) each way, with the
distinct changed pairs the kernel computes (it de-duplicates them in one pass: a hash table of
each first colour and the pair it came in; ``np.unique`` of the two textures' RGB packed into 48
bits before, and still for a colour recoloured more than one way).  Before it de-duplicated, the kernel over every changed texel
took 1.02 s and 1.77 s for the two cases where ``np.unique`` of their pairs took 0.21 s and
0.38 s (load average 8.7, same process).

    .venv/bin/python benchmarks/bench_region_check.py [--repeat 3]
"""

from __future__ import annotations

import sys
from functools import partial

import numpy as np
from common import bench_parser, best_of, load_average, shared, write_results
from shoe_cases import truth_mask


def main(argv=None) -> int:
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--repeat", type=int, default=3, help="timed calls per route (best kept)")
    args = ap.parse_args(argv)
    folder = shared("materials-variants-shoe", "glTF")
    if folder is None:
        print("real data not present: ../shared/data/materials-variants-shoe", file=sys.stderr)
        return 2
    from showroom.io.images import read_image
    from showroom.io.targets import parse_target
    from showroom.region import measure
    from showroom.texture.engine import recolour_image

    truth = truth_mask(folder)
    beach = read_image(folder / "diffuseBeach.jpg")
    navy, _ = recolour_image(beach, parse_target("lab:25,2,-25"), mask=truth)
    original = np.asarray(beach.encoded_rgb(), np.float64)
    cases = [("Beach recoloured navy in the knit", navy.encoded_rgb()),
             ("Beach against Midnight", read_image(folder / "diffuseMidnight.jpg").encoded_rgb())]
    fused = measure.texel_de00
    rows = []
    print(f"load average {load_average()}")
    for name, other in cases:
        new = np.asarray(other, np.float64)
        flat_a, flat_b = original.reshape(-1, 3), new.reshape(-1, 3)
        fused(flat_a, flat_b)  # the kernel loaded from numba's cache (or compiled) once
        def cold():  # a first colourway: no memory of the region's colour clusters
            measure.forget_colour_clusters()
            return measure.region_change(original, new, truth)

        t_first = best_of(cold, args.repeat)
        r_new = measure.region_change(original, new, truth)
        t_new = best_of(lambda: measure.region_change(original, new, truth), args.repeat)
        measure.texel_de00 = partial(fused, fused=False)
        try:
            t_old = best_of(cold, args.repeat)
            r_old = measure.region_change(original, new, truth)
        finally:
            measure.texel_de00 = fused
        de_new = fused(flat_a, flat_b)
        de_old = fused(flat_a, flat_b, fused=False)
        numbers = [k for k, v in r_old.__dict__.items() if isinstance(v, (int, float))
                   and v is not None]
        report_diff = max(abs(float(getattr(r_new, k)) - float(getattr(r_old, k)))
                          for k in numbers)
        t_kernel = best_of(lambda: fused(flat_a, flat_b), args.repeat)
        t_kernel_old = best_of(lambda: fused(flat_a, flat_b, fused=False), args.repeat)
        differ = np.any(flat_a != flat_b, axis=-1)
        codes = np.rint(np.concatenate([flat_a[differ], flat_b[differ]], 1) * 255)
        distinct = int(np.unique(codes.astype(np.int64) @ (256 ** np.arange(6)), axis=0).size)
        row = {"case": name, "texels": int(differ.size), "changed_texels": int(differ.sum()),
               "distinct_changed_pairs": distinct, "old_s": t_old, "new_first_s": t_first,
               "new_s": t_new, "speedup_first": t_old / t_first, "speedup": t_old / t_new, "de00_fused_s": t_kernel, "de00_colour_science_s": t_kernel_old,
               "max_texel_de00_diff": float(np.abs(de_new - de_old).max()),
               "max_texel_de00_rel_diff": float((np.abs(de_new - de_old)
                                                 / np.maximum(de_old, 1e-300)).max()),
               "max_report_diff": report_diff, "warnings_equal": r_new.warnings == r_old.warnings,
               "changed_outside": r_new.changed_outside, "outside_p99_de00": r_new.outside_p99_de00}
        rows.append(row)
        print(f"{name}: {row['changed_texels']} of {row['texels']} texels changed "
              f"({distinct} distinct pairs); region_change colour-science {t_old:.2f} s, fused "
              f"{t_first:.2f} s ({row['speedup_first']:.1f}x), a further colourway against the "
              f"same region {t_new:.2f} s ({row['speedup']:.1f}x); the ΔE00 step alone {t_kernel_old:.2f} s -> "
              f"{t_kernel:.3f} s ({t_kernel_old / t_kernel:.0f}x); largest ΔE00 "
              f"difference {row['max_texel_de00_diff']:.2e} "
              f"(relative {row['max_texel_de00_rel_diff']:.2e}), of the report {report_diff:.2e}")
    write_results("region_check", {"load_average": load_average(), "repeat": args.repeat,
                                   "cases": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
