"""The showroom's FastAPI application: :func:`create_app`.

Routes (JSON unless said otherwise; every client value is checked, and an invalid one is answered
422 with FastAPI's ``{"detail": [{"loc": [...], "msg": ...}]}`` naming the field):

* ``GET /`` the page (``pages/index.html``, plain JavaScript, no build step), ``GET /room`` the
  room view, ``GET /dress`` dressing a product with a photo; ``/vendor/…`` the 3-D viewer's
  scripts from the installed ``node_modules`` (:mod:`.viewer`);
* ``GET /api/health`` (``warmup``: ``warming`` or ``ready``, :mod:`.warmup`);
  ``GET /api/products``; ``GET /api/products/{id}`` (parts, variants);
  ``GET /api/products/{id}/model.glb?colour=&part=`` the product as GLB for the 3-D view;
  ``GET /api/dyes`` (the dye library with spectra); ``GET /api/illuminants``;
* ``GET /api/preview.png?product=&colour=&illuminant=&part=&width=&height=`` a pyrender preview
  (PNG, ``ETag``; 304 on ``If-None-Match``; 429 when too many previews wait);
* ``POST /api/jobs`` a physical render job under one to six lights (202; 429 queue full; 503
  shutting down or no worker), ``GET /api/jobs/{id}`` its state and progress,
  ``DELETE /api/jobs/{id}`` cancel, ``GET /api/jobs/{id}/files/{name}`` its images and report;
* ``GET /api/rooms``, ``POST /api/room/jobs`` a room with products placed in it (:mod:`.room`);
* ``POST /api/dress/jobs`` a product dressed with an uploaded photo (the product flow, in a
  worker of its own), ``GET /api/jobs/{id}/product/{path}`` its contact sheet and pictures;
* ``POST /api/uploads/spd``, ``POST /api/uploads/glb``, ``POST /api/uploads/photo``,
  ``POST /api/uploads/mask`` (multipart field ``file``; 413 beyond the size limit, checked
  while the body arrives);
* ``GET /api/export.glb?product=&colour=&part=`` the product with the picked colour as a
  KHR_materials_variants variant (where :mod:`showroom.io.gltf.export` is present).

The data directory holds ``uploads/spd``, ``products`` (uploaded GLBs), ``gltf`` (glTF models put
there by hand, listed like ``../shared/data``'s), ``jobs`` and ``cache``.

This module is the factory and its lifespan; the routes are registered by their groups
(:mod:`.routes_catalogue`, :mod:`.routes_region`, :mod:`.routes_gallery`, :mod:`.routes_jobs`,
:mod:`.routes_dress`, :mod:`.routes_room`, :mod:`.routes_uploads`, :mod:`.routes_studio`), the request bodies are
:mod:`.api_models`, what the groups share :mod:`.api_common`, the upload size limit :mod:`.body_limit`.
"""

from __future__ import annotations

import contextlib
from collections import OrderedDict
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from ...render.preview import configure_environment
from ...version import __version__
from . import (routes_catalogue, routes_dress, routes_gallery, routes_jobs, routes_region,
               routes_room, routes_studio, routes_uploads)
from . import uploads as upload_checks
from .api_common import STATIC_DIR, NotFound, ServerContext, error, json_safe
from .body_limit import BodyLimit
from .catalogue import Catalogue
from .choices import DyeRecovery
from .jobs import JobQueue
from .options import ServerOptions
from .preview_service import PreviewService
from .viewer import NODE_MODULES, vendor_dirs
from .warmup import Warmup

# The factory, and the names this module has always offered (now defined beside it).
__all__ = ["create_app"]


