"""The product flow as typed stages: a product and its colourways → recoloured textures → the
dressed 3-D product rendered under several lights → every picture cross-validated against the
physical render → report and GLB.

:func:`run_product` is what ``showroom product``, the web showroom, the batch runner and
:func:`showroom.product` run.  Each stage is a function from typed values to typed values that can
be called and tested on its own:

1. :func:`showroom.pipeline.load.load_product` — the product (a GLB/glTF file, a scene file, or a
   product the project generates: :mod:`showroom.assets.products`) on the studio stage
   (:mod:`showroom.pipeline.studio`), the part to dress, its texture and the region to recolour;
2. :func:`showroom.pipeline.colourways.recolour_textures` — each colourway's texture, the 2-D
   mapping (:mod:`showroom.texture.engine`) of that texture inside the region;
3. :func:`render_grid` — every colourway × illuminant rendered physically (Mitsuba, spectral; one
   loaded scene, :class:`~showroom.render.mitsuba.session.MitsubaSession`), its samples in two
   halves whose difference is the Monte-Carlo noise floor, and as a preview (pyrender; one kept
   preview per light, drawn in a thread while Mitsuba samples: :mod:`showroom.pipeline.previews`),
   with the renderer's own masks of the part and of the recoloured region; meanwhile another
   thread measures what needs no render (each texture against its region, the metamer mismatch
   regions);
4. :func:`crossval_grid` — the routes of :mod:`showroom.validate.crossval_product` (preview,
   photo-only recolour, image-only relight) measured over the recoloured region;
5. :func:`results_of` and :func:`showroom.pipeline.report.write_product_report` — ``results.json``
   and ``index.html``; ``product.glb`` holds one KHR_materials_variants variant per colourway
   whose texture is exactly the one rendered.

The folder is built beside its destination and renamed into place at the end
(:mod:`showroom.pipeline.output`): a failed or interrupted run leaves no partial output.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import math
import shutil
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Iterator, Mapping
from typing import Any, Callable

import numpy as np

from ..colour.cie import illuminant_names
from ..errors import InputError
from ..io.gltf.product import write_product_glb
from ..io.images import write_mask
from ..io.jsonio import write_json
from ..io.spectrum_syntax import illuminant_spectrum, scene_under
from ..render.mitsuba.masks import coverage, primary_hits, region_coverage
from ..render.mitsuba.render import xyz_to_outputs
from ..render.mitsuba.session import MitsubaSession
from ..texture.mapping import validate_method
from ..validate.compare import write_delta_e_map
from ..validate.scene_white import scene_light
from ..validate.crossval_product import (
    explain,
    noise_floor,
    noise_floor_of_halves,
    recolour_render,
    region_delta_e,
    region_whatif,
    relight_render,
)
from .background import Background
from .colourways import metamer_mismatch, recolour_textures, scene_for, texture_mean_Y
from .disk_cache import cached
from .intent import intent_checks, region_checks
from .load import ProductSetup, cache_root, load_product, parse_colourways, slug
from .options import MAX_RENDERS, ProductOptions
from .output import RESULTS_FILE, abandon_output, finish_output, prepare_output
from .previews import PreviewWork
from .report import write_product_report
from .resume import RenderCells
from .studio import short_name

log = logging.getLogger("showroom")

__all__ = ["run_product", "checked_illuminants", "GridRenders", "render_grid", "grid_scenes",
           "original_scene", "crossval_grid", "results_of", "sampler_text"]


def checked_illuminants(items: Any) -> list[str]:
    """The illuminant names of a run (``["D65", "A,FL11"]`` → three), each resolved now so that
    an unknown name or a bad SPD file stops the run before any work."""
    out: list[str] = []
    for item in items:
        for name in str(item).split(","):
            name = name.strip()
            if not name:
                continue
            illuminant_spectrum(name)
            if name in out:
                raise InputError(f"illuminant {name!r} is given twice")
            out.append(name)
    if not out:
        raise InputError("--illuminant needs at least one illuminant")
    return out


class _Progress:
    """A tqdm bar on stderr (where wanted) and/or a ``(done, total, message)`` callback."""
    def __init__(self, total: int, progress: bool | Callable | None):
        from tqdm import tqdm

        self.callback = progress if callable(progress) else None
        show = progress if isinstance(progress, bool) else (progress is None and
                                                             sys.stderr.isatty())
        self.bar = tqdm(total=total, desc="product", unit="step", file=sys.stderr,
                        disable=not show, leave=False)
        self.done, self.total = 0, total

    def step(self, message: str) -> None:
        self.done += 1
        self.bar.set_postfix_str(message, refresh=False)
        self.bar.update(1)
        if self.callback is not None:
            self.callback(self.done, self.total, message)

    def close(self) -> None:
        self.bar.close()


class _StageClock:
    """Wall seconds of each stage of a run, and the profile ``results.json`` keeps of them."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextlib.contextmanager
    def __call__(self, stage: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - t0

    def profile(self, grid: Mapping[str, float], total: float,
                overlapped: Mapping[str, float] | None = None) -> dict:
        """``stages``: each stage's seconds, the render stage split into its parts (masks, Mitsuba
        scene building and loading, compilation, sampling, the previews' visibility trace, the wait
        for the previews, and the rest: writing the images and noise floors); ``overlapped``:
        the seconds of work done in other threads meanwhile (the previews; the checks that need
        no render), not part of the stages' wall time; ``mitsuba_sampling_s`` and
        ``share_sampling`` (of the whole run), what a run costs beyond its samples."""
        stages: dict[str, Any] = {k: round(v, 3) for k, v in self.seconds.items()}
        render = self.seconds.get("render", 0.0)
        parts = {k: round(v, 3) for k, v in grid.items()}
        parts["writing"] = round(max(render - sum(grid.values()), 0.0), 3)
        stages["render"] = {"total": round(render, 3), **parts}
        sampling = float(grid.get("mitsuba_sampling", 0.0))
        return {"stages": stages, "total_s": total, "mitsuba_sampling_s": round(sampling, 3),
                "share_sampling": round(sampling / total, 3) if total > 0 else None,
                "overlapped": {k: round(v, 3) for k, v in (overlapped or {}).items()}}


def _checked_request(product: Any, out: Path, options: ProductOptions) -> tuple[dict, list, str]:
    """The run's colourways (empty for the product's own variants), illuminants and mapping
    method, checked before anything is read: at least one colourway, at most
    :data:`MAX_RENDERS` renders, and an output folder that is not an input's."""
    want_variants = options.colourways == "variants"
    cws = {} if want_variants else parse_colourways(options.colourways or {})
    if not cws and not want_variants:
        raise InputError("give at least one --colourway NAME=COLOUR")
    ills = checked_illuminants(options.illuminants)
    method = validate_method(options.method).name
    if len(cws) * len(ills) > MAX_RENDERS:
        raise InputError(f"{len(cws)} colourways x {len(ills)} illuminants is more than "
                         f"{MAX_RENDERS} renders; split the job")
    inputs = [p for p in (product, options.photo, options.mask)
              if isinstance(p, (str, Path)) and Path(p).exists()]
    for p in inputs:
        if Path(p).resolve() == out.resolve() or out.resolve() in Path(p).resolve().parents:
            raise InputError("the output folder would overwrite an input; choose another -o", out)
    return cws, ills, method


def run_product(product: Any, out_dir: str | Path, options: ProductOptions, *,
                progress: bool | Callable | None = None) -> dict:
    """Run the whole flow (module docstring) and return the content of ``results.json``.

    Parameters
    ----------
    product : path or str
        A GLB/glTF file, a scene file (TOML) or the name of a generated product.
    out_dir : path
        The output folder (replaced whole, atomically; never an input's folder).
    options : ProductOptions
        Colourways, illuminants, region, size, samples, …
    progress : bool or callable, optional
        True/False for a bar on stderr, or a callable ``(done, total, message)``.
    """
    t_start = time.perf_counter()
    want_variants = options.colourways == "variants"
    cws, ills, method = _checked_request(product, Path(out_dir), options)
    out = Path(out_dir)
    assets = Path(options.assets) if options.assets is not None else cache_root()
    w, h = options.size
    clock = _StageClock()
    with clock("load"):  # the product, its part and its region
        setup = load_product(product, assets, options, aspect=w / h)
    if want_variants:
        if not setup.variants:
            raise InputError("has no KHR_materials_variants variants to cross-validate; give "
                             "colourways (showroom product ... --colourway NAME=COLOUR)",
                             setup.source)
        cws = {v: None for v in setup.variants}
    tmp = prepare_output(out, RESULTS_FILE)
    side = export = None
    try:
        with clock("recolour"):
            textures = recolour_textures(setup, cws, method, tmp / "textures")
        # what needs no render, measured (and the GLB written) while the grid renders
        side = Background(_side_checks, setup, textures, ills, not options.preview_only)
        export = Background(_write_glb, setup, textures, tmp / "product.glb")
        n_phys = 0 if options.preview_only else len(cws) * len(ills) + 1
        bar = _Progress(1 + n_phys + len(cws) * len(ills) + 1, progress)
        try:
            with clock("render"):
                grid = render_grid(setup, textures, ills, options, tmp, bar)
            maps = _Maps()
            try:
                with clock("crossval"):
                    checks = side.result()
                    routes = crossval_grid(setup, textures, grid, method, tmp, checks, maps)
                    # docs/regions.md §Checks
                    intent_checks(setup, textures, grid, routes, ills, tmp, checks["regions"])
                with clock("export"):  # written meanwhile: its wait
                    glb = export.result()
            finally:
                with clock("crossval"):  # the ΔE maps drawn meanwhile
                    maps.wait()
            bar.step("product.glb")
        finally:
            bar.close()
        results = results_of(setup, textures, grid, routes, glb, options, ills, method)
        with clock("report"):
            write_product_report(tmp, results)
        results["seconds"] = round(time.perf_counter() - t_start, 2)
        results["profile"] = clock.profile(grid.timings, results["seconds"],
                                           {**grid.overlapped, "checks": side.seconds,
                                            "export": export.seconds})
        write_json(tmp / RESULTS_FILE, results)
        finish_output(tmp, out)
    except BaseException as exc:
        if side is not None:
            side.cancel()
        if export is not None:
            export.cancel()
        abandon_output(tmp, out, exc)  # a write without room: one OutputError naming out
        raise
    return results


# Metamer mismatch regions of this process, by colour and light: a colour's region (linear
# programmes, a second or so each) is the same in every run that asks for it.
_MISMATCH: dict[tuple, Any] = {}
_MISMATCH_KEPT = 256


def _mismatch_of(info: dict, ill: str) -> Any:
    """:func:`~showroom.pipeline.colourways.metamer_mismatch`, once per colour and light."""
    key = (info.get("_variant"), bool(info.get("_spectrum")),
           tuple(float(v) for v in np.asarray(info["target_XYZ_D65"]).ravel()), ill)
    if key not in _MISMATCH:
        if len(_MISMATCH) >= _MISMATCH_KEPT:
            _MISMATCH.clear()
        _MISMATCH[key] = _mismatch_kept(info, ill)
    return copy.deepcopy(_MISMATCH[key])


def _mismatch_kept(info: dict, ill: str) -> Any:
    """:func:`~showroom.pipeline.colourways.metamer_mismatch`, kept on disk
    (:mod:`~showroom.pipeline.disk_cache`) by the colour's coordinates and the light's spectrum:
    the 258 linear programmes of a colour's region under a light (a second or more here) are
    the same in every run that asks for it."""
    if info.get("_variant") is not None or info.get("_spectrum"):
        return metamer_mismatch(info, ill)  # nothing to compute: None at once
    light = illuminant_spectrum(ill)
    params = {"XYZ_D65": [float(v) for v in np.asarray(info["target_XYZ_D65"]).ravel()],
              "light": [np.asarray(light.wavelengths, np.float64).tolist(),
                        np.asarray(light.values, np.float64).tolist()]}
    return cached("metamer-mismatch", "showroom.pipeline.colourways", [], params,
                  lambda: metamer_mismatch(info, ill))


def _side_checks(setup: ProductSetup, textures: dict, ills: list[str], physical: bool) -> dict:
    """What a run measures of its colourways without a render (run in a thread while the grid
    renders: :class:`~showroom.pipeline.background.Background`): each texture against its region
    (:func:`~showroom.pipeline.intent.region_checks`), the metamer mismatch region of each
    colourway's colour under each light but D65 (``physical``: only where there are physical
    renders to relight), and the shown texture's mean luminance over the region."""
    out: dict[str, Any] = {"regions": region_checks(setup, textures),
                           "mismatch": {}, "texture_mean_Y": None}
    if physical:
        out["texture_mean_Y"] = texture_mean_Y(setup)
        out["mismatch"] = {(cw, ill): _mismatch_of(info, ill)
                           for cw, info in textures.items() for ill in ills if ill != "D65"}
    return out


@dataclass
class GridRenders:
    """What :func:`render_grid` made: the region's pixel mask and its share of the frame, each
    colourway × illuminant's physical XYZ (``physical``) and preview XYZ (``previews``), the
    original product under D65, the render entries of ``results.json`` and the renderer used."""
    mask: np.ndarray
    product_share: float
    measurable: bool
    entries: list[dict] = field(default_factory=list)
    physical: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)
    previews: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)
    original_d65: np.ndarray | None = None
    renderer: str | None = None
    preview_note: str | None = None
    spp_used: int | None = None
    # seconds spent inside the grid, by kind: Mitsuba's scene building and loading, its Dr.Jit
    # compilation, its sampling, the previews' visibility trace and the wait for the previews after
    # the physical renders (the rest is writing images, noise floors)
    timings: dict[str, float] = field(default_factory=lambda: dict.fromkeys(
        ("masks", "mitsuba_scene", "mitsuba_compile", "mitsuba_sampling", "preview_build",
         "preview_wait"), 0.0))
    # seconds of work done in another thread beside the grid (the previews' worker)
    overlapped: dict[str, float] = field(default_factory=dict)

    def add_physical(self, result: Any) -> None:
        """Account a physical render's own timings (RenderResult.timings)."""
        t = result.timings
        compile_s = float(t.get("compile", 0.0))
        self.timings["mitsuba_compile"] += compile_s
        self.timings["mitsuba_sampling"] += float(t["render"]) - compile_s
        self.timings["mitsuba_scene"] += sum(float(t.get(k, 0.0)) for k in
                                             ("setup", "build", "load", "convert"))


