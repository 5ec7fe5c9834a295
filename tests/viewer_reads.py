"""What the page tests read off a 3-D view in headless Chromium: the pixels <model-viewer> last
drew (:func:`view_rgba`) and its own hit test over a grid of screen points (:func:`view_grid`).

The hit test is <model-viewer>'s (``positionAndNormalFromPoint`` for the texture coordinate,
``materialFromPoint`` for the material, null where nothing of the model is hit), which
ray-casts in JavaScript against every triangle of the scene: since the page draws the studio's
floor beside the model (static/common.js ``showroomFloor``, some 10⁵ triangles against the
sofa's 4 × 10³) a cast took 8-18 ms on a 2-core machine, and a 96 × 72 grid of two casts a
point about two minutes.  The floor is never a product's point (no texture coordinate, no
material of the model), and from a camera above it it cannot hide one (it lies at the bottom of
the model's bounding box, so a ray from above meets the model before it), so the grid is cast
with the floor left out of the casting (its ``raycast`` a no-op while the grid is cast,
synchronously: no frame is drawn meanwhile), and some of its points, evenly spread, are cast
again with the floor in, the two answers checked equal: about :data:`CHECKED_ON` of those on the
model (where the floor could hide it) and :data:`CHECKED_OFF` of the others.
"""

from __future__ import annotations

import base64

import numpy as np

# About this many points of a grid cast again with the floor in: on the model, off it
CHECKED_ON, CHECKED_OFF = 32, 16

# The drawn RGBA of a view's canvas (<model-viewer>'s toDataURL: what it last drew), as base64
# of its bytes, row by row: one string back, not a list of millions of numbers.
_RGBA = """async (id) => {
  const mv = document.getElementById(id);
  const img = new Image();
  await new Promise((ok, e) => { img.onload = ok; img.onerror = e; img.src = mv.toDataURL("image/png"); });
  const c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let s = "";
  for (let k = 0; k < d.length; k += 0x8000) s += String.fromCharCode.apply(null, d.subarray(k, k + 0x8000));
  return {w: c.width, h: c.height, data: btoa(s)};
}"""

# For each grid point (i / nx, j / ny of the view, 0 < i < nx, 0 < j < ny, row by row): its
# client point and the texture coordinate under it, or the name of the material there (null
# off the model): one cast a point; the floor out of the casting, and some points cast again
# with it in (module docstring).
_GRID = """([id, nx, ny, materials, on, off]) => {
  const mv = document.getElementById(id);
  const r = mv.getBoundingClientRect();
  const sym = Object.getOwnPropertySymbols(mv).find((s) => s.description === "scene");
  const floors = [];
  if (sym && mv[sym]) mv[sym].traverse((o) => { if (o.userData && o.userData.showroomFloorOf) floors.push(o); });
  const cast = (x, y) => {
    if (materials) { const m = mv.materialFromPoint(x, y); return [null, null, m ? m.name : null]; }
    const h = mv.positionAndNormalFromPoint(x, y);
    return [h && h.uv ? h.uv.u : null, h && h.uv ? h.uv.v : null, null];
  };
  const at = (i, j) => [r.left + (r.width * i) / nx, r.top + (r.height * j) / ny];
  const points = [];
  const own = floors.map((o) => Object.prototype.hasOwnProperty.call(o, "raycast") ? o.raycast : undefined);
  try {
    floors.forEach((o) => { o.raycast = () => {}; });
    for (let j = 1; j < ny; j++) for (let i = 1; i < nx; i++) {
      const [x, y] = at(i, j);
      points.push([x, y, i / nx, j / ny, ...cast(x, y)]);
    }
  } finally {
    floors.forEach((o, k) => { if (own[k] === undefined) delete o.raycast; else o.raycast = own[k]; });
  }
  // the checked points: about `on` of those on the model, where the floor could hide it, and
  // `off` of the others (the floor's own answer there: no texture coordinate, no material)
  const hit = points.map((p, k) => (p[4] !== null || p[6] !== null ? k : -1)).filter((k) => k >= 0);
  const miss = points.map((p, k) => (p[4] === null && p[6] === null ? k : -1)).filter((k) => k >= 0);
  const spread = (ks, n) => ks.filter((_, q) => q % Math.max(1, Math.floor(ks.length / n)) === 0);
  const differ = [];
  let checked = 0;
  for (const k of [...spread(hit, on), ...spread(miss, off)]) {
    const got = cast(points[k][0], points[k][1]), was = points[k].slice(4);
    checked += 1;
    if (got.some((v, q) => v !== was[q])) differ.push([points[k][2], points[k][3], was, got]);
  }
  return {points, checked, differ};
}"""


def view_rgba(page, view: str = "viewer") -> np.ndarray:
    """``(h, w, 4)`` uint8: what the view ``view`` (its element id) last drew."""
    got = page.evaluate(_RGBA, view)
    data = np.frombuffer(base64.b64decode(got["data"]), np.uint8)
    return data.reshape(got["h"], got["w"], 4)


def view_grid(page, nx: int, ny: int, *, materials: bool = False, view: str = "viewer") -> list:
    """<model-viewer>'s hit test at each grid point of the view ``view`` (``i / nx``, ``j / ny``
    of it, ``0 < i < nx``, ``0 < j < ny``, row by row): ``[x, y, fx, fy, u, v, material]``,
    its client point, its share of the width and height, and the texture coordinate under it
    (``positionAndNormalFromPoint``) or, with ``materials``, the name of the material there
    (``materialFromPoint``; ``u`` and ``v`` None), None off the model; checked against
    <model-viewer>'s cast with the studio's floor in at some of the points (module
    docstring)."""
    got = page.evaluate(_GRID, [view, nx, ny, materials, CHECKED_ON, CHECKED_OFF])
    assert got["checked"] > 0 and not got["differ"], (
        f"the hit test without the floor differs from <model-viewer>'s own at "
        f"{len(got['differ'])} of {got['checked']} points: {got['differ'][:5]}")
    return got["points"]
