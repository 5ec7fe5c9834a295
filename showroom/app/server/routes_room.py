"""The showroom's room routes: the ``/room`` page, ``GET /api/rooms`` (rooms and the products
that can be placed in them) and ``POST /api/room/jobs`` (a room with products placed in it,
composed by :mod:`.room`, rendered progressively by :mod:`.progressive`)."""

from __future__ import annotations

from dataclasses import replace

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.concurrency import run_in_threadpool

from ...errors import InputError
from ...io.spectrum_syntax import scene_under
from ...pipeline.studio import STAGE_FLOOR, short_name
from ...validate.scene_white import scene_light
from .api_common import ServerContext, catalogue, invalid, with_dye
from .api_models import RoomRequest
from .catalogue import apply_choice
from .pages import page
from .pick_view import flow_scene
from .room import MAX_ROOM_PRODUCTS, compose_room
from .progressive import run_progressive_room_job
from .routes_jobs import check_lights_and_samples, queue_job

__all__ = ["register"]


def _room_listing(cat) -> dict:
    """The rooms (scene products) and the glTF products with their parts (a product whose
    parts cannot be listed is left out)."""
    items = cat.products()
    out_rooms = [p.to_json() for p in items if p.kind == "scene"]
    out_products = []
    for p in items:
        if p.kind != "gltf":
            continue
        try:
            parts = [q.to_json() for q in cat.parts(p.id)]
        except InputError:
            continue
        out_products.append({**p.to_json(), "parts": parts})
    return {"rooms": out_rooms, "products": out_products, "max_products": MAX_ROOM_PRODUCTS}


async def _placed_items(request: Request, ctx: ServerContext, cat, items) -> list:
    """The room request's ``items`` resolved: ``(product, part, colour choice)`` each, a product
    at most once and glTF only, else 422 naming the item's field."""
    chosen = []
    seen = set()
    for i, item in enumerate(items):
        where = ("body", "items", i)
        if item.product in seen:
            raise invalid((*where, "product"), "this product is in the room already",
                          item.product)
        seen.add(item.product)
        try:
            prod, prt, choice, _ = await run_in_threadpool(
                ctx.resolve, cat, "body", item.product, item.colour, item.part, [])
            choice = await with_dye(request, "body", choice)
        except RequestValidationError as exc:  # the field named within its item
            raise RequestValidationError([{**e, "loc": (*where, *tuple(e["loc"])[1:])}
                                          for e in exc.errors()]) from None
        if prod.kind != "gltf":
            raise invalid((*where, "product"), "only glTF products can be placed in a room",
                          item.product)
        chosen.append((prod, prt, choice))
    return chosen


def register(app: FastAPI, ctx: ServerContext) -> None:
    """The room page, its listing and its job on ``app``."""
    @app.get("/room", include_in_schema=False)
    async def room_page():
        return page("room")

    @app.get("/api/rooms")
    async def rooms(request: Request):
        """Rooms (scene products) and the products that can be placed in them (glTF)."""
        return await run_in_threadpool(_room_listing, catalogue(request))

    @app.post("/api/room/jobs", status_code=202)
    async def submit_room_job(request: Request, body: RoomRequest):

        check_lights_and_samples(body)
        cat = catalogue(request)
        try:
            room, _, room_choice, lights = await run_in_threadpool(
                ctx.resolve, cat, "body", body.room, body.room_colour, None, body.illuminants)
        except RequestValidationError as exc:  # named as the room request names them
            names = {"product": "room", "colour": "room_colour"}
            raise RequestValidationError([
                {**e, "loc": tuple(names.get(str(k), k) if i == 1 else k
                                   for i, k in enumerate(e["loc"]))}
                for e in exc.errors()]) from None
        if room.kind != "scene":
            raise invalid(("body", "room"), f"{room.id!r} is not a room (a scene); rooms: "
                          + ", ".join(p.id for p in cat.products() if p.kind == "scene"),
                          body.room)
        if room_choice.kind == "dye":
            raise invalid(("body", "room_colour"), "a room takes one of its own colourways "
                          "('variant:NAME') or 'original'", body.room_colour)
        chosen = await _placed_items(request, ctx, cat, body.items)

        def payload():
            scene, _ = apply_choice(cat.scene(room.id), room, room_choice, None, cat.alpha_dir)
            placed = []
            for prod, prt, choice in chosen:
                # The product as the product flow stages it (pick_view.flow_scene), without
                # its stage's floor: the room is its stage.
                ps = flow_scene(cat, prod, choice, prt, aspect=body.width / body.height).scene
                ps = replace(ps, objects=tuple(o for o in ps.objects
                                               if short_name(o.name) != STAGE_FLOOR))
                placed.append((prod, ps))
            try:
                scene, names, placements = compose_room(scene, placed, ctx.dirs["cache"],
                                                        aspect=body.width / body.height)
            except InputError as exc:
                raise invalid(("body", "items"), exc.message) from None
            titles = [p["title"] for p in placements]
            request_info = {**body.model_dump(), "room_title": room.title,
                            "placements": placements,
                            "items": [{**it.model_dump(), "colour_choice": c.describe()}
                                      for it, (_, _, c) in zip(body.items, chosen)]}
            # The display's exposure: a white diffuser at the camera's target (the products)
            # shows as white, whatever the products' own lightness.
            white_Y = scene_light(scene_under(scene, lights[0].spectrum)).white_Y
            return {"scene": scene, "illuminants": lights, "objects": tuple(names),
                    "exposure": 1.0 / white_Y if white_Y > 0 else None,
                    "width": body.width, "height": body.height, "spp": body.spp,
                    "seed": body.seed, "tolerance": body.tolerance,
                    "mesh_cache": str(ctx.dirs["cache"] / "meshes"), "dye_spectrum": None,
                    "expose_on_part": bool(names), "request": request_info,
                    # each placed product's objects: the regions of the picture's noise floor
                    "groups": {p["title"] if titles.count(p["title"]) == 1 else p["product"]:
                               p["objects"] for p in placements}}

        # Shown at once and refined pass by pass (.progressive).
        return await queue_job(request, {**body.model_dump(), "kind": "room"}, payload,
                               task=run_progressive_room_job)