def render_grid(setup: ProductSetup, textures: dict, ills: list[str], options: ProductOptions,
                folder: Path, bar: _Progress) -> GridRenders:
    """Stage 3: the masks, the original under D65, and every colourway × illuminant rendered
    physically (its samples in two halves: the noise floor) and as a preview (in a thread of its
    own while the physical renders sample: :mod:`showroom.pipeline.previews`); images written
    into ``folder``."""
    size, spp, seed, variant = options.size, options.spp, options.seed, options.mitsuba_variant
    session = _take_session()  # one load for every physical render of the grid
    finished = False
    cells = RenderCells(folder)  # a killed run's finished renders reused (pipeline/resume.py)
    previews = None
    try:
        base = setup.scene.with_render(width=size[0], height=size[1], spp=spp, seed=seed)
        setup.scene = base
        grid = _masks(setup, base, size, variant, folder)
        bar.step("masks")
        scenes = grid_scenes(setup, textures, ills)
        lights = {ill: scene_light(scenes[(cw, ill)]) for cw, ill in scenes}
        stems = {(cw, ill): f"{cw}_{slug(ill)}" for cw, ill in scenes}
        preview_ok, note = _preview_available()
        grid.preview_note = None if preview_ok else note
        if preview_ok:  # drawn while the physical renders sample
            previews = PreviewWork(scenes, list(setup.objects), folder, stems, _write_png, lights)
            grid.timings["preview_build"] = previews.build_s
        if not options.preview_only:
            original = original_scene(setup)
            # in halves as the cells are, so that it takes their seeds and sample counts: the
            # recolour route compares two renders of the same samples' pattern, as it did when
            # every render took one seed
            r = cells.render(original, progress=False, variant=variant, session=session,
                             **({"halves": True} if spp > 1 else {}))
            grid.add_physical(r)
            grid.original_d65 = np.asarray(r.xyz, np.float64)
            _write_render(folder, "original_D65", grid.original_d65,
                          scene_light(original).white_xy)
            bar.step("original D65")
            grid.renderer, grid.spp_used = r.variant, int(r.spp)
        for (cw, ill), scene in scenes.items():
            stem, light = stems[(cw, ill)], lights[ill]
            entry: dict[str, Any] = {"colourway": cw, "illuminant": ill,
                                     "target": textures[cw]["target"], "mask": f"{stem}_mask.png"}
            shutil.copyfile(folder / "region_mask.png", folder / entry["mask"])
            if not options.preview_only:
                # the picture's samples in two halves: their difference is its noise floor (one
                # sample per pixel has no halves: a second render at the next seed)
                noise = {"halves": True} if spp > 1 else {"more_seeds": (seed + 1,)}
                r1 = cells.render(scene, progress=False, variant=variant, session=session,
                                  **noise)
                grid.add_physical(r1)
                bar.step(f"{cw} {ill}")
                xyz = np.asarray(r1.xyz, np.float64)
                grid.physical[(cw, ill)] = xyz
                entry.update(_write_render(folder, stem, xyz, light.white_xy))
                entry["noise_floor"] = _noise_floor(r1, grid.mask, light)
            if previews is not None:
                entry["preview"] = f"{stem}_preview.png"
            grid.entries.append(entry)
        if previews is not None:
            t_wait = time.perf_counter()
            grid.previews = previews.result()
            previews_s, previews = previews.seconds, None
            grid.timings["preview_wait"] = time.perf_counter() - t_wait
            grid.overlapped["preview"] = previews_s
        for cw, ill in scenes:
            bar.step(f"{cw} {ill} preview")
        if (resumed := cells.summary()) is not None:
            setup.notes.append(resumed)
        finished = True
    finally:
        if previews is not None:  # a failure before the previews were collected
            previews.cancel()
        _give_back_session(session, finished)
    return grid


