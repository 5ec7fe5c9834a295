"""The room view: several glTF products of the catalogue placed together in one interior scene,
each in its own colourway, physically rendered as one picture under the chosen lights.

A room is any scene product of the catalogue (the project's living room by default, or a scene
given to ``serve --scene``).  Products are placed on its floor at *slots*: for the living room,
places chosen clear of its sofa, table and curtains; for any other room, a row across the floor
in front of the camera's target.  A product is turned about the vertical by the slot's angle and
stands with its lowest point on the floor; one larger than the slot's footprint is scaled down
to fit it (the page says so).  The room's own objects keep their colourway (the room's own
colourway picker), each placed product takes its variant or a picked dye on a part
(:func:`~.catalogue.apply_choice`, the same as a product on its own).

The render is an ordinary render job (:func:`~.worker.run_render_job`): the composed scene under
one to six lights, the colour inconstancy measured over the placed products' pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...io.meshes import load_mesh
from ...model.geometry import Object, Transform

__all__ = ["Slot", "ROOM_SLOTS", "MAX_ROOM_PRODUCTS", "room_slots", "compose_room"]

MAX_ROOM_PRODUCTS = 3


@dataclass(frozen=True)
class Slot:
    """Where a product stands: ``position`` on the floor (x, y, z, metres), turned ``yaw``
    degrees about +y, fitting within ``footprint`` metres (the larger horizontal side)."""
    position: tuple[float, float, float]
    yaw: float
    footprint: float


# The living room (showroom/scenes/living-room.toml): a sofa against the back wall (x −1…1, z −1.95…
# −1.05), a draped table at (1.65, −1.2), curtains on the left wall; the camera at (0.5, 1.3,
# 2.4) looks towards (−0.25, 0.8, −1.2).  The slots are clear floor in view.
ROOM_SLOTS = {
    "living-room": (Slot((-1.35, 0.0, -0.35), 40.0, 1.1), Slot((1.0, 0.0, -0.1), -35.0, 1.1),
                    Slot((-0.2, 0.0, 0.35), 10.0, 0.9)),
}


def room_slots(room_scene, n: int) -> list[Slot]:
    """``n`` slots in ``room_scene`` (module docstring)."""
    name = (room_scene.name or "").lower()
    fixed = ROOM_SLOTS.get(name, ())
    if len(fixed) >= n:
        return list(fixed[:n])
    cam = room_scene.camera
    eye, target = np.asarray(cam.position, float), np.asarray(cam.target, float)
    ahead = target - eye
    ahead[1] = 0.0
    ahead /= max(np.linalg.norm(ahead), 1e-9)
    right = np.array([-ahead[2], 0.0, ahead[0]])
    floor_y = _floor_height(room_scene)
    # Halfway from the eye to the target, across the view, 1.1 m apart.
    base = eye + 0.5 * (target - eye)
    yaw = math.degrees(math.atan2(-ahead[0], -ahead[2]))  # +z of the product towards the eye
    out = list(fixed)
    k = 0
    while len(out) < n:
        offset = (k - (n - len(fixed) - 1) / 2) * 1.1
        p = base + offset * right
        out.append(Slot((float(p[0]), floor_y, float(p[2])), yaw, 1.0))
        k += 1
    return out


def _floor_height(scene) -> float:
    """The top of the lowest large horizontal surface: the lowest vertex of the scene."""
    lows = []
    for o in scene.objects:
        try:
            v = np.asarray(load_mesh(o.mesh).vertices, float) @ o.matrix()[:3, :3].T + o.matrix()[:3, 3]
        except Exception:  # noqa: BLE001 - a mesh that does not load is not the floor
            continue
        lows.append(float(v[:, 1].min()))
    return min(lows) if lows else 0.0


def _bounds(objects) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for o in objects:
        v = np.asarray(load_mesh(o.mesh).vertices, float) @ o.matrix()[:3, :3].T + o.matrix()[:3, 3]
        lo, hi = np.minimum(lo, v.min(0)), np.maximum(hi, v.max(0))
    return lo, hi


def compose_room(room_scene, placed, cache_dir) -> tuple[object, list[str], list[dict]]:
    """``room_scene`` with ``placed`` products in it.

    ``placed``: ``(product, product scene with its choice applied)`` pairs (glTF products: the
    showroom's product scene, :func:`~.catalogue.gltf_product_scene`, whose stage objects are
    named ``showroom/…``).  Returns ``(scene, the placed objects' names, placements)``, each
    placement ``{"product", "slot", "scale", "scaled"}`` for the page.
    """
    if len(placed) > MAX_ROOM_PRODUCTS:
        raise InputError(f"at most {MAX_ROOM_PRODUCTS} products in a room, not {len(placed)}")
    slots = room_slots(room_scene, len(placed))
    objects = list(room_scene.objects)
    materials = dict(room_scene.materials)
    names, placements = [], []
    taken = {o.name for o in objects}
    for (product, scene), slot in zip(placed, slots):
        own = [o for o in scene.objects if not o.name.startswith("showroom/")]
        if not own:
            raise InputError(f"product {product.id!r} has nothing to place")
        lo, hi = _bounds(own)
        size = float(max(hi[0] - lo[0], hi[2] - lo[2]))
        scale = min(1.0, slot.footprint / size) if size > 0 else 1.0
        # World = T·Ry·S·(the object's own matrix): the product's bottom centre on the slot.
        bottom = np.array([(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2])
        yaw = math.radians(slot.yaw)
        rot = np.array([[math.cos(yaw), 0, math.sin(yaw)], [0, 1, 0],
                        [-math.sin(yaw), 0, math.cos(yaw)]])
        shift = np.asarray(slot.position, float) - rot @ (scale * bottom)
        outer = np.eye(4)
        outer[:3, :3] = rot * scale
        outer[:3, 3] = shift
        for o in own:
            if o.name in taken:
                raise InputError(f"product {product.id!r} is in the room twice")
            taken.add(o.name)
            world = outer @ o.matrix()
            objects.append(_with_matrix(o, world, Object, Transform))
            names.append(o.name)
            materials[o.material] = scene.materials[o.material]
            for m in (o.variants or {}).values():
                if m in scene.materials:
                    materials[m] = scene.materials[m]
        placements.append({"product": product.id, "title": product.title,
                           "slot": [round(v, 3) for v in slot.position], "yaw": slot.yaw,
                           "scale": round(scale, 4), "scaled": scale < 1.0})
    from dataclasses import replace

    return replace(room_scene, objects=tuple(objects), materials=materials), names, placements


def _with_matrix(obj, world: np.ndarray, Object, Transform):
    """``obj`` with object-to-world ``world`` (a rotation times a uniform scale, and a shift):
    as a :class:`~showroom.model.Transform` of translate, x-y-z Euler angles and scale."""
    from dataclasses import replace

    m = world[:3, :3]
    scale = np.linalg.norm(m, axis=0)
    r = m / scale
    # Rz·Ry·Rx: ry = asin(−r20), rx = atan2(r21, r22), rz = atan2(r10, r00).
    ry = math.asin(float(np.clip(-r[2, 0], -1.0, 1.0)))
    if abs(math.cos(ry)) > 1e-6:
        rx = math.atan2(r[2, 1], r[2, 2])
        rz = math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: put it all in x
        rx = math.atan2(-r[1, 2], r[1, 1])
        rz = 0.0
    t = Transform(translate=tuple(float(v) for v in world[:3, 3]),
                  rotate=tuple(math.degrees(a) for a in (rx, ry, rz)),
                  scale=tuple(float(v) for v in scale))
    placed = replace(obj, transform=t)
    if not np.allclose(placed.matrix(), world, atol=1e-6):
        raise InputError(f"object {obj.name!r}: its placement is not a rotation and scale")
    return placed
