"""The 3-D view's shadows: the preview's traced per-vertex visibility, carried to the page in
the product's GLB, and the studio's emitters for the page's shader to light it by.

The page (``<model-viewer>``, three.js) lights a product by the studio's environment picture
alone (:mod:`showroom.pipeline.environment`): no shadow, no occlusion, and three.js's diffuse
light from an environment is its prefiltered picture, not the cosine-weighted integral, with the
key taken as a disc at infinity (one light for every point of the product). The physical render
and the preview have the product's own shadows and occlusion, the floor's bounce with the
product's shadow on it, and the key's fall-off over the product (the white sole of the knit
shoe, lower than its centre and partly turned from the key, was L* 64.3 on the page against the
physical render's 61.6; 62.1 with what follows). So each of the page's glTF primitives carries the preview's traced visibility
(:func:`~showroom.render.preview.visibility.bake_visibility`: key, sky, ground, lit ground) as
the application-specific vertex attribute ``_VISIBILITY`` (glTF 2.0 §3.7.2.1: a name with a
leading underscore; three.js's GLTFLoader keeps it as ``_visibility``), traced against the
product on the stage the physical render puts it on (pipeline/studio.py: the key
``studio_lights`` places above the product's bounding box, the floor at its bottom), and the
scene's ``extras.showroomStudio`` states that stage's emitters on the page's scale (a white
diffuser at the product's centre facing the key at display white, π in three.js's irradiance,
as the environment picture's convention): the key's 2 × 2 points, normal and power, the sky's
irradiance and the floor's under the sky and under the key where its light is reckoned. The
page's shader (static/common.js) lights the diffuse and the sheen from them as the preview's
shader does (render/preview/shader.py) and keeps the environment for the specular lobes.
The stage's floor, the grey card the physical render puts the product on, goes with them as
``extras.showroomStudio.floor`` (:func:`with_visibility`): a grid traced by the same tracer
against the product (its shadow on the floor) for the page to draw beside the model, lit by the
same shader.

The tracing (Mitsuba's ray tracer, about a second on the shoe once Mitsuba has started, and
Mitsuba's start, 8-11 s on a loaded 2-core machine, the first time in a process) is done once
per file's content: kept for the process's last few products and on disk among the slow steps
of :mod:`showroom.pipeline.disk_cache` (``$XDG_CACHE_HOME/showroom/steps/view-visibility``),
keyed by the SHA-256 of the files the product is made of, the tracer's parameters
(:data:`TRACER`) and the source of this module and of what it imports, so a server started
later reads it, and a changed file (the glTF's buffers and images too) or tracer is traced
anew.  The server's warm-up, which makes a GLB of its first glTF products (:mod:`.warmup`),
traces them before the first visitor; a GLB asked for before that waits for it.
"""

from __future__ import annotations

import base64
import json
import math
import struct
import threading
from pathlib import Path

import numpy as np

from ...colour.spaces import XYZ_to_linear_srgb
from ...colour.spectra import named_reflectance
from ...colour.spectral import reflectance_to_XYZ
from ...errors import ShowroomError
from ...io.digest import gltf_files
from ...io.gltf.read import load_gltf
from ...lru import LruCache
from ...model.lights import Camera
from ...model.scene import Scene
from ...pipeline.disk_cache import cached
from ...pipeline.studio import STAGE_FLOOR_DYE, studio_lights
from ...pipeline.texture import adapted_linear
from ...render.preview.visibility import (HEMISPHERE_RAYS, LIGHT_SAMPLES, RAY_OFFSET,
                                          bake_visibility)
from ...validate.scene_white import scene_light

__all__ = ["VISIBILITY_ATTRIBUTE", "TRACER", "TRACE_STEP", "floor_grid", "floor_albedo",
           "studio_emitters", "traced_parts", "with_visibility"]

VISIBILITY_ATTRIBUTE = "_VISIBILITY"
KEY_POINTS = 2  # per side of the key's rectangle, for the page's shader
# The page's floor: a grid over the physical stage's floor (pipeline/studio.py: 60 radii wide)
# and beyond it, to FLOOR_HALF radii from the centre (the visitor's camera orbits lower than the
# studio's, whose frame's top is ~4° below the horizon: the page's floor ends under 1° below
# it): lines FLOOR_STEP of the product's radius apart within FLOOR_INNER radii of its centre
# (the product's shadow, soft at the contact), then each FLOOR_GROWTH times the last.
FLOOR_HALF = 100.0  # in the product's radii
FLOOR_INNER = 1.2
FLOOR_STEP = 1 / 48
FLOOR_GROWTH = 1.12
_FLOAT, _ARRAY_BUFFER = 5126, 34962
_GLB_MAGIC, _JSON, _BIN = 0x46546C67, 0x4E4F534A, 0x004E4942