def grid_scenes(setup: ProductSetup, textures: dict, ills: list[str]) -> dict:
    """``(colourway, illuminant) → scene`` of the grid: the product dressed in each colourway
    (:func:`~showroom.pipeline.colourways.scene_for`) under each light, in that order (the
    order the grid renders them)."""
    scenes = {}
    for cw, info in textures.items():
        dressed = scene_for(setup, info.get("_path"), cw, info.get("_variant"), info)
        for ill in ills:
            scenes[(cw, ill)] = scene_under(dressed, ill)
    return scenes


def original_scene(setup: ProductSetup):
    """The product as it is, under D65: the photo-only recolour route's picture."""
    return scene_under(scene_for(setup, None, "original"), "D65")


# The loaded Mitsuba scene of this process's last finished grid, for the next run (a server's
# next job, a colourway asked again): its session re-dresses it as it does between cells, so the
# next run of the same product loads nothing (another product's scene is loaded afresh).  One at
# a time: a run that finds it taken makes its own.
_SESSIONS: list[MitsubaSession] = []
_SESSIONS_LOCK = threading.Lock()


def _take_session() -> MitsubaSession:
    with _SESSIONS_LOCK:
        return _SESSIONS.pop() if _SESSIONS else MitsubaSession()


def _give_back_session(session: MitsubaSession, finished: bool) -> None:
    """Keep ``session`` for the next run where its grid finished and none is kept already;
    otherwise drop what it holds."""
    with _SESSIONS_LOCK:
        if finished and not _SESSIONS:
            _SESSIONS.append(session)
            return
    session.close()


