"""Pixel-wise colour comparison of two images: ΔE statistics, ΔE maps and S-CIELAB.

Both images are sRGB-encoded floats ``(H, W, 3)`` in [0, 1]; their CIELAB is computed with the
sRGB reference, D65 and the CIE 1931 2° observer (IEC 61966-2-1), the colour differences by
colour-science through :func:`showroom.colour.difference.delta_E`.  Image A is the reference (standard)
for the asymmetric formulas (ΔE94, CMC).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..colour.difference import delta_E
from ..colour.spaces import srgb_to_Lab
from ..errors import InputError
from ..io.images import QUICK_PNG, write_planes
from ..perception.scielab import (
    DEFAULT_FILTER_SET,
    SCIELAB_FILTER_SETS,
    samples_per_degree,
    scielab_Lab,
)

__all__ = [
    "LAB_REFERENCE",
    "COMPARE_FORMULAS",
    "delta_e_statistics",
    "compare_images",
    "compare_with_map",
    "delta_e_map",
    "write_delta_e_map",
]

LAB_REFERENCE = "CIELAB of the sRGB values: D65, CIE 1931 2° observer (IEC 61966-2-1)"

# Output key → (colorimetry.delta_E method, keyword arguments).
COMPARE_FORMULAS = {
    "dE76": ("CIE 1976", {}),  # ΔE*ab, CIE 15:2004
    "dE94": ("CIE 1994", {}),  # graphic-arts weights, CIE 116-1995
    "dE94_textiles": ("CIE 1994 textiles", {}),  # kL = 2, K1 = 0.048, K2 = 0.014
    "dE00": ("CIE 2000", {}),  # CIE 142-2001
    "CMC": ("CMC", {"l": 2.0, "c": 1.0}),  # CMC(2:1), ISO 105-J03
}
_DEFAULT_SCIELAB = {"viewing_distance_mm": 500.0, "dpi": 300.0}
_BLOCK = 1 << 18  # pixels per block of the CIELAB and ΔE computation


def _size(shape) -> str:
    return f"{shape[1]}x{shape[0]}"


def _check_image(a, name: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 3 or a.shape[-1] != 3:
        raise InputError(f"image {name} must be (H, W, 3), not shape {a.shape}")
    return a


def _check_pair(encoded_a, encoded_b) -> tuple[np.ndarray, np.ndarray]:
    a = _check_image(encoded_a, "A")
    b = _check_image(encoded_b, "B")
    if a.shape != b.shape:
        raise InputError(
            f"images differ in size: A is {_size(a.shape)}, B is {_size(b.shape)}; "
            "compare images of the same size"
        )
    return a, b


def _check_mask(mask, shape) -> np.ndarray | None:
    if mask is None:
        return None
    m = np.asarray(mask, dtype=bool)
    if m.shape != tuple(shape[:2]):
        raise InputError(f"mask is {_size(m.shape)} but the images are {_size(shape)}")
    if not m.any():
        raise InputError("mask selects no pixels (white = in)")
    return m


def delta_e_statistics(dE, mask=None) -> dict:
    """``{"mean", "median", "p95", "max"}`` of a ΔE array over ``mask`` (True = in) or all of it.

    ``p95`` is the 95th percentile with linear interpolation between order statistics
    (numpy's default, Hyndman & Fan type 7).
    """
    values = np.asarray(dE, dtype=np.float64)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != values.shape:
            raise InputError(f"mask shape {m.shape} does not match the ΔE array {values.shape}")
        values = values[m]
    values = values.ravel()
    if values.size == 0:
        raise InputError("no pixels to summarise")
    mean = float(values.mean())
    median, p95 = (float(v) for v in np.percentile(values, [50.0, 95.0]))
    return {"mean": mean, "median": median, "p95": p95, "max": float(values.max())}


def compare_images(encoded_a, encoded_b, mask=None, scielab=None) -> dict:
    """Colour differences between two sRGB-encoded images ``(H, W, 3)`` over ``mask`` or all pixels.

    Returns a JSON-ready dict: ``dE76``, ``dE94``, ``dE94_textiles``, ``dE00`` and ``CMC``
    (2:1), each ``{mean, median, p95, max}``, with ``pixels``, ``lab_reference`` and
    ``reference_image``.  ``scielab`` (a dict, possibly empty, of ``samples_per_degree`` or
    ``viewing_distance_mm`` and ``dpi``, and ``filter_set``) adds ``"scielab"``: ΔE00 and ΔE76
    statistics after S-CIELAB filtering (Zhang & Wandell 1996) with its viewing geometry.  The
    filtering sees the whole image (a region's surround affects how it looks); the statistics
    cover the mask.
    """
    return _compare(encoded_a, encoded_b, mask, scielab, map_method=None)[0]


def compare_with_map(encoded_a, encoded_b, mask=None, scielab=None, method: str = "CIE 2000"):
    """:func:`compare_images` and the per-pixel ``(H, W)`` map of ``method`` from one CIELAB pass."""
    return _compare(encoded_a, encoded_b, mask, scielab, map_method=method)


def _compare(encoded_a, encoded_b, mask, scielab, map_method):

    a, b = _check_pair(encoded_a, encoded_b)
    m = _check_mask(mask, a.shape)
    # The map needs every pixel, the statistics only the mask's.
    if map_method is None and m is not None:
        pa, pb, keep = a[m], b[m], None
    else:
        pa, pb = a.reshape(-1, 3), b.reshape(-1, 3)
        keep = None if m is None else m.ravel()
    n = pa.shape[0]
    formulas = dict(COMPARE_FORMULAS)
    map_key = next((k for k, (meth, kw) in formulas.items() if meth == map_method and not kw),
                   None)
    if map_method is not None and map_key is None:
        map_key = "_map"
        formulas[map_key] = (map_method, {})
    values = {key: np.empty(n) for key in formulas}
    # In blocks: colour-science's ΔE00 makes ~40 temporaries the size of its input.
    for lo in range(0, n, _BLOCK):
        hi = min(n, lo + _BLOCK)
        lab_a, lab_b = srgb_to_Lab(pa[lo:hi]), srgb_to_Lab(pb[lo:hi])
        for key, (method, kwargs) in formulas.items():
            values[key][lo:hi] = delta_E(lab_a, lab_b, method, **kwargs)
    out = {
        "pixels": int(n if keep is None else np.count_nonzero(keep)),
        "size": [int(a.shape[1]), int(a.shape[0])],
        "masked": m is not None,
        "lab_reference": LAB_REFERENCE,
        "reference_image": "A (the standard for the asymmetric ΔE94 and CMC)",
    }
    for key in COMPARE_FORMULAS:
        out[key] = delta_e_statistics(values[key] if keep is None else values[key][keep])
    if scielab is not None:
        out["scielab"] = _scielab_summary(a, b, m, dict(scielab))
    dE_map = None if map_key is None else values[map_key].reshape(a.shape[:2])
    return out, dE_map


def _scielab_summary(a, b, mask, params: dict) -> dict:

    unknown = set(params) - {"samples_per_degree", "viewing_distance_mm", "dpi", "filter_set"}
    if unknown:
        raise InputError(f"unknown S-CIELAB parameter(s): {', '.join(sorted(unknown))}")
    filter_set = params.get("filter_set", DEFAULT_FILTER_SET)
    spd = params.get("samples_per_degree")
    distance = params.get("viewing_distance_mm", _DEFAULT_SCIELAB["viewing_distance_mm"])
    dpi = params.get("dpi", _DEFAULT_SCIELAB["dpi"])
    if spd is None:
        spd = samples_per_degree(distance, dpi)
    else:
        distance = dpi = None  # given directly: no geometry to report
    lab_a = scielab_Lab(a, samples_per_degree=spd, filter_set=filter_set)
    lab_b = scielab_Lab(b, samples_per_degree=spd, filter_set=filter_set)
    if mask is not None:
        lab_a, lab_b = lab_a[mask], lab_b[mask]
    lab_a, lab_b = lab_a.reshape(-1, 3), lab_b.reshape(-1, 3)
    dE = {"dE00": np.empty(len(lab_a)), "dE76": np.empty(len(lab_a))}
    for lo in range(0, len(lab_a), _BLOCK):
        hi = lo + _BLOCK
        dE["dE00"][lo:hi] = delta_E(lab_a[lo:hi], lab_b[lo:hi], "CIE 2000")
        dE["dE76"][lo:hi] = delta_E(lab_a[lo:hi], lab_b[lo:hi], "CIE 1976")
    summary = {
        "dE00": delta_e_statistics(dE["dE00"]),
        "dE76": delta_e_statistics(dE["dE76"]),
        "samples_per_degree": float(spd),
        "viewing_distance_mm": None if distance is None else float(distance),
        "dpi": None if dpi is None else float(dpi),
        "filter_set": filter_set,
        "filters": SCIELAB_FILTER_SETS[filter_set]["source"],
        "boundary": "half-sample symmetric reflection",
        "method": "S-CIELAB, Zhang & Wandell (1996)",
    }
    if spd < 20.0:
        summary["note"] = (
            f"{spd:.1f} samples per degree is coarse: the narrowest kernels are below one pixel "
            "and act as the identity"
        )
    return summary


def delta_e_map(encoded_a, encoded_b, method: str = "CIE 2000") -> np.ndarray:
    """Per-pixel colour difference ``(H, W)`` between two sRGB-encoded images (A the reference)."""
    a, b = _check_pair(encoded_a, encoded_b)
    return np.asarray(delta_E(srgb_to_Lab(a), srgb_to_Lab(b), method), dtype=np.float64)


_MAP_FORMATS = (".png", ".exr")


def write_delta_e_map(path, dE, mask=None, vmax=None, title=None) -> Path:
    """Write a ΔE map: a PNG heat map with a colour bar, or the raw values as a float EXR.

    PNG: the perceptually uniform *viridis* colormap from 0 to ``vmax`` (default: the 99th
    percentile inside the mask, so one outlier does not flatten the picture; the colour bar marks
    values above it), pixels outside ``mask`` grey.  EXR (a path ending in ``.exr``): channel
    ``dE`` in float32, 0 outside the mask, plus a ``mask`` channel (1 = in) when a mask is given.
    Written to a temporary file beside ``path`` and renamed into place.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in _MAP_FORMATS:
        raise InputError(f"ΔE map must be .png or .exr, not {ext or '(none)'}", path)
    values = np.asarray(dE, dtype=np.float64)
    if values.ndim != 2:
        raise InputError(f"a ΔE map must be (H, W), not shape {values.shape}")
    m = None if mask is None else np.asarray(mask, dtype=bool)
    if m is not None and m.shape != values.shape:
        raise InputError(f"mask is {_size(m.shape)} but the ΔE map is {_size(values.shape)}")
    if ext == ".exr":
        _write_exr(values, m, path)
    else:
        _write_png(path, values, m, vmax, title)
    return path


def _write_exr(values: np.ndarray, mask, path: Path) -> None:

    planes = [np.where(mask, values, 0.0) if mask is not None else values]
    names = ["dE"]
    if mask is not None:
        planes.append(mask.astype(np.float64))
        names.append("mask")
    data = np.stack(planes, axis=-1).astype(np.float32)
    write_planes(path, data, names, "float", {"showroom:content": "per-pixel colour difference"})


# ΔE map pictures, kept one layout (size, range, colour bar ends, title) at a time: a product
# run draws a dozen alike.  matplotlib draws a layout's figure once without its image — the
# background: title, colour bar, ticks and labels, placed by the constrained layout — and each
# map's pixels are then coloured, resampled and pasted onto a copy of it as matplotlib's imshow
# draws them (its colormap, norm and resampler, the image's place on the canvas): a 192² map's
# picture in under 10 ms of CPU, its PNG in about as much again, where drawing the figure again
# took 0.09–0.12 s.  A layout whose first map the paste does not reproduce pixel for pixel
# (against matplotlib's drawing of the whole figure) has every map drawn by matplotlib, onto
# the kept background.
_FIGURES: OrderedDict = OrderedDict()
_FIGURES_KEPT = 4
_FIGURES_LOCK = threading.Lock()
# the map's picture deflated for speed (io.images.QUICK_PNG)
_PNG_ATTRIBUTES = {"oiio:ColorSpace": "srgb_rec709_scene", **QUICK_PNG}


def _write_png(path: Path, values: np.ndarray, mask, vmax, title) -> None:
    inside = values if mask is None else values[mask]
    finite = inside[np.isfinite(inside)]
    if vmax is None:
        vmax = float(np.percentile(finite, 99.0)) if finite.size else 1.0
    vmax = float(vmax) if np.isfinite(vmax) and vmax > 0 else 1.0
    shown_px = np.isfinite(values) if mask is None else mask & np.isfinite(values)
    shown = np.ma.masked_array(values, mask=~shown_px)  # as matplotlib's imshow masks them
    extend = "max" if finite.size and finite.max() > vmax else "neither"
    key = (values.shape, vmax, title, extend)
    with _FIGURES_LOCK:  # taken out while drawn: one thread at a time draws on a figure
        kept = _FIGURES.pop(key, None)
    canvas = _MapCanvas(shown, vmax, title, extend) if kept is None else kept
    rgb = canvas.picture(shown)
    with _FIGURES_LOCK:
        _FIGURES[key] = canvas
        while len(_FIGURES) > _FIGURES_KEPT:
            _FIGURES.popitem(last=False)
    write_planes(path, rgb, ("R", "G", "B"), "uint8", _PNG_ATTRIBUTES)


class _MapCanvas:
    """One layout's ΔE map figure (:func:`_map_figure`), its background and where its image
    goes; :meth:`picture` draws a map on it.  Built from the layout's first map."""

    def __init__(self, shown: np.ma.MaskedArray, vmax: float, title, extend: str):
        import matplotlib

        cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.5")
        self.figure, self.image = _map_figure(shown, cmap, vmax, title, extend)
        canvas = self.figure.canvas
        canvas.draw()  # the constrained layout, computed once and kept
        self.first: np.ndarray | None = np.array(canvas.buffer_rgba())[..., :3]
        self.figure.set_layout_engine("none")
        renderer = canvas.get_renderer()
        drawn, x0, y0, self.transform = self.image.make_image(
            renderer, renderer.get_image_magnification())
        self.image.set_visible(False)
        canvas.draw()
        self.image.set_visible(True)
        self.saved = canvas.copy_from_bbox(self.figure.bbox)
        self.background = np.array(canvas.buffer_rgba())[..., :3]
        self.out_shape = rows, cols = drawn.shape[:2]
        # Agg places the image's first row at the bottom (matplotlib's draw_image)
        height, width = self.background.shape[:2]
        top, left = height - (int(y0) + rows), int(x0)
        self.window = (slice(top, top + rows), slice(left, left + cols))
        within = 0 <= top <= height - rows and 0 <= left <= width - cols
        pasted, self.pick = self._interpolation(shown.shape)
        self.fast = within and pasted and np.array_equal(self._pasted(shown), self.first)

    def _interpolation(self, shape) -> tuple[bool, np.ndarray | None]:
        """Set the image's 'antialiased' interpolation as matplotlib resolves it at this size
        (matplotlib.image: colours resampled below a threefold magnification, the data from it
        on; nearest neighbours above threefold or at exactly one- or twofold, a Hanning filter
        otherwise), so that both drawings are defined.  Returns whether :meth:`_pasted` draws
        it and, for nearest neighbours, each image pixel's map pixel (flat index, the canvas's
        rows top down; None for the Hanning filter on colours)."""
        from matplotlib import image as mimage
        from matplotlib.transforms import Affine2D

        h, w = shape
        dx, dy = np.abs(np.diff(self.transform.transform([[0, 0], [w, h]]), axis=0))[0]
        stage = "rgba" if dx < 3 * w or dy < 3 * h else "data"
        nearest = all(d > 3 * n or d == n or d == 2 * n for d, n in ((dx, w), (dy, h)))
        self.image.set_interpolation("nearest" if nearest else "hanning")
        self.image.set_interpolation_stage(stage)
        if not nearest:
            return stage == "rgba", None
        # matplotlib.image._resample's nearest neighbour: the map flipped both ways, so that a
        # canvas pixel centred on the edge of two map pixels takes the left (upper) one
        trans = Affine2D().translate(-w, 0).scale(-1, 1) + self.transform
        index = np.arange(h * w, dtype=np.float64).reshape(h, w)[:, ::-1]
        if self.image.origin == "upper":
            trans = Affine2D().translate(0, -h).scale(1, -1) + trans
            index = index[::-1]
        out = np.full(self.out_shape, -1.0)
        mimage.resample(np.ascontiguousarray(index), out, trans, mimage.NEAREST,
                        self.image.get_resample(), 1.0, self.image.get_filternorm(),
                        self.image.get_filterrad())
        if np.any(out < 0) or np.any(out != np.rint(out)):
            return False, None  # an image pixel not wholly one map pixel's
        return True, out[::-1].astype(np.intp)

    def picture(self, shown: np.ma.MaskedArray) -> np.ndarray:
        """The map's picture, ``(H, W, 3)`` uint8: the layout's first map as drawn for it."""
        if self.first is not None:
            picture, self.first = self.first, None
            return picture
        return self._pasted(shown) if self.fast else self._drawn(shown)

    def _drawn(self, shown) -> np.ndarray:
        """matplotlib drawing the map's image onto the background."""
        self.image.set_data(shown)
        self.figure.canvas.restore_region(self.saved)
        self.figure.draw_artist(self.image)
        return np.array(self.figure.canvas.buffer_rgba())[..., :3]

    def _pasted(self, shown) -> np.ndarray:
        """The map's image as matplotlib's imshow makes it, pasted onto the background."""
        from matplotlib import image as mimage

        im = self.image
        if self.pick is not None:  # a pointwise colormap commutes with picking pixels
            colours = im.to_rgba(shown, bytes=True)
            pixels = colours.reshape(-1, 4)[self.pick]
        else:  # matplotlib.image's colours resampled (opaque: no premultiplied alpha)
            colours = im.to_rgba(shown)
            if not np.all(colours[..., 3] == 1.0):
                return self._drawn(shown)
            out = np.zeros((*self.out_shape, 4))
            mimage.resample(colours, out, self.transform, mimage.HANNING, im.get_resample(),
                            1.0, im.get_filternorm(), im.get_filterrad())
            if not np.all(out[..., 3] == 1.0):  # demultiplied as matplotlib does
                alpha = out[..., 3].copy()
                out /= np.where(alpha != 0, alpha, 1)[..., None]
                out[..., 3] = alpha
            pixels = im.to_rgba(out, bytes=True, norm=False)[::-1]
        if not np.all(pixels[..., 3] == 255):
            return self._drawn(shown)
        picture = self.background.copy()
        picture[self.window] = pixels[..., :3]
        return picture


def _map_figure(shown, cmap, vmax: float, title, extend: str):
    """A ΔE map's figure (the image and its colour bar, constrained layout) and its image."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # no pyplot: no global state
    from matplotlib.figure import Figure

    h, w = shown.shape
    # The image area gets about one screen pixel per image pixel, within 400–1600 pixels.
    dpi = 100
    long_side = min(max(h, w), 1600)
    long_side = max(long_side, 400)
    scale = long_side / max(h, w)
    fig = Figure(
        figsize=(w * scale / dpi + 1.6, h * scale / dpi + 0.8), dpi=dpi, layout="constrained"
    )
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    im = ax.imshow(shown, cmap=cmap, vmin=0.0, vmax=vmax, interpolation="antialiased")
    ax.set_axis_off()
    ax.set_title(title or "ΔE00 (CIEDE2000)", fontsize=10)
    cb = fig.colorbar(im, ax=ax, fraction=0.05, pad=0.02, extend=extend)
    cb.set_label("ΔE")
    return fig, im
