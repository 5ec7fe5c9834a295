"""The showroom's photo-dress routes: the ``/dress`` page, ``POST /api/dress/jobs`` (a product
dressed with an uploaded fabric photograph, the ``showroom product`` flow in a worker of its
own, its physical picture shown at once and refined: :mod:`.progressive`),
``GET /api/jobs/{id}/physical/{name}`` (a dress or room job's progressive pictures) and
``GET /api/jobs/{id}/product/{path}`` (its contact sheet and pictures)."""

from __future__ import annotations

import re

from fastapi import FastAPI, Request
from fastapi import Path as PathParam
from fastapi.responses import FileResponse
from starlette.concurrency import run_in_threadpool

from . import uploads as upload_checks
from .api_common import NotFound, ServerContext, catalogue, check, invalid
from .api_models import JOB_ID, MAX_JOB_SAMPLES, DressRequest
from .choices import canonical_colour, resolve_illuminant
from .pages import page
from .routes_jobs import check_lights_and_samples, find_job, queue_job
from .progressive import run_progressive_dress_job

__all__ = ["register"]


def register(app: FastAPI, ctx: ServerContext) -> None:
    """The photo-dress page, job and files on ``app``."""
    dirs = ctx.dirs

    @app.get("/dress", include_in_schema=False)
    async def dress_page():
        return page("dress")

    @app.post("/api/dress/jobs", status_code=202)
    async def submit_dress_job(request: Request, body: DressRequest):

        check_lights_and_samples(body)
        n_renders = len(body.colourways) * len(body.illuminants)
        if body.width * body.height * body.spp * n_renders > 2 * MAX_JOB_SAMPLES:
            raise invalid(("body", "spp"), f"width × height × spp × renders is at most "
                          f"{2 * MAX_JOB_SAMPLES}; lower the size, the samples, the colourways "
                          "or the lights", body.spp)
        cat = catalogue(request)
        prod = await run_in_threadpool(check, ("body", "product"), cat.get, body.product)
        photo = check(("body", "photo"), upload_checks.stored_image, body.photo, dirs["photos"],
                      "photo")
        mask = None if body.mask is None else check(
            ("body", "mask"), upload_checks.stored_image, body.mask, dirs["masks"], "mask")
        colourways = {}
        for name, text in body.colourways.items():
            if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9 _-]{0,39}", name):
                raise invalid(("body", "colourways", name), "a colourway name is 1-40 "
                              "letters, digits, spaces, _ or -", name)
            choice = check(("body", "colourways", name), canonical_colour, text, ())
            if choice.kind != "dye":
                raise invalid(("body", "colourways", name), "a colour (hex, lab:, a dye of "
                              "the library)", text)
            colourways[name] = text.strip()
        lights = [check(("body", "illuminants", i), resolve_illuminant, t, dirs["spd"])
                  for i, t in enumerate(body.illuminants)]
        ill_args = [ill.key if not ill.key.startswith("upload:") else
                    str(dirs["spd"] / f"{ill.key.split(':', 1)[1]}.csv") for ill in lights]

        def payload():
            return {"product": str(prod.path), "photo": str(photo),
                    "mask": None if mask is None else str(mask), "part": body.part,
                    "regions": body.regions, "colourways": colourways,
                    "illuminants": ill_args, "size": (body.width, body.height),
                    "spp": body.spp, "preview_only": body.preview_only, "seed": body.seed,
                    "assets": str(dirs["cache"] / "product-assets"),
                    "request": {**body.model_dump(), "product_title": prod.title}}

        # Its own worker process: the product flow loads both renderers, textures and caches
        # of its own, kept from no other job.
        return await queue_job(request, {**body.model_dump(), "kind": "dress"}, payload,
                               task=run_progressive_dress_job, fresh=True)

    @app.get("/api/jobs/{job_id}/physical/{name}")
    async def physical_picture(request: Request, job_id: str = PathParam(pattern=JOB_ID),
                               name: str = PathParam(pattern=r"pass-[0-9]{3}\.png")):
        """One of a dress or room job's progressive pictures (its status's ``physical.image``
        names the latest), while it runs and after."""
        job = find_job(request, job_id)
        path = job.folder / "physical" / name
        if not path.is_file():
            raise NotFound(f"job {job_id} has no picture {name}")
        return FileResponse(path, media_type="image/png",
                            headers={"Cache-Control": "private, max-age=600"})

    @app.get("/api/jobs/{job_id}/product/{name:path}")
    async def dress_file(request: Request, job_id: str = PathParam(pattern=JOB_ID),
                         name: str = PathParam(max_length=200)):
        """A file of a finished photo-dress job's product folder (its contact sheet and the
        pictures it links), only the names the job listed."""
        job = find_job(request, job_id)
        files = (job.report or {}).get("product_files", {}) if job.state == "done" else {}
        if name not in files:
            raise NotFound(f"job {job_id} has no file {name}")
        path = (job.folder / "product" / name).resolve()
        if (job.folder / "product").resolve() not in path.parents:
            raise NotFound(f"job {job_id} has no file {name}")
        return FileResponse(path, headers={"Cache-Control": "private, max-age=600"})