def _noise_floor(result: Any, mask: np.ndarray, light: Any) -> float | None:
    """A physical render's Monte-Carlo noise floor over ``mask``: from its two halves, or from
    its render at a second seed."""
    if "halves" in result.extra:
        (a, b), (n_a, n_b) = result.extra["halves"], result.extra["half_spp"]
        return noise_floor_of_halves(np.asarray(a, np.float64), np.asarray(b, np.float64), n_a,
                                     n_b, mask, light.white_Y, light.white_xy)
    return noise_floor(np.asarray(result.xyz, np.float64),
                       np.asarray(result.extra["more_xyz"][0], np.float64), mask,
                       light.white_Y, light.white_xy)


def _masks(setup: ProductSetup, base: Any, size: tuple[int, int], variant: str | None,
           folder: Path) -> GridRenders:
    """The renderer's own masks of the part and of the recoloured region (written into
    ``folder``), and the grid that holds them."""
    t_masks = time.perf_counter()
    hits = primary_hits(base, size, k=3, variant=variant)
    part_cov = coverage(hits, setup.objects)
    region_cov = part_cov if setup.region is None or setup.texture is None else \
        region_coverage(hits, setup.objects, setup.region, setup.texture.uv_transform)
    write_mask(folder / "part_mask.png", part_cov)
    write_mask(folder / "region_mask.png", region_cov)
    product_share = float(part_cov.mean())
    if product_share == 0:
        raise InputError(f"part {short_name(setup.part)!r} is not visible from the camera")
    # Statistics over pixels wholly inside the region (an edge pixel mixes in the background).
    mask = region_cov >= 1.0 - 1e-9
    write_mask(folder / "measured_mask.png", mask)  # the pixels every statistic is over
    grid = GridRenders(mask=mask, product_share=product_share, measurable=bool(mask.any()))
    grid.timings["masks"] = time.perf_counter() - t_masks
    if not grid.measurable:
        setup.notes.append("the recoloured region covers no whole pixel at this size: the "
                           "renders are made but no route is measured; render larger "
                           "(--size) or widen the region")
    return grid


