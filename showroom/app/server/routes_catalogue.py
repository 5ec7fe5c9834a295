"""The showroom's catalogue routes: the page, health, products and their parts (with the measured
fidelity of their views), the dye library and lights, the pyrender preview, the product as GLB
for the 3-D view under a light, a picked colour's texture alone (the page swaps it into the GLB
it has, docs/web.md) or, on a part whose colour is its material's factor, the material values
the page sets, and the GLB export of a picked colour (:func:`register`, then
:func:`register_export`)."""

from __future__ import annotations

import asyncio
import hashlib
import json
import re

from fastapi import Depends, FastAPI, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from ...colour.spectral import reflectance_to_Lab
from ...errors import InputError, ShowroomError
from ...io.gltf.export import build_colourways_glb
from ...io.targets import parse_target
from ...pipeline.texture import REFERENCE_LIGHT
from ...render.preview.colour import MEASURED_ERROR, MEASURED_PRODUCT_ERROR, product_error_text
from ...version import __version__
from .api_common import (
    NOTE_HEADER,
    check_base,
    ServerContext,
    catalogue,
    check,
    error,
    invalid,
    shown_product,
    with_dye,
)
from .api_models import MAX_JOB_LIGHTS, MAX_JOB_SAMPLES, PRODUCT_ID
from .catalogue import Catalogue
from .choices import (
    ColourChoice,
    canonical_colour,
    colour_whatif,
    dye_library,
    illuminant_menu,
    resolve_illuminant,
)
from .fidelity import product_fidelity, webgl_note
from .pages import page
from .pick_view import part_key, pick_applies, pick_factor_glb, pick_glb
from .preview_service import Busy, PreviewRequest
from .texture_swap import texture_kept, view_factors, view_material, view_texture
from .viewer import product_glb, viewer_available

__all__ = ["register", "register_export", "EXPORT_VARIANT"]

EXPORT_VARIANT = "showroom pick"


def register(app: FastAPI, ctx: ServerContext) -> None:
    """The page, health, the catalogue's lists, the 3-D view's model and the preview, on
    ``app``, one route group each."""
    _register_page(app, ctx)
    _register_products(app)
    _register_model(app, ctx)
    _register_texture(app, ctx)
    _register_factors(app, ctx)
    _register_library(app, ctx)
    _register_preview(app, ctx)


def _register_page(app: FastAPI, ctx: ServerContext) -> None:
    """The page itself and ``/api/health``."""
    @app.get("/", include_in_schema=False)
    async def index():
        return page("index")

    @app.get("/favicon.ico", include_in_schema=False)
    async def favicon():
        return Response(status_code=204)

    @app.get("/api/health")
    async def health(request: Request):
        viewer_ok, viewer_why = viewer_available(ctx.node_modules)
        return {"ok": True, "version": __version__, "jobs": request.app.state.jobs.stats(),
                "glb_export": _glb_export_available(),
                "viewer": {"available": viewer_ok, "message": viewer_why,
                           "script": "/vendor/model-viewer/model-viewer.min.js"},
                "limits": {"spd_bytes": ctx.spd_limit, "glb_bytes": ctx.glb_limit,
                           "job_samples": MAX_JOB_SAMPLES, "job_lights": MAX_JOB_LIGHTS},
                "preview_error": _preview_error(),
                "warmup": request.app.state.warmup.status()}


def _register_products(app: FastAPI) -> None:
    """The product list and one product's details, with the measured fidelity of its 3-D view
    and preview against the physical render (:func:`~.fidelity.product_fidelity`)."""
    @app.get("/api/products")
    async def products(request: Request):
        items = await run_in_threadpool(catalogue(request).products)
        return {"products": [p.to_json() for p in items]}

    @app.get("/api/products/{product_id}")
    async def product(request: Request, product_id: str = PathParam(pattern=PRODUCT_ID,
                                                                    max_length=100)):
        cat = catalogue(request)
        try:
            details = await run_in_threadpool(cat.details, product_id)
        except InputError as exc:
            return error(404, exc.message)
        return {**details, "fidelity": product_fidelity(cat.get(product_id))}


