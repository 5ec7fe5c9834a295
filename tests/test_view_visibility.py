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
