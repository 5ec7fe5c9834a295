"""Speed of the dichromatic separation and transfer, as ratios to a numpy copy in the same run.

a. End to end in memory on a 4-megapixel (2000 × 2000) linear image with shading, highlights and
   noise, V_S given: R_B selection, the line fit (6.11), V_BR, α and β for every pixel and the
   synthesis I1' = α1·V_B2' + β1·V_S' clipped to [0, 1], for one region (the whole image) and for
   three (the two halves of a two-coloured sphere and the ground) — by the fused kernels that the
   ``separate`` and ``transfer`` commands use (:func:`~showroom.synthesis.transfer_fast.separate_image_fast`
   and :func:`~showroom.synthesis.transfer_fast.synthesise_transfer_fast`, the CLI path, and the one-region
   :func:`showroom.synthesis.transfer_fast.transfer_fast`) and by the numpy path
   (:func:`separate_image` + :func:`synthesise_transfer`), each against a numpy copy of the same
   array (the floor: one read and one write of the image), measured beside it.
b. The vectorised exact NNLS (:func:`showroom.shading.separate`) against scipy.optimize.nnls
   called per pixel, on the same pixels (the answers agree to 1e-12: tests/test_separation.py).

Best of several runs each (other processes share the CPUs).  Run:
.venv/bin/python benchmarks/bench_synthesis_speed.py [--repeat N] [--name NAME]
(writes benchmarks/results/NAME.json, default synthesis_speed).
"""

from __future__ import annotations

import os
import time

import numpy as np

from common import bench_parser, best_of, write_results

V_B = np.array([0.62, 0.27, 0.11])
V_B_SECOND = np.array([0.15, 0.35, 0.50])
V_S = np.array([0.95, 0.92, 0.88])
TARGET = np.array([0.08, 0.18, 0.45])


def test_image(h=2000, w=2000, dtype=np.float32, seed=7, two_colours=False):
    """A lit, glossy sphere on a dark ground: α Lambert, β Blinn-Phong, Gaussian noise; with
    ``two_colours`` its right half has another body colour.  Returns the image (and, with
    ``two_colours``, the three region masks: left half, right half, ground)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[:h, :w].astype(np.float32)
    x = (x - w / 2) / (0.48 * min(h, w))
    y = (y - h / 2) / (0.48 * min(h, w))
    r2 = x * x + y * y
    nz = np.sqrt(np.clip(1 - r2, 0, None))
    light = np.array([0.4, -0.5, 0.77]) / np.linalg.norm([0.4, -0.5, 0.77])
    half = light + [0, 0, 1]
    half /= np.linalg.norm(half)
    on = r2 < 1
    alpha = np.where(on, 0.85 * np.clip(x * light[0] + y * light[1] + nz * light[2], 0, None), 0.05)
    beta = np.where(on, 0.1 * np.clip(x * half[0] + y * half[1] + nz * half[2], 0, None) ** 40, 0)
    body = np.where((on & (x > 0))[..., None], V_B_SECOND, V_B) if two_colours else V_B
    img = alpha[..., None] * body + beta[..., None] * V_S
    img += rng.normal(0, 0.002, img.shape)
    img = np.clip(img, 0, 1).astype(dtype)
    if not two_colours:
        return img
    return img, [on & (x <= 0), on & (x > 0), ~on]


def _time(label, fn, copy_s, repeat, row):
    s = best_of(fn, repeat)
    row[label + "_ms"] = 1e3 * s
    row[label + "_over_copy"] = s / copy_s
    return s


def measure(repeat: int = 5) -> dict:
    from scipy.optimize import nnls

    from showroom.shading import separate
    from showroom.synthesis import transfer as T
    from showroom.synthesis import transfer_fast as TF

    out = {}
    for regions in (1, 3):
        for dtype in (np.float32, np.float64):
            if regions == 1:
                img, masks = test_image(dtype=dtype), None
            else:
                img, masks = test_image(dtype=dtype, two_colours=True)
            TF.transfer_fast(img[:64, :64], V_S, TARGET)  # compile (or load the cache) first
            copy_s = best_of(img.copy, repeat)
            row = {"pixels": img.shape[0] * img.shape[1], "regions": regions}
            if regions == 1:  # the one-region kernel, clipped output
                _time("fused", lambda: TF.transfer_fast(img, V_S, TARGET), copy_s, repeat, row)

            def fused_path():  # what the separate and transfer commands run
                sep = TF.separate_image_fast(img, V_S, masks)
                TF.synthesise_transfer_fast(img, sep, TARGET)

            fused_path()
            fused = _time("fused_cli", fused_path, copy_s, repeat, row)
            if dtype == np.float64:
                def numpy_path():
                    sep = T.separate_image(img, V_S, masks)
                    T.synthesise_transfer(img, sep, TARGET)

                t_np = _time("numpy_path", numpy_path, copy_s, 2, row)
                row["fused_cli_speedup_over_numpy"] = t_np / fused
            copy_s = min(copy_s, best_of(img.copy, repeat))  # the copy again, beside them
            row["numpy_copy_ms"] = 1e3 * copy_s
            for k in [k for k in row if k.endswith("_ms") and k != "numpy_copy_ms"]:
                row[k[:-3] + "_over_copy"] = row[k] / row["numpy_copy_ms"]
            out[f"{regions}_region{'s' if regions > 1 else ''}_{np.dtype(dtype).name}"] = row
    # b. NNLS: the vectorised solve against scipy's per-pixel active set, on the same pixels.
    px = test_image(400, 500, np.float64).reshape(-1, 3)[:20000]
    A = np.stack([V_B, V_S], axis=1)
    t0 = time.perf_counter()
    for p in px:
        nnls(A, p)
    t_scipy = time.perf_counter() - t0
    t_vec = best_of(lambda: separate(px, V_B, V_S), repeat)
    out["nnls"] = {"pixels": len(px), "scipy_per_pixel_ms": 1e3 * t_scipy,
                   "vectorised_ms": 1e3 * t_vec, "speedup": t_scipy / t_vec}
    return out


def main(argv=None) -> int:
    p = bench_parser(__doc__, json=False)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--name", default="synthesis_speed",
                   help="results file name under benchmarks/results (default synthesis_speed)")
    args = p.parse_args(argv)
    load0 = os.getloadavg()[0]
    print(f"{os.cpu_count()} CPUs, load average {load0:.2f}; best of {args.repeat}")
    result = measure(args.repeat)
    print(f"{'case':24s}{'path':16s}{'time ms':>10s}{'× copy':>9s}{'copy ms':>9s}")
    for case, row in result.items():
        if case == "nnls":
            continue
        for label in ("fused", "fused_cli", "numpy_path"):
            if label + "_ms" in row:
                print(f"{case:24s}{label:16s}{row[label + '_ms']:10.1f}"
                      f"{row[label + '_over_copy']:9.2f}{row['numpy_copy_ms']:9.1f}")
    nn = result["nnls"]
    print(f"NNLS on {nn['pixels']} pixels: scipy per pixel {nn['scipy_per_pixel_ms']:.0f} ms, "
          f"vectorised {nn['vectorised_ms']:.2f} ms ({nn['speedup']:.0f}×)")
    load1 = os.getloadavg()[0]
    print(f"load average at the end {load1:.2f}")
    write_results(args.name, {"repeat": args.repeat, "load_average": [load0, load1], **result})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