def _register_model(app: FastAPI, ctx: ServerContext) -> None:
    """``GET /api/products/{id}/model.glb``: the product for the 3-D view."""
    @app.get("/api/products/{product_id}/model.glb",
             responses={200: {"content": {"model/gltf-binary": {}}}})
    async def product_model(request: Request,
                            product_id: str = PathParam(pattern=PRODUCT_ID, max_length=100),
                            colour: str = Query("original", max_length=200),
                            part: str | None = Query(None, max_length=200),
                            base: str | None = Query(None, max_length=200),
                            region: int | None = Query(None, ge=1, le=10000),
                            illuminant: str = Query(REFERENCE_LIGHT, max_length=100)):
        """The product as GLB for the 3-D view: its own variants, and a picked colour on a
        part as the variant ``showroom pick`` over the variant ``base`` on show, in the
        product's region or in the numbered candidate ``region`` the user pointed at
        (:func:`~.viewer.product_glb`, :mod:`.region_pick`); every base colour as it shows
        under ``illuminant`` to an observer adapted to it
        (:func:`~showroom.pipeline.texture.glb_under`)."""
        cat = catalogue(request)
        shown_product(cat, product_id, base)
        prod, prt, choice, lights = await run_in_threadpool(
            ctx.resolve, cat, "query", product_id, colour, part, [illuminant])
        if needs_dye(cat, prod, prt, choice):
            choice = await with_dye(request, "query", choice)
        data, variants = await _model(request, cat, prod, prt, choice, base, region, lights[0])
        etag = '"' + hashlib.sha1(data).hexdigest()[:20] + '"'
        headers = {"ETag": etag, "Cache-Control": "private, max-age=600",
                   "X-Showroom-Variants": json.dumps(variants, ensure_ascii=True),
                   "X-Showroom-Illuminant": lights[0].key,
                   "X-Showroom-Note": webgl_note(prod, lights[0].key)}
        if request.headers.get("if-none-match") == etag:
            return Response(status_code=304, headers=headers)
        return Response(data, media_type="model/gltf-binary", headers=headers)


async def _model(request: Request, cat: Catalogue, prod, prt, choice, base, region, light):
    """The 3-D view's ``(GLB bytes, variants)``, kept (the last 12) by what makes them."""
    dyed = choice.kind == "dye"
    key = (prod.id, prt.id if dyed else None, choice.key if dyed else None,
           base if dyed else None, region if dyed else None, light.key)
    cache = request.app.state.models
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    try:
        cache[key] = await run_in_threadpool(product_glb, cat, prod, choice if dyed else None,
                                             prt, base, region if dyed else None, light)
    except InputError as exc:
        raise invalid(("query", "product"), f"cannot show it in 3-D: {exc}") from None
    while len(cache) > 12:
        cache.popitem(last=False)
    return cache[key]


def needs_dye(cat: Catalogue, product, part, choice) -> bool:
    """Whether the 3-D view of ``choice`` needs its dye recovered (a reflectance, in a worker
    process: :func:`~.api_common.with_dye`): not for a colour text on a glTF part (``lab:``,
    ``lch:``, hex, ``srgb:``), which the product flow's texture takes as it is
    (:func:`~.pick_view.pick_target`) and a part without a texture as its material's target
    (:func:`~.viewer.product_glb`)."""
    if choice.kind != "dye" or choice.dye is not None:
        return False
    if product.kind != "gltf" or part is None:
        return True
    try:
        parse_target(choice.key)
    except InputError:
        return True
    return False