def crossval_grid(setup: ProductSetup, textures: dict, grid: GridRenders, method: str,
                  folder: Path, checks: Mapping[str, Any] | None = None,
                  maps: _Maps | None = None) -> list[dict]:
    """Stage 4: the routes against the physical renders, over the recoloured region — the
    preview, the photo-only recolour of the original's D65 render, and the image-only relight of
    each colourway's D65 render to the other lights; ΔE maps and predictions into ``folder``.
    ``checks``: the metamer mismatch regions and the texture's mean luminance where the run
    measured them already (:func:`_side_checks`); ``maps``: where the ΔE maps are drawn in a
    thread of their own (None: here, before returning)."""
    if not grid.physical or not grid.measurable:
        return []
    _map = maps.write if maps is not None else _map_now
    routes: list[dict] = []
    mask = grid.mask
    floors = {(e["colourway"], e["illuminant"]): e.get("noise_floor") for e in grid.entries}
    checks = checks or {}
    tex_mean_Y = checks.get("texture_mean_Y")
    if tex_mean_Y is None:
        tex_mean_Y = texture_mean_Y(setup)
    mismatch = checks.get("mismatch") or {}
    lit: dict[str, tuple[Any, Any]] = {}

    def under(ill: str) -> tuple[Any, Any]:  # the scene under ``ill`` and its light, once each
        if ill not in lit:
            scene = scene_under(setup.scene, ill)
            lit[ill] = (scene, scene_light(scene))
        return lit[ill]

    for (cw, ill), xyz in grid.physical.items():
        light = under(ill)[1]
        stem = f"{cw}_{slug(ill)}"
        floor = floors[(cw, ill)]
        if (cw, ill) in grid.previews:
            stats, dmap = region_delta_e(xyz, grid.previews[(cw, ill)], mask, light.white_Y,
                                         light.white_xy)
            routes.append(_route(cw, ill, "preview", stats, floor,
                                 _map(folder, f"{stem}_preview_dE.png", dmap, mask)))
        if ill == "D65" and grid.original_d65 is not None:
            pred, rep = recolour_render(grid.original_d65, mask,
                                        textures[cw]["target_XYZ_D65"], tex_mean_Y,
                                        light.white_Y, method)
            stats, dmap = region_delta_e(xyz, pred, mask, light.white_Y, light.white_xy)
            _write_png(folder / f"{stem}_recolour.png", pred, light.white_xy)
            routes.append(_route(cw, ill, "recolour", stats, floor,
                                 _map(folder, f"{stem}_recolour_dE.png", dmap, mask),
                                 material=setup.scene.materials[setup.part],
                                 image=f"{stem}_recolour.png", method=method,
                                 shading=rep["shading"]))
    for (cw, ill), xyz in grid.physical.items():
        if ill == "D65" or (cw, "D65") not in grid.physical:
            continue
        scene, light = under(ill)
        pred, how = relight_render(grid.physical[(cw, "D65")], ill)
        stats, dmap = region_delta_e(xyz, pred, mask, light.white_Y, light.white_xy)
        stem = f"{cw}_{slug(ill)}"
        _write_png(folder / f"{stem}_relight.png", pred, light.white_xy)
        extra: dict[str, Any] = {}
        mm = mismatch[(cw, ill)] if (cw, ill) in mismatch else metamer_mismatch(textures[cw],
                                                                                  ill)
        if mm is not None:
            extra["metamer_mismatch"] = mm
        # the what-if of the region's mean colour (docs/whatif.md), beside the per-pixel 3×3
        extra["whatif"] = region_whatif(
            grid.physical[(cw, "D65")], xyz, mask, under("D65")[1],
            light, _whatif_target(scene, ill),
            albedo_Y=float(np.asarray(textures[cw]["target_XYZ_D65"])[1]))
        routes.append(_route(cw, ill, "relight", stats, floors[(cw, ill)],
                             _map(folder, f"{stem}_relight_dE.png", dmap, mask),
                             image=f"{stem}_relight.png", transform=how, **extra))
    return routes


