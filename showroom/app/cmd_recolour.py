"""``showroom recolour IMAGE... --target T [--target T2 ...] -o OUT``: 2-D fabric colour mapping.

One output per image and target: several targets make colourways (``--target navy=lab:25,2,-25``
names one; the name goes into the output's file name).  Every output comes with its error figures:
the mean colour of the result against the target (CIEDE2000, colour-science), the pixels clipped,
and the chosen method's measured accuracy from ``benchmarks/bench_mapping_quality.py``.

Outputs are checked before any work (type, folder writable, never an input) and written to hidden
temporary files renamed into place only when every output has succeeded.  Temporary files an
interrupted run left behind (``kill -9``) are removed at the next start; an output that already
holds the same job (same input bytes, target, method and options, recorded in the file) is kept
and not recomputed, so a rerun after an interruption only does what is missing.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import re
from dataclasses import dataclass
from pathlib import Path

from ..colour.targets import TARGET_SYNTAX
from ..errors import InputError
from ..io.atomic import clean_partials
from ..io.digest import sha256_of_file
from ..io.images import IMAGE_EXTENSIONS, read_image, read_job_key, read_mask, write_image
from ..io.targets import parse_target
from ..texture.engine import recolour_image, region_mean_linear
from ..texture.mapping import MAPPING_METHODS, RIDGE, validate_method
from ..texture.mapping_quality import MEASURED, SOURCE
from ..texture.sigma import load_relation
from ..version import __version__
from .common import (
    add_bit_depth_argument,
    add_display_argument,
    add_json_argument,
    add_mapping_method_argument,
    check_output,
    load_display,
    print_json,
    progress,
    soft_proof,
)

log = logging.getLogger("showroom")

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_.-]{0,63}")


DESCRIPTION = ("Recolour textured fabric images, keeping their texture. Each output is "
               "reported with the mean colour of the result against the target (ΔE00), the pixels "
               "clipped and the method's measured accuracy. Methods: "
               + "; ".join(f"{m.name}: {m.summary} [{m.reference}]" for m in MAPPING_METHODS.values()))


def add_arguments(p) -> None:
    p.add_argument("images", nargs="+", metavar="IMAGE",
                   help="PNG, TIFF, JPEG or EXR (also the renderer's linear CIE XYZ EXR)")
    p.add_argument("--target", "-t", required=True, action="append", metavar="[NAME=]COLOUR",
                   help=f"{TARGET_SYNTAX}; repeat for colourways (one output per image and "
                   "target, named IMAGE_NAME.ext in the -o folder; NAME defaults to t1, t2, ...)")
    p.add_argument("-o", "--output", required=True,
                   help="output file (one image, one target) or folder (several)")
    add_mapping_method_argument(p)
    p.add_argument("--mask", help="mask image, white = recolour (one mask for all images)")
    p.add_argument("--sigma", help="texture strength σ_n for 'scaled': one value or r,g,b "
                   "in 8-bit code values (the chapter's units)")
    p.add_argument("--relation", help="σ relation JSON from 'showroom fit-sigma' for 'scaled'")
    p.add_argument("--ridge", type=float,
                   help=f"ridge on m for 'interreflection' (default {RIDGE:g})")
    add_bit_depth_argument(p)
    add_json_argument(p)
    add_display_argument(p)


def _method_params(args) -> dict:
    import numpy as np

    params = {}
    if args.sigma is not None:
        try:
            vals = [float(v) for v in args.sigma.split(",")]
        except ValueError:
            raise InputError(f"--sigma {args.sigma!r}: expected a number or r,g,b") from None
        if len(vals) not in (1, 3) or not all(np.isfinite(vals)) or min(vals) < 0:
            raise InputError(f"--sigma {args.sigma!r}: expected one or three non-negative numbers")
        params["sigma"] = np.array(vals) / 255.0
    if args.relation is not None:
        params["relation"] = load_relation(args.relation)
    if args.ridge is not None:
        if not (np.isfinite(args.ridge) and args.ridge >= 0):
            raise InputError(f"--ridge {args.ridge:g}: expected a non-negative number")
        params["ridge"] = args.ridge
    return params


@dataclass
class _Target:
    name: str
    text: str
    colour: object  # a ColourTarget


def parse_targets(texts) -> list[_Target]:
    """``[NAME=]COLOUR`` texts → named targets (names unique, default t1, t2, …)."""
    targets = []
    for k, text in enumerate(texts):
        name, sep, rest = text.partition("=")
        if sep and ":" not in name and not name.startswith("#"):
            if not _NAME.fullmatch(name):
                raise InputError(f"--target {text!r}: a colourway name is letters, digits, "
                                 "'_', '.', '-' (starting with a letter)")
            colour_text = rest
        else:
            name, colour_text = f"t{k + 1}", text
        targets.append(_Target(name, colour_text, parse_target(colour_text)))
    names = [t.name for t in targets]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"--target names repeat ({', '.join(dup)}); give each colourway its own")
    return targets


def _outputs(args, targets) -> list[tuple[str, _Target, Path]]:
    """``(input, target, output)`` for every job, every output checked before any work."""
    inputs = [Path(i) for i in args.images]
    guarded = inputs + [args.mask, args.display, args.relation]
    out = Path(args.output)
    several = len(inputs) > 1 or len(targets) > 1
    if not several and not (out.is_dir() or str(args.output).endswith(os.sep)):
        return [(args.images[0], targets[0], check_output(out, guarded, image=True))]
    what = "several images" if len(inputs) > 1 else "several targets"
    if out.exists() and not out.is_dir():
        raise InputError(f"{what} need an output folder, not a file", out)
    if not out.exists() and out.suffix.lower() in IMAGE_EXTENSIONS:
        raise InputError(f"{what} need an output folder, and this looks like a file name; "
                         "give a folder (e.g. -o out/)", out)
    jobs = []
    for src in inputs:
        for t in targets:
            name = f"{src.stem}_{t.name}{src.suffix}" if len(targets) > 1 else src.name
            jobs.append((str(src), t, out / name))
    names = [d.name for _, _, d in jobs]
    if len(set(names)) != len(names):
        raise InputError("several inputs share a file name; recolour them separately", out)
    return [(s, t, check_output(d, guarded, image=True)) for s, t, d in jobs]


def _file_digest(path, cache: dict) -> str:
    if path is None:
        return ""
    key = str(path)
    if key not in cache:
        try:
            cache[key] = sha256_of_file(path)
        except OSError as exc:
            raise InputError(f"cannot read ({exc.strerror or exc})", path) from None
    return cache[key]


def _job_key(args, src, target: _Target, dst: Path, digests: dict) -> str:
    """What an output was made from: input bytes, target, method, options, package version."""
    parts = [__version__, _file_digest(src, digests), target.text, args.method.lower(),
             str(args.sigma), _file_digest(args.relation, digests), str(args.ridge),
             _file_digest(args.mask, digests), _file_digest(args.display, digests),
             str(args.bit_depth), dst.suffix.lower()]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:32]


def _remove_if_empty(folder: Path) -> None:
    """Remove ``folder`` if it is an empty directory (one made for outputs, on failure)."""
    if folder.is_dir() and not any(folder.iterdir()):
        folder.rmdir()


def error_figures(result, source, mask, target) -> dict:
    """The mean colour of the result's region against the target, CIEDE2000 by colour-science.

    Both in CIELAB of linear sRGB (D65, 2°, the sRGB reference; XYZ images through the matrix).
    The target is the one asked for, unclipped (an out-of-gamut target shows its real shortfall);
    ``mean`` is the source region's linear mean, as a spectrophotometer would measure it.
    """
    import colour
    import numpy as np

    got = region_mean_linear(result, mask)
    want = region_mean_linear(source, mask) if target.is_mean else target.linear_srgb()
    cs = colour.RGB_COLOURSPACES["sRGB"]
    lab = [colour.XYZ_to_Lab(np.asarray(cs.matrix_RGB_to_XYZ) @ v, cs.whitepoint)
           for v in (got, want)]
    return {
        "mean_dE00": round(float(colour.delta_E(lab[0], lab[1], method="CIE 2000")), 4),
        "mean_Lab": [round(float(v), 3) for v in lab[0]],
        "target_Lab": [round(float(v), 3) for v in lab[1]],
        "reference": "mean linear sRGB of the region vs the target, CIELAB D65 2° (sRGB), "
                     "CIEDE2000 (colour-science)",
    }


def measured_accuracy(method: str) -> dict | None:
    """The method's figures from the package's benchmark table, or ``None`` if not measured."""
    m = MEASURED.get(method)
    if m is None:
        return None
    return {**m, "units": "mean pixel ΔE*ab", "source": SOURCE}


def accuracy_line(method: str, acc: dict | None) -> str:
    if acc is None:
        return f"method {method}: no measured accuracy"
    shoe = acc["shoe_cross_colour"]
    pair = "Beach→Midnight"
    shoe_txt = f", {shoe[pair]:.2f} shoe {pair}" if pair in shoe else ""
    return (f"method {method}: measured {acc['wicker_self_reproduction']:.2f} ΔE*ab wicker "
            f"self-reproduction{shoe_txt} (benchmarks/bench_mapping_quality.py)")


def run(args) -> int:

    targets = parse_targets(args.target)
    method = validate_method(args.method)
    params = _method_params(args)
    display = load_display(args.display)
    if args.mask is not None and not Path(args.mask).is_file():
        raise InputError("no such mask file", args.mask)
    jobs = _outputs(args, targets)
    for src in dict.fromkeys(s for s, _, _ in jobs):
        if not Path(src).is_file():
            raise InputError("no such file" if not Path(src).exists() else
                             "is a folder, not an image", src)
    staged_name, keys, done, ready = _resume(args, jobs)
    accuracy = measured_accuracy(method.name)
    reports = []
    images: dict = {}
    masks: dict = {}
    warnings: list[tuple[str, str]] = []  # said once every output has succeeded
    new_folders = {d.parent for _, _, d in jobs if not d.parent.exists()}
    with contextlib.ExitStack() as stack:
        for folder in sorted(new_folders, reverse=True):  # made for outputs: gone on failure
            stack.callback(_remove_if_empty, folder)
        staged = [(staged_name[d], d) for d in sorted(ready)]  # renamed when all have succeeded
        todo = [j for j in jobs if j[2] not in done and j[2] not in ready]
        for src, target, dst in progress(todo, desc="recolour"):
            if src not in images:
                images.clear()  # one source image in memory at a time (targets loop inside)
                images[src] = read_image(src)
            image = images[src]
            mask = None
            if args.mask is not None:
                if image.shape not in masks:
                    masks[image.shape] = read_mask(args.mask, image.shape)
                mask = masks[image.shape]
            work = image.as_linear_srgb() if image.encoding == "xyz" else image
            try:
                result, report = recolour_image(work, target.colour, method.name, mask, **params)
            except InputError as exc:
                raise exc.with_path(src)
            if image.encoding == "xyz":  # back to the renderer's XYZ
                result = image.with_linear(result.linear_rgb())
            report["error"] = error_figures(result, image, mask, target.colour)
            if display is not None:
                result = _soft_proof(result, report, display, args.display)
            tmp = staged_name[dst]
            stack.callback(tmp.unlink, missing_ok=True)
            report["clipped_on_write"] = write_image(tmp, result, bit_depth=args.bit_depth,
                                                     job=keys[dst])
            staged.append((tmp, dst))
            report.update(input=str(src), output=str(dst), colourway=target.name,
                          target=target.colour.describe(), colour=image.colour_note(),
                          measured_accuracy=accuracy, status="written")
            if image.assumed:
                warnings.append((src, image.colour_note()))
            if report["clipped_pixels"]:
                warnings.append((src, f"{report['clipped_pixels']} pixel(s) clipped to the sRGB "
                                      "gamut"))
            warnings += [(src, note) for note in report["notes"]]
            reports.append(report)
        for tmp, dst in staged:
            os.replace(tmp, dst)
        stack.pop_all()
    for src, text in dict.fromkeys(warnings):
        log.warning("%s: %s", src, text)
    for src, target, dst in jobs:
        if dst in done or dst in ready:
            reports.append({"input": str(src), "output": str(dst), "colourway": target.name,
                            "status": "up to date" if dst in done else
                            "finished by an interrupted run", "method": method.name})
    order = {str(d): k for k, (_, _, d) in enumerate(jobs)}
    reports.sort(key=lambda r: order[r["output"]])
    if args.json:
        print_json(reports[0] if len(reports) == 1 else
                   {"images": reports, "measured_accuracy": accuracy})
        return 0
    _print_reports(reports)
    print(accuracy_line(method.name, accuracy))
    return 0


def _resume(args, jobs):
    """``(staged name, job key, done, ready)`` of each output: an output (or an output staged by
    an interrupted run) that holds this job is kept; other partial files are removed."""
    staged_name = {dst: dst.with_name(f".{dst.stem}.partial{dst.suffix}") for _, _, dst in jobs}
    digests: dict = {}
    keys = {dst: _job_key(args, src, t, dst, digests) for src, t, dst in jobs}
    done = {dst for dst in keys if read_job_key(dst) == keys[dst]}
    ready = {dst for dst in keys if dst not in done
             and read_job_key(staged_name[dst]) == keys[dst]}
    keep = {staged_name[d] for d in ready}
    for f in clean_partials([d for _, _, d in jobs], keep=keep):
        log.info("removed %s, left by an interrupted run", f)
    return staged_name, keys, done, ready


def _soft_proof(result, report: dict, display, profile_path):
    """The result as the display's drive values in its own dtype, the proof noted in ``report``."""
    drive, report["display"], notes = soft_proof(result.linear_rgb(), display, profile_path,
                                                 result.rgb.dtype)
    report["notes"] = list(report["notes"]) + notes
    return result.with_rgb(drive, encoding="srgb")


def _print_reports(reports: list[dict]) -> None:
    """One line per output: its error against the target, or why it was not recomputed."""
    for r in reports:
        if r["status"] != "written":
            print(f"{r['input']} -> {r['output']}: {r['status']} (the file records this job), "
                  "not recomputed")
            continue
        e = r["error"]
        print(f"{r['input']} -> {r['output']}: {r['method']}, mean ΔE00 {e['mean_dE00']:.2f} "
              f"vs the target {r['target'].get('target', '')}, "
              f"{r['clipped_pixels']} of {r['region_pixels']} pixels clipped; {r['colour']}")