def _register_texture(app: FastAPI, ctx: ServerContext) -> None:
    """``GET /api/products/{id}/texture.png``: a picked colour's texture alone (the page swaps it
    into the GLB it has, in the material of its variant ``showroom pick``)."""
    @app.get("/api/products/{product_id}/texture.png",
             responses={200: {"content": {"image/png": {}}}})
    async def product_texture(request: Request,
                              product_id: str = PathParam(pattern=PRODUCT_ID, max_length=100),
                              colour: str = Query(..., max_length=200),
                              part: str | None = Query(None, max_length=200),
                              base: str | None = Query(None, max_length=200),
                              region: int | None = Query(None, ge=1, le=10000),
                              illuminant: str = Query(REFERENCE_LIGHT, max_length=100),
                              preview: bool = Query(False)):
        """The texture of the variant ``showroom pick`` that ``model.glb`` with the same query
        gives (:func:`view_texture`): the same bytes, without the GLB around them; with
        ``preview=true`` the progressive swap's first, smaller picture where there is one
        (``X-Showroom-Preview: 1``; else the texture itself, ``0``).  422 where the pick is more
        than a texture (the page then loads ``model.glb``).  ``X-Showroom-Material``: the glTF
        material of ``model.glb`` without a colour whose copy with this texture is the pick's
        material (:func:`view_material`), for the page's first colour on that GLB."""
        cat, prod, prt, choice, light = await _picked_dye(
            request, ctx, product_id, colour, part, base, illuminant, "a texture is")
        hit = texture_kept(prod, prt, choice, base, region, light, preview)
        try:
            png, is_preview = await run_in_threadpool(view_texture, cat, prod, choice, prt,
                                                      base, region, light, preview)
            source = await run_in_threadpool(view_material, cat, prod, prt, base, region)
        except InputError as exc:
            raise invalid(("query", "part"), f"no texture to swap: {exc.message}") from None
        etag = '"' + hashlib.sha1(png).hexdigest()[:20] + '"'
        headers = {"ETag": etag, "Cache-Control": "private, max-age=600",
                   "X-Showroom-Cache": "hit" if hit else "miss",
                   "X-Showroom-Preview": "1" if is_preview else "0",
                   "X-Showroom-Illuminant": light.key}
        if source is not None:  # the page may make the variant "showroom pick" from it
            headers["X-Showroom-Material"] = str(source)
        if request.headers.get("if-none-match") == etag:
            return Response(status_code=304, headers=headers)
        return Response(png, media_type="image/png", headers=headers)


def _register_factors(app: FastAPI, ctx: ServerContext) -> None:
    """``GET /api/products/{id}/factors``: a picked colour on a part whose colour is its
    material's factor (the sofa's velvet) as the material values the page sets on the GLB it
    has, the product flow's factor stage under that light: the page's new colour without a GLB."""
    @app.get("/api/products/{product_id}/factors")
    async def product_factors(request: Request,
                              product_id: str = PathParam(pattern=PRODUCT_ID, max_length=100),
                              colour: str = Query(..., max_length=200),
                              part: str | None = Query(None, max_length=200),
                              base: str | None = Query(None, max_length=200),
                              illuminant: str = Query(REFERENCE_LIGHT, max_length=100)):
        """The material values of the variant ``showroom pick`` that ``model.glb`` with the
        same query gives, where the part's colour is its material's factor
        (:func:`~.texture_swap.view_factors`): ``material``, the glTF material of ``model.glb``
        without a colour the page copies, and ``set``, each field of the copy to change; 422
        where the part's colour is a texture (``texture.png``) or the GLB is needed."""
        cat, prod, prt, choice, light = await _picked_dye(
            request, ctx, product_id, colour, part, base, illuminant, "factors are")
        try:
            made = await run_in_threadpool(view_factors, cat, prod, choice, prt, base, light)
        except InputError as exc:
            raise invalid(("query", "part"), f"no factors to set: {exc.message}") from None
        return {"product": prod.id, "colour": choice.key, "illuminant": light.key, **made}


