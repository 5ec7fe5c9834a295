"""``showroom recolour`` end to end on 24-megapixel files, as ratios to an OpenImageIO copy.

The inputs are made with the project's own code, as ``bench_recolour_speed.py`` makes its images:
../shared/data/clearcoat-wicker/wicker_basecolor.png tiled to 4000×6000 (a seeded synthetic weave
where that is absent), written through :func:`showroom.io.images.write_image` in a temporary folder
as an 8-bit sRGB TIFF and as a half-float linear EXR (the 16-bit values of that benchmark decoded
by IEC 61966-2-1 and rounded to half).

The command is run in this process through the CLI's entry (:func:`showroom.app.cli.main`:
``recolour IN --target lab:45,25,-30 -o OUT``, the default method, the output in the input's
format), everything it does included: the input's digest for the job key, the read, the
recolouring, the error figures, the write and the rename.  Its output is removed before each run
(it records its job, and a rerun over it would be "up to date").  The baseline is the file I/O the
command cannot avoid, in the same process: OpenImageIO reads the same file into memory in its
stored type and writes it to the same format with the type, channel names, compression (the
codec's default, as ``write_planes`` leaves it) and attributes the command's writer gives it
(:func:`showroom.io.images.write_planes`).  The two are interleaved, best of ``--repeat`` runs
each: other processes share the CPUs, and the best run is the one they disturbed least; the load
average is printed at the start and the end.

A format over its goal (and with ``--profile`` every format) is then run once more under
cProfile, and where the command's time goes is printed.

Run: .venv/bin/python benchmarks/bench_recolour_command.py [--repeat N] [--profile]
(writes benchmarks/results/recolour_command.json).
"""

from __future__ import annotations

import contextlib
import cProfile
import io
import os
import pstats
import sys
import tempfile
import time
from pathlib import Path

from bench_recolour_speed import SHAPE, TARGET, test_images
from common import bench_parser, load_average, write_results
from showroom.app.cli import main as showroom_main
from showroom.io.images import Image, write_image
from showroom.io.codec_errors import oiio_module

# The project's goals for the command over the copy: 8-bit TIFF, half EXR.
GOALS = {"tiff_uint8": 1.2, "exr_half": 1.5}


def make_inputs(folder: Path) -> tuple[dict[str, Path], str]:
    """The 8-bit sRGB TIFF and the half linear EXR, written by the project's writer."""
    images, what = test_images(SHAPE)
    paths = {"tiff_uint8": folder / "in.tif", "exr_half": folder / "in.exr"}
    write_image(paths["tiff_uint8"], images["uint8"])
    write_image(paths["exr_half"], Image(images["half"].rgb, "linear", assumed=False),
                bit_depth="half")
    return paths, what


def oiio_copy(src: Path, dst: Path) -> None:
    """Read ``src`` whole with OpenImageIO in its stored type; write it as the command's writer
    does (``write_planes``): same type, channel names, default compression, the attributes
    ``write_image`` sets (colour space, encoding, job key; TIFF's description)."""
    oiio = oiio_module()
    inp = oiio.ImageInput.open(str(src))
    spec_in = inp.spec()
    fmt = spec_in.format
    data = inp.read_image(0, 0, 0, spec_in.nchannels, fmt)
    inp.close()
    spec = oiio.ImageSpec(spec_in.width, spec_in.height, spec_in.nchannels, fmt)
    spec.channelnames = tuple(spec_in.channelnames)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    enc = "srgb" if src.suffix == ".tif" else "linear"
    spec.attribute("oiio:ColorSpace", "srgb_rec709_scene" if enc == "srgb" else "lin_rec709_scene")
    spec.attribute("showroom:encoding", enc)
    job = "0" * 32
    spec.attribute("showroom:job", job)
    if src.suffix == ".tif":
        spec.attribute("ImageDescription", f"showroom-encoding={enc} showroom-job={job}")
    out = oiio.ImageOutput.create(str(dst))
    if not (out.open(str(dst), spec) and out.write_image(data)):
        raise RuntimeError(f"copy {dst}: {out.geterror()}")
    out.close()


