"""The showroom's pointing routes: the candidate region under a texture coordinate of a glTF
product, and that region highlighted on its texture (:mod:`.region_pick`, docs/regions.md)."""

from __future__ import annotations

from fastapi import FastAPI, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from ...errors import InputError
from .api_common import ServerContext, catalogue, check, error, invalid
from .api_models import PRODUCT_ID
from .region_pick import highlight_png, part_image, product_regions, region_answer, region_at, \
    texel_of

__all__ = ["register"]


def _gltf_product(request: Request, product_id: str, base: str | None):
    """The catalogue's glTF product ``product_id`` with ``base`` checked, or an error reply."""
    cat = catalogue(request)
    try:
        prod = cat.get(product_id)
    except InputError as exc:
        return None, error(404, exc.message)
    if prod.kind != "gltf":
        raise invalid(("path", "product_id"), "pointing at regions works on glTF products' "
                      "textures; this product is a scene", product_id)
    if base is not None and base not in prod.variants:
        raise invalid(("query", "base"), f"the product has no variant {base!r}; variants: "
                      f"{', '.join(prod.variants) or '(none)'}", base)
    return prod, None


def _part_material(request: Request, product_id: str, part_id: str | None) -> str | None:
    """The scene material name of the catalogue part (its one material), None if several."""
    cat = catalogue(request)
    try:
        part = cat.part(product_id, part_id)
    except InputError as exc:
        raise invalid(("query", "part"), exc.message, part_id) from None
    scene = check(("path", "product_id"), cat.scene, product_id)
    names = {scene.material_of(scene.object(o)).name for o in part.objects}
    return next(iter(names)) if len(names) == 1 else None


def register(app: FastAPI, ctx: ServerContext) -> None:
    """``GET /api/products/{id}/region`` and ``…/region.png`` on ``app``."""
    @app.get("/api/products/{product_id}/region")
    async def region_under(request: Request,
                           product_id: str = PathParam(pattern=PRODUCT_ID, max_length=100),
                           u: float | None = Query(None, ge=-1e4, le=1e4),
                           v: float | None = Query(None, ge=-1e4, le=1e4),
                           x: int | None = Query(None, ge=0, le=1 << 16),
                           y: int | None = Query(None, ge=0, le=1 << 16),
                           part: str | None = Query(None, max_length=200),
                           base: str | None = Query(None, max_length=200)):
        """The candidate region under texture coordinate ``(u, v)`` (glTF: origin top left) or
        texel ``(x, y)`` of the part's texture in the variant ``base`` on show: its number (what
        ``region=`` of ``model.glb`` and ``export.glb`` takes), readable part, share, whether it
        is fabric and why, and the URL of its highlight."""
        prod, fail = _gltf_product(request, product_id, base)
        if fail is not None:
            return fail
        if (u is None or v is None) and (x is None or y is None):
            raise invalid(("query",), "give a texture coordinate u and v, or a texel x and y")
        material = await run_in_threadpool(_part_material, request, product_id, part)
        try:
            regions = await run_in_threadpool(product_regions, prod.path, base)
            image = await run_in_threadpool(part_image, prod.path, regions, material, base)
        except InputError as exc:
            raise invalid(("query", "part"), exc.message, part) from None
        shape = next((c.mask.shape for c in regions.candidates
                      if c.image == image and c.mask is not None), None)
        if shape is None:
            raise invalid(("query", "part"), "the part's texture has no candidate region", part)
        if u is not None and v is not None:
            texel = texel_of(u, v, shape)
        elif x is not None and y is not None and x < shape[1] and y < shape[0]:
            texel = (x, y)
        else:
            raise invalid(("query", "x"), f"the texel lies outside the {shape[1]}×{shape[0]} "
                          "texture", [x, y])
        cand = region_at(regions, image, *texel)
        answer = region_answer(regions, cand, texel, image)
        answer["highlight"] = None if cand is None else (
            f"/api/products/{product_id}/region.png?region={cand.number}"
            + (f"&base={base}" if base else ""))
        return answer

    @app.get("/api/products/{product_id}/region.png",
             responses={200: {"content": {"image/png": {}}}})
    async def region_highlight(request: Request,
                               product_id: str = PathParam(pattern=PRODUCT_ID, max_length=100),
                               region: int = Query(..., ge=1, le=10000),
                               base: str | None = Query(None, max_length=200)):
        """Candidate ``region``'s texture in the variant ``base`` with the region highlighted
        (:func:`~.region_pick.highlight_png`), for the 3-D view to show before a colour."""
        prod, fail = _gltf_product(request, product_id, base)
        if fail is not None:
            return fail
        try:
            regions = await run_in_threadpool(product_regions, prod.path, base)
            png = await run_in_threadpool(highlight_png, prod.path, regions, region, base)
        except InputError as exc:
            raise invalid(("query", "region"), exc.message, region) from None
        return Response(png, media_type="image/png",
                        headers={"Cache-Control": "private, max-age=600"})
