"""How well ΔE*ab, ΔE94, CIEDE2000 and CMC predict visual differences: STRESS and PF/3 on COMBVD.

Data: ../shared/data/colour-difference-combvd (the COMBVD sets as used by Melgosa, Huertas &
Berns 2008: BFD-P, Leeds, RIT-DuPont, Witt; here BFD-P is its D65 part only).  Each set is
evaluated alone, then combined with the CIEDE2000-development weights 1/9/9/7 and unweighted.
The asymmetric formulas (ΔE94, CMC) take the first colour of each pair as the standard; the
swapped order is shown beside them.  Figures from outside the project follow the table.

Run: .venv/bin/python benchmarks/bench_formula_performance.py [--json FILE]
"""

from __future__ import annotations

import sys

from common import bench_parser, shared, write_results

from showroom.perception.performance import (
    PERFORMANCE_FORMULAS,
    REFERENCE_STRESS,
    VisualDataSet,
    evaluate_formulas,
    load_combvd,
    stress_significance,
)


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    args = ap.parse_args(argv)
    folder = shared("colour-difference-combvd")
    if folder is None:
        print("skipped: ../shared/data/colour-difference-combvd is absent")
        return 0
    sets = load_combvd(folder)
    for ds in sets.values():
        for note in ds.notes:
            print(f"note: {note}")
    rows = evaluate_formulas(sets)
    unweighted = {f: r for f in PERFORMANCE_FORMULAS
                  for r in evaluate_formulas(sets, [f], weights={k: 1.0 for k in sets})
                  if r["dataset"] == "combined"}
    names = list(sets) + ["combined"]

    print("\nSTRESS (García et al. 2007) / PF/3 (6.6), n pairs: "
          + ", ".join(f"{k} {v.n}" for k, v in sets.items()))
    print(f"{'formula':11s}" + "".join(f"{n:>18s}" for n in names) + f"{'unweighted':>18s}")
    table = {(r["formula"], r["dataset"]): r for r in rows}
    for f in PERFORMANCE_FORMULAS:
        cells = [f"{table[(f, n)]['STRESS']:8.2f} /{table[(f, n)]['PF3']:7.2f}" for n in names]
        u = unweighted[f]
        cells.append(f"{u['STRESS']:8.2f} /{u['PF3']:7.2f}")
        print(f"{f:11s}" + "".join(f"{c:>18s}" for c in cells))

    print("\nasymmetric formulas with the pair order swapped (sample as the standard), STRESS:")
    for f in ("CIE94", "CMC(1:1)"):
        swapped = {k: VisualDataSet(v.name, v.Lab[:, ::-1], v.delta_V, v.parts,
                                    v.reference_whites) for k, v in sets.items()}
        srows = {r["dataset"]: r for r in evaluate_formulas(swapped, [f])}
        print(f"  {f:9s}" + "".join(f"{n}: {srows[n]['STRESS']:.2f}  " for n in names))

    n = table[("CIEDE2000", "combined")]["n"]
    print("\nF-test on the combined set (95 %): CIEDE2000 against")
    for f in ("CIELAB", "CIE94", "CMC(1:1)"):
        t = stress_significance(table[("CIEDE2000", "combined")]["STRESS"],
                                table[(f, "combined")]["STRESS"], n)
        print(f"  {f:9s} F = {t['F']:.3f}, interval [{t['interval'][0]:.3f}, "
              f"{t['interval'][1]:.3f}]: {t['verdict'].replace('A', 'CIEDE2000')}")

    print("\nfigures from outside the project:")
    ours = {("CIELAB", "Witt"): table[("CIELAB", "Witt")]["STRESS"],
            ("CIELAB", "RIT-DuPont"): table[("CIELAB", "RIT-DuPont")]["STRESS"],
            ("CIELAB", "COMBVD"): table[("CIELAB", "combined")]["STRESS"]}
    for key, (value, source) in REFERENCE_STRESS.items():
        mine = ours.get(key)
        if mine is None and key[1] == "COMBVD 3813":
            f = {"CMC": "CMC(1:1)"}.get(key[0], key[0])
            mine, how = unweighted[f]["STRESS"], "ours unweighted, 3065 pairs"
        else:
            how = "ours"
        print(f"  {key[0]:9s} {key[1]:12s} {value:6.2f}  ({source}); {how} {mine:.2f}")
    write_results("formula_performance",
                  {"rows": rows, "unweighted_combined": list(unweighted.values())}, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
