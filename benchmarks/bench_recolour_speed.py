"""Recolouring speed on 24-megapixel 8-bit, 16-bit and half-float images, as ratios to a numpy copy.

The 8-bit image is ../shared/data/clearcoat-wicker/wicker_basecolor.png tiled to 4000×6000 (a
seeded synthetic weave where that is absent), in memory: file I/O is excluded.  The 16-bit image
is the same scaled by 257 with seeded noise of ±½ an 8-bit code (so that it uses the 16-bit codes),
the half image its linear values (IEC 61966-2-1 decoding) rounded to float16 and held as float32,
as :func:`showroom.io.images.read_image` returns a half EXR, tagged linear.  The baseline of each
is a numpy copy of the same array, measured in the same run beside it.

Every method of MAPPING_METHODS is timed through :func:`showroom.texture.engine.recolour_image`
on each image: the full image where the call takes a fused path (the report's ``fast_path``), else
a 600×800 crop through the float reference, its time scaled to the full size.  Times are the best
of several runs: other processes share the CPUs, and the best run is the one they disturbed least;
the load average is printed at the start and the end.  Peak extra memory (fused paths) is measured
with tracemalloc, which sees numpy's allocations but not numba's inside the kernels.

For the 8-bit default method the run also times its two passes over the pixels apart (the count
of the colours present, the look-up of each pixel's new colour) beside a plain read of the image
(``max``) and the copy: the memory traffic the two passes need is about one copy and one read; for
the 16-bit one its three (the statistics, the m histogram, the synthesis).

Run: .venv/bin/python benchmarks/bench_recolour_speed.py [--repeat N] [--name NAME]
(writes benchmarks/results/NAME.json, default recolour_speed).
"""

from __future__ import annotations

import os
import sys
import tracemalloc
from functools import lru_cache

import numpy as np

from common import bench_parser, best_of, shared, write_results
from showroom.io.targets import parse_target
from showroom.colour.encoding import srgb_decode
from showroom.io.images import Image, read_image
from showroom.texture.engine import recolour_image
from showroom.texture.mapping import MAPPING_METHODS

SHAPE = (4000, 6000)
CROP = (600, 800)
TARGET = "lab:45,25,-30"