# What a traced result depends on besides the files and the code (the disk cache's key)
TRACE_STEP = "view-visibility"
TRACER = {"key_points": KEY_POINTS,
          "floor": [FLOOR_HALF, FLOOR_INNER, FLOOR_STEP, FLOOR_GROWTH],
          "rays": HEMISPHERE_RAYS, "light_samples": LIGHT_SAMPLES, "ray_offset": RAY_OFFSET}

# (every file of the product, its modification time and size) → traced_parts' answer
_TRACED = LruCache(8)
_TRACE_LOCK = threading.Lock()  # one tracing at a time (Mitsuba's scene and JIT)


class _Untraced(Exception):
    """No tracer here (no Mitsuba): nothing to keep on disk."""


def studio_emitters(centre, radius: float, floor_y: float) -> dict:
    """The stage's emitters around a product at ``centre`` of bounding radius ``radius`` on a
    floor at height ``floor_y``, on the page's scale (module docstring): ``keyPoints`` (the
    key's 2 × 2 stratified points), ``keyNormal``, ``keyPower`` (its radiance × the area of
    one point's share, linear sRGB), ``sky`` (the irradiance of the whole sky), ``floorSky``
    and ``floorKey`` (the irradiance of a whole lower hemisphere of floor lit by the sky, and
    by the key where the traced lit ground is reckoned: ``floorPoint``, the floor under the
    centre)."""
    centre = np.asarray(centre, np.float64)
    lights = studio_lights(centre, radius)
    key = next(light for light in lights if light.kind == "area")
    ambient = sum(light.intensity for light in lights if light.kind == "constant")
    scene = Scene(objects=(), materials={}, lights=tuple(lights),
                  camera=Camera(position=tuple(centre + radius * np.array([0.0, 0.35, 1.0])),
                                target=tuple(centre), fov=30.0))
    white = scene_light(scene)  # a white diffuser at the centre facing the key
    scale = math.pi / white.white_Y  # model irradiance (white under E shows Y = E) → page
    colour = np.asarray(white.V_S, np.float64)
    m = key.to_world()
    g = (np.arange(KEY_POINTS) + 0.5) / KEY_POINTS * 2 - 1
    points = (np.array([(x, y, 0.0, 1.0) for x in g for y in g]) @ m.T)[:, :3]
    normal = np.asarray(key.normal, np.float64)
    power = scale * key.intensity * key.area / len(points) * colour
    floor = np.array([centre[0], floor_y, centre[2]])
    # the floor's irradiance from the key where the lit ground is reckoned, finely sampled
    # (E = L·∫cosθ·cosθ'/d² dA)
    fine = (np.arange(16) + 0.5) / 16 * 2 - 1
    pts = (np.array([(x, y, 0.0, 1.0) for x in fine for y in fine]) @ m.T)[:, :3]
    to = pts - floor
    d = np.linalg.norm(to, axis=1)
    w = to / d[:, None]
    kernel = np.maximum(w[:, 1], 0.0) * np.maximum(-(w @ normal), 0.0) / d ** 2
    e_floor_key = scale * key.intensity * key.area / len(pts) * float(kernel.sum()) * colour
    sky = scale * math.pi * ambient * colour
    rho = np.clip(XYZ_to_linear_srgb(reflectance_to_XYZ(
        named_reflectance(*STAGE_FLOOR_DYE).to_sd(), "D65", 2)), 0.0, None)

    def r(v) -> list[float]:
        return [round(float(x), 7) for x in np.ravel(v)]
    return {"keyPoints": r(points), "keyNormal": r(normal), "keyPower": r(power),
            "sky": r(sky), "floorSky": r(rho * sky), "floorKey": r(rho * e_floor_key),
            "floorPoint": r(floor)}