def results_of(setup: ProductSetup, textures: dict, grid: GridRenders, routes: list[dict],
               glb: dict, options: ProductOptions, ills: list[str], method: str) -> dict:
    """Stage 5: the content of ``results.json`` from what the stages made."""
    notes = list(setup.notes)
    if grid.preview_note is not None:
        notes.append(f"no preview: {grid.preview_note}")
    for cw, info in textures.items():
        notes.extend(f"colourway {cw}: {n}" for n in info.get("notes", []))
    notes.extend(f"{glb['file']}: {n}" for n in glb.get("notes", []))  # what writing it clipped
    for e in grid.entries:
        if e.get("png_clipped"):
            notes.append(f"{e['png']}: {e['png_clipped']} pixel(s) outside the sRGB gamut, "
                         f"clipped in the PNG ({e['physical']} keeps the colours)")
    return {
        "product": {"source": setup.source, "kind": setup.kind, "name": setup.name,
                    "part": setup.label or short_name(setup.part),
                    "part_material": short_name(setup.part), "objects": setup.objects,
                    "texture": None if setup.texture is None else str(setup.texture.path),
                    "region": setup.region_source,
                    "variants": list(setup.variants), **setup.info},
        "settings": {"size": list(options.size), "spp": grid.spp_used,
                     "spp_requested": options.spp, "sampler": sampler_text(options.spp,
                                                                           grid.spp_used),
                     "seed": options.seed, "method": method, "illuminants": ills,
                     "preview_only": options.preview_only, "renderer": grid.renderer},
        "frame": {"product_share": grid.product_share,
                  "region_pixels": int(grid.mask.sum()), "part_mask": "part_mask.png",
                  "region_mask": "region_mask.png", "measured_mask": "measured_mask.png"},
        "colourways": {k: {kk: vv for kk, vv in v.items() if not kk.startswith(("_", "target_"))}
                       for k, v in textures.items()},
        "renders": grid.entries,
        "crossval": routes,
        "glb": glb,
        "notes": notes,
    }


