"""The studio stage: a product on a grey floor under a soft key light, the camera on the product.

A glTF product (a catalogue's, the ``product`` command's, the web app's) is rendered on a stage
generated around it (:func:`studio_stage`, :func:`studio_scene`): a ColorChecker neutral 6.5
floor to the horizon, a D65 area light high above and a dim ambient.  The camera is placed on the
product's projected extent (:func:`frame_camera`), not on the stage, so the product fills the
picture whatever its size.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..colour.spectra import named_reflectance
from ..io.gltf.read import load_gltf
from ..io.gltf.to_model import gltf_import
from ..io.meshes import load_mesh
from ..io.spectrum_syntax import illuminant_spectrum
from ..model.geometry import GeneratedMesh, Object, Transform
from ..model.lights import Camera, Light, Render
from ..model.materials import Material
from ..model.scene import Scene

if TYPE_CHECKING:
    from ..model.geometry import Object
    from ..model.lights import Camera
    from ..model.materials import Material
    from ..model.scene import Scene

__all__ = ["FRAME_AZIMUTHS", "STAGE_FLOOR", "STAGE_FLOOR_DYE", "short_name", "frame_camera",
           "studio_lights", "studio_stage", "studio_scene"]


def _world_vertices(obj) -> np.ndarray:
    v = np.asarray(load_mesh(obj.mesh).vertices, dtype=np.float64)
    return (np.c_[v, np.ones(len(v))] @ obj.matrix().T)[:, :3]


def _frame(v: np.ndarray, direction, fov: float, aspect: float, fill: float):
    """``(camera, share)`` for one viewing direction: the camera as close as lets every vertex
    fall inside ``fill`` of the frame, aimed at the middle of the vertices' projected extent;
    ``share`` the convex hull of the projected vertices over the frame's area."""
    from scipy.spatial import ConvexHull


    lo, hi = v.min(axis=0), v.max(axis=0)
    centre = (lo + hi) / 2
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    right = np.cross(np.array([0.0, 1.0, 0.0]), d)
    right /= np.linalg.norm(right)
    up = np.cross(d, right)
    ty = math.tan(math.radians(fov / 2)) * fill
    tx = ty * float(aspect)
    size = float(np.linalg.norm(hi - lo))
    def fit(target):
        rel = v - target
        x, y, z = rel @ right, rel @ up, rel @ d  # z towards the camera
        # A vertex at depth D − z projects to |x| / (D − z) ≤ tx: D ≥ z + |x| / tx (and y).
        dist = float(max(np.max(z + np.abs(x) / tx), np.max(z + np.abs(y) / ty), 1e-6))
        return max(dist, float(np.max(z)) + 1e-3 * size), x, y, z

    target = centre
    for _ in range(6):  # aim at the middle of the projected extent, then come as close as fits
        dist, x, y, z = fit(target)
        px, py = x / (dist - z), y / (dist - z)
        shift = ((px.max() + px.min()) / 2, (py.max() + py.min()) / 2)
        if abs(shift[0]) < 1e-3 * tx and abs(shift[1]) < 1e-3 * ty:
            break
        target = target + (right * shift[0] + up * shift[1]) * dist
    dist, x, y, z = fit(target)
    pts = np.c_[x / (dist - z), y / (dist - z)]
    try:
        share = float(ConvexHull(pts).volume) / (4 * tx * ty / fill ** 2)
    except Exception:  # noqa: BLE001 - a flat or degenerate product: no hull to measure
        share = 0.0
    position = target + d * dist
    return Camera(tuple(position), tuple(target), (0.0, 1.0, 0.0), fov, "y"), share


# Viewing directions tried, degrees about the vertical from the front (+Z, a little above):
# the front view unless a three-quarter view fills the frame clearly better (a long product in
# a square frame).
FRAME_AZIMUTHS = (0.0, 35.0, -35.0)
_FRAME_PREFERENCE = 1.15


