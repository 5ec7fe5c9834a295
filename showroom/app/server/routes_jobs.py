"""The showroom's render-job routes: ``POST /api/jobs`` (:func:`register`), and a job's state,
cancelling it and its files (:func:`register_status`), with the helpers the dress and room jobs
share (:func:`queue_job`, :func:`job_json`, :func:`find_job`,
:func:`check_lights_and_samples`)."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, JSONResponse
from starlette.concurrency import run_in_threadpool

from .api_common import (NotFound, ServerContext, catalogue, check_base, error, invalid,
                         with_dye)
from .api_models import FILE_NAME, JOB_ID, MAX_JOB_SAMPLES, JobRequest
from .jobs import QueueFull, Unavailable
from .pick_view import flow_scene

__all__ = ["register", "register_status", "job_json", "check_lights_and_samples", "queue_job",
           "find_job"]


def job_json(request: Request, job) -> dict:
    """A job's state as answered, with its result and the URLs of its files once done."""
    d = job.to_json(request.app.state.jobs.position(job))
    d["url"] = f"/api/jobs/{job.id}"
    if job.state == "done" and job.report:
        files = job.report.get("files", {})
        d["result"] = {**{k: v for k, v in job.report.items() if k != "files"},
                       "files": [{"name": n, "what": what,
                                  "url": f"/api/jobs/{job.id}/files/{n}"}
                                 for n, what in files.items()]}
    return d


def check_lights_and_samples(body) -> None:
    """A job's samples within :data:`~.api_models.MAX_JOB_SAMPLES` (per pair of lights) and
    its lights distinct, else 422 naming the field."""
    n_lights = len(body.illuminants)
    if body.width * body.height * body.spp * max(n_lights, 2) > 2 * MAX_JOB_SAMPLES:
        raise invalid(("body", "spp"), f"width × height × spp is at most "
                      f"{MAX_JOB_SAMPLES} for one or two lights (less for more lights: "
                      f"{2 * MAX_JOB_SAMPLES} samples in all); lower the size, the "
                      "samples or the number of lights", body.spp)
    seen: dict[str, int] = {}
    for i, text in enumerate(body.illuminants):
        key = text.strip().lower()
        if key in seen:
            raise invalid(("body", "illuminants", i), f"light {i + 1} is light "
                          f"{seen[key] + 1} again; pick another to compare", text)
        seen[key] = i


async def queue_job(request: Request, params: dict, payload_fn, task=None,
                    fresh: bool = False):
    """Submit a job (its payload made in a worker thread): 202 with its state, 429 when the
    queue is full, 503 when no worker can take it."""
    try:
        job = request.app.state.jobs.submit(params, await run_in_threadpool(payload_fn),
                                            task=task, fresh=fresh)
    except QueueFull as exc:
        return error(429, str(exc), {"Retry-After": "5"})
    except Unavailable as exc:
        return error(503, str(exc), {"Retry-After": "10"})
    return JSONResponse(job_json(request, job), status_code=202,
                        headers={"Location": f"/api/jobs/{job.id}"})


def find_job(request: Request, job_id: str):
    job = request.app.state.jobs.get(job_id)
    if job is None:
        raise NotFound(f"no job {job_id}")
    return job


def register(app: FastAPI, ctx: ServerContext) -> None:
    """``POST /api/jobs`` on ``app``: a physical render of the product as picked."""
    @app.post("/api/jobs", status_code=202)
    async def submit_job(request: Request, body: JobRequest):
        check_lights_and_samples(body)
        prod, prt, choice, lights = await run_in_threadpool(
            ctx.resolve, catalogue(request), "body", body.product, body.colour, body.part,
            body.illuminants)
        check_base(prod, body.base, "body")
        choice = await with_dye(request, "body", choice)
        cat = catalogue(request)

        def payload():
            # Staged as the product flow stages it, a picked colour on a textured part in the
            # flow's own texture, on a factor part as the flow's factor stage dresses it
            # (pick_view.flow_scene): its objects named as in that scene; the dye-alone
            # measure of the dye the part is drawn in (the picked one for a texture).
            flow = flow_scene(cat, prod, choice, prt, body.base, body.width / body.height,
                              body.region)
            return {"scene": flow.scene, "illuminants": lights, "objects": list(flow.objects),
                    "width": body.width, "height": body.height, "spp": body.spp,
                    "seed": body.seed, "tolerance": body.tolerance,
                    "mesh_cache": str(ctx.dirs["cache"] / "meshes"),
                    "dye_spectrum": choice.dye if flow.dye is None else flow.dye,
                    "request": {**body.model_dump(), "product_title": prod.title,
                                "part_label": prt.label, "colour_choice": choice.describe()}}

        return await queue_job(request, body.model_dump(), payload)


def register_status(app: FastAPI) -> None:
    """A job's state, cancelling it and its files, on ``app`` (any kind of job)."""
    @app.get("/api/jobs/{job_id}")
    async def get_job(request: Request, job_id: str = PathParam(pattern=JOB_ID)):
        return job_json(request, find_job(request, job_id))

    @app.delete("/api/jobs/{job_id}")
    async def cancel_job(request: Request, job_id: str = PathParam(pattern=JOB_ID)):
        find_job(request, job_id)
        job = request.app.state.jobs.cancel(job_id)
        return job_json(request, job)

    @app.get("/api/jobs/{job_id}/files/{name}")
    async def job_file(request: Request, job_id: str = PathParam(pattern=JOB_ID),
                       name: str = PathParam(pattern=FILE_NAME, max_length=64),
                       download: bool = False):
        job = find_job(request, job_id)
        files = (job.report or {}).get("files", {}) if job.state == "done" else {}
        if name not in files:  # only the names the job wrote, joined to its own folder
            raise NotFound(f"job {job_id} has no file {name}")
        media = {"png": "image/png", "exr": "image/x-exr", "json": "application/json"}
        # A file name (an attachment) for a download or a non-picture; None: shown inline.
        filename = f"showroom-{job_id[:8]}-{name}" if download or \
            not name.endswith(".png") else None
        return FileResponse(job.folder / name, media_type=media[name.rsplit(".", 1)[1]],
                            filename=filename)
