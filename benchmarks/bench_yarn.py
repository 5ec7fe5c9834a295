"""Yarn-level renders: render cost, every mapping method against them, their texture statistics.

a. Cost: the bounce stack of each fabric × lighting (``depth + 1`` renders in two seeded halves)
   against one ordinary spectral render per dye at the same size and samples (the baseline, timed
   in this process); the noise floor (two half-sample truths, ΔE00 / √2) at 256² for a few spp,
   and the spp that reaches ≤ 0.3 ΔE00 there (the floor falls as spp^-½).
b. The method × fabric × lighting × dye-pair table: every ordered pair of
   ``crossval_yarn.YARN_DYES``, mean / p95 ΔE00 and mean ΔE*ab of every method (and the
   dichromatic transfer, lit case) against the yarn truth, with the noise floor; the same methods
   on the real shoe pair (../shared/data, the knit region of bench_mapping_quality), and the
   rankings side by side.  ``dE00_half``: the same method from one half of the samples, to show
   how much of an error is noise.
c. Statistics: W_Y, the channel-vs-ΔY slopes and the distribution of m of the renders dyed to the
   real textures' mean colours (scanner lighting, as a base-colour texture is a scan) against the
   shoe knit (Beach, Midnight) and the wicker; ``--tune`` first renders a few yarn-model variants
   and reports their distance to the real statistics.

Run: .venv/bin/python benchmarks/bench_yarn.py [--size 96] [--spp 48] [--tune] [--quick]
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from dataclasses import replace

import numpy as np

from common import bench_parser, shared, write_results
from showroom.assets import yarns
from showroom.colour.spaces import XYZ_to_Lab, XYZ_to_linear_srgb, linear_srgb_to_XYZ
from showroom.colour.encoding import srgb_decode
from showroom.validate import crossval_yarn as cy


def lab_of(lin):
    return XYZ_to_Lab(linear_srgb_to_XYZ(np.asarray(lin).reshape(-1, 3).mean(0)))


def real_textures():
    """``{name: (encoded pixels (N, 3), encoded image, mask)}`` of the real textures present."""
    from bench_mapping_quality import shoe_region

    from showroom.colour.spaces import srgb_to_Lab
    from showroom.io.images import read_image

    out = {}
    shoe = shared("materials-variants-shoe", "glTF")
    if shoe:
        enc = {k: read_image(shoe / f"diffuse{k}.jpg").encoded_rgb() for k in ("Beach", "Midnight")}
        region = shoe_region({k: srgb_to_Lab(v) for k, v in enc.items()})
        for k, v in enc.items():
            out[f"shoe knit {k}"] = (v[region], v, region)
    wicker = shared("clearcoat-wicker", "wicker_basecolor.png")
    if wicker:
        w = read_image(wicker).encoded_rgb()
        out["wicker"] = (w.reshape(-1, 3), w, None)
    return out


def matched_dye(stack, target_lab, rounds=3):
    """A dye (Lab text, recovered by Jakob 2019) whose yarn render has the mean colour
    ``target_lab``: fixed-point steps on the render's mean CIELAB."""
    from showroom.io.spectrum_syntax import reflectance_spectrum

    lab = np.asarray(target_lab, dtype=np.float64).copy()
    for _ in range(rounds):
        lab[0] = min(lab[0], 96.0)
        text = f"lab:{lab[0]:.2f},{lab[1]:.2f},{lab[2]:.2f}"
        lin = XYZ_to_linear_srgb(stack.xyz(reflectance_spectrum(text)))
        got = lab_of(lin)
        lab = lab + (np.asarray(target_lab) - got)
    return text, lin, float(np.linalg.norm(got - target_lab))


def statistics_rows(stacks, reals, lighting="scanner"):
    from showroom.colour.encoding import srgb_encode

    rows = {}
    for rname, (px, _, _) in reals.items():
        real = cy.texture_statistics(px)
        target = XYZ_to_Lab(linear_srgb_to_XYZ(srgb_decode(px).mean(0)))
        row = {"real": real, "target_lab": [float(v) for v in target], "renders": {}}
        for (fabric, light), st in stacks.items():
            if light != lighting:
                continue
            text, lin, miss = matched_dye(st, target)
            enc = srgb_encode(np.clip(lin, 0, 1))
            s = cy.texture_statistics(enc)
            s["dye"], s["mean_colour_miss_dE76"] = text, miss
            s["distance"] = distance(s, real)
            row["renders"][fabric] = s
        rows[rname] = row
    return rows


