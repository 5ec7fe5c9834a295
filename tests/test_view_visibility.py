"""The 3-D view's GLB carries the traced visibility and the stage's emitters
(app/server/view_visibility.py): checked against what the geometry and the page's convention
say, not against the tracer's own numbers.  The knit shoe from ../shared/data (skipped where
absent); the tracing needs Mitsuba's LLVM variant (the ``llvm`` fixture)."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest

from conftest import shared_file


@pytest.fixture(scope="module")
def shoe_glb():
    from showroom.io.gltf.container import glb_from_file

    path = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    return path, glb_from_file(path).to_bytes()


def _chunks(data: bytes):
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    off = 20 + jlen
    blen = struct.unpack_from("<I", data, off)[0]
    return doc, data[off + 8:off + 8 + blen]


def _accessor(doc, blob, index, width):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    assert acc["componentType"] == 5126
    return np.frombuffer(blob, "<f4", acc["count"] * width, start).reshape(-1, width)


def test_the_shoe_glb_carries_its_visibility_where_the_geometry_says(llvm, shoe_glb):
    from showroom.app.server.view_visibility import with_visibility

    path, data = shoe_glb
    doc, blob = _chunks(with_visibility(data, path))
    prim = doc["meshes"][0]["primitives"][0]
    attrs = prim["attributes"]
    assert "_VISIBILITY" in attrs  # glTF 2.0 §3.7.2.1: an application-specific name
    vis = _accessor(doc, blob, attrs["_VISIBILITY"], 4)
    normals = _accessor(doc, blob, attrs["NORMAL"], 3)
    pos = _accessor(doc, blob, attrs["POSITION"], 3)
    assert len(vis) == len(pos) and np.all((vis >= 0) & (vis <= 1))
    ambient = vis[:, 1] + vis[:, 2]
    assert np.all(ambient <= 1 + 1e-6)
    # an unoccluded point sees the sky by its view factor (1 + n·up)/2 (the rest is ground):
    # the shoe's top-most, upward-facing points see the whole sky
    up = normals[:, 1] / np.linalg.norm(normals, axis=1)
    top = (up > 0.95) & (pos[:, 1] > pos[:, 1].max() - 0.1 * np.ptp(pos[:, 1]))
    assert top.sum() > 5 and float(np.median(vis[top, 1])) > 0.9
    # points facing the floor see no sky; the inside of the shoe (the lining, under the
    # collar) less of both than the outside
    down = up < -0.95
    assert down.sum() > 50 and float(np.median(vis[down, 1])) < 0.1
    assert float(np.percentile(ambient, 5)) < 0.5 < float(np.percentile(ambient, 95))
    # the file's own scene: the emitters stated for the page
    assert "showroomStudio" in doc["scenes"][doc.get("scene", 0)]["extras"]


def test_the_stage_emitters_put_the_white_at_pi(llvm):
    """A white diffuser at the product's centre facing the key shows as display white: its
    irradiance on the page's scale is π (three.js's Lambert term is albedo·E/π) as the
    project's white is reckoned (validate/scene_white.py: the key as a point source at its
    centre, the whole sky); the key's 2 × 2 points sum its light over the rectangle as a fine
    quadrature of the same rectangle does (within 2 %)."""
    from showroom.app.server.view_visibility import studio_emitters

    centre, radius = np.array([0.3, 1.0, -0.2]), 0.5
    s = studio_emitters(centre, radius, centre[1] - radius)
    pts = np.asarray(s["keyPoints"]).reshape(-1, 3)
    mid, kn = pts.mean(axis=0), np.asarray(s["keyNormal"])
    power = np.asarray(s["keyPower"]) * len(pts)  # radiance × the whole area

    def kernel(points, n):
        to = points - centre
        d = np.linalg.norm(to, axis=1)
        w = to / d[:, None]
        return np.maximum(w @ n, 0) * np.maximum(-(w @ kn), 0) / d ** 2

    n = (mid - centre) / np.linalg.norm(mid - centre)
    e_point = power * kernel(mid[None], n)[0] + np.asarray(s["sky"])
    assert np.allclose(e_point, math.pi, rtol=0.005), e_point
    # the rectangle: its 2 × 2 points lie at the centres of its quarters
    u, v = (pts[1] - pts[0]), (pts[2] - pts[0])
    g = (np.arange(64) + 0.5) / 64 - 0.5
    fine = mid + 2 * (g[:, None, None] * u + g[None, :, None] * v).reshape(-1, 3)
    assert np.isclose(kernel(pts, n).mean(), kernel(fine, n).mean(), rtol=0.02)  # 1.4 %
    # the floor: a grey card (ColorChecker neutral 6.5, Y about 0.36) under the whole sky
    ratio = np.asarray(s["floorSky"]) / np.asarray(s["sky"])
    assert np.allclose(ratio, ratio.mean(), atol=0.01) and 0.3 < ratio.mean() < 0.42


def test_the_shoe_glb_carries_the_stage_floor_with_its_shadow(llvm, shoe_glb):
    """The page's floor (extras.showroomStudio.floor): a grid over the physical stage's floor
    (pipeline/studio.py: 60 radii wide, at the product's bottom; the page's reaches further), fine under the product, each
    vertex's traced visibility: far from the shoe it sees the whole key and the whole sky
    (nothing above it), under the shoe none of the key (the key is above the product); its
    albedo the grey card's, ColorChecker neutral 6.5 (L* 66.2 under D65, X-Rite's published
    figure, ±1), neutral, and under A still neutral to the observer adapted to it."""
    import base64

    from showroom.app.server.view_visibility import with_visibility
    from showroom.colour.spectra import cie_illuminant

    path, data = shoe_glb
    doc, blob = _chunks(with_visibility(data, path))
    floor = doc["scenes"][doc.get("scene", 0)]["extras"]["showroomStudio"]["floor"]
    import trimesh  # the file's world bounds, as another glTF reader finds them

    lo, hi = trimesh.load(path, force="scene").bounds
    xs, zs = np.asarray(floor["xs"]), np.asarray(floor["zs"])
    radius = float(np.linalg.norm(hi - lo)) / 2
    assert np.isclose(floor["y"], lo[1], atol=1e-5)
    assert np.ptp(xs) >= 60 * radius and np.ptp(zs) >= 60 * radius  # at least the stage's
    assert np.all(np.diff(xs) > 0) and np.all(np.diff(zs) > 0)
    assert float(np.diff(xs)[len(xs) // 2]) < radius / 30  # fine under the product
    vis = np.frombuffer(base64.b64decode(floor["visibility"]), "<f4").reshape(
        len(zs), len(xs), 4)
    assert np.all((vis >= 0) & (vis <= 1))
    mid = (lo + hi) / 2
    far = ((np.abs(zs - mid[2])[:, None] > 3 * radius)
           | (np.abs(xs - mid[0])[None, :] > 3 * radius))
    assert np.allclose(vis[far][:, :2], 1.0, atol=0.02)  # 64 rays: 1/64 is 0.016
    cx, cz = np.searchsorted(xs, mid[0]), np.searchsorted(zs, mid[2])
    assert vis[cz, cx, 0] < 0.05  # under the shoe: its shadow
    rgb = np.asarray(floor["albedo"])
    y = float(rgb @ [0.2126, 0.7152, 0.0722])  # linear sRGB → Y (IEC 61966-2-1)
    assert abs(116 * y ** (1 / 3) - 16 - 66.2) < 1.0 and np.ptp(rgb) < 0.01
    a = with_visibility(data, path, cie_illuminant("A"))
    rgb_a = np.asarray(_chunks(a)[0]["scenes"][0]["extras"]["showroomStudio"]["floor"]["albedo"])
    assert np.ptp(rgb_a) < 0.02 and abs(rgb_a.mean() - rgb.mean()) < 0.02
