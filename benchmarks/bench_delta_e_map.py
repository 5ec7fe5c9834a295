"""A ΔE map PNG's CPU time: :func:`showroom.validate.compare.write_delta_e_map` (the layout's
background drawn by matplotlib once, each map's pixels coloured, resampled and pasted onto it)
against matplotlib drawing the kept figure again for each map (``set_data`` + ``savefig``, the
route before), in one process.

The maps are a product run's: ``--size`` (repeatable; default 192x192, the run's, and 128x96,
where matplotlib takes nearest neighbours on the data rather than a Hanning filter on the
colours), ``vmax`` 5, the product's
region an ellipse inside the frame, values a smooth ΔE field with render noise and a few pixels
above the range.  Per route: CPU seconds a map (``time.process_time``) over ``--maps`` maps after
one warm-up map of the same layout (which draws the figure and its constrained layout), and the
ratio; the map route's picture (``_MapCanvas`` pasting) and its PNG write alone as well; and
a layout's first map each way (a new figure and its layout), 5 of each.  The
machine is shared: the load average is printed and recorded beside the times.

    .venv/bin/python benchmarks/bench_delta_e_map.py [--size 192x192 ...] [--maps 20] [--json FILE]
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from common import bench_parser, load_average, write_results


def _maps(h: int, w: int, n: int) -> tuple[np.ndarray, list[np.ndarray]]:
    rng = np.random.default_rng(27)
    yy, xx = np.mgrid[:h, :w]
    mask = ((xx - w / 2) / (0.45 * w)) ** 2 + ((yy - h / 2) / (0.38 * h)) ** 2 < 1
    maps = []
    for i in range(n + 1):
        field = 1.2 + np.sin(xx / (9.0 + i) + i) * np.cos(yy / 13.0)
        m = np.abs(field + rng.normal(0.0, 0.35, (h, w)))
        m[rng.random((h, w)) < 0.002] = 7.5  # above the range: the colour bar's 'max' end
        maps.append(m)
    return mask, maps


def _cpu_per_map(fn, maps) -> float:
    t = time.process_time()
    for i, m in enumerate(maps):
        fn(i, m)
    return (time.process_time() - t) / len(maps)


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--size", action="append",
                    help="map size WxH, repeatable (default: 192x192 and 128x96)")
    ap.add_argument("--maps", type=int, default=20, help="timed maps per route (default 20)")
    args = ap.parse_args(argv)
    load_start = load_average()
    print(f"load average at start: {load_start}")
    figures = [_bench(size, args.maps) for size in args.size or ["192x192", "128x96"]]
    load = load_average()
    print(f"load average at end: {load}")
    write_results("delta_e_map", {"sizes": figures, "load_average_start": load_start,
                                  "load_average_end": load}, also=args.json)
    return 0


def _bench(size: str, n: int) -> dict:
    """One map size's figures: both routes, CPU seconds a map."""
    import matplotlib

    from showroom.io.images import write_planes
    from showroom.validate import compare

    w, h = (int(v) for v in size.lower().split("x"))
    mask, maps = _maps(h, w, n)
    warm, timed = maps[0], maps[1:]
    compare._FIGURES.clear()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        # Before: the kept figure drawn again by matplotlib for each map.
        cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.5")
        shown = [np.ma.masked_array(m, mask=~mask) for m in maps]
        fig, im = compare._map_figure(shown[0], cmap, 5.0, None, "max")
        fig.savefig(str(folder / "warm.png"), format="png")
        fig.set_layout_engine("none")

        def redraw(i, m):
            im.set_data(shown[i + 1])
            fig.savefig(str(folder / f"redraw{i}.png"), format="png")

        before = _cpu_per_map(redraw, timed)
        # After: write_delta_e_map from the layout's kept background.
        compare.write_delta_e_map(folder / "warm_fast.png", warm, mask, vmax=5.0)
        after = _cpu_per_map(
            lambda i, m: compare.write_delta_e_map(folder / f"map{i}.png", m, mask, vmax=5.0),
            timed)
        (canvas,) = compare._FIGURES.values()
        pictures = []
        picture = _cpu_per_map(lambda i, m: pictures.append(canvas.picture(shown[i + 1])), timed)
        png = _cpu_per_map(lambda i, m: write_planes(folder / f"png{i}.png", pictures[i],
                                                     ("R", "G", "B"), "uint8",
                                                     compare._PNG_ATTRIBUTES), timed)
        # A layout's first map (the figure and its constrained layout made): 5 of each.
        def new_figure(i, m):
            fig, _ = compare._map_figure(shown[i], cmap, 5.0, None, "max")
            fig.savefig(str(folder / f"new{i}.png"), format="png")

        def new_layout(i, m):
            compare._FIGURES.clear()
            compare.write_delta_e_map(folder / f"layout{i}.png", m, mask, vmax=5.0)

        first_before = _cpu_per_map(new_figure, maps[:5])
        first_after = _cpu_per_map(new_layout, maps[:5])
        sizes = {"redraw": (folder / "redraw0.png").stat().st_size,
                 "map": (folder / "map0.png").stat().st_size}
    print(f"{size}, {len(timed)} maps, CPU a map:")
    print(f"  matplotlib redraw (set_data + savefig)   {before * 1e3:7.1f} ms")
    print(f"  write_delta_e_map (kept background)       {after * 1e3:7.1f} ms   "
          f"ratio {before / after:.1f}x")
    print(f"    its picture {picture * 1e3:.1f} ms, its PNG write {png * 1e3:.1f} ms "
          f"(file {sizes['map'] / 1e3:.0f} kB against {sizes['redraw'] / 1e3:.0f} kB)")
    print(f"  a layout's first map: a new figure + savefig {first_before * 1e3:.0f} ms, "
          f"write_delta_e_map {first_after * 1e3:.0f} ms")
    print(f"  fast path in use: {canvas.fast}")
    return {"size": size, "maps": len(timed), "fast_path": bool(canvas.fast),
            "matplotlib_redraw_cpu_s": before, "write_delta_e_map_cpu_s": after,
            "ratio": before / after, "picture_cpu_s": picture, "png_write_cpu_s": png,
            "png_bytes": sizes, "first_map_new_figure_cpu_s": first_before,
            "first_map_write_delta_e_map_cpu_s": first_after}


if __name__ == "__main__":
    raise SystemExit(main())