async def _picked_dye(request: Request, ctx: ServerContext, product_id: str, colour: str,
                      part: str | None, base: str | None, illuminant: str, made: str):
    """The picked colour of a texture or factor swap, ``(catalogue, product, part, choice,
    light)``: ``colour`` on ``part`` of the product on show over its variant ``base``, under
    ``illuminant``, with its dye recovered where the 3-D view needs it (:func:`needs_dye`); 422
    where ``colour`` is one of the product's own variants (``made``: what the route makes, "a
    texture is" / "factors are", for the message)."""
    cat = catalogue(request)
    shown_product(cat, product_id, base)
    prod, prt, choice, lights = await run_in_threadpool(
        ctx.resolve, cat, "query", product_id, colour, part, [illuminant])
    if choice.kind != "dye":
        raise invalid(("query", "colour"), f"{made} made for a picked colour (a dye, "
                      "Lab or hex), not the product's own variants", colour)
    if needs_dye(cat, prod, prt, choice):
        choice = await with_dye(request, "query", choice)
    return cat, prod, prt, choice, lights[0]


def _register_library(app: FastAPI, ctx: ServerContext) -> None:
    """The dye library, the lights and the light switcher's what-if."""
    @app.get("/api/dyes")
    async def dyes():
        return {"library": "ColorChecker (Ohta), colour-science", "observer_Lab": "D65, 10°",
                "dyes": await run_in_threadpool(dye_library)}

    @app.get("/api/illuminants")
    async def illuminants():
        return {"illuminants": illuminant_menu(ctx.dirs["spd"])}

    @app.get("/api/whatif")
    async def whatif(colour: str = Query(..., max_length=200),
                     illuminant: str = Query("A", max_length=100)):
        """The light switcher's what-if: the picked colour under the light, likely within ±r
        ΔE00 (:func:`~.choices.colour_whatif`, docs/whatif.md)."""
        low = colour.strip().lower()
        if low in ("", "original") or low.startswith("variant:"):
            choice = ColourChoice(low or "original",
                                  "variant" if low.startswith("variant:") else "original")
        else:
            choice = check(("query", "colour"), canonical_colour, colour)
        light = check(("query", "illuminant"), resolve_illuminant, illuminant, ctx.dirs["spd"])
        return await run_in_threadpool(colour_whatif, choice, light)


def _colourway_on_show(base: str | None = Query(None, max_length=200),
                       region: int | None = Query(None, ge=1, le=10000)) -> tuple:
    """``(base, region)`` of a query: the variant a picked colour goes over and the numbered
    candidate region it dyes, as the 3-D view has them."""
    return base, region


def _register_preview(app: FastAPI, ctx: ServerContext) -> None:
    """``GET /api/preview.png``: the pyrender preview (:mod:`.preview_service`)."""
    @app.get("/api/preview.png", responses={200: {"content": {"image/png": {}}}})
    async def preview(request: Request,
                      product: str = Query(..., max_length=100),
                      colour: str = Query("original", max_length=200),
                      illuminant: str = Query("D65", max_length=100),
                      part: str | None = Query(None, max_length=200),
                      width: int = Query(320, ge=32, le=1024),
                      height: int = Query(240, ge=32, le=1024),
                      adapt: bool = Query(True),
                      shown: tuple = Depends(_colourway_on_show)):
        """The product as picked, under the light, on the product flow's stage; a picked
        colour on a glTF product's textured part is the product flow's texture over the
        variant ``base`` in the product's region or candidate ``region``, as the 3-D view's
        (:mod:`.preview_service`)."""
        base, region = shown
        prod, prt, choice, lights = await run_in_threadpool(
            ctx.resolve, catalogue(request), "query", product, colour, part, [illuminant])
        check_base(prod, base)
        choice = await with_dye(request, "query", choice)
        req = PreviewRequest(prod, prt, choice, lights[0], width, height, adapt, base, region)
        service = request.app.state.previews
        try:
            fut = service.submit(req)
        except Busy as exc:
            return error(429, str(exc), {"Retry-After": "1"})
        try:
            png, etag, info = await asyncio.wrap_future(fut)
        except InputError as exc:
            raise invalid(("query",), exc.message) from None
        except ShowroomError as exc:  # PreviewUnavailable: no OpenGL here
            return error(503, f"preview unavailable: {exc}")
        headers = {"ETag": etag, "Cache-Control": "private, max-age=600",
                   "X-Showroom-Note": NOTE_HEADER}
        if info.get("clipped"):
            headers["X-Showroom-Clipped"] = "outside sRGB under this light: " + ", ".join(
                info["clipped"]).encode("ascii", "replace").decode()
        if request.headers.get("if-none-match") == etag:
            return Response(status_code=304, headers=headers)
        return Response(png, media_type="image/png", headers=headers)


