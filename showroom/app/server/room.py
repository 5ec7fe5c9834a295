"""The room view: several glTF products of the catalogue placed together in one interior scene,
each in its own colourway, physically rendered as one picture under the chosen lights.

A room is any scene product of the catalogue (the project's fitted interior by default, its
living room, or a scene given to ``serve --scene``).  The fitted interior
(``showroom/scenes/room.toml``, :func:`fit_interior`) is built around what is placed in it: the
products stand on the floor in a row against the back wall, facing the camera; the walls, ceiling,
window and lamp are moved to leave room around them, and the camera frames their bounding sphere
(its distance from the sphere's radius and the field of view) from inside the room, where no wall
lies between it and the products (:func:`camera_clear`, a ray test against the room's quads).
In any other room products are placed on its floor at *slots*: for the living room, places chosen
clear of its sofa, table and curtains; for any other room, a row across the floor in front of the
camera's target.  A product is turned about the vertical by the slot's angle and
stands with its lowest point on the floor; one larger than the slot's footprint is scaled down
to fit it (the page says so).  The room's own objects keep their colourway (the room's own
colourway picker), each placed product takes its variant or a picked dye on a part
(:func:`~.catalogue.apply_choice`, the same as a product on its own).

The render is an ordinary render job (:func:`~.worker.run_render_job`): the composed scene under
one to six lights, the colour inconstancy measured over the placed products' pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ...errors import InputError
from ...io.meshes import load_mesh
from ...model.geometry import GeneratedMesh, Object, Transform

__all__ = ["Slot", "ROOM_SLOTS", "MAX_ROOM_PRODUCTS", "INTERIOR", "room_slots", "compose_room",
           "fit_interior", "interior_slots", "room_quads", "camera_clear"]

MAX_ROOM_PRODUCTS = 3
# The scene name of the fitted interior (showroom/scenes/room.toml).
INTERIOR = "fitted room"
# The fitted interior's camera: a vertical field of view, seen from this far to the right and
# above the products' centre (degrees), the bounding sphere filling this share of the smaller
# field of view; the room at least this large (metres) and this far beyond the products and the
# camera.
_INTERIOR_FOV_V = 50.0
_INTERIOR_AZIMUTH, _INTERIOR_ELEVATION = 24.0, 14.0
_INTERIOR_FILL = 1.0
_ROOM_MIN = (4.0, 2.7, 4.0)  # width, height, depth
_ROOM_MARGIN = 0.7
_WALL_GAP = 0.06  # between the back wall and a product's back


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


def interior_slots(bounds) -> list[Slot]:
    """The fitted interior's slots for products of ``bounds`` (``(lo, hi)`` each, their own
    coordinates): a row across the back wall (z = 0), 0.3 m apart, each product's back
    :data:`_WALL_GAP` from the wall and its front (+z, as glTF has it) towards the camera; a
    product over 3.5 m across (a file in other units) is scaled down to that."""
    sizes = []
    for lo, hi in bounds:
        size = float(max(hi[0] - lo[0], hi[2] - lo[2]))
        scale = min(1.0, 3.5 / size) if size > 0 else 1.0
        sizes.append((scale * float(hi[0] - lo[0]), scale * float(hi[2] - lo[2])))
    total = sum(w for w, _ in sizes) + 0.3 * (len(sizes) - 1)
    x, out = -total / 2, []
    for w, d in sizes:
        out.append(Slot((x + w / 2, 0.0, _WALL_GAP + d / 2), 0.0, 3.5))
        x += w + 0.3
    return out


def compose_room(room_scene, placed, cache_dir, aspect: float = 4 / 3) -> tuple[object, list[str],
                                                                            list[dict]]:
    """``room_scene`` with ``placed`` products in it.

    ``placed``: ``(product, product scene with its choice applied)`` pairs (glTF products: the
    showroom's product scene, :func:`~.catalogue.gltf_product_scene`, whose stage objects are
    named ``showroom/…``).  The fitted interior (:data:`INTERIOR`) is fitted to them for a
    picture of ``aspect`` (width / height).  Returns ``(scene, the placed objects' names,
    placements)``, each placement ``{"product", "title", "slot", "yaw", "scale", "scaled",
    "objects"}`` for the page.
    """
    if len(placed) > MAX_ROOM_PRODUCTS:
        raise InputError(f"at most {MAX_ROOM_PRODUCTS} products in a room, not {len(placed)}")
    interior = (room_scene.name or "").lower() == INTERIOR
    owned = []
    for product, scene in placed:
        own = [o for o in scene.objects if not o.name.startswith("showroom/")]
        if not own:
            raise InputError(f"product {product.id!r} has nothing to place")
        owned.append((product, scene, own, *_bounds(own)))
    slots = interior_slots([(lo, hi) for *_, lo, hi in owned]) if interior else \
        room_slots(room_scene, len(placed))
    objects = list(room_scene.objects)
    materials = dict(room_scene.materials)
    names, placements = [], []
    taken = {o.name for o in objects}
    for (product, scene, own, lo, hi), slot in zip(owned, slots):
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
        mine = []
        for o in own:
            if o.name in taken:
                raise InputError(f"product {product.id!r} is in the room twice")
            taken.add(o.name)
            world = outer @ o.matrix()
            objects.append(_with_matrix(o, world, Object, Transform))
            mine.append(o.name)
            materials[o.material] = scene.materials[o.material]
            for m in (o.variants or {}).values():
                if m in scene.materials:
                    materials[m] = scene.materials[m]
        names.extend(mine)
        placements.append({"product": product.id, "title": product.title,
                           "slot": [round(v, 3) for v in slot.position], "yaw": slot.yaw,
                           "scale": round(scale, 4), "scaled": scale < 1.0, "objects": mine})
    composed = replace(room_scene, objects=tuple(objects), materials=materials)
    if interior and names:
        composed = fit_interior(composed, names, aspect)
    return composed, names, placements


def fit_interior(scene, names, aspect: float = 4 / 3):
    """The fitted interior ``scene`` (``showroom/scenes/room.toml``) around its objects
    ``names`` (module docstring): the camera at the distance where their bounding sphere fills
    :data:`_INTERIOR_FILL` of the smaller field of view, seen from the front right and a little
    above; the room's box around the products and the camera with :data:`_ROOM_MARGIN` to
    spare; the window in the left wall beside the products, the lamp above between them and the
    camera.  Raises :class:`InputError` if the camera would not see them from inside the room."""
    lo, hi = _bounds([o for o in scene.objects if o.name in set(names)])
    centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo) / 2)
    fov_v = math.radians(_INTERIOR_FOV_V)
    fov_h = 2 * math.atan(math.tan(fov_v / 2) * float(aspect))
    # A sphere of radius r seen from d subtends asin(r / d) each side of the view's axis.
    distance = radius / math.sin(_INTERIOR_FILL * min(fov_v, fov_h) / 2)
    az, el = math.radians(_INTERIOR_AZIMUTH), math.radians(_INTERIOR_ELEVATION)
    ahead = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
    eye = centre + distance * ahead
    m = _ROOM_MARGIN
    half_w = max(_ROOM_MIN[0] / 2, abs(eye[0]) + m, abs(lo[0]) + m, abs(hi[0]) + m)
    height = max(_ROOM_MIN[1], eye[1] + 0.5, hi[1] + 0.6)
    depth = max(_ROOM_MIN[2], eye[2] + m, hi[2] + m)
    box = {"floor": ("floor", {"width": 2 * half_w, "depth": depth}, (0.0, 0.0, depth / 2),
                     (0.0, 0.0, 0.0)),
           "ceiling": ("floor", {"width": 2 * half_w, "depth": depth},
                       (0.0, height, depth / 2), (180.0, 0.0, 0.0)),
           "back-wall": ("wall", {"width": 2 * half_w, "height": height}, (0.0, 0.0, 0.0),
                         (0.0, 0.0, 0.0)),
           "front-wall": ("wall", {"width": 2 * half_w, "height": height}, (0.0, 0.0, depth),
                          (0.0, 180.0, 0.0)),
           "left-wall": ("wall", {"width": depth, "height": height},
                         (-half_w, 0.0, depth / 2), (0.0, 90.0, 0.0)),
           "right-wall": ("wall", {"width": depth, "height": height},
                          (half_w, 0.0, depth / 2), (0.0, -90.0, 0.0))}
    objects = []
    for o in scene.objects:
        if o.name in box:
            gen, params, at, turn = box[o.name]
            o = replace(o, mesh=GeneratedMesh(gen, params),
                        transform=Transform(translate=at, rotate=turn))
        objects.append(o)
    window_z = float(np.clip(centre[2] + 1.2, 0.9, depth - 0.9))
    window_y = min(1.5, height - 0.9)
    lamp_z = float((centre[2] + eye[2]) / 2)
    lights = []
    for light in scene.lights:
        if light.name == "window":
            light = replace(light, position=(-half_w + 0.01, window_y, window_z),
                            target=(0.0, window_y, window_z),
                            size=(min(1.4, depth - 1.0), min(1.3, height - 1.2)))
        elif light.name == "lamp":
            light = replace(light, position=(float(centre[0]), height - 0.02, lamp_z),
                            target=(float(centre[0]), 0.0, lamp_z))
        lights.append(light)
    camera = replace(scene.camera, position=tuple(float(v) for v in eye),
                     target=tuple(float(v) for v in centre), up=(0.0, 1.0, 0.0),
                     fov=math.degrees(fov_h), fov_axis="x")
    fitted = replace(scene, objects=tuple(objects), lights=tuple(lights), camera=camera)
    corners = [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
               for z in (lo[2], hi[2])]
    ok, why = camera_clear(fitted, [centre, *corners])
    if not ok:
        raise InputError(f"the room cannot frame the products: {why}")
    return fitted


def room_quads(scene) -> dict[str, np.ndarray]:
    """The room's flat surfaces (its ``wall`` and ``floor`` meshes) as world-space rectangles,
    ``{name: (4, 3) corners in order round the rectangle}``."""
    out = {}
    for o in scene.objects:
        if not isinstance(o.mesh, GeneratedMesh) or o.mesh.generator not in ("wall", "floor"):
            continue
        p = o.mesh.kwargs()
        w = float(p.get("width", 4.0))
        local: list[tuple[float, float, float]]
        if o.mesh.generator == "wall":
            h = float(p.get("height", 2.6))
            local = [(-w / 2, 0.0, 0.0), (w / 2, 0.0, 0.0), (w / 2, h, 0.0), (-w / 2, h, 0.0)]
        else:
            d = float(p.get("depth", 4.0))
            local = [(-w / 2, 0.0, d / 2), (w / 2, 0.0, d / 2), (w / 2, 0.0, -d / 2), (-w / 2, 0.0, -d / 2)]
        m = o.matrix()
        out[o.name] = np.array(local, float) @ m[:3, :3].T + m[:3, 3]
    return out


def camera_clear(scene, points) -> tuple[bool, str]:
    """Whether ``scene``'s camera lies inside the box of its room's quads (:func:`room_quads`)
    and sees each of ``points`` with no quad between: ``(ok, why not)``."""
    quads = room_quads(scene)
    if not quads:
        return True, ""
    eye = np.asarray(scene.camera.position, float)
    allq = np.concatenate(list(quads.values()))
    lo, hi = allq.min(0), allq.max(0)
    if not (np.all(eye > lo + 1e-6) and np.all(eye < hi - 1e-6)):
        return False, f"the camera at {np.round(eye, 3).tolist()} is outside the room's box"
    for point in points:
        d = np.asarray(point, float) - eye
        for name, q in quads.items():
            e1, e2 = q[1] - q[0], q[3] - q[0]
            n = np.cross(e1, e2)
            den = float(n @ d)
            if abs(den) < 1e-12:
                continue
            t = float(n @ (q[0] - eye)) / den
            if not 1e-6 < t < 1 - 1e-6:
                continue
            x = eye + t * d - q[0]
            u, v = float(x @ e1) / float(e1 @ e1), float(x @ e2) / float(e2 @ e2)
            if 0 <= u <= 1 and 0 <= v <= 1:
                return False, f"the {name} lies between the camera and the products"
    return True, ""


def _with_matrix(obj, world: np.ndarray, Object, Transform):
    """``obj`` with object-to-world ``world`` (a rotation times a uniform scale, and a shift):
    as a :class:`~showroom.model.Transform` of translate, x-y-z Euler angles and scale."""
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
