"""Patch extraction from a photographed colour chart (a 6×4 ColorChecker by default).

The chart is located by four corner points, clockwise from the outer corner of the top-left
patch (ColorChecker "dark skin"), then the top-right patch's ("bluish green"), the bottom-right
("black") and the bottom-left ("white"), in image pixel coordinates (x right, y down; pixel
``(i, j)`` is the point ``x = j, y = i``).  A plane-to-plane homography from the chart's own
coordinates to the image (the direct linear transform, Hartley & Zisserman 2004 §4.1) handles
perspective; the central part of each patch is sampled, well away from its edges.  Explicit
axis-aligned boxes may be given instead, one per patch, sampled as given.

A chart that is not where the corners say is an :class:`~showroom.errors.InputError`: corners
outside the image, not clockwise or not convex, patches too small, patches whose pixels vary far
more than a printed patch does, or patch luminances whose order does not follow the reference's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..io.profiles import numeric_columns, read_table

__all__ = [
    "ChartLayout",
    "COLORCHECKER_LAYOUT",
    "ChartSample",
    "parse_corners",
    "check_corners",
    "homography",
    "patch_centres",
    "sample_chart",
    "sample_boxes",
    "read_boxes",
    "patch_means",
    "sample_image",
    "check_chart",
    "MAX_PATCH_STD",
    "MIN_RANK_CORRELATION",
    "MIN_PATCH_PIXELS",
]

# A printed patch photographed in focus varies by a few code values (sensor noise, JPEG); a box
# across a patch edge or off the chart by tens.  Standard deviation of the encoded values, 0-1.
MAX_PATCH_STD = 0.08
# Spearman correlation of the patches' luminance with the reference's: a correctly located
# ColorChecker gives ~0.95 or more (0.98 on the photographs in tests); a chart read rotated or
# off its patches far less.
MIN_RANK_CORRELATION = 0.8
MIN_PATCH_PIXELS = 4


@dataclass(frozen=True)
class ChartLayout:
    """A grid of ``columns`` × ``rows`` square patches separated by ``gap`` (a fraction of the
    patch width); patches are numbered row by row from the top-left."""
    columns: int = 6
    rows: int = 4
    gap: float = 0.25
    name: str = "ColorChecker 24 (6 × 4)"

    @property
    def patches(self) -> int:
        return self.columns * self.rows

    @property
    def size(self) -> tuple[float, float]:
        """Width and height in patch widths, corner patch edge to corner patch edge."""
        return (self.columns + (self.columns - 1) * self.gap,
                self.rows + (self.rows - 1) * self.gap)


# ColorChecker Classic and Passport: 6 × 4 patches; the gap is ~0.29 of a patch on the Passport
# (measured on the test photographs), ~0.25 on the Classic; sampling the central half of each
# patch makes the exact value immaterial.
COLORCHECKER_LAYOUT = ChartLayout()


@dataclass(frozen=True)
class ChartSample:
    """Per-patch statistics of a sampled chart: ``means`` and ``stds`` ``(P, 3)`` of the values
    given (e.g. linear RGB), ``encoded_means`` and ``encoded_stds`` ``(P, 3)`` of the encoded
    values, ``counts`` ``(P,)`` pixels per patch and ``centres`` ``(P, 2)`` in image
    coordinates."""
    means: np.ndarray
    stds: np.ndarray
    encoded_means: np.ndarray
    encoded_stds: np.ndarray
    counts: np.ndarray
    centres: np.ndarray
    method: str


def parse_corners(text: str) -> np.ndarray:
    """``"x1,y1,x2,y2,x3,y3,x4,y4"`` → ``(4, 2)``."""
    parts = [p for p in str(text).replace(";", ",").replace(" ", ",").split(",") if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--corners {text!r}: expected eight numbers x1,y1,...,x4,y4") from None
    if len(values) != 8 or not np.all(np.isfinite(values)):
        raise InputError(f"--corners {text!r}: expected eight finite numbers x1,y1,...,x4,y4 "
                         "(clockwise from the top-left patch's corner)")
    return np.array(values, dtype=np.float64).reshape(4, 2)


def check_corners(corners, shape, layout: ChartLayout = COLORCHECKER_LAYOUT) -> np.ndarray:
    """Validate ``(4, 2)`` corners against an image of ``shape`` ``(H, W)``."""
    c = np.asarray(corners, dtype=np.float64)
    if c.shape != (4, 2) or not np.all(np.isfinite(c)):
        raise InputError(f"chart corners must be four finite (x, y) points, not shape {c.shape}")
    h, w = shape[:2]
    outside = [i + 1 for i, (x, y) in enumerate(c) if not (0 <= x <= w - 1 and 0 <= y <= h - 1)]
    if outside:
        raise InputError(f"chart not found: corner(s) {', '.join(map(str, outside))} lie outside "
                         f"the {w}x{h} image")
    # Clockwise on screen (y down) is a positive shoelace sum; convexity: every turn the same way.
    edges = np.roll(c, -1, axis=0) - c
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1,
                                                                                    axis=0)[:, 0]
    area = 0.5 * float(np.sum(c[:, 0] * np.roll(c[:, 1], -1) - np.roll(c[:, 0], -1) * c[:, 1]))
    if area <= 0 or np.any(turns <= 0):
        raise InputError("chart not found: the corners must run clockwise from the top-left "
                         "patch's corner and make a convex quadrilateral")
    min_area = layout.patches * MIN_PATCH_PIXELS * 16
    if area < min_area:
        raise InputError(f"chart not found: the corners enclose {area:.0f} pixels, too few for "
                         f"{layout.patches} patches")
    return c


def homography(src, dst) -> np.ndarray:
    """The 3×3 ``H`` with ``dst ~ H·src`` from four point pairs ``(4, 2)`` (DLT, Hartley &
    Zisserman 2004 algorithm 4.1, with ``h33 = 1``)."""
    s = np.asarray(src, dtype=np.float64)
    d = np.asarray(dst, dtype=np.float64)
    a = np.zeros((8, 8))
    b = np.zeros(8)
    for i, ((x, y), (u, v)) in enumerate(zip(s, d)):
        a[2 * i] = [x, y, 1, 0, 0, 0, -u * x, -u * y]
        a[2 * i + 1] = [0, 0, 0, x, y, 1, -v * x, -v * y]
        b[2 * i], b[2 * i + 1] = u, v
    try:
        h = np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        raise InputError("chart not found: the corners are degenerate (three on a line)") from None
    return np.append(h, 1.0).reshape(3, 3)


def _apply_h(h, pts) -> np.ndarray:
    p = np.asarray(pts, dtype=np.float64)
    q = p @ h[:, :2].T + h[:, 2]
    return q[..., :2] / q[..., 2:3]


def _chart_square(layout: ChartLayout) -> np.ndarray:
    w, h = layout.size
    return np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])


def patch_centres(corners, layout: ChartLayout = COLORCHECKER_LAYOUT) -> np.ndarray:
    """Image coordinates ``(P, 2)`` of the patch centres, row by row from the top-left."""
    h = homography(_chart_square(layout), corners)
    pitch = 1.0 + layout.gap
    j, i = np.meshgrid(np.arange(layout.columns), np.arange(layout.rows))
    chart = np.stack([j.ravel() * pitch + 0.5, i.ravel() * pitch + 0.5], axis=-1)
    return _apply_h(h, chart)


def _stats(values, encoded, labels, n, method, centres) -> ChartSample:
    v = values.reshape(-1, 3)
    e = encoded.reshape(-1, 3)
    lab = labels.ravel()
    keep = lab >= 0
    v, e, lab = v[keep], e[keep], lab[keep]
    counts = np.bincount(lab, minlength=n)
    small = np.flatnonzero(counts < MIN_PATCH_PIXELS)
    if small.size:
        raise InputError(f"chart not found: patch {small[0] + 1} covers {counts[small[0]]} "
                         f"pixel(s); at least {MIN_PATCH_PIXELS} are needed (a larger chart in "
                         "the image, or check the corners)")

    def mean_std(a):  # two passes: no cancellation for uniform patches
        a = a.astype(np.float64, copy=False)
        mean = np.stack([np.bincount(lab, a[:, c], n) for c in range(3)], axis=-1) / \
            counts[:, None]
        dev = (a - mean[lab]) ** 2
        var = np.stack([np.bincount(lab, dev[:, c], n) for c in range(3)], axis=-1) / \
            counts[:, None]
        return mean, np.sqrt(var)

    means, stds = mean_std(v)
    emeans, estds = mean_std(e)
    return ChartSample(means, stds, emeans, estds, counts, centres, method)


def sample_chart(values, corners, layout: ChartLayout = COLORCHECKER_LAYOUT, *,
                 fraction: float = 0.5, encoded=None) -> ChartSample:
    """Patch statistics of an image ``values`` ``(H, W, 3)`` (typically linear RGB) inside the
    central ``fraction`` (of the width and of the height) of each patch located by ``corners``.

    ``encoded`` (the same image as encoded values, 0–1) is where the noise check looks; default
    ``values``.  Every pixel whose centre maps inside a patch's central square counts.
    """
    v = np.asarray(values)
    if v.ndim != 3 or v.shape[-1] != 3:
        raise InputError(f"a chart image must be (H, W, 3), not shape {v.shape}")
    if not 0 < fraction <= 1:
        raise InputError(f"the sampled fraction of a patch must lie in (0, 1], not {fraction}")
    c = check_corners(corners, v.shape, layout)
    e = v if encoded is None else np.asarray(encoded)
    x0, y0 = np.floor(c.min(axis=0)).astype(int)
    x1, y1 = np.ceil(c.max(axis=0)).astype(int) + 1
    ys, xs = np.mgrid[y0:y1, x0:x1]
    h_inv = homography(c, _chart_square(layout))
    uv = _apply_h(h_inv, np.stack([xs, ys], axis=-1).astype(np.float64))
    pitch = 1.0 + layout.gap
    col = np.floor(uv[..., 0] / pitch).astype(int)
    row = np.floor(uv[..., 1] / pitch).astype(int)
    du = uv[..., 0] - col * pitch - 0.5
    dv = uv[..., 1] - row * pitch - 0.5
    inside = ((col >= 0) & (col < layout.columns) & (row >= 0) & (row < layout.rows)
              & (np.abs(du) < fraction / 2) & (np.abs(dv) < fraction / 2))
    labels = np.where(inside, row * layout.columns + col, -1)
    return _stats(v[y0:y1, x0:x1], e[y0:y1, x0:x1], labels, layout.patches,
                  f"corners, central {100 * fraction:g} % of each patch's width",
                  patch_centres(c, layout))


def read_boxes(path, layout: ChartLayout = COLORCHECKER_LAYOUT) -> np.ndarray:
    """Patch boxes from a CSV: one row per patch (patch order), columns x0,y0,x1,y1 (a header
    naming them, or none), pixel coordinates, the box's edges included."""
    table = read_table(path)
    boxes = numeric_columns(table, ("x0", "y0", "x1", "y1"), headerless=(0, 1, 2, 3),
                            what="patch boxes need x0,y0,x1,y1")
    if len(boxes) != layout.patches:
        raise InputError(f"{len(boxes)} patch boxes for the {layout.patches} patches of a "
                         f"{layout.name}", path)
    return boxes