def _floor_lines(radius: float) -> np.ndarray:
    """The floor's grid lines about the centre, in metres (:data:`FLOOR_HALF`)."""
    step = FLOOR_STEP * radius
    inner = list(np.arange(1, int(round(FLOOR_INNER / FLOOR_STEP)) + 1) * step)
    while inner[-1] < FLOOR_HALF * radius:
        step *= FLOOR_GROWTH
        inner.append(min(inner[-1] + step, FLOOR_HALF * radius))
    half = np.array(inner)
    return np.concatenate([-half[::-1], [0.0], half])


def floor_grid(centre, radius: float, floor_y: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(xs, zs, vertices, faces)`` of the page's floor under a product at ``centre`` of
    bounding radius ``radius``: its grid lines' x and z (:data:`FLOOR_STEP`), the vertices
    row by row (z outer, x inner) at height ``floor_y`` and two triangles a cell, facing up."""
    t = _floor_lines(radius)
    xs, zs = float(centre[0]) + t, float(centre[2]) + t
    gx, gz = np.meshgrid(xs, zs)
    vertices = np.stack([gx.ravel(), np.full(gx.size, float(floor_y)), gz.ravel()], -1)
    n = len(t)
    i = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel()
    faces = np.concatenate([np.stack([i, i + n, i + 1], -1),
                            np.stack([i + 1, i + n, i + n + 1], -1)])
    return xs, zs, vertices, faces


def floor_albedo(spectrum=None) -> list[float]:
    """The stage floor's grey card (:data:`~showroom.pipeline.studio.STAGE_FLOOR_DYE`) as
    linear sRGB under D65, or under ``spectrum`` as an observer adapted to it sees it, as the
    page's textures are adapted (:func:`~showroom.pipeline.texture.adapted_linear`)."""
    dye = named_reflectance(*STAGE_FLOOR_DYE)
    if spectrum is None:
        rgb = XYZ_to_linear_srgb(reflectance_to_XYZ(dye.to_sd(), "D65", 2))
    else:
        rgb = adapted_linear(np.ones(3), spectrum, dye)
    return [round(float(v), 6) for v in np.clip(rgb, 0.0, 1.0)]


def _stage(parts) -> tuple[np.ndarray, float, float]:
    """The centre, bounding radius and floor height pipeline/studio.studio_stage gives the
    product (its world vertices' bounding box)."""
    v = np.concatenate([p.vertices for p in parts])
    lo, hi = v.min(axis=0), v.max(axis=0)
    return (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2, float(lo[1])


def traced_parts(path) -> tuple[dict, dict] | None:
    """``({(mesh, primitive): (V, 4) float32}, studio)`` of a glTF file on the studio stage:
    each primitive's traced visibility (key, sky, ground, lit ground) where one node alone draws
    it, and :func:`studio_emitters` of the stage (its ``floorPoint`` at the floor's height);
    None where it cannot be traced here (no Mitsuba). Kept in memory per file and on disk per
    content (module docstring)."""
    path = Path(path)
    files = gltf_files(path)  # a .gltf's buffers and images too: a changed .bin is a new key
    key = tuple((str(f.resolve()), st.st_mtime_ns, st.st_size) for f in files
                for st in (f.stat(),))
    hit = _TRACED.get(key)
    if hit is not None:
        return hit or None
    with _TRACE_LOCK:
        hit = _TRACED.get(key)
        if hit is not None:
            return hit or None
        try:
            made = cached(TRACE_STEP, __name__, files, TRACER, lambda: _traced(path))
        except _Untraced:
            made = None
        _TRACED.put(key, made if made is not None else ())
    return made


def _traced(path: Path) -> tuple[dict, dict]:
    made = _trace(path)
    if made is None:
        raise _Untraced(str(path))
    return made


def _trace(path: Path) -> tuple[dict, dict] | None:
    asset = load_gltf(path)
    parts = list(asset.parts)
    centre, radius, floor_y = _stage(parts)
    studio = studio_emitters(centre, radius, floor_y)
    light = next(light for light in studio_lights(centre, radius) if light.kind == "area")
    objects = []
    for p in parts:
        normals = p.normals if p.normals is not None else p.trimesh().vertex_normals
        objects.append((p.name, p.vertices, normals, p.faces, True))
    # the floor: seen by the key and the sky but where the product hides them (its shadow)
    xs, zs, fv, ff = floor_grid(centre, radius, floor_y)
    floor_name = "\0studio-floor"
    objects.append((floor_name, fv, np.tile([0.0, 1.0, 0.0], (len(fv), 1)), ff, False))
    try:
        traced = bake_visibility(objects, light, ground_point=np.array(studio["floorPoint"]))
    except (ShowroomError, ImportError, RuntimeError):  # no Mitsuba (LLVM) here: the page
        return None                                    # lights unshadowed, by its environment
    drawn: dict[tuple[int, int], int] = {}
    for p in parts:
        drawn[(p.mesh, p.primitive)] = drawn.get((p.mesh, p.primitive), 0) + 1
    out = {(p.mesh, p.primitive): np.asarray(traced[p.name], np.float32) for p in parts
           if drawn[(p.mesh, p.primitive)] == 1 and p.name in traced}
    if floor_name in traced:
        vis = np.ascontiguousarray(traced[floor_name], "<f4")
        studio = dict(studio, floor={
            "xs": [round(float(v), 6) for v in xs], "zs": [round(float(v), 6) for v in zs],
            "y": round(float(floor_y), 7),
            "visibility": base64.b64encode(vis.tobytes()).decode("ascii")})
    return out, studio


def _chunks(data: bytes) -> tuple[dict, bytes]:
    """A GLB's JSON document and BIN chunk (glTF 2.0 §4.4)."""
    magic, _, _ = struct.unpack_from("<III", data, 0)
    if magic != _GLB_MAGIC:
        raise ValueError("not a GLB")
    jlen, jtype = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20:20 + jlen])
    off = 20 + jlen
    blob = b""
    if off + 8 <= len(data):
        blen, btype = struct.unpack_from("<II", data, off)
        if btype == _BIN:
            blob = data[off + 8:off + 8 + blen]
    return doc, blob


