"""The render job, run in a worker process: Mitsuba renders of the picked product under one to six
lights, their display images, the colour-inconstancy ΔE00 between each pair of lights (the first
pair's map also as EXR) and the report.

The job talks to the server through its folder only: ``progress.json`` (written atomically: the
fraction done, the stage, the worker's process id) and a ``cancel`` file the server creates to
ask it to stop, checked between render passes.  A long render is split into equal passes (each
its own sampler seed; their mean weighted by samples is the render), so that progress moves and
a cancel is seen within a pass.  All lights share seeds (common random numbers: less noise
in their differences).  The worker process keeps one loaded Mitsuba scene
(:class:`~showroom.render.mitsuba.session.MitsubaSession`) for every pass and light of a job and
for its next jobs: another light, seed or colour of the same product updates the loaded scene
(its spectra, textures and sensor) instead of loading it again; another product loads afresh.
Each render equals a render of it alone with the same seed.

Display images: all renders on one exposure (``1 / Y`` at the 99.5th percentile of the first,
so the scene's highlights reach white; with ``expose_on_part``, of the part's pixels only), each adapted to D65 for the display from its own light's
white (CAT02, :func:`~showroom.render.mitsuba.render.xyz_to_outputs`): the pictures show what an
adapted eye sees, which is what the ΔE00 map measures (:mod:`.metamerism`).
"""

from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path

import numpy as np

from ...errors import InputError, ShowroomError
from ...io.jsonio import write_json
from ...io.spectrum_syntax import scene_under
from ...pipeline.options import ProductOptions
from ...pipeline.product import run_product
from ...render.backends import render_scene, validate_backend
from ...render.mitsuba.render import xyz_to_outputs
from ...render.mitsuba.session import MitsubaSession
from ...render.mitsuba.variants import select_variant
from ...validate.compare import write_delta_e_map
from .metamerism import (
    MEASURE_NOTE,
    colour_inconstancy_map,
    dye_inconstancy,
    light_white_XYZ,
    mean_colour_inconstancy,
    summarise,
)

__all__ = ["JobCancelled", "Progress", "run_render_job", "run_dress_job", "pass_plan", "warm_up",
           "worker_session", "describe_error"]

log = logging.getLogger("showroom.server")

# About this many samples a pass (a quarter of a second or so of llvm_ad_spectral here).
_PASS_SAMPLES = 600_000
_MAX_PASSES = 8


class JobCancelled(Exception):
    """The server asked the job to stop."""

class Progress:
    """Writes ``progress.json`` in the job folder; raises :class:`JobCancelled` once the server
    has created ``cancel`` there."""
    def __init__(self, job_dir):
        self.dir = Path(job_dir)
        self.pid = os.getpid()

    def cancelled(self) -> bool:
        return (self.dir / "cancel").exists()

    def __call__(self, fraction: float, stage: str) -> None:
        if self.cancelled():
            raise JobCancelled("cancelled")
        tmp = self.dir / f".progress.{self.pid}.tmp"
        tmp.write_text(json.dumps({"progress": round(float(fraction), 4), "stage": stage,
                                   "pid": self.pid, "time": time.time()}))
        os.replace(tmp, self.dir / "progress.json")