def sample_boxes(values, boxes, layout: ChartLayout = COLORCHECKER_LAYOUT, *,
                 encoded=None) -> ChartSample:
    """Patch statistics inside explicit boxes ``(P, 4)``: ``x0, y0, x1, y1`` (inclusive)."""
    v = np.asarray(values)
    if v.ndim != 3 or v.shape[-1] != 3:
        raise InputError(f"a chart image must be (H, W, 3), not shape {v.shape}")
    b = np.asarray(boxes, dtype=np.float64)
    if b.shape != (layout.patches, 4) or not np.all(np.isfinite(b)):
        raise InputError(f"patch boxes must be ({layout.patches}, 4) finite x0,y0,x1,y1")
    h, w = v.shape[:2]
    e = v if encoded is None else np.asarray(encoded)
    labels = np.full((h, w), -1)
    for k, (bx0, by0, bx1, by1) in enumerate(np.rint(b).astype(int)):
        if not (0 <= bx0 <= bx1 < w and 0 <= by0 <= by1 < h):
            raise InputError(f"chart not found: box {k + 1} ({bx0},{by0})-({bx1},{by1}) is empty "
                             f"or outside the {w}x{h} image")
        if np.any(labels[by0:by1 + 1, bx0:bx1 + 1] >= 0):
            raise InputError(f"patch box {k + 1} overlaps an earlier one")
        labels[by0:by1 + 1, bx0:bx1 + 1] = k
    centres = np.stack([(b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2], axis=-1)
    return _stats(v, e, labels, layout.patches, "explicit patch boxes", centres)


def patch_means(values, corners=None, boxes=None, layout: ChartLayout = COLORCHECKER_LAYOUT,
                **kwargs) -> ChartSample:
    """:func:`sample_chart` with ``corners`` or :func:`sample_boxes` with ``boxes``."""
    if (corners is None) == (boxes is None):
        raise InputError("give the chart's corners or its patch boxes (one of the two)")
    if corners is not None:
        return sample_chart(values, corners, layout, **kwargs)
    kwargs.pop("fraction", None)
    return sample_boxes(values, boxes, layout, **kwargs)


def sample_image(image, corners=None, boxes=None, layout: ChartLayout = COLORCHECKER_LAYOUT,
                 fraction: float = 0.5) -> ChartSample:
    """:func:`patch_means` of an :class:`~showroom.io.images.Image`: means of its linear RGB,
    the noise check on its encoded values; only the chart's bounding box is decoded."""
    from dataclasses import replace

    h, w = image.shape
    if corners is not None:
        c = check_corners(corners, (h, w), layout)
        lo, hi = np.floor(c.min(axis=0)), np.ceil(c.max(axis=0)) + 1
    elif boxes is not None:
        b = np.asarray(boxes, dtype=np.float64)
        if b.ndim != 2 or b.shape[1] != 4 or not np.all(np.isfinite(b)):
            raise InputError(f"patch boxes must be (P, 4) finite x0,y0,x1,y1, not {b.shape}")
        lo = np.floor(np.minimum(b[:, :2], b[:, 2:]).min(axis=0))
        hi = np.ceil(np.maximum(b[:, :2], b[:, 2:]).max(axis=0)) + 1
    else:
        raise InputError("give the chart's corners or its patch boxes (one of the two)")
    x0, y0 = (int(v) for v in np.clip(lo, 0, None))
    x1, y1 = int(min(hi[0], w)), int(min(hi[1], h))
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"chart not found: the patch boxes lie outside the {w}x{h} image")
    crop = replace(image, rgb=image.rgb[y0:y1, x0:x1], extra=None)
    shift = np.array([x0, y0], dtype=np.float64)
    if corners is not None:
        sample = sample_chart(crop.linear_rgb(), c - shift, layout, fraction=fraction,
                              encoded=crop.encoded_rgb())
    else:
        outside = (b[:, 0] < 0) | (b[:, 1] < 0) | (b[:, 2] > w - 1) | (b[:, 3] > h - 1)
        if outside.any():
            k = int(np.argmax(outside))
            raise InputError(f"chart not found: box {k + 1} lies outside the {w}x{h} image")
        sample = sample_boxes(crop.linear_rgb(), b - np.tile(shift, 2), layout,
                              encoded=crop.encoded_rgb())
    return replace(sample, centres=sample.centres + shift)