def distance(s, real):
    """How far a render's statistics are from a real texture's: relative W_Y and m-spread
    differences plus the mean absolute slope difference."""
    return float(abs(s["W_Y"] - real["W_Y"]) / real["W_Y"]
                 + abs(s["m"]["spread"] - real["m"]["spread"]) / real["m"]["spread"]
                 + np.mean([abs(s["slope"][c] - real["slope"][c]) for c in "RGB"]))


def method_rows(stacks, dyes, floor_cache):
    from showroom.texture.mapping import MAPPING_METHODS

    table = {}
    for (fabric, lighting), st in stacks.items():
        lit = lighting == "showroom"
        imgs = {d: cy.yarn_images(st, d) for d in dyes}
        for src, tgt in itertools.permutations(dyes, 2):
            x_lin = imgs[src][0]
            x_enc = cy._encoded(x_lin)[0]
            entry, _ = cy._pair_entry(x_enc, x_lin, imgs[tgt], MAPPING_METHODS, lit, cy._v_s())
            # The same mapping from one half of the samples (source and truth alike).
            half_x = imgs[src][1]
            half_y = (imgs[tgt][1], imgs[tgt][1], imgs[tgt][2])
            e_half, _ = cy._pair_entry(cy._encoded(half_x)[0], half_x, half_y, MAPPING_METHODS,
                                       lit, cy._v_s())
            for m, v in entry["methods"].items():
                v["dE00_half"] = e_half["methods"][m]["dE00"]
            entry["pair_dE76"] = float(np.linalg.norm(lab_of(x_lin) - lab_of(imgs[tgt][0])))
            table[f"{fabric}/{lighting}/{src}->{tgt}"] = entry
    return table


def ranking(rows):
    names = [m for m in next(iter(rows.values()))["methods"] if m != cy.TRANSFER]
    means = {m: float(np.mean([r["methods"][m]["dE00"] for r in rows.values()])) for m in names}
    return sorted(means, key=means.get), means


def shoe_pairs():
    from showroom.colour.spaces import srgb_to_Lab
    from showroom.io.images import read_image
    from showroom.texture.mapping import MAPPING_METHODS, map_pixels
    from showroom.validate.compare import compare_images

    shoe = shared("materials-variants-shoe", "glTF")
    if not shoe:
        return None
    from bench_mapping_quality import shoe_region

    enc = {k: read_image(shoe / f"diffuse{k}.jpg").encoded_rgb() for k in ("Beach", "Midnight")}
    region = shoe_region({k: srgb_to_Lab(v) for k, v in enc.items()})
    out = {}
    for a, b in (("Beach", "Midnight"), ("Midnight", "Beach")):
        src, dst = enc[a][region], enc[b][region]
        t_enc, t_lin = dst.mean(0), srgb_decode(dst).mean(0)
        row = {}
        for m in MAPPING_METHODS:
            mapped = np.clip(map_pixels(src, m, t_enc, t_lin), 0, 1)
            st = compare_images(dst[:, None, :], mapped[:, None, :])
            row[m] = {"dE00": st["dE00"]["mean"], "dE76": st["dE76"]["mean"],
                      "dE00_p95": st["dE00"]["p95"]}
        out[f"{a}->{b}"] = row
    return out