def _glb(doc: dict, blob: bytes) -> bytes:
    text = json.dumps(doc, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    total = 12 + 8 + len(text) + (8 + len(blob) if blob else 0)
    out = struct.pack("<III", _GLB_MAGIC, 2, total) + struct.pack("<II", len(text), _JSON) + text
    if blob:
        out += struct.pack("<II", len(blob), _BIN) + blob
    return out


def with_visibility(data: bytes, path, spectrum=None) -> bytes:
    """A GLB of the glTF file ``path`` (its meshes and primitives as the file numbers them)
    with each primitive's traced visibility as ``_VISIBILITY`` and the stage's emitters as its
    scenes' ``extras.showroomStudio`` (module docstring), with the stage's floor under the
    light ``spectrum`` (None: D65) as its ``floor``: the grid (:func:`floor_grid`: ``xs``,
    ``zs``, ``y``), its vertices' traced visibility (``visibility``: base64 of little-endian
    float32, 4 a vertex, row by row) and its ``albedo`` (:func:`floor_albedo`), for the page to
    draw beside the model (not in it: <model-viewer> frames the camera by the model's bounds);
    ``data`` as it is where the file cannot be traced here, and a primitive whose vertex count
    differs from the file's left without."""
    traced = traced_parts(path)
    if traced is None:
        return data
    vis, studio = traced
    doc, chunk = _chunks(data)
    if len(doc.get("buffers", [])) > 1:
        return data
    blob = bytearray(chunk)
    added = 0
    for (mesh, prim), values in vis.items():
        try:
            primitive = doc["meshes"][mesh]["primitives"][prim]
            count = doc["accessors"][primitive["attributes"]["POSITION"]]["count"]
        except (KeyError, IndexError, TypeError):
            continue
        if count != len(values) or VISIBILITY_ATTRIBUTE in primitive["attributes"]:
            continue
        blob += b"\0" * (-len(blob) % 4)
        raw = np.ascontiguousarray(values, "<f4").tobytes()
        doc.setdefault("bufferViews", []).append(
            {"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw),
             "target": _ARRAY_BUFFER})
        blob += raw
        doc.setdefault("accessors", []).append(
            {"bufferView": len(doc["bufferViews"]) - 1, "componentType": _FLOAT,
             "count": len(values), "type": "VEC4"})
        primitive["attributes"][VISIBILITY_ATTRIBUTE] = len(doc["accessors"]) - 1
        added += 1
    if not added:
        return data
    if "floor" in studio:
        studio = dict(studio, floor=dict(studio["floor"], albedo=floor_albedo(spectrum)))
    for scene in doc.get("scenes", []):
        scene.setdefault("extras", {})["showroomStudio"] = studio
    blob += b"\0" * (-len(blob) % 4)
    doc["buffers"] = [{"byteLength": len(blob)}]
    return _glb(doc, bytes(blob))
