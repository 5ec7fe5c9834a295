"""Illuminant transforms side by side (docs/architecture.md §Illuminant transforms; chapter eq. 6.12).

The chapter's protocol: T_L fitted on the 24 ColorChecker patches (N. Ohta's reflectances), errors
in sample (the 24) and out of sample (the 99 CIE 2017 colour evaluation samples), mean and max ΔE94
(graphic-arts weights) under the target illuminant.  Devices: XYZ with the CIE 1964 10° observer
and linear sRGB (fixed D65 white balance, the image pipeline's device).  Illuminant changes: D65→A,
D65→FL11, and the chapter's mild kind of change, D65→D50 (the chapter: 0.385 in sample).

Routes: 3×3 least squares; root-polynomial degree 2 and 3 (Finlayson 2015); von Kries CAT02 and
Bradford; and the spectral route without a measured reflectance: a reflectance recovered from each
colour under D65 (Jakob 2019, Otsu 2018, Mallett 2019), then re-illuminated.  With the measured
reflectance the spectral route is exact (0 by construction) and is not listed.  The row
"reference" is no route: a degree-3 root-polynomial fitted on the 99 test colours themselves, what a
13-term function of the D65 colour leaves even on its own training colours (metamerism); both its
columns are that one fit.

Run: .venv/bin/python benchmarks/bench_illuminant.py [--json FILE]   (about a minute)
"""

from __future__ import annotations

import sys
import time

from common import bench_parser, write_results

from showroom.synthesis.illuminant import (
    evaluate_prediction,
    evaluate_transform,
    transform_for,
)
from showroom.synthesis.spectral import predict_by_recovery, training_pairs

DEVICES = ("xyz", "srgb")
TARGETS = ("A", "FL11", "D50")
FITTED = (("3x3", "3x3", 1, None), ("root-polynomial 2", "root-polynomial", 2, None),
          ("root-polynomial 3", "root-polynomial", 3, None), ("CAT02", "cat", 1, "CAT02"),
          ("Bradford", "cat", 1, "Bradford"))
RECOVERY = ("Jakob 2019", "Otsu 2018", "Mallett 2019")
SETS = ("colorchecker", "cie2017")  # in sample, out of sample


def measure() -> list[dict]:
    rows = []
    for device in DEVICES:
        for target in TARGETS:
            pairs = {s: training_pairs(s, "D65", target, device) for s in SETS}
            for label, method, degree, cat in FITTED:
                t = transform_for("D65", target, device, method, "colorchecker", degree,
                                  cat or "CAT02")
                errs = [evaluate_transform(t, *pairs[s]) for s in SETS]
                rows.append(_row(device, target, label, errs))
            # Not a route: the 13-term root-polynomial fitted on the 99 test colours themselves;
            # what it leaves even there is metamerism, not a lack of training colours.
            t = transform_for("D65", target, device, "root-polynomial", "cie2017", 3)
            ref = evaluate_transform(t, *pairs["cie2017"])
            rows.append(_row(device, target, "reference: rp3 fit on 99", [ref, ref]))
        # One recovery per colour serves every target: recover under D65 once per device.
        for method in RECOVERY:
            sds = {}
            for target in TARGETS:
                errs = []
                for s in SETS:
                    v, v2 = training_pairs(s, "D65", target, device)
                    if s not in sds:
                        pred, sds[s] = predict_by_recovery(v, "D65", target, device, method)
                    else:
                        from showroom.synthesis.spectral import device_responses

                        pred = device_responses(sds[s], target, device)
                    errs.append(evaluate_prediction(pred, v2, device, target))
                rows.append(_row(device, target, f"spectral, {method}", errs))
    order = {t: i for i, t in enumerate(TARGETS)}
    rows.sort(key=lambda r: (DEVICES.index(r["device"]), order[r["target"]]))
    # The baseline measured in the same run: the chapter's 3×3 for the same device and change.
    base = {(r["device"], r["target"]): r["out_of_sample_mean"] for r in rows if r["route"] == "3x3"}
    for r in rows:
        r["out_of_sample_vs_3x3"] = r["out_of_sample_mean"] / base[(r["device"], r["target"])]
    return rows


def _row(device, target, route, errs) -> dict:
    ins, out = errs
    return {
        "device": device, "target": target, "route": route,
        "in_sample_mean": ins["dE94"]["mean"], "in_sample_max": ins["dE94"]["max"],
        "out_of_sample_mean": out["dE94"]["mean"], "out_of_sample_max": out["dE94"]["max"],
        "out_of_sample_dE00_mean": out["dE00"]["mean"],
    }


def main(argv=None) -> int:
    p = bench_parser(__doc__)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    rows = measure()
    elapsed = time.perf_counter() - t0
    print("ΔE94 (graphic arts) under the target; T_L from D65, 24 ColorChecker patches; "
          "out of sample = 99 CIE 2017 samples")
    head = f"{'device':6} {'D65→':5} {'route':24} {'in (24) mean':>12} {'max':>6}   " \
           f"{'out (99) mean':>13} {'max':>6}   {'ΔE00 out':>8} {'÷ 3x3':>6}"
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['device']:6} {r['target']:5} {r['route']:24} {r['in_sample_mean']:12.3f} "
              f"{r['in_sample_max']:6.2f}   {r['out_of_sample_mean']:13.3f} "
              f"{r['out_of_sample_max']:6.2f}   {r['out_of_sample_dE00_mean']:8.3f} "
              f"{r['out_of_sample_vs_3x3']:6.2f}")
    print(f"\nchapter: 0.385 in sample (mild blue-filter change); goal for the spectral "
          f"route: ≤ 0.5 mean out of sample for D65→A and D65→FL11.  {elapsed:.1f} s")
    write_results("illuminant", {"rows": rows, "seconds": elapsed}, also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