def noise_vs_spp(fabric, lighting, size, spp_list, model):
    from showroom.colour.encoding import srgb_encode
    from showroom.io.spectrum_syntax import reflectance_spectrum
    from showroom.validate.compare import compare_images

    sd = reflectance_spectrum(cy.YARN_DYES["madder"])
    rows = []
    for spp in spp_list:
        t = time.perf_counter()
        st = yarns.render_stack(yarns.Swatch(fabric, lighting, size, spp, model=model))
        wall = time.perf_counter() - t
        h = [srgb_encode(np.clip(XYZ_to_linear_srgb(st.xyz(sd, half=k)), 0, 1)) for k in (0, 1)]
        floor = compare_images(*h)["dE00"]["mean"] / math.sqrt(2)
        rows.append({"spp": spp, "noise_floor_dE00": floor,
                     "render_seconds": st.meta["render_seconds"], "wall_seconds": wall})
    # floor ∝ spp^-½: the spp for 0.3 ΔE00 from the highest-spp point.
    last = rows[-1]
    need = int(math.ceil(last["spp"] * (last["noise_floor_dE00"] / 0.3) ** 2))
    per_spp = last["render_seconds"] / last["spp"]
    return {"fabric": fabric, "lighting": lighting, "size": size, "rows": rows,
            "spp_for_0.3_dE00": need, "stack_seconds_at_that_spp": need * per_spp}


def tune(reals, size, spp):
    """The first-guess model, one change at a time, and the tuned default (the combination)."""
    base = yarns.UNTUNED_MODEL
    variants = {
        "first guess": base,
        "uniform fibres (albedo_spread 0)": replace(base, albedo_spread=0.0),
        "matte (specular 0)": replace(base, specular=0.0),
        "dense (12 fibres, packing 0.75)": replace(base, fibres=12, packing=0.75),
        "high twist (0.8 / 1.6)": replace(base, twist=0.8, fibre_twist=1.6),
        "strong albedo spread 0.6": replace(base, albedo_spread=0.6),
        "sheen (specular 0.12)": replace(base, specular=0.12),
        "open (yarn radius 0.4, backing gap 0.3)": replace(base, yarn_radius=0.4,
                                                          backing_gap=0.3),
        "the four helpful changes, specular 0.12": replace(yarns.DEFAULT_MODEL, specular=0.12),
        "tuned default (the four, specular 0.08)": yarns.DEFAULT_MODEL,
    }
    pairs = {"wicker": "plain", "shoe knit Beach": "jersey"}
    out = {}
    for name, model in variants.items():
        t = time.perf_counter()
        stacks = {(f, "scanner"): yarns.render_stack(yarns.Swatch(
                      f, "scanner", size, spp, model=model, half=5.0 if f == "jersey" else 3.0))
                  for f in sorted(set(pairs.values()))}
        rows = statistics_rows(stacks, {k: v for k, v in reals.items() if k in pairs})
        out[name] = {"model": model.to_dict(), "seconds": time.perf_counter() - t,
                     "distance": {r: rows[r]["renders"][f]["distance"] for r, f in pairs.items()},
                     "statistics": {r: rows[r]["renders"][f] for r, f in pairs.items()}}
        out[name]["total_distance"] = float(sum(out[name]["distance"].values()))
        print(f"  tune {name:34s} distance " + ", ".join(
            f"{r} {d:.3f}" for r, d in out[name]["distance"].items()), flush=True)
    return out