def register_export(app: FastAPI, ctx: ServerContext) -> None:
    """``GET /api/export.glb`` on ``app``: the product with the picked colour as a variant."""
    @app.get("/api/export.glb", responses={200: {"content": {"model/gltf-binary": {}}}})
    async def export_glb(request: Request, product: str = Query(..., max_length=100),
                         colour: str = Query(..., max_length=200),
                         part: str | None = Query(None, max_length=200),
                         base: str | None = Query(None, max_length=200),
                         region: int | None = Query(None, ge=1, le=10000)):
        if not _glb_export_available():
            return error(501, "GLB export is not available in this installation")
        prod, prt, choice, _ = await run_in_threadpool(ctx.resolve, catalogue(request),
                                                       "query", product, colour, part, [])
        choice = await with_dye(request, "query", choice)
        if choice.kind != "dye":
            raise invalid(("query", "colour"), "export takes a picked colour (a dye, Lab or "
                          "hex), not the product's own variants", colour)
        check_base(prod, base)
        cache = request.app.state.exports
        key = (prod.id, prt.id, choice.key, base, region)
        if key not in cache:
            try:
                cache[key] = await run_in_threadpool(_export, catalogue(request), prod, prt,
                                                     choice, base, region)
            except InputError as exc:
                raise invalid(("query", "product"), f"cannot export it: {exc}") from None
            while len(cache) > 8:
                cache.popitem(last=False)
        name = re.sub(r"[^a-z0-9]+", "-", f"{prod.id}-{choice.key}".lower()).strip("-")
        return Response(cache[key], media_type="model/gltf-binary",
                        headers={"Content-Disposition": f'attachment; filename="{name}.glb"'})


def _glb_export_available() -> bool:
    """GLB export is part of the package (:mod:`showroom.io.gltf.export`, imported above): the
    health answer keeps the field the page reads."""
    return True


def _preview_error() -> dict:
    """The pyrender preview's measured colour error (for the page's statement)."""
    return {"scene": MEASURED_ERROR["scene"], "reference": MEASURED_ERROR["reference"],
            **MEASURED_ERROR["exact"], "products": MEASURED_PRODUCT_ERROR,
            "products_text": product_error_text()}


def _export(cat: Catalogue, product, part, choice, base: str | None = None,
            region: int | None = None) -> bytes:
    """The product's GLB with the picked colour on ``part`` as the variant
    :data:`EXPORT_VARIANT`: on a glTF product's textured part the 3-D view's own texture over
    the variant ``base`` in the product's region or candidate ``region``
    (:func:`~.pick_view.pick_glb`), else
    :func:`~showroom.io.gltf.export.build_colourways_glb` with the dye as CIELAB under D65,
    CIE 1964 10° (the textile default of ``lab:``)."""
    if product.kind == "gltf" and pick_applies(cat.scene(product.id), part):
        return pick_glb(cat, product, choice, part, EXPORT_VARIANT, base, region=region)[0]
    if product.kind == "gltf" and part_key(part) is not None:
        made = pick_factor_glb(cat, product, choice, part, EXPORT_VARIANT, base)
        if made is not None:  # a factor part: the product flow's factor stage, as the view
            return made[0]
    lab = reflectance_to_Lab(choice.dye.to_sd(), "D65", 10)
    target = "lab:" + ",".join(f"{v:.3f}" for v in lab)
    # Keys: a glTF part by its name in the file (after the product's group), a scene object.
    keys = [o.split("/", 1)[1] if product.kind == "gltf" else o for o in part.objects]
    colourways = [{"name": EXPORT_VARIANT, "materials": {k: target for k in keys}}]
    return build_colourways_glb(product.path, colourways).glb
