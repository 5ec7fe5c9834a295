"""Catalogue rendering, the worker's side: one job rendered, with its cross-validation ΔE.

:func:`render_job` runs in a worker process of an executor (:mod:`showroom.app.batch_executors`)
and sends the pixels back as a :class:`RenderOutcome`; :mod:`showroom.app.batch` writes them.  The
cross-validation ΔE and its CIELAB are described in that module's docstring.

A worker keeps one :class:`~showroom.render.mitsuba.session.MitsubaSession` (one per thread: a
Dask worker may run tasks on several) for all the Mitsuba jobs it is given: the next job of the
same product (another colourway's dyes or textures, another light, another view's camera, the
noise render's second seed) updates the loaded scene instead of loading it again, and a job of
another structure loads afresh.  Each render equals a render of its job alone with the same seed
(``tests/test_batch_session.py``); a job's hash and its cache entry do not depend on which way it
went (the sidecar's ``render.scene_load`` says which: ``loaded`` or ``updated``).
"""

from __future__ import annotations

import math
import os
import socket
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ShowroomError
from ..pipeline.studio import STAGE_FLOOR
from ..render.backends import render_scene
from ..render.mitsuba.masks import coverage, primary_hits
from ..render.mitsuba.session import MitsubaSession
from ..render.mitsuba.variants import import_mitsuba
from ..validate.crossval_product import frame_delta_e

if TYPE_CHECKING:
    from .batch_catalogue import Job

__all__ = ["RenderOutcome", "render_job", "worker_session"]


@dataclass(frozen=True, eq=False)
class RenderOutcome:
    """What a worker sends back: the pixels, timings and the cross-validation ΔE, or an error."""
    xyz: np.ndarray | None
    timings: dict
    variant: str | None = None
    spp: int = 0
    notes: tuple = ()
    crossval: dict | None = None
    worker: str = ""
    worker_s: float = 0.0
    error: str | None = None
    load: str | None = None  # the Mitsuba scene "loaded" or "updated" (a session's), else None


_WORKER: dict = {"threads": None}
_LOCAL = threading.local()


def worker_session():
    """This worker thread's :class:`~showroom.render.mitsuba.session.MitsubaSession`, made on
    first use and kept for the process's later jobs (module docstring)."""
    session = getattr(_LOCAL, "session", None)
    if session is None:
        session = _LOCAL.session = MitsubaSession()
    return session


def prepare_worker(threads: int) -> None:
    """Dr.Jit's thread count, once per process (it fixes the film's summation order)."""
    if _WORKER["threads"] == threads:
        return

    import_mitsuba()
    import drjit as dr

    dr.set_thread_count(int(threads))
    _WORKER["threads"] = threads


def watch_parent(parent: int) -> None:
    """Exit when the process that started this worker is gone (kill -9 of the batch)."""
    def loop():
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(0)

    threading.Thread(target=loop, name="showroom-parent-watch", daemon=True).start()


def product_region(scene) -> np.ndarray | None:
    """``(H, W)`` bool: the pixels wholly covered by a studio product (every object but the
    stage's floor; 3 × 3 rays a pixel), or None for a scene without the studio stage."""
    names = [o.name for o in scene.objects]
    product = [n for n in names if not n.endswith(STAGE_FLOOR)]
    if len(product) == len(names) or not product:
        return None
    return coverage(primary_hits(scene, k=3), product) >= 1.0


def _crossval(job, result, options: dict) -> dict:

    t = time.perf_counter()
    if job.crossval == "noise":
        seed = (job.scene.render.seed + 1) % (2**31)
        other = render_scene(job.scene.with_seed(seed), backend=job.backend, progress=False,
                             **options)
        out = frame_delta_e(result.xyz, other.xyz, job.white_xy, 1 / math.sqrt(2))
        out["seed"] = seed
    else:  # preview: over the product's pixels on a studio stage, else the frame's
        other = render_scene(job.scene, backend="pyrender", progress=False)
        region = product_region(job.scene)
        out = frame_delta_e(result.xyz, other.xyz, job.white_xy, region=region)
        out["region"] = "frame" if region is None else "product"
    return {"method": job.crossval, **out, "seconds": time.perf_counter() - t}


def render_job(job: Job, threads: int = 1, session: bool = True) -> RenderOutcome:
    """Render one :class:`~showroom.app.batch_catalogue.Job` (in a worker): XYZ and the
    cross-validation ΔE; a user error (a bad scene, a NaN render) comes back as ``error``.
    ``session``: a Mitsuba job through the worker's :func:`worker_session` (False: the scene
    loaded for this job alone, as a benchmark's baseline)."""
    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    options = {}
    try:
        if job.backend == "mitsuba":
            prepare_worker(threads)
            if session:
                options["session"] = worker_session()
        result = render_scene(job.scene, backend=job.backend, progress=False, **options)
        crossval = _crossval(job, result, options) if job.crossval != "none" else None
    except BaseException as exc:
        if "session" in options:  # whatever the loaded scene holds now, the next job loads afresh
            options["session"].close()
        if not isinstance(exc, ShowroomError):
            raise
        return RenderOutcome(None, {}, worker=worker, error=str(exc),
                             worker_s=time.perf_counter() - t0)
    load = result.extra.get("load") if "session" in options else None  # "loaded" or "updated"
    return RenderOutcome(result.xyz, dict(result.timings), result.variant, result.spp,
                         tuple(result.notes), crossval, worker, time.perf_counter() - t0,
                         load=None if load is None else str(load))