def main(argv=None):
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--spp", type=int, default=48)
    ap.add_argument("--tune", action="store_true", help="render yarn-model variants first")
    ap.add_argument("--quick", action="store_true", help="tiny renders: a smoke run")
    args = ap.parse_args(argv)
    size, spp = (24, 4) if args.quick else (args.size, args.spp)
    reals = real_textures()
    if not reals:
        print("../shared/data absent: the statistics and the shoe pair are skipped",
              file=sys.stderr)
    figures = {"size": size, "spp": spp, "model": yarns.DEFAULT_MODEL.to_dict()}
    if args.tune and reals:
        print("yarn-model variants (scanner, 64², 24 spp) against the real statistics:")
        figures["tuning"] = tune(reals, 24 if args.quick else 64, 4 if args.quick else 24)

    # a. cost
    from showroom.io.spectrum_syntax import reflectance_spectrum

    stacks, cost = {}, {}
    for fabric in yarns.FABRICS:
        for lighting in yarns.LIGHTINGS:
            half = 5.0 if fabric == "jersey" else 3.0
            t = time.perf_counter()
            st = yarns.render_stack(yarns.Swatch(fabric, lighting, size, spp, half=half))
            wall = time.perf_counter() - t
            stacks[(fabric, lighting)] = st
            t = time.perf_counter()
            for d in cy.YARN_DYES:
                st.xyz(reflectance_spectrum(cy.YARN_DYES[d]))
            per_dye = (time.perf_counter() - t) / len(cy.YARN_DYES)
            cost[f"{fabric}/{lighting}"] = {"stack_render_seconds": st.meta["render_seconds"],
                                            "renders": st.meta["renders"],
                                            "wall_seconds_this_run": wall,
                                            "seconds_per_dye_from_stack": per_dye,
                                            "bounce_shares": [float(v) for v in
                                                              st.bounce_shares()]}
            sh = st.bounce_shares()
            print(f"{fabric:7s} {lighting:8s} stack {st.meta['render_seconds']:6.1f} s "
                  f"({st.meta['renders']} renders), a dye from it {1e3 * per_dye:.0f} ms; white "
                  f"light after ≥ 2 dye interactions {100 * sh[2:].sum():.0f} %", flush=True)
    # The baseline: one ordinary spectral render of one dye, same size and samples.
    sd = reflectance_spectrum(cy.YARN_DYES["madder"])
    t = time.perf_counter()
    yarns.render_direct(yarns.Swatch("twill", "scanner", size=size, spp=spp), sd)
    direct = time.perf_counter() - t
    tw = cost["twill/scanner"]["stack_render_seconds"]
    n_dyes = len(cy.YARN_DYES)
    figures["cost"] = {
        "per_swatch": cost, "direct_spectral_render_seconds_twill_scanner": direct,
        "stack_over_direct": tw / direct,
        "break_even_dyes": tw / direct,
        f"direct_for_{n_dyes}_dyes_seconds": n_dyes * direct,
        f"stack_for_{n_dyes}_dyes_seconds": tw + n_dyes * cost["twill/scanner"][
            "seconds_per_dye_from_stack"]}
    print(f"direct spectral render of one dye: {direct:.1f} s; the stack costs "
          f"{tw / direct:.1f} direct renders and gives every dye (and the noise floor)")
    if not args.quick:
        figures["noise_256"] = noise_vs_spp("twill", "scanner", 256, [2, 4], yarns.DEFAULT_MODEL)
        nz = figures["noise_256"]
        print("256² twill scanner noise floor: " + ", ".join(
            f"{r['spp']} spp {r['noise_floor_dE00']:.2f}" for r in nz["rows"])
              + f" -> ≤ 0.3 ΔE00 needs {nz['spp_for_0.3_dE00']} spp "
              f"(≈ {nz['stack_seconds_at_that_spp'] / 60:.0f} min a stack here)")

    # b. methods
    dyes = list(cy.YARN_DYES)
    rows = method_rows(stacks, dyes, None)
    figures["pairs"] = rows
    near = {k: r for k, r in rows.items() if r["pair_dE76"] <= cy.DYE_PAIR_LIMIT}
    rank_all, means_all = ranking(rows)
    rank_near, means_near = ranking(near) if near else (None, None)
    names = list(dict.fromkeys(m for r in rows.values() for m in r["methods"]))
    per_case = {}
    for key, r in rows.items():
        fabric, lighting, _ = key.split("/")
        for m in names:
            if m in r["methods"]:
                c = per_case.setdefault(f"{fabric}/{lighting}", {}).setdefault(
                    m, {"dE00": [], "dE00_near": [], "excess_near": [], "floor": [], "half": []})
                c["dE00"].append(r["methods"][m]["dE00"])
                c["half"].append(r["methods"][m]["dE00_half"])
                c["floor"].append(r["noise_floor"]["dE00"])
                if r["pair_dE76"] <= cy.DYE_PAIR_LIMIT:
                    c["dE00_near"].append(r["methods"][m]["dE00"])
                    c["excess_near"].append(r["methods"][m]["dE00"] - r["noise_floor"]["dE00"])
    table = {case: {m: {"mean_dE00": float(np.mean(v["dE00"])),
                        "mean_dE00_near": float(np.mean(v["dE00_near"])) if v["dE00_near"] else None,
                        "max_excess_near": float(np.max(v["excess_near"])) if v["excess_near"] else None,
                        "mean_dE00_half_samples": float(np.mean(v["half"])),
                        "mean_floor": float(np.mean(v["floor"]))}
                    for m, v in ms.items()} for case, ms in per_case.items()}
    figures["table"] = table
    print(f"\nmean ΔE00 over {len(dyes) * (len(dyes) - 1)} ordered dye pairs "
          f"({len(near) // max(len(stacks), 1)} near pairs per case, ≤ {cy.DYE_PAIR_LIMIT:.0f} "
          "ΔE*ab)")
    print(f"{'case':18s}" + "".join(f"{m[:14]:>16s}" for m in names) + f"{'floor':>8s}")
    for case, ms in table.items():
        print(f"{case:18s}" + "".join(
            f"{ms[m]['mean_dE00']:>8.2f} ({ms[m]['mean_dE00_near'] or float('nan'):>5.2f})"
            if m in ms else f"{'':>16s}" for m in names)
              + f"{next(iter(ms.values()))['mean_floor']:>8.2f}")
    from showroom.texture.mapping import DEFAULT_METHOD

    goal = all(v[DEFAULT_METHOD]["max_excess_near"] is None
               or v[DEFAULT_METHOD]["max_excess_near"] <= 0.5 for v in table.values())
    figures["ranking_yarn_all"] = rank_all
    figures["ranking_yarn_near"] = rank_near
    figures["mean_dE00_yarn_all"] = means_all
    figures["mean_dE00_yarn_near"] = means_near
    figures["default_method"] = DEFAULT_METHOD
    figures["goal_default_within_floor_plus_0.5_near"] = goal
    print(f"yarn ranking (all pairs): {' < '.join(rank_all)}")
    if rank_near:
        print(f"yarn ranking (near pairs): {' < '.join(rank_near)}")
    print(f"default ({DEFAULT_METHOD}) within noise floor + 0.5 ΔE00 on every near pair: {goal}")
    shoe = shoe_pairs()
    if shoe:
        figures["shoe"] = shoe
        for pair, r in shoe.items():
            order = sorted(r, key=lambda m: r[m]["dE00"])
            figures.setdefault("ranking_shoe", {})[pair] = order
            print(f"shoe {pair}: " + ", ".join(f"{m} {r[m]['dE00']:.2f} ΔE00 / {r[m]['dE76']:.2f} "
                                               "ΔE*ab" for m in order))
        mean_shoe = {m: float(np.mean([r[m]["dE00"] for r in shoe.values()]))
                     for m in next(iter(shoe.values()))}
        figures["ranking_shoe_mean"] = sorted(mean_shoe, key=mean_shoe.get)
        figures["same_ranking"] = figures["ranking_shoe_mean"] == rank_all
        print(f"shoe ranking (both directions): {' < '.join(figures['ranking_shoe_mean'])}; "
              f"same as the yarn renders: {figures['same_ranking']}")

    # c. statistics
    if reals:
        stats = statistics_rows(stacks, reals)
        figures["statistics"] = stats
        print("\nstatistics (scanner renders dyed to each real texture's mean colour)")
        print(f"{'':26s}{'W_Y':>7s}{'slope R':>9s}{'G':>6s}{'B':>6s}{'m p5':>7s}{'p50':>6s}"
              f"{'p95':>6s}{'spread':>8s}{'dist':>7s}")

        def line(name, s, d=None):
            print(f"{name:26s}{s['W_Y']:7.1f}{s['slope']['R']:9.2f}{s['slope']['G']:6.2f}"
                  f"{s['slope']['B']:6.2f}{s['m']['p5']:7.2f}{s['m']['p50']:6.2f}"
                  f"{s['m']['p95']:6.2f}{s['m']['spread']:8.2f}"
                  + ("" if d is None else f"{d:7.2f}"))

        for rname, row in stats.items():
            line(rname + " (real)", row["real"])
            for fabric, s in row["renders"].items():
                line(f"  {fabric}", s, s["distance"])
    write_results("yarn", figures)


if __name__ == "__main__":
    main()