def sampler_text(requested: int, used: int | None) -> str:
    """What the physical renders sampled, in words: ``used`` samples per pixel (what Mitsuba
    took; None: no physical render) against the ``requested`` count."""
    if used is None:
        return "no physical render (preview only): no samples taken"
    if used == requested:
        return f"{used} samples per pixel (multijitter sampler)"
    r = math.isqrt(requested)
    return (f"{used} samples per pixel: {requested} asked for, and Mitsuba's multijitter sampler "
            f"stratifies a pixel into a {r} × {used // r} grid (⌊√{requested}⌋ rows), so it "
            f"takes {used}")


def _route(cw: str, ill: str, route: str, stats: dict, floor: Any, dmap: str,
           material: Any = None, **extra: Any) -> dict:

    out = {"colourway": cw, "illuminant": ill, "route": route, **stats, "noise_floor": floor,
           "map": dmap, **extra}
    if stats.get("dE00_mean") is not None and floor is not None:
        out["within_tolerance"] = bool(stats["dE00_mean"] <= floor + 1.0)
        why = explain(route, {**stats, **extra}, floor, material)
        if why:
            out["why"] = why
    return out


def _whatif_target(scene: Any, ill: str) -> Any:
    """The light as the what-if takes it: its CIE name, or the spectrum of an SPD file."""
    if ill.strip().upper() in {n.upper() for n in illuminant_names()}:
        return ill
    return scene.lights[0].spectrum.to_sd()