def create_app(data_dir, options: ServerOptions | None = None, *, job_task=None) -> FastAPI:
    """The showroom application over ``data_dir`` (created if missing), set up by ``options``
    (:class:`~.options.ServerOptions`; default its defaults); ``job_task`` replaces the render
    jobs' work (tests).  Services start with the application's lifespan (``with
    TestClient(app)``, or uvicorn).
    """
    o = ServerOptions() if options is None else options
    spd_limit, glb_limit = o.spd_limit, o.glb_limit

    data = Path(data_dir)
    node_modules = Path(o.node_modules) if o.node_modules is not None else NODE_MODULES
    dirs = {"spd": data / "uploads" / "spd", "photos": data / "uploads" / "photos",
            "masks": data / "uploads" / "masks", "products": data / "products",
            "gltf": data / "gltf", "jobs": data / "jobs", "cache": data / "cache"}

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        _start_services(app, o, dirs, job_task)
        try:
            yield
        finally:
            _stop_services(app)

    app = FastAPI(title="showroom", version=__version__, lifespan=lifespan,
                  docs_url="/api/docs", openapi_url="/api/openapi.json")
    app.add_middleware(BodyLimit, limits={"/api/uploads/spd": spd_limit,
                                          "/api/uploads/glb": glb_limit,
                                          "/api/uploads/photo": upload_checks.PHOTO_LIMIT,
                                          "/api/uploads/mask": upload_checks.MASK_LIMIT})
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    for name, folder in vendor_dirs(node_modules).items():  # the viewer, served locally
        app.mount(f"/vendor/{name}", StaticFiles(directory=folder, check_dir=False),
                  name=f"vendor-{name}")
    app.state.data_dir = data
    ctx = ServerContext(dirs=dirs, node_modules=node_modules, spd_limit=spd_limit,
                        glb_limit=glb_limit)

    @app.exception_handler(RequestValidationError)
    async def _unprocessable(request: Request, exc: RequestValidationError):
        from fastapi.encoders import jsonable_encoder

        errors = json_safe(jsonable_encoder(exc.errors()))
        return JSONResponse({"detail": errors}, status_code=422)

    @app.exception_handler(NotFound)
    async def _not_found(request: Request, exc: NotFound):
        return error(404, str(exc))

    # Registered in this order (the API's listing, /api/openapi.json, keeps it).
    routes_catalogue.register(app, ctx)
    routes_region.register(app, ctx)
    routes_gallery.register(app, ctx)
    routes_jobs.register(app, ctx)
    routes_dress.register(app, ctx)
    routes_room.register(app, ctx)
    routes_jobs.register_status(app)
    routes_uploads.register(app, ctx)
    routes_catalogue.register_export(app, ctx)
    routes_studio.register(app)
    return app


def _start_services(app: FastAPI, o: ServerOptions, dirs: dict, job_task) -> None:
    """The application's services on ``app.state``, started with its lifespan: the catalogue,
    the previews, the render jobs, the colour recovery and the warm-up (:mod:`.warmup`: the
    products loaded, their regions found and the kernels run before the first colour)."""
    for d in dirs.values():
        d.mkdir(parents=True, exist_ok=True)
    configure_environment()  # before OpenGL is imported, and inherited by the workers
    catalogue = Catalogue(o.scenes_dir, [*o.gltf_dirs, dirs["gltf"]], dirs["products"],
                          dirs["cache"], files=o.files)
    app.state.catalogue = catalogue
    app.state.previews = PreviewService(catalogue, max_pending=o.preview_max_pending)
    # With the warm-up, the render workers (Mitsuba in a spawned process each) are warmed
    # after it has made the first colours ready, so that they do not take its cores.
    app.state.jobs = JobQueue(dirs["jobs"], max_running=o.max_running,
                              max_queued=o.max_queued, task=job_task,
                              cancel_grace_s=o.cancel_grace_s,
                              warm=o.warm_workers and not o.warm_up, mp_context=o.mp_context)
    app.state.exports = OrderedDict()
    app.state.models = OrderedDict()
    app.state.dyes = DyeRecovery(o.recovery_workers)
    app.state.warmup = Warmup(catalogue, app.state.dyes,
                              later=(app.state.jobs.warm_all,) if o.warm_workers else ())
    if o.warm_up:
        app.state.warmup.start()


def _stop_services(app: FastAPI) -> None:
    """Every service of :func:`_start_services` ended."""
    app.state.warmup.close()
    # Every worker ends here (not merely asked to): multiprocessing's resource tracker, which
    # they share, then ends with this process.
    app.state.jobs.close()
    app.state.previews.close()
    app.state.dyes.close()
