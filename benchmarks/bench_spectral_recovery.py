"""New-colour cost of spectrum recovery: colour-science's per-colour Jakob 2019 fit against the
cached coefficient table with its polish (showroom.synthesis.upsampling), on colours that are new to
the process (no memo hit), one at a time as a scene or the web showroom asks for them, and as a
batch (predict_by_recovery's path).  Also the table's one-off build time (into a fresh cache
folder) and the largest ΔE00 between table and fit under D65 and A on the colours timed.

Run: .venv/bin/python benchmarks/bench_spectral_recovery.py [--colours N]   (a minute or two)
"""

from __future__ import annotations

import statistics
import tempfile
import time

import colour
import numpy as np
from common import bench_parser, write_results

from showroom.synthesis import upsampling

CMFS = colour.MSDS_CMFS["CIE 1964 10 Degree Standard Observer"]
D65 = colour.SDS_ILLUMINANTS["D65"]
A = colour.SDS_ILLUMINANTS["A"]


def _lab(values, wl, ill):
    sd = colour.SpectralDistribution(values, wl)
    white = colour.XYZ_to_xy(colour.sd_to_XYZ(ill, CMFS) / 100)
    return colour.XYZ_to_Lab(colour.sd_to_XYZ(sd, CMFS, ill) / 100, white)


def main(argv=None) -> int:
    p = bench_parser(__doc__, json=False)
    p.add_argument("--colours", type=int, default=24, help="random new colours to time (24)")
    args = p.parse_args(argv)
    rng = np.random.default_rng(7)
    # Random surface colours: CIELAB within L* 20-85, chroma up to 60 (textile range), as XYZ.
    white_xy = colour.XYZ_to_xy(colour.sd_to_XYZ(D65, CMFS) / 100)
    L = rng.uniform(20, 85, args.colours)
    C = rng.uniform(0, 60, args.colours)
    h = rng.uniform(0, 2 * np.pi, args.colours)
    lab = np.stack([L, C * np.cos(h), C * np.sin(h)], 1)
    xyz = colour.Lab_to_XYZ(lab, white_xy)

    with tempfile.TemporaryDirectory() as tmp:
        import os

        os.environ["SHOWROOM_CACHE_DIR"] = tmp
        t0 = time.perf_counter()
        table = upsampling.spectral_table(CMFS, D65)
        build_s = time.perf_counter() - t0
        upsampling._TABLES.clear()
        t0 = time.perf_counter()
        table = upsampling.spectral_table(CMFS, D65)
        read_s = time.perf_counter() - t0

    fit_t, table_t, worst = [], [], 0.0
    for x in xyz:
        t0 = time.perf_counter()
        fit = colour.XYZ_to_sd(x, method="Jakob 2019", cmfs=CMFS, illuminant=D65)
        fit_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        wl, values, source = upsampling.upsample_XYZ(x, CMFS, D65, table=table)
        table_t.append(time.perf_counter() - t0)
        for ill in (D65, A):
            de = colour.delta_E(_lab(fit.values, fit.wavelengths, ill), _lab(values[0], wl, ill),
                                method="CIE 2000")
            worst = max(worst, float(de))
    t0 = time.perf_counter()
    _, _, sources = upsampling.upsample_XYZ(xyz, CMFS, D65, table=table)
    batch_s = (time.perf_counter() - t0) / len(xyz)

    fit_p50, table_p50 = statistics.median(fit_t), statistics.median(table_t)
    print(f"{len(xyz)} new colours (D65, 10°)      p50 s/colour   max s/colour")
    print(f"  exact fit (colour-science)    {fit_p50:12.4f}   {max(fit_t):12.4f}")
    print(f"  table + polish, one at a time {table_p50:12.5f}   {max(table_t):12.5f}")
    print(f"  table + polish, as a batch    {batch_s:12.5f}")
    print(f"speed-up (p50, one at a time): {fit_p50 / table_p50:.0f}x; batch: "
          f"{fit_p50 / batch_s:.0f}x")
    print(f"from the table: {int(np.sum(sources == 'table'))} of {len(xyz)}; largest ΔE00 table vs "
          f"fit under D65 and A: {worst:.4f}")
    print(f"table ({upsampling.TABLE_SIZE}³ cells, {upsampling.TABLE_COLOURSPACE}): built in "
          f"{build_s:.1f} s once, read from the cache in {read_s:.3f} s")
    write_results("bench_spectral_recovery", {
        "colours": len(xyz),
        "fit_p50_s": fit_p50, "fit_max_s": max(fit_t),
        "table_p50_s": table_p50, "table_max_s": max(table_t), "table_batch_s_per_colour": batch_s,
        "speedup_p50": fit_p50 / table_p50, "speedup_batch": fit_p50 / batch_s,
        "from_table": int(np.sum(sources == "table")),
        "max_dE00_table_vs_fit_D65_A": worst,
        "table_size": upsampling.TABLE_SIZE, "table_build_s": build_s, "table_read_s": read_s,
    })
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