def test_image(shape=SHAPE) -> tuple[np.ndarray, str]:
    """A realistic texture of ``shape``: the wicker tiled, else a seeded synthetic weave."""
    wicker = shared("clearcoat-wicker", "wicker_basecolor.png")
    if wicker:
        tile = read_image(wicker).rgb[..., :3]
        reps = (-(-shape[0] // tile.shape[0]), -(-shape[1] // tile.shape[1]), 1)
        return np.ascontiguousarray(np.tile(tile, reps)[: shape[0], : shape[1]]), "wicker, tiled"
    rng = np.random.default_rng(6)
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float32)
    weave = 0.5 + 0.25 * np.sin(xx * 0.8) * np.cos(yy * 0.8) + 0.25 * np.sin((xx + yy) * 0.05)
    shade = weave + 0.04 * rng.standard_normal(shape, dtype=np.float32)
    rgb = np.stack([200 * shade, 140 * shade**1.2, 90 * shade**1.5], axis=-1)
    return np.clip(rgb, 0, 255).astype(np.uint8), "synthetic weave (wicker absent)"


def test_images(shape=SHAPE) -> tuple[dict[str, Image], str]:
    """The 8-bit, 16-bit and half-float versions of :func:`test_image` (see the module text)."""
    img8, what = test_image(shape)
    rng = np.random.default_rng(16)
    noise = rng.integers(-128, 129, size=img8.shape, dtype=np.int32)
    img16 = np.clip(img8.astype(np.int32) * 257 + noise, 0, 65535).astype(np.uint16)
    half = srgb_decode(img16 / 65535.0).astype(np.float16).astype(np.float32)
    return {"uint8": Image(img8), "uint16": Image(img16),
            "half": Image(half, encoding="linear", assumed=False)}, what


def crop_of(image: Image) -> Image:
    return Image(np.ascontiguousarray(image.rgb[: CROP[0], : CROP[1]]), image.encoding,
                 image.assumed)


def peak_extra_bytes(fn) -> int:
    """Peak numpy memory allocated during ``fn()`` beyond what was held before (tracemalloc)."""
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak - base


def passes(rgb: np.ndarray, repeat: int) -> dict:
    """The 8-bit colour-table path's two pixel passes (interreflection and linear), timed apart,
    beside a read and a copy."""
    from showroom.kernels import colour_table as K

    count = lambda: K.colour_counts(rgb)  # noqa: E731
    with K.counted_colours(rgb) as (keys, _, table):
        lookup = lambda: K.lookup_codes(rgb, None, table)  # noqa: E731
        lookup_ms = best_of(lookup, repeat) * 1e3
    return {"count_ms": best_of(count, repeat) * 1e3,
            "lookup_ms": lookup_ms,
            "read_ms": best_of(rgb.max, repeat) * 1e3,
            "copy_ms": best_of(rgb.copy, repeat) * 1e3,
            "colours": len(keys)}


def deep_passes(rgb: np.ndarray, target, repeat: int) -> dict:
    """The 16-bit default method's three passes over the pixels, timed apart, beside a copy."""
    from showroom.kernels.code_tables import decode_tables
    from showroom.kernels.interreflection import m_histogram, synthesise_codes
    from showroom.shading import interreflection_matrix
    from showroom.texture import fused_interreflection as K
    from showroom.texture.mapping import RIDGE

    stats = lambda: K.deep_statistics(rgb, None)  # noqa: E731
    n, mean_lv, ends = stats()
    P, q = interreflection_matrix(np.exp(mean_lv), RIDGE)
    lo, hi = K.code_range_coefficients(ends, 65535, P, q)
    nbins = K.m_bins(lo[1], hi[1])
    mhist = lambda: m_histogram(rgb, P, q, lo[1], hi[1], nbins, None, hi[0])  # noqa: E731
    body = np.array([0.2, 0.1, 0.3])  # any body colour: the synthesis costs the same
    W = P[0][None, :] + np.log(body)[:, None] * P[1][None, :]
    synth = lambda: synthesise_codes(rgb, W, q[0] + np.log(body) * q[1])  # noqa: E731
    rows = rgb.reshape(rgb.shape[0], -1)
    out = np.empty_like(rows)
    _, lv = decode_tables(65535)
    without = lambda: _synthesis_without_encoding(rows, lv, W, q[0] + np.log(body) * q[1], out)  # noqa: E731
    without()
    return {"statistics_ms": best_of(stats, repeat) * 1e3,
            "m_histogram_ms": best_of(mhist, repeat) * 1e3,
            "synthesis_ms": best_of(synth, repeat) * 1e3,
            "synthesis_without_encoding_ms": best_of(without, repeat) * 1e3,
            "copy_ms": best_of(rgb.copy, repeat) * 1e3}


def _synthesis_without_encoding(rows, lv, W, b, out):
    """The 16-bit synthesis pass with a plain rounding of ``log U`` in place of ``e^u`` and the
    IEC 61966-2-1 encoding: what the pass costs without them (for where the time goes)."""
    return _without_kernel()(rows, lv, W, b, out)


@lru_cache(maxsize=1)
def _without_kernel():
    import numba as nb

    @nb.njit(parallel=True, fastmath=True, error_model="numpy")
    def kernel(rows, lv, W, b, out):
        w = rows.shape[1] // 3
        for i in nb.prange(rows.shape[0]):
            row = rows[i]
            orow = out[i]
            u = np.empty(3 * w)
            for j in range(w):
                l0 = lv[np.intp(row[3 * j])]
                l1 = lv[np.intp(row[3 * j + 1])]
                l2 = lv[np.intp(row[3 * j + 2])]
                for n in range(3):
                    u[3 * j + n] = W[n, 0] * l0 + W[n, 1] * l1 + W[n, 2] * l2 + b[n]
            for t in range(3 * w):
                orow[t] = np.uint16(np.int32(min(max(-4096.0 * u[t], 0.0), 65535.0)))
        return 0

    return kernel


def measure(repeat: int, images: dict[str, Image], target) -> dict:
    out = {}
    for kind, image in images.items():
        rgb = image.rgb
        mpix = rgb.shape[0] * rgb.shape[1] / 1e6
        crop = crop_of(image)
        scale = rgb.shape[0] * rgb.shape[1] / (crop.rgb.shape[0] * crop.rgb.shape[1])
        # Compile (or load numba's cache) on a tiny image first: compile time is not measured.
        for name in MAPPING_METHODS:
            recolour_image(Image(rgb[:16, :16].copy(), image.encoding, image.assumed), target,
                           name)
        copy_s = best_of(rgb.copy, repeat)
        row = {"dtype": rgb.dtype.name, "encoding": image.encoding, "megapixels": mpix,
               "bytes": rgb.nbytes, "copy_ms": copy_s * 1e3, "methods": {}}
        print(f"\n{kind}: {rgb.shape[1]}×{rgb.shape[0]} {rgb.dtype.name} {image.encoding} "
              f"({rgb.nbytes / 1e6:.0f} MB); numpy copy {copy_s * 1e3:.1f} ms")
        print(f"  {'method':18s}{'path':24s}{'time ms':>10s}{'Mpix/s':>9s}{'× copy':>9s}"
              f"{'copy ms':>9s}{'peak extra':>12s}")
        for name in MAPPING_METHODS:
            # Which path the full image takes, probed on a small one: 8-bit "linear" takes the
            # table of colours only from ¼ Mpix, so it is probed at full size (fast when fused).
            probe = rgb if (name == "linear" and rgb.dtype == np.uint8) else rgb[:64, :64].copy()
            _, report = recolour_image(Image(probe, image.encoding, image.assumed), target, name)
            fused = bool(report["fast_path"])
            src = image if fused else crop
            run = lambda: recolour_image(src, target, name)  # noqa: E731
            run()
            seconds = best_of(run, repeat if fused else max(2, repeat // 3))
            seconds *= 1.0 if fused else scale
            # The copy again, beside this method: the ratio uses the better of the two copies.
            copy_s = min(copy_s, best_of(rgb.copy, max(3, repeat // 2)))
            extra = peak_extra_bytes(run) / src.rgb.nbytes if fused else None
            path = "fused" if fused else "float reference (crop)"
            print(f"  {name:18s}{path:24s}{seconds * 1e3:10.1f}{mpix / seconds:9.0f}"
                  f"{seconds / copy_s:9.2f}{copy_s * 1e3:9.1f}"
                  + (f"{extra:11.2f}×" if extra is not None else f"{'':12s}"))
            row["methods"][name] = {"path": path, "ms": seconds * 1e3,
                                    "ratio_to_copy": seconds / copy_s,
                                    "copy_ms": copy_s * 1e3,
                                    "peak_extra_per_image_byte": extra}
        row["copy_ms"] = copy_s * 1e3
        if rgb.dtype == np.uint8:
            row["interreflection_passes"] = passes(rgb, repeat)
            p = row["interreflection_passes"]
            print(f"  interreflection's passes: count {p['count_ms']:.1f} ms, look-up "
                  f"{p['lookup_ms']:.1f} ms ({p['colours']} colours); a read of the image "
                  f"{p['read_ms']:.1f} ms, a copy {p['copy_ms']:.1f} ms")
        if rgb.dtype == np.uint16:
            row["interreflection_passes"] = deep_passes(rgb, target, repeat)
            p = row["interreflection_passes"]
            print(f"  interreflection's passes: statistics {p['statistics_ms']:.1f} ms, m histogram "
                  f"{p['m_histogram_ms']:.1f} ms, synthesis {p['synthesis_ms']:.1f} ms (without "
                  f"e^u and the encoding {p['synthesis_without_encoding_ms']:.1f} ms); a copy "
                  f"{p['copy_ms']:.1f} ms")
        out[kind] = row
    return out


def main(argv=None):
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--repeat", type=int, default=7, help="runs per timing; the best is kept")
    ap.add_argument("--name", default="recolour_speed",
                    help="results file name under benchmarks/results (default recolour_speed)")
    args = ap.parse_args(argv)
    images, what = test_images()
    target = parse_target(TARGET)
    load0 = os.getloadavg()[0]
    print(f"images: {SHAPE[1]}×{SHAPE[0]} ({SHAPE[0] * SHAPE[1] / 1e6:.0f} Mpix), {what}; target "
          f"{TARGET}; {os.cpu_count()} CPUs, load average {load0:.2f}; best of {args.repeat}")
    figures = measure(args.repeat, images, target)
    load1 = os.getloadavg()[0]
    print(f"\nload average at the end {load1:.2f} (other processes share the CPUs)")
    write_results(args.name, {"image": what, "shape": list(SHAPE), "target": TARGET,
                              "repeat": args.repeat, "load_average": [load0, load1],
                              "images": figures})
    return 0


if __name__ == "__main__":
    sys.exit(main())