def _write_render(folder: Path, stem: str, xyz: np.ndarray, white_xy: Any) -> dict:

    rep = xyz_to_outputs(xyz, folder / f"{stem}.exr", folder / f"{stem}.png",
                         illuminant_xy=white_xy)
    return {"physical": f"{stem}.exr", "png": f"{stem}.png", "png_clipped": rep["png_clipped"]}


def _write_png(path: Path, xyz: np.ndarray, white_xy: Any) -> None:

    xyz_to_outputs(xyz, None, path, illuminant_xy=white_xy)


def _map_now(folder: Path, name: str, dmap: np.ndarray, mask: np.ndarray) -> str:

    write_delta_e_map(folder / name, np.nan_to_num(dmap), mask, vmax=5.0)
    return name


class _Maps:
    """The ΔE maps of a run (:func:`~showroom.validate.compare.write_delta_e_map`: a figure's
    layout drawn once, ~0.1 s, then each map pasted into it, ~15 ms at 192²), drawn in a
    thread of their own while the run measures, checks and exports; :meth:`wait` for them
    (their errors raised there) before the folder is finished."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="maps")
        self._futures: list = []

    def write(self, folder: Path, name: str, dmap: np.ndarray, mask: np.ndarray) -> str:
        """:func:`_map_now`, queued: the map's file name at once."""
        self._futures.append(self._pool.submit(_map_now, folder, name, np.array(dmap),
                                               np.array(mask)))
        return name

    def wait(self) -> None:
        try:
            for f in self._futures:
                f.result()
        finally:
            self._pool.shutdown(wait=True)


def _preview_available() -> tuple[bool, str]:
    try:
        from ..render.preview import preview_available

        return preview_available()
    except ImportError as exc:  # pyrender missing
        return False, str(exc)


def _write_glb(setup: ProductSetup, textures: dict, path: Path) -> dict:

    new = {k: v["_path"] for k, v in textures.items() if "_path" in v}
    # a part whose colour is its material's factor: each colourway a factor (and sheen colour)
    factors = {k: (v["_factor"], v["_sheen"]) for k, v in textures.items() if "_factor" in v}
    if not new and not factors:
        return {"file": None, "variants": list(setup.variants), "colourways": {},
                "note": "the product's own variants: no new GLB"}
    sheens = {k: v["target_XYZ_D65"] for k, v in textures.items() if "_path" in v}
    report = write_product_glb(setup, new, path, sheen_targets=sheens, factors=factors)
    # Paths in results.json are relative to the output folder: the folder is built under another
    # name and renamed into place (showroom.pipeline.output), so an absolute path would name the
    # temporary folder.
    for cw, made in report.get("colourways", {}).items():
        made["texture"] = textures[cw]["texture"]
    return report
