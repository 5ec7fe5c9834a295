"""Catalogue rendering: jobs (:mod:`showroom.app.batch_catalogue`) on a process pool or Dask, cached by
content, resumable, with a manifest and an HTML contact sheet.

Who does what.  Workers render (:func:`render_job`: the scene → XYZ, and the cross-validation
ΔE where asked) and send the pixels back; the client (this process) writes every file, so that
one process owns the output folder: no shared file system is needed for outputs (workers on a
remote cluster must see the input files at the same paths).  Each job's files are written to a
hidden temporary name and renamed into place (``.exr`` linear CIE XYZ, ``.png`` sRGB, a
``.thumb.png`` for large renders), then its sidecar ``.json`` records the job's content hash
and every output's SHA-256.  A job is cached when its sidecar holds the same hash and every
output exists with the recorded checksum, so a truncated or garbled file is found and redone.
A ``kill -9`` loses the renders in flight only; hidden temporary files are removed on the next
run (the folder is locked by one batch at a time).

Executors.  :class:`LocalPool` (default): ``concurrent.futures.ProcessPoolExecutor`` with spawned
workers; a worker that dies breaks the pool, which is rebuilt, and the jobs that were running are
run again one at a time to find the one that kills its worker (retried ``retries`` times, then
failed).  :class:`DaskExecutor`: ``dask.distributed`` on an existing
scheduler or a LocalCluster of N single-threaded worker processes on loopback; the scheduler
reschedules the tasks of a worker that dies.  Same seeds give the same images on every executor:
each worker renders with ``threads`` Dr.Jit threads (default 1), and with one thread Mitsuba's
LLVM back-end accumulates the film in a fixed order (with several, atomic adds make the last bits
vary, measured ~1e-7).

Cross-validation ΔE per output (``[catalogue] crossval``): CIEDE2000 (CIE 142-2001) in CIELAB
whose white has the illuminant's chromaticity (CIE 1931 2°) and the luminance of the physical
render's 99th percentile of Y (its brightest surfaces taken as white, the same white for both
images), over the pixels whose Y reaches 1 % of that white:

* ``noise``: a second render with seed + 1; the ΔE00 between two independent renders, divided by
  √2, estimates one render's ΔE00 against the converged image (for small noise ΔE00 is locally a
  norm of a Gaussian difference whose standard deviation is √2 times one render's);
* ``preview``: the pyrender preview of the same job against the physical render (how far the
  real-time preview can be trusted for this product, docs/architecture.md §Rendering); for a
  product on the studio stage over the pixels the product covers wholly (the stage's floor,
  where a rasteriser's per-vertex shadows cannot follow the physical render's, measured ~12
  ΔE00 a pixel on the Sheen Chair's, is left out), with the ΔE00 of the product's mean colours
  beside the per-pixel figures (the sidecar's ``region``, ``dE00_of_means``) and the sRGB
  gamut's part in it (``gamut_dE00_of_means``: how far the physical mean colour lies outside
  what an RGB renderer can show; ``dE00_of_means_in_gamut``: the preview against the physical
  render clipped to the gamut), which the contact sheet states beyond 0.5 ΔE00.

The worker's side is :mod:`showroom.app.batch_worker`, the executors
:mod:`showroom.app.batch_executors`; this module owns the output folder, the manifest, the
contact sheet and the batch itself.
"""

from __future__ import annotations

import contextlib
import csv
import html
import io
import json
import logging
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from ..colour.cie import illuminant_names
from ..colour.whatif import predict_colour
from ..errors import InputError
from ..io.atomic import atomic_path
from ..io.digest import sha256_of_file
from ..io.jsonio import write_json
from ..io.report import Report
from ..io.spectrum_syntax import whatif_source
from ..render.mitsuba.render import xyz_to_outputs

# The worker's side and the executors live in their own modules; their names stay importable here.
from .batch_executors import DaskExecutor, LocalPool, WorkerLost, open_executor  # noqa: F401
from .batch_worker import RenderOutcome, prepare_worker, render_job  # noqa: F401
from .common import progress as bar

__all__ = ["MARKER", "BatchSummary", "run_batch", "check_cached"]

log = logging.getLogger("showroom")

