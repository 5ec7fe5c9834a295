"""What the page tests read off a 3-D view in headless Chromium: the pixels <model-viewer> last
drew (:func:`view_rgba`) and its own hit test over a grid of screen points (:func:`view_grid`).

The hit test is <model-viewer>'s (``positionAndNormalFromPoint`` for the texture coordinate,
``materialFromPoint`` for the material, null where nothing of the model is hit), ray-cast in
JavaScript against every triangle it may hit.  The studio's floor the page draws beside the model
(static/common.js ``showroomFloor``, some 10⁵ triangles against the sofa's 4 × 10³) is not one of
them: the page makes it a thing nobody points at, as <model-viewer>'s own shadow plane, so a
point over it meets nothing (a 96 × 72 grid cast against it took about two minutes here).
"""

from __future__ import annotations

import base64

import numpy as np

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
# off the model): one cast a point.
_GRID = """([id, nx, ny, materials]) => {
  const mv = document.getElementById(id);
  const r = mv.getBoundingClientRect();
  const cast = (x, y) => {
    if (materials) { const m = mv.materialFromPoint(x, y); return [null, null, m ? m.name : null]; }
    const h = mv.positionAndNormalFromPoint(x, y);
    return [h && h.uv ? h.uv.u : null, h && h.uv ? h.uv.v : null, null];
  };
  const points = [];
  for (let j = 1; j < ny; j++) for (let i = 1; i < nx; i++) {
    const x = r.left + (r.width * i) / nx, y = r.top + (r.height * j) / ny;
    points.push([x, y, i / nx, j / ny, ...cast(x, y)]);
  }
  return points;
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
    (``materialFromPoint``; ``u`` and ``v`` None), None off the model (over the floor too)."""
    return page.evaluate(_GRID, [view, nx, ny, materials])