def pass_plan(width: int, height: int, spp: int) -> tuple[int, int]:
    """``(passes, spp per pass)``: equal passes of about :data:`_PASS_SAMPLES` samples, at most
    :data:`_MAX_PASSES`, covering at least ``spp``."""
    n = int(np.clip(round(width * height * spp / _PASS_SAMPLES), 1, min(_MAX_PASSES, spp)))
    return n, -(-spp // n)


def warm_up() -> int:
    """Import the renderer and pick its variant (the first job then starts at once)."""
    validate_backend("mitsuba")
    select_variant(None)
    return os.getpid()


def _part_mask(scene, objects, width: int, height: int):
    """The part's pixels from a pyrender segmentation of the same camera, or ``(None, why)``."""
    try:
        from ...render.preview import Preview, preview_available

        ok, why = preview_available()
        if not ok:
            return None, why
        with Preview(scene, width, height, samples=0, normal_maps=False) as p:
            mask = np.zeros((height, width), dtype=bool)
            for name in objects:
                mask |= p.object_mask(name)
        return mask, ""
    except Exception as exc:  # noqa: BLE001 - the mask is a refinement; the job goes on
        return None, f"{type(exc).__name__}: {exc}"


_SESSION: dict = {}


def worker_session():
    """This worker process's :class:`~showroom.render.mitsuba.session.MitsubaSession` (module
    docstring), made on first use."""
    session = _SESSION.get("session")
    if session is None:
        session = _SESSION["session"] = MitsubaSession()
    return session


def _render(scene, illuminant, payload, plan, progress, span, label):

    n_pass, per = plan
    total, samples, result = None, 0, None
    lo, hi = span
    session = worker_session()
    for k in range(n_pass):
        progress(lo + (hi - lo) * k / n_pass, f"{label}: pass {k + 1} of {n_pass}")
        try:
            result = render_scene(scene, backend="mitsuba", illuminant=illuminant.spectrum,
                                  spp=per, size=(payload["width"], payload["height"]),
                                  seed=payload["seed"] + k, progress=False,
                                  mesh_cache=payload.get("mesh_cache"), session=session)
        except BaseException:  # whatever the loaded scene holds now, the next render loads afresh
            session.close()
            raise
        xyz = result.xyz.astype(np.float64)
        total = xyz * result.spp if total is None else total + xyz * result.spp
        samples += result.spp
    return (total / samples).astype(np.float32), samples, result


def run_render_job(job_dir: str, payload: dict, render=None) -> dict:
    """Render the job in ``job_dir`` (module docstring); returns the report (also written to
    ``report.json``).  ``render``: what renders one light (default equal passes, ``_render``'s
    arguments and result; the room's progressive passes, :mod:`.progressive`).

    ``payload``: ``scene`` (the product with the visitor's colour applied), ``illuminants`` (one
    to six :class:`~.choices.Illuminant`), ``objects`` (the recoloured part's objects),
    ``width``, ``height``, ``spp``, ``seed``, ``tolerance``, ``request`` (the public parameters,
    copied into the report) and optionally ``mesh_cache``, ``dye_spectrum`` (the picked
    dye, for the dye-alone measure) and ``exposure`` (the display images' own).
    """
    t0 = time.perf_counter()
    folder = Path(job_dir)
    progress = Progress(folder)
    progress(0.01, "starting the renderer")
    scene = payload["scene"]
    lights = list(payload["illuminants"])
    w, h = int(payload["width"]), int(payload["height"])
    plan = pass_plan(w, h, int(payload["spp"]))
    n = len(lights)
    renders, samples, meta = [], 0, None
    for i, ill in enumerate(lights):
        span = (0.05 + 0.85 * i / n, 0.05 + 0.85 * (i + 1) / n)
        xyz, samples, result = (render or _render)(scene, ill, payload, plan, progress, span,
                                                   f"render {i + 1} of {n} ({ill.key})")
        renders.append(xyz)
        meta = result
    if meta is None:
        raise ValueError("a render job needs at least one light in payload['illuminants']")
    progress(0.91, "comparing")
    objects = payload.get("objects") or ()
    mask, why = None, "no part"
    if objects and (n >= 2 or payload.get("expose_on_part")):
        mask, why = _part_mask(scene_under(scene, lights[0].spectrum), objects, w, h)
        if mask is not None and not mask.any():
            mask, why = None, "the part is not in view"
    y = renders[0][..., 1]
    # The exposure: the 99.5th percentile of Y to white, over the part where asked (a room's
    # placed products, not its bright window), else over the frame.
    exposed = y[mask] if payload.get("expose_on_part") and mask is not None else y
    exposed = exposed[np.isfinite(exposed)]
    top = float(np.percentile(exposed, 99.5)) if exposed.size else 1.0
    exposure = float(np.clip(1.0 / top, 0.05, 50.0)) if top > 0 else 1.0
    if payload.get("exposure"):  # the caller's (a room: its white at the products to white)
        exposure = float(payload["exposure"])
    files: dict[str, str] = {}
    whites = [light_white_XYZ(ill.spectrum) for ill in lights]
    import colour

    for i, (xyz, ill, white) in enumerate(zip(renders, lights, whites), 1):
        name = f"render-{i}"
        xyz_to_outputs(xyz, folder / f"{name}.exr", folder / f"{name}.png",
                       illuminant_xy=colour.XYZ_to_xy(white), exposure=exposure)
        files[f"{name}.png"] = f"sRGB picture under {ill.label}, adapted to D65 for the display"
        files[f"{name}.exr"] = f"CIE XYZ render under {ill.label} (linear, unadapted)"
    report = {
        "request": payload.get("request", {}),
        "scene": scene.name,
        "illuminants": [ill.describe() for ill in lights],
        "render": {"backend": "mitsuba", "variant": meta.variant, "width": w, "height": h,
                   "spp": samples, "passes": plan[0], "seed": int(payload["seed"]),
                   "observer": meta.observer, "fallback": meta.fallback or None,
                   "notes": list(meta.notes)},
        "display": {"exposure": round(exposure, 5),
                    "adaptation": "CAT02 to D65 from each light's white (display images only)"},
    }
    if n >= 2:
        region = "the recoloured part" if mask is not None else \
            f"the whole frame (no part mask: {why})"
        report.update(_compare_lights(folder, list(zip(renders, whites, lights)), mask, region,
                                      exposure, payload, files, progress))
    files["report.json"] = "this report"
    report["files"] = files
    report["timings_s"] = {"total": round(time.perf_counter() - t0, 3)}
    progress(0.98, "writing the report")
    write_json(folder / "report.json", report)
    return report


def _compare_lights(folder: Path, shots: list, mask, region: str, exposure: float,
                    payload: dict, files: dict, progress) -> dict:
    """Colour inconstancy between every pair of lights (``shots``: ``(XYZ render, white,
    light)`` each): per-pair statistics over ``region``, the ΔE00 maps written (and listed in
    ``files``); returns the report's ``inconstancy`` (the first pair) and ``pairs``."""
    renders = [x for x, _, _ in shots]
    whites = [wh for _, wh, _ in shots]
    lights = [ill for _, _, ill in shots]
    n = len(shots)
    tolerance = float(payload.get("tolerance", 1.0))
    dye = payload.get("dye_spectrum")
    pairs = []
    matrix = [[0.0] * n for _ in range(n)]
    for a in range(n):
        for b in range(a + 1, n):
            dE = colour_inconstancy_map(renders[a], whites[a], renders[b], whites[b],
                                        exposure)
            headline = mean_colour_inconstancy(renders[a], whites[a], renders[b],
                                               whites[b], mask, exposure)
            stats = summarise(dE, mask, tolerance, headline)
            stats["region"] = region
            stats["lights"] = [a + 1, b + 1]
            stats["keys"] = [lights[a].key, lights[b].key]
            if dye is not None:
                stats["dye_alone_dE00"] = round(dye_inconstancy(dye, lights[a].spectrum,
                                                                lights[b].spectrum), 4)
            first_pair = a == 0 and b == 1
            name = "delta-e" if first_pair else f"delta-e-{a + 1}-{b + 1}"
            inside = dE[mask] if mask is not None else dE.ravel()
            vmax = max(2.0 * stats["tolerance"], float(np.percentile(inside, 99.0)))
            write_delta_e_map(folder / f"{name}.png", dE, mask, vmax=vmax,
                              title=f"ΔE00 {lights[a].key} vs {lights[b].key} (adapted)")
            files[f"{name}.png"] = (f"ΔE00 map between {lights[a].key} and "
                                    f"{lights[b].key} after adaptation (heat map)")
            if first_pair:
                write_delta_e_map(folder / "delta-e.exr", dE, mask)
                files["delta-e.exr"] = "ΔE00 values (float EXR, with the part mask)"
            stats["map"] = f"{name}.png"
            matrix[a][b] = matrix[b][a] = stats["mean_colour_dE00"]
            pairs.append(stats)
            progress(0.91 + 0.06 * len(pairs) / (n * (n - 1) // 2), "comparing")
    first = dict(pairs[0])
    first["note"] = MEASURE_NOTE
    if dye is not None and dye.estimated:
        first["dye_note"] = ("the dye's spectrum was recovered from a colour (Jakob "
                             "2019): one plausible reflectance among its metamers, so "
                             "its change under another light is an estimate")
    out: dict[str, dict] = {"inconstancy": first}
    worst = max(pairs, key=lambda p: p["mean_colour_dE00"])
    out["pairs"] = {"tolerance": tolerance, "matrix_dE00": matrix,
                       "pairs": pairs, "worst": worst["keys"],
                       "worst_dE00": worst["mean_colour_dE00"],
                       "warning": any(p["warning"] for p in pairs),
                       "note": MEASURE_NOTE}
    return out


def run_dress_job(job_dir: str, payload: dict) -> dict:
    """Dress a product with a fabric photograph: :func:`showroom.pipeline.product.run_product` (the
    ``showroom product`` flow) into ``job_dir/product``, its steps as the job's progress.

    ``payload``: ``product`` (a scene or glTF file), ``photo``, optionally ``mask`` (files),
    ``part``, ``regions`` (``"auto"``), ``colourways`` (``{name: colour}``), ``illuminants``
    (names or SPD files), ``size``, ``spp``, ``preview_only``, ``seed``, ``assets`` (the asset
    cache), ``request`` (the public parameters).  Returns the report: the product flow's
    results (its renders and the measured errors of every route) and the files."""
    t0 = time.perf_counter()
    folder = Path(job_dir)
    progress = Progress(folder)
    progress(0.01, "loading the product")

    def step(done: int, total: int, message: str) -> None:
        progress(0.02 + 0.95 * done / max(total, 1), f"{message} ({done} of {total})")

    out = folder / "product"
    try:
        options = ProductOptions(part=payload.get("part"), photo=payload.get("photo"),
                                 mask=payload.get("mask"), regions=payload.get("regions"),
                                 colourways=payload["colourways"],
                                 illuminants=payload["illuminants"], size=tuple(payload["size"]),
                                 spp=int(payload["spp"]),
                                 preview_only=bool(payload.get("preview_only")),
                                 seed=int(payload.get("seed", 0)), assets=payload.get("assets"))
        results = run_product(payload["product"], out, options, progress=step)
    except InputError as exc:  # without the server's file names (the product is named)
        title = payload.get("request", {}).get("product_title", "the product")
        raise InputError(f"{title}: {exc.message}") from None
    files = {}
    for p in sorted(out.rglob("*")):
        if p.is_file():
            files[str(p.relative_to(out))] = p.stat().st_size
    report = {"request": payload.get("request", {}), "kind": "dress", "product": results,
              "product_files": files, "contact_sheet": "index.html" if "index.html" in files
              else None, "files": {"report.json": "this report"},
              "timings_s": {"total": round(time.perf_counter() - t0, 3)}}

    progress(0.99, "writing the report")
    write_json(folder / "report.json", report)
    return report


def describe_error(exc: BaseException) -> str:
    """One line for a failed job."""
    if isinstance(exc, ShowroomError):
        return str(exc)
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")