def command(src: Path, dst: Path) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        rc = showroom_main(["recolour", str(src), "--target", TARGET, "-o", str(dst)])
    if rc != 0:
        raise RuntimeError(f"showroom recolour {src} exited {rc}")


def timed(fn, *args) -> float:
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


def profile(src: Path, dst: Path, top: int = 18) -> str:
    """The command once under cProfile: the calls that take the most cumulative time."""
    dst.unlink(missing_ok=True)
    prof = cProfile.Profile()
    prof.runcall(command, src, dst)
    text = io.StringIO()
    pstats.Stats(prof, stream=text).sort_stats("cumulative").print_stats(top)
    return text.getvalue()


def measure(paths: dict[str, Path], folder: Path, repeat: int) -> list[dict]:
    rows = []
    for fmt, src in paths.items():
        out = folder / f"out{src.suffix}"
        copy_to = folder / f"copy{src.suffix}"
        # Warm-up (numba's kernels loaded, the file in the page cache): not measured.
        out.unlink(missing_ok=True)
        command(src, out)
        oiio_copy(src, copy_to)
        cmd_s, copy_s = [], []
        for _ in range(repeat):  # interleaved: a burst of other work hits both alike
            out.unlink(missing_ok=True)
            cmd_s.append(timed(command, src, out))
            copy_to.unlink(missing_ok=True)
            copy_s.append(timed(oiio_copy, src, copy_to))
        mpix = SHAPE[0] * SHAPE[1] / 1e6
        row = {"format": fmt, "megapixels": mpix, "input_bytes": src.stat().st_size,
               "output_bytes": out.stat().st_size, "command_s": min(cmd_s),
               "copy_s": min(copy_s), "ratio": min(cmd_s) / min(copy_s), "goal": GOALS[fmt],
               "command_runs_s": cmd_s, "copy_runs_s": copy_s, "load": load_average()}
        print(f"{fmt:12s}{mpix:6.0f}{src.stat().st_size / 1e6:8.0f}{row['command_s']:11.2f}"
              f"{row['copy_s']:9.2f}{row['ratio']:8.2f}×{row['goal']:6.1f}×   {row['load']}")
        rows.append(row)
    return rows


def main(argv=None) -> int:
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--repeat", type=int, default=5, help="runs of each; the best is kept")
    ap.add_argument("--profile", action="store_true",
                    help="profile the command once per format (cProfile) and print it; a format "
                    "over its goal is profiled without it")
    args = ap.parse_args(argv)
    load0 = load_average()
    with tempfile.TemporaryDirectory(prefix="bench_recolour_command_") as tmp:
        folder = Path(tmp)
        paths, what = make_inputs(folder)
        print(f"images: {SHAPE[1]}×{SHAPE[0]}, {what}; target {TARGET}, default method; "
              f"{os.cpu_count()} CPUs, load average {load0}; best of {args.repeat}, interleaved")
        print(f"{'format':12s}{'Mpix':>6s}{'MB in':>8s}{'command s':>11s}{'copy s':>9s}"
              f"{'ratio':>9s}{'goal':>7s}   load")
        rows = measure(paths, folder, args.repeat)
        profiles = {}
        over = {r["format"] for r in rows if r["ratio"] > r["goal"]}
        for fmt, src in paths.items():
            if args.profile or fmt in over:
                profiles[fmt] = profile(src, folder / f"profiled{src.suffix}")
                print(f"\n--- where `showroom recolour` spends its time: {fmt} ---\n"
                      f"{profiles[fmt]}")
    load1 = load_average()
    print(f"load average at the end {load1} (other processes share the CPUs)")
    for r in rows:
        if r["ratio"] > r["goal"]:
            print(f"{r['format']}: {r['ratio']:.2f}× the copy, over the goal of {r['goal']}×")
    write_results("recolour_command", {"image": what, "shape": list(SHAPE), "target": TARGET,
                                       "repeat": args.repeat, "load": [load0, load1],
                                       "records": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