MARKER = ".showroom-batch"
_LOCK = ".showroom-batch.lock"
_SIDECAR_FORMAT = 1
_MANIFEST_EVERY_S = 5.0
_CSV_COLUMNS = ("id", "product", "colourway", "view", "illuminant", "status", "gltf_variants",
                "exr", "exr_sha256", "png", "png_sha256", "render_s", "worker_s",
                "mitsuba_variant", "width", "height", "spp", "seed", "crossval_method",
                "crossval_dE00_mean", "crossval_dE00_p95", "job_hash", "source_sha256",
                "geometry_sha256", "materials_sha256", "illuminant_sha256", "camera_sha256",
                "render_sha256", "settings_sha256", "colourway_sha256", "error")


# --- the output folder ---------------------------------------------------------------------------


@contextlib.contextmanager
def _locked(out: Path, write: bool = True) -> Iterator[Path]:
    """The folder for this batch alone: refused if another batch holds it; temporaries of an
    interrupted run (hidden files) are removed.  ``write=False`` only checks (a dry run)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("is a file; give a folder for the renders", out)
    if out.exists() and any(out.iterdir()) and not (out / MARKER).exists():
        raise InputError("exists and was not written by 'showroom batch'; choose another -o", out)
    if not write:
        yield out
        return
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("written by showroom batch\n")
    fd = os.open(out / _LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            import fcntl

            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # pragma: no cover - not POSIX: no lock
            pass
        except OSError:
            raise InputError("another 'showroom batch' is writing this folder", out) from None
        for dirpath, _, files in os.walk(out):
            for name in files:
                if name.startswith(".") and name not in (MARKER, _LOCK):
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(os.path.join(dirpath, name))
        yield out
    finally:
        os.close(fd)


def check_cached(job: Any, out: Path) -> tuple[dict | None, str]:
    """``(sidecar record, "cached")`` when the job's outputs are complete and intact, else
    ``(None, reason)``: ``new`` (never rendered), ``changed`` (its inputs changed) or
    ``corrupt`` (an output missing, or not the file that was written)."""
    side = Path(out) / f"{job.stem}.json"
    if not side.exists():
        return None, "new"
    try:
        record = json.loads(side.read_text(encoding="utf-8"))
        outputs = record["outputs"]
        digest = record["job_hash"]
    except (OSError, ValueError, KeyError, TypeError):
        return None, "corrupt"
    if digest != job.digest:
        return None, "changed"
    for entry in outputs.values():
        p = Path(out) / entry["path"]
        if (not p.is_file() or p.stat().st_size != entry["bytes"]
                or sha256_of_file(p) != entry["sha256"]):
            return None, "corrupt"
    return record, "cached"


def _thumbnail(xyz: np.ndarray, size: int) -> np.ndarray | None:
    """A box-filtered copy whose longest side is at most ``size`` (None if already small)."""
    h, w = xyz.shape[:2]
    k = math.ceil(max(h, w) / size)
    if k <= 1:
        return None
    h2, w2 = h // k, w // k
    return xyz[: h2 * k, : w2 * k].reshape(h2, k, w2, k, 3).mean(axis=(1, 3))


def _write_outputs(job, outcome: RenderOutcome, out: Path) -> dict:
    """The job's files, each renamed into place when complete, then its sidecar."""
    stem = out / job.stem
    stem.parent.mkdir(parents=True, exist_ok=True)
    white = job.white_xy if job.output.adapt else None
    targets = {"exr": stem.with_suffix(".exr"), "png": stem.with_suffix(".png")}
    if outcome.xyz is None:
        raise ValueError(f"job {job.id}: a failed outcome has no pixels to write")
    thumb = _thumbnail(outcome.xyz, job.output.thumbnail)
    if thumb is not None:
        targets["thumbnail"] = stem.with_name(stem.name + ".thumb.png")
    files = {}
    with contextlib.ExitStack() as stack:
        tmp = {}
        for key, dst in targets.items():
            t = dst.with_name(f".{dst.name}.{os.getpid()}.partial{dst.suffix}")
            stack.callback(t.unlink, missing_ok=True)
            tmp[key] = t
        report = xyz_to_outputs(outcome.xyz, tmp["exr"], tmp["png"], illuminant_xy=white,
                                exposure=job.output.exposure)
        if thumb is not None:
            xyz_to_outputs(thumb, None, tmp["thumbnail"], illuminant_xy=white,
                           exposure=job.output.exposure)
        for key, dst in targets.items():
            files[key] = {"path": dst.relative_to(out).as_posix(),
                          "sha256": sha256_of_file(tmp[key]),
                          "bytes": tmp[key].stat().st_size}
            os.replace(tmp[key], dst)
    t = outcome.timings
    record = {
        "format": _SIDECAR_FORMAT, "id": job.id, "product": job.product,
        "colourway": job.colourway, "view": job.view, "illuminant": job.illuminant,
        "gltf_variants": dict(job.gltf_variants), "job_hash": job.digest,
        "inputs": dict(job.inputs), "outputs": files,
        "render": {"backend": job.backend, "mitsuba_variant": outcome.variant,
                   "width": job.scene.render.width, "height": job.scene.render.height,
                   "spp": outcome.spp, "seed": job.scene.render.seed,
                   "scene_load": outcome.load},
        "render_s": float(t.get("total", 0.0)), "worker_s": outcome.worker_s,
        "timings_s": {k: round(float(v), 4) for k, v in t.items()}, "worker": outcome.worker,
        "crossval": outcome.crossval, "png_clipped": report["png_clipped"],
        "notes": list(outcome.notes),
        "rendered_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    write_json(stem.with_suffix(".json"), record)
    return record


# --- manifest and contact sheet ------------------------------------------------------------------


def _csv_row(r: dict) -> dict:
    inp, cv, out = r.get("inputs", {}), r.get("crossval") or {}, r.get("outputs", {})
    render = r.get("render", {})
    row = {k: r.get(k, "") for k in ("id", "product", "colourway", "view", "illuminant",
                                     "status", "render_s", "worker_s", "job_hash", "error")}
    row.update(
        gltf_variants=";".join(f"{k}={v}" for k, v in r.get("gltf_variants", {}).items()),
        exr=out.get("exr", {}).get("path", ""), exr_sha256=out.get("exr", {}).get("sha256", ""),
        png=out.get("png", {}).get("path", ""), png_sha256=out.get("png", {}).get("sha256", ""),
        mitsuba_variant=render.get("mitsuba_variant", ""), width=render.get("width", ""),
        height=render.get("height", ""), spp=render.get("spp", ""), seed=render.get("seed", ""),
        crossval_method=cv.get("method", ""), crossval_dE00_mean=cv.get("dE00_mean", ""),
        crossval_dE00_p95=cv.get("dE00_p95", ""),
        source_sha256=inp.get("source", {}).get("sha256", ""),
        **{f"{k}_sha256": inp.get(k, "") for k in ("geometry", "materials", "illuminant",
                                                   "camera", "render", "settings", "colourway")})
    return row


def write_manifest(out: Path, catalogue: Any, records: list[dict], summary: dict) -> None:
    """``manifest.json`` and ``manifest.csv`` (one row per output), both atomic."""
    write_json(out / "manifest.json", {
        "catalogue": {"name": catalogue.name, "path": str(catalogue.path),
                      "description": catalogue.description, "crossval": catalogue.crossval},
        "summary": summary, "outputs": records})
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=_CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for r in records:
        writer.writerow(_csv_row(r))
    with atomic_path(out / "manifest.csv") as tmp:
        tmp.write_text(buf.getvalue(), encoding="utf-8")


_SHEET_CSS = """table.sheet td{text-align:center;vertical-align:top}
table.sheet img{width:160px;image-rendering:pixelated;border:1px solid #ddd}
table.sheet .cap{font-size:.8em;color:#555}td.failed{background:#fbeaea}"""

# Beyond this the physical colour lies noticeably outside what any sRGB frame can show.
GAMUT_NOTE_DE00 = 0.5


def _crossval_caption(cv: dict) -> str:
    """The contact sheet's cross-validation line: the per-pixel mean ΔE00, the ΔE00 of the
    product's mean colours, and where the physical colour lies outside the sRGB gamut, that
    figure against the render clipped to the gamut."""
    mean, of_means = cv.get("dE00_mean"), cv.get("dE00_of_means")
    text = f"ΔE00 {mean:.2f} · " if isinstance(mean, float) else ""
    if isinstance(of_means, float):
        text += f"of the means {of_means:.2f}"
        if (cv.get("gamut_dE00_of_means") or 0.0) > GAMUT_NOTE_DE00:
            text += (f" ({cv['dE00_of_means_in_gamut']:.2f} within sRGB: the physical colour "
                     f"lies {cv['gamut_dE00_of_means']:.2f} outside it)")
        text += " · "
    return text


def _whatif_caption(job: Any, base_dir: Path, memo: dict) -> str:
    """The what-if of a colourway's dyes under the job's light from their colour under D65
    (docs/whatif.md: the ΔE00 radius that holds a real fabric of that colour with 95 %
    probability), ``what-if from D65: ±r ΔE00`` (per material where there are several); empty
    under D65 or for a colourway without dyes."""
    if job.illuminant.upper() == "D65" or not job.dyes:
        return ""
    names = {n.upper(): n for n in illuminant_names()}
    target = names.get(job.illuminant.upper()) or job.scene.lights[0].spectrum.to_sd()
    parts = []
    for material, dye in job.dyes:
        key = (dye, job.illuminant)
        if key not in memo:
            try:
                xyz, _ = whatif_source(dye, "D65", "10", base_dir)
                memo[key] = float(predict_colour(xyz, "D65", target, "10").radius)
            except InputError:  # a dye file gone since the catalogue was read
                memo[key] = None
        if memo[key] is not None:
            parts.append(f"{material} ±{memo[key]:.1f}" if len(job.dyes) > 1
                         else f"±{memo[key]:.1f}")
    return f"what-if from D65: {', '.join(parts)} ΔE00 · " if parts else ""


def write_contact_sheet(out: Path, catalogue: Any, records: list[dict],
                        summary: dict) -> Path:
    """``index.html``: one row per product × colourway × view, one column per illuminant."""
    report = Report(f"showroom batch: {catalogue.name}", out)
    if catalogue.description:
        report.paragraph(catalogue.description)
    report.paragraph(
        f"{summary['jobs']} outputs: {summary['rendered']} rendered, {summary['cached']} from "
        f"the cache, {summary['failed']} failed; {summary['executor']}; "
        f"{summary['wall_s']:.1f} s. PNGs are sRGB (IEC 61966-2-1) of the linear CIE XYZ EXRs.",
        note=True)
    if catalogue.crossval != "none":
        report.paragraph(f"Under each image: mean ΔE00 by cross-validation method "
                         f"'{catalogue.crossval}' (showroom.app.batch docstring; a studio "
                         "product's preview over the product's pixels, with the ΔE00 of their "
                         "mean colours, and where the physical colour lies outside the sRGB "
                         "gamut, which no RGB preview can show, that figure within it), then "
                         "the render time.", note=True)
    report.paragraph("Under a colourway with dyes rendered under another light than D65: the "
                     "what-if of each dye's colour (its D65 coordinates alone, docs/whatif.md), "
                     "the ΔE00 radius that holds a real fabric of that colour under the light "
                     "with 95 % probability.", note=True)
    jobs = {j.id: j for j in catalogue.jobs}
    memo: dict = {}
    cols = list(catalogue.illuminants)
    rows: dict[tuple, dict] = {}
    for r in records:
        rows.setdefault((r["product"], r["colourway"], r["view"]), {})[r["illuminant"]] = r
    parts = ["<style>" + _SHEET_CSS + "</style><table class=\"sheet\"><tr><th>product / "
             "colourway / view</th>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols)
             + "</tr>"]
    for (product, cw, view), cells in rows.items():
        parts.append(f"<tr><td>{html.escape(product)}<br>{html.escape(cw)}"
                     f"<br><span class=\"cap\">{html.escape(view)}</span></td>")
        for c in cols:
            cell = cells.get(c)
            if cell is None:
                parts.append("<td></td>")
            elif cell.get("status") == "failed":
                parts.append(f"<td class=\"failed\">failed<br><span class=\"cap\">"
                             f"{html.escape(str(cell.get('error', '')))}</span></td>")
            else:
                o = cell["outputs"]
                img = o.get("thumbnail", o["png"])["path"]
                job = jobs.get(cell["id"])
                cap = (_crossval_caption(cell.get("crossval") or {})
                       + (_whatif_caption(job, catalogue.path.parent, memo) if job else "")
                       + f"{cell.get('render_s', 0):.2f} s")
                parts.append(f"<td><a href=\"{html.escape(o['png']['path'])}\"><img src=\""
                             f"{html.escape(img)}\" loading=\"lazy\" "
                             f"alt=\"{html.escape(cell['id'])}\"></a><br>"
                             f"<span class=\"cap\">{html.escape(cap)}</span></td>")
        parts.append("</tr>")
    parts.append("</table>")
    report.parts.append("".join(parts))
    path = out / "index.html"
    with atomic_path(path) as tmp:
        tmp.write_text(report.html(), encoding="utf-8")
    return path


# --- the batch -----------------------------------------------------------------------------------


@dataclass
class BatchSummary:
    """What a batch did: counts, the records (one per job, catalogue order) and the files."""
    jobs: int
    rendered: int
    cached: int
    failed: int
    redone: dict
    wall_s: float
    executor: str
    records: list = field(repr=False, default_factory=list)
    manifest: Path | None = None
    contact_sheet: Path | None = None

    def to_dict(self) -> dict:
        return {"jobs": self.jobs, "rendered": self.rendered, "cached": self.cached,
                "failed": self.failed, "redone": self.redone, "wall_s": round(self.wall_s, 3),
                "executor": self.executor}


def run_batch(catalogue: Any, out: str | Path, executor: Any = None, *,
              progress: bool | None = None, render_fn: Callable[..., Any] | None = None,
              retries: int = 2, dry_run: bool = False) -> BatchSummary:
    """Render the catalogue's jobs that are not cached into ``out``; write the manifest and the
    contact sheet.  ``executor`` a :class:`LocalPool` or :class:`DaskExecutor` (default a new
    process pool, closed at the end; one passed in is left open); ``render_fn`` replaces
    :func:`render_job` (a picklable ``fn(job, threads)``, for tests and benchmarks);
    ``dry_run`` only checks the cache.  Workers are spawned processes, which re-import the
    main module: a script calling this needs an ``if __name__ == "__main__":`` guard.
    """
    t0 = time.perf_counter()
    with _locked(Path(out), write=not dry_run) as out:
        records: dict[str, dict] = {}
        todo: list[Any] = []
        reasons: dict[str, int] = {}
        for job in catalogue.jobs:
            rec, reason = check_cached(job, out)
            if rec is not None:
                records[job.stem] = {**rec, "status": "cached"}
            else:
                todo.append(job)
                reasons[reason] = reasons.get(reason, 0) + 1
        redone = {k: v for k, v in reasons.items() if k != "new"}
        if redone:
            log.info("re-rendering: %s", ", ".join(f"{v} {k}" for k, v in redone.items()))
        own = executor is None and todo and not dry_run
        if own:
            executor = LocalPool()
        label = executor.describe() if executor is not None else "none"
        counts = {"rendered": 0, "failed": 0}

        def ordered():
            return [records[j.stem] for j in catalogue.jobs if j.stem in records]

        def summary():
            return BatchSummary(len(catalogue.jobs), counts["rendered"],
                                len(catalogue.jobs) - len(todo), counts["failed"], redone,
                                time.perf_counter() - t0, label)

        last = time.perf_counter()
        try:
            if todo and not dry_run:
                stream = executor.run(render_fn or render_job, todo, retries)
                for job, outcome in bar(stream, total=len(todo), desc="batch", disable=progress
                                        if progress is None else not progress):
                    if isinstance(outcome, BaseException) or outcome.error:
                        err = outcome.error if isinstance(outcome, RenderOutcome) else \
                            f"{type(outcome).__name__}: {outcome}"
                        log.warning("%s: failed: %s", job.id, err)
                        records[job.stem] = {"id": job.id, "product": job.product,
                                             "colourway": job.colourway, "view": job.view,
                                             "illuminant": job.illuminant, "status": "failed",
                                             "error": err, "job_hash": job.digest,
                                             "inputs": dict(job.inputs)}
                        counts["failed"] += 1
                    else:
                        records[job.stem] = {**_write_outputs(job, outcome, out),
                                             "status": "rendered"}
                        counts["rendered"] += 1
                    if time.perf_counter() - last > _MANIFEST_EVERY_S:
                        write_manifest(out, catalogue, ordered(), summary().to_dict())
                        last = time.perf_counter()
        finally:
            if own:
                executor.close()
        result = summary()
        result.records = ordered()
        if not dry_run:
            write_manifest(out, catalogue, result.records, result.to_dict())
            result.manifest = out / "manifest.json"
            result.contact_sheet = write_contact_sheet(out, catalogue, result.records,
                                                       result.to_dict())
        else:
            result.records = [{"id": j.id, "status": "cached" if j.stem in records else
                               "to render"} for j in catalogue.jobs]
    return result