def frame_camera(vertices: ArrayLike, direction: ArrayLike = (0.0, 0.35, 1.0), fov: float = 30.0,
                 aspect: float = 1.0, fill: float = 0.92) -> Camera:
    """A camera on the product: looking from ``direction`` (towards the camera) or a
    three-quarter view of it (:data:`FRAME_AZIMUTHS`, whichever fills the frame best, the front
    preferred), vertical field of view ``fov`` degrees, placed as close as lets every vertex fall
    inside ``fill`` of the frame's half-width and half-height for an image ``aspect`` = W / H:
    the product, not the stage, fills the picture."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(direction, dtype=np.float64)
    best = None
    for k, az in enumerate(FRAME_AZIMUTHS):
        t = math.radians(az)
        rot = np.array([d[0] * math.cos(t) + d[2] * math.sin(t), d[1],
                        -d[0] * math.sin(t) + d[2] * math.cos(t)])
        cam, share = _frame(v, rot, fov, aspect, fill)
        score = share * (_FRAME_PREFERENCE if k == 0 else 1.0)
        if best is None or score > best[0]:
            best = (score, cam)
    assert best is not None  # the loop tries at least one view
    return best[1]


def studio_lights(centre: ArrayLike, radius: float) -> list[Light]:
    """The stage's lights around a product at ``centre`` of bounding radius ``radius``: a soft
    D65 key light high above and a dim D65 ambient (the same in every stage, in proportion)."""
    centre = np.asarray(centre, dtype=np.float64)
    d65 = illuminant_spectrum("D65")
    # High above (about 60° up from the camera), out of frame in the usual views (an area light
    # is black from behind); a (3 r)² rectangle 7 r away subtends ~0.18 sr, so intensity 6 puts
    # a white facing it near Y = 1 on the reflectance-factor scale (showroom.model).
    key_at = centre + radius * np.array([-0.6, 7.0, 0.6])
    return [Light("key", "area", d65, 6.0, "D65", tuple(key_at), tuple(centre),
                  (3 * radius, 3 * radius)),
            Light("ambient", "constant", d65, 0.12, "D65")]


STAGE_FLOOR_DYE = ("colorchecker", "neutral 6.5")  # the stage floor: a grey card to the horizon


def studio_stage(objects: Iterable[Object], materials: Mapping[str, Material], name: str,
                 assets: Path, *, aspect: float = 1.0) -> Scene:
    """``objects`` (with their ``materials``) on a grey floor (ColorChecker neutral 6.5) under a
    soft D65 key light and a dim ambient, the camera framing the objects
    (:func:`frame_camera`: vertical field of view 30°, from the front and a little above)."""
    objects, materials = list(objects), dict(materials)
    verts = np.concatenate([_world_vertices(o) for o in objects])
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
    floor = f"{name}/studio-floor"
    materials[floor] = Material(floor, "diffuse", named_reflectance(*STAGE_FLOOR_DYE))
    size = 60 * radius  # to the horizon: the frame's top looks ~4° below it, from ~2 r up
    objects.append(Object(floor, GeneratedMesh("floor", {"width": size, "depth": size}), floor,
                          Transform(translate=(float(centre[0]), float(lo[1]),
                                               float(centre[2])))))
    lights = studio_lights(centre, radius)
    camera = frame_camera(verts, aspect=aspect)
    return Scene(objects=tuple(objects), materials=materials, lights=tuple(lights),
                 camera=camera, render=Render(), name=name, path=None, assets=Path(assets))


STAGE_FLOOR = "studio-floor"  # the stage's floor object is named GROUP/studio-floor


def short_name(name: str) -> str:
    """An object's or material's name within its group, as users give it: ``GROUP/part`` →
    ``part`` (a glTF file's objects are imported as ``GROUP/…``); other names as they are."""
    return name.split("/", 1)[1] if "/" in name else name


def studio_scene(gltf_path: str | Path, name: str, assets: Path, *,
                 aspect: float = 1.0) -> tuple[Scene, tuple[str, ...]]:
    """A glTF file on the studio stage (:func:`studio_stage`).  Returns ``(scene, the file's
    KHR_materials_variants)``: the variants are the product's colourway choices."""
    asset = load_gltf(gltf_path)
    objects, materials = gltf_import(gltf_path, None, group=name,
                                     cache_dir=Path(assets) / "gltf")
    return studio_stage(objects, materials, name, assets, aspect=aspect), tuple(asset.variants)