def _spearman(a, b) -> float:
    from scipy.stats import spearmanr

    return float(spearmanr(a, b).statistic)


def check_chart(sample: ChartSample, reference_Y, labels=None) -> float:
    """Raise :class:`InputError` where the sample does not look like the chart; returns the
    Spearman rank correlation of the patches' luminance (``means`` as linear RGB, Rec. 709
    weights) with ``reference_Y``."""
    names = labels or [f"{k + 1}" for k in range(len(sample.means))]
    worst = int(np.argmax(sample.encoded_stds.max(axis=1)))
    spread = float(sample.encoded_stds[worst].max())
    if spread > MAX_PATCH_STD:
        raise InputError(
            f"chart not found: patch {worst + 1} ({names[worst]}) varies by {spread:.3f} (standard "
            f"deviation of 0-1 values; a printed patch varies by less than {MAX_PATCH_STD}): the "
            "sampled area crosses a patch edge or misses the chart; check the corners")
    y = sample.means @ np.array([0.2126, 0.7152, 0.0722])  # ITU-R BT.709 luminance weights
    rho = _spearman(y, np.asarray(reference_Y, dtype=np.float64))
    if not rho >= MIN_RANK_CORRELATION:
        raise InputError(
            f"chart not found: the patches' lightness order does not follow the reference's "
            f"(rank correlation {rho:.2f}, at least {MIN_RANK_CORRELATION} expected): corners in "
            "the wrong order (clockwise from the top-left patch, dark skin), the wrong chart, or "
            "the wrong reference")
    return rho
