"""Texture analysis of a fabric (chapter §6.3): statistics, correlations, histograms, W_Y, NGTDM.

Everything is measured where the chapter measured it, on encoded device RGB, and reported in
8-bit code values (sRGB-encoded values × 255):

* mean and standard deviation (population, ``ddof = 0``) of R, G, B and of the luminance
  ``Y = 0.299 R + 0.587 G + 0.114 B`` (6.2);
* per channel, Pearson's ``r`` between the deviation ``ΔV_n = V_n − mean(V_n)`` and the luminance
  deviation ``ΔY`` (the chapter's Fig. 6.4: 0.985 / 0.915 / 0.988 for R / G / B), with the slope of
  the least-squares line ``ΔV_n ≈ b_n ΔY``;
* histograms of R, G, B and Y (Fig. 6.3): ``bins`` equal bins over ``[−0.5, 255.5]``, so that with
  256 bins each 8-bit code has its own bin;
* the texture strength (6.5) ``W_Y = Y_R − Y_L``, the full width of the luminance histogram at half
  its peak (see :func:`half_maximum_width` for the smoothing, interpolation and multi-modal rule);
* the NGTDM features (Amadasun & King 1989, :mod:`showroom.texture.ngtdm`) of the luminance
  quantised to ``levels`` equal grey levels over the fixed range [0, 255] (so that numbers from
  different images compare; with 256 levels a grey tone is the luminance code, rounded down).

A mask restricts every statistic to its pixels; for the NGTDM a neighbourhood uses in-mask
pixels only.  A constant region (``σ_Y = 0``) raises no numpy warning: its ``W_Y`` is 0, the
correlations are undefined (NaN, ``null`` in JSON) and its NGTDM has coarseness ``inf``
(``null`` in JSON; no grey-tone differences at all) and contrast, busyness, complexity and
strength 0; :attr:`TextureAnalysis.constant` is set and a note says so.  Whether that is an error
is the caller's decision (``showroom analyse`` treats it as one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, validate_choice
from ..shading import luma_601
from .ngtdm import NEIGHBOURHOODS, ngtdm_features, ngtdm_matrix, quantise_levels

__all__ = [
    "CHANNELS",
    "CODE_MAX",
    "DEFAULT_SMOOTHING",
    "DEFAULT_LEVELS",
    "Histogram",
    "TextureStrength",
    "TextureAnalysis",
    "analyse_texture",
    "half_maximum_width",
]

CHANNELS = ("R", "G", "B")
# The chapter's statistics are in 8-bit device code values.
CODE_MAX = 255.0
# σ of the Gaussian that smooths the luminance histogram before W_Y, in bins.  One bin (one code
# value with 256 bins) removes the comb that 8-bit R, G, B leave in Y while widening a Gaussian
# histogram of σ_Y = 10 codes by only 0.5 % (widths add in quadrature).
DEFAULT_SMOOTHING = 1.0
DEFAULT_LEVELS = 256
# σ_Y below this many code values counts as a constant region (≈ mapping.CONSTANT_SIGMA).
CONSTANT_SIGMA_CODES = 1e-5 * CODE_MAX
# Bins of the deviation density kept for the Fig. 6.4 plots (not part of to_dict()).
DENSITY_BINS = 128


def _finite_or_none(v):
    v = float(v)
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class Histogram:
    """Pixel counts per bin ``(bins,)`` and the bin edges ``(bins + 1,)``, in code values."""

    counts: np.ndarray
    edges: np.ndarray

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.edges[:-1] + self.edges[1:])

    def to_dict(self) -> dict:
        return {"counts": self.counts.tolist(), "edges": self.edges.tolist()}


@dataclass(frozen=True)
class TextureStrength:
    """Equation (6.5), ``W_Y = Y_R − Y_L`` at half the peak of the smoothed luminance histogram."""

    width: float
    y_left: float
    y_right: float
    peak: float
    half_maximum: float
    smoothing_sigma_bins: float
    bin_width: float
    segments: int
    smoothed: np.ndarray

    def to_dict(self) -> dict:
        return {
            "W_Y": self.width,
            "Y_L": self.y_left,
            "Y_R": self.y_right,
            "peak": self.peak,
            "half_maximum": self.half_maximum,
            "smoothing": {
                "method": "gaussian",
                "sigma_bins": self.smoothing_sigma_bins,
                "sigma_code_values": self.smoothing_sigma_bins * self.bin_width,
            },
            "interpolation": "linear between bin centres",
            "crossings": "outermost",
            "segments_above_half_maximum": self.segments,
            "smoothed_counts": self.smoothed.tolist(),
        }


@dataclass(frozen=True)
class TextureAnalysis:
    """The result of :func:`analyse_texture`; all values in 8-bit code values.

    ``mean``, ``std``: keys R, G, B, Y.  ``correlation``, ``slope``: keys R, G, B (NaN where
    undefined).  ``histograms``: keys R, G, B, Y.  ``ngtdm``: the features and their parameters,
    or ``None`` (with a note) where the region has no usable neighbourhood.  ``density``: per
    channel the 2-D histogram of ``(ΔY, ΔV_n)`` with its extent, for the plots only.
    """

    pixels: int
    shape: tuple[int, ...]
    mean: dict[str, float]
    std: dict[str, float]
    correlation: dict[str, float]
    slope: dict[str, float]
    histograms: dict[str, Histogram]
    texture_strength: TextureStrength
    ngtdm: dict | None
    constant: bool
    notes: list[str] = field(default_factory=list)
    density: dict = field(default_factory=dict, repr=False)

    @property
    def W_Y(self) -> float:
        return self.texture_strength.width

    def to_dict(self) -> dict:
        """JSON-ready: plain lists and floats, ``None`` for NaN and infinity."""
        ngtdm = None
        if self.ngtdm is not None:
            ngtdm = {k: (_finite_or_none(v) if isinstance(v, float) else v)
                     for k, v in self.ngtdm.items()}
        return {
            "units": "8-bit code values (sRGB-encoded device RGB x 255)",
            "pixels": self.pixels,
            "shape": list(self.shape),
            "mean": {k: float(v) for k, v in self.mean.items()},
            "std": {k: float(v) for k, v in self.std.items()},
            "correlation": {k: _finite_or_none(v) for k, v in self.correlation.items()},
            "slope": {k: _finite_or_none(v) for k, v in self.slope.items()},
            "texture_strength": self.texture_strength.to_dict(),
            "ngtdm": ngtdm,
            "histograms": {k: h.to_dict() for k, h in self.histograms.items()},
            "constant": self.constant,
            "notes": list(self.notes),
        }


def half_maximum_width(counts, centres, smoothing: float = DEFAULT_SMOOTHING) -> TextureStrength:
    """``W_Y = Y_R − Y_L`` (6.5) of a histogram ``counts`` at bin ``centres`` (equally spaced).

    The counts are first smoothed by a Gaussian of ``smoothing`` bins (0: none; zeros assumed
    beyond the ends).  ``Y_L`` and ``Y_R`` are where the smoothed histogram crosses half its peak,
    found by linear interpolation between the two bin centres either side.  A multi-modal
    histogram has several stretches above half the peak; the OUTERMOST crossings are used, so
    ``W_Y`` spans every mode that reaches half the peak (and the gaps between them), and
    ``segments`` says how many such stretches there were (1 for a unimodal histogram).  A
    histogram already above half its peak in an end bin gives that bin's centre.
    """
    from scipy.ndimage import gaussian_filter1d

    counts = np.asarray(counts, dtype=np.float64)
    c = np.asarray(centres, dtype=np.float64)
    if smoothing < 0 or not math.isfinite(smoothing):
        raise InputError(f"the histogram smoothing σ must be ≥ 0 bins, not {smoothing!r}")
    width = float(c[1] - c[0]) if c.size > 1 else 1.0
    h = gaussian_filter1d(counts, smoothing, mode="constant", cval=0.0) if smoothing > 0 else counts
    peak = float(h.max()) if h.size else 0.0
    if not peak > 0:
        raise InputError("the luminance histogram is empty: the region has no pixels")
    half = peak / 2
    above = h >= half
    j = int(np.argmax(above))
    k = int(h.size - 1 - np.argmax(above[::-1]))
    if j == 0:
        y_left = float(c[0])
    else:  # h[j-1] < half <= h[j]
        y_left = float(c[j - 1] + (half - h[j - 1]) / (h[j] - h[j - 1]) * (c[j] - c[j - 1]))
    if k == h.size - 1:
        y_right = float(c[-1])
    else:  # h[k+1] < half <= h[k]
        y_right = float(c[k] + (h[k] - half) / (h[k] - h[k + 1]) * (c[k + 1] - c[k]))
    segments = int(np.count_nonzero(np.diff(above.astype(np.int8)) == 1) + int(above[0]))
    return TextureStrength(y_right - y_left, y_left, y_right, peak, half, float(smoothing),
                           width, segments, h)


def _validate(encoded, mask):
    a = np.asarray(encoded)
    if a.ndim < 1 or a.shape[-1] != 3:
        raise InputError(f"expected colour values of shape (..., 3), got {a.shape}")
    if a.dtype.kind not in "f":
        raise InputError(
            f"expected sRGB-encoded float values in [0, 1], got {a.dtype}: "
            "use Image.encoded_rgb() or divide integer codes by their maximum"
        )
    if mask is not None:
        mask = np.asarray(mask)
        if mask.shape != a.shape[:-1]:
            raise InputError(f"the mask is {mask.shape} but the image is {a.shape[:-1]}")
        mask = mask.astype(bool)
        if not mask.any():
            raise InputError("the mask selects no pixels (white = in)")
    if a.size == 0:
        raise InputError("the image has no pixels")
    return a, mask


def _histogram(values, edges_lo: float, bin_width: float, bins: int) -> np.ndarray:
    idx = np.clip(np.floor((values - edges_lo) / bin_width), 0, bins - 1).astype(np.intp)
    return np.bincount(idx, minlength=bins)


def _density(dy, values, bins: int = DENSITY_BINS) -> dict:
    """2-D histogram of ``(ΔY, ΔV)`` for a Fig. 6.4 plot (bincount: fast on 4 Mpix).

    ΔV bins are whole code values wide and centred on the codes, so 8-bit data leave no empty
    stripes; ``extent`` is ``(ΔY lo, ΔY hi, ΔV lo, ΔV hi)``.
    """
    lim = float(max(np.abs(dy).max(), 0.5))
    ix = np.clip(((dy + lim) * (bins / (2 * lim))).astype(np.intp), 0, bins - 1)
    vmin, vmax = float(values.min()), float(values.max())
    w = max(1.0, float(np.ceil((vmax - vmin + 1) / bins)))
    lo = np.floor(vmin) - 0.5
    ny = int(np.ceil((vmax + 0.5 - lo) / w))
    iy = np.clip(((values - lo) / w).astype(np.intp), 0, ny - 1)
    counts = np.bincount(iy * bins + ix, minlength=ny * bins).reshape(ny, bins)
    mean = float(values.mean())
    return {"counts": counts, "extent": (-lim, lim, lo - mean, lo + ny * w - mean)}


def analyse_texture(
    encoded,
    mask=None,
    bins: int = 256,
    smoothing: float = DEFAULT_SMOOTHING,
    levels: int = DEFAULT_LEVELS,
    d: int = 1,
    neighbourhood: str = "full",
) -> TextureAnalysis:
    """Texture statistics of an sRGB-encoded float image ``(H, W, 3)`` in [0, 1] (module docstring).

    Parameters
    ----------
    encoded : (..., 3) float
        sRGB-encoded device RGB in [0, 1] (values outside are clipped for the histograms and the
        NGTDM, and counted in a note).  Any leading shape works for the statistics; the NGTDM
        needs an image ``(H, W, 3)`` and is ``None`` otherwise.
    mask : (...) bool, optional
        The region (True = in), shaped like ``encoded[..., 0]``.
    bins : int
        Histogram bins over [−0.5, 255.5] code values.
    smoothing : float
        σ in bins of the Gaussian smoothing the luminance histogram before ``W_Y`` (0: none).
    levels, d, neighbourhood
        NGTDM grey levels (luminance quantised over [0, 255]), neighbourhood size (window
        ``(2d+1)²``) and ``"full"`` (the paper) or ``"partial"`` (IBSI/pyradiomics) windows.
    """
    a, mask = _validate(encoded, mask)
    if int(bins) != bins or bins < 2:
        raise InputError(f"the number of histogram bins must be an integer ≥ 2, not {bins!r}")
    neighbourhood = validate_choice(neighbourhood, NEIGHBOURHOODS, "neighbourhood", fold=str)
    bins = int(bins)
    px = a[mask] if mask is not None else a.reshape(-1, 3)
    if not np.all(np.isfinite(px)):
        raise InputError("the image contains NaN or infinite values; clean it first")
    v = px.astype(np.float64) * CODE_MAX  # a new array: the caller's is never touched
    y = luma_601(v)  # (6.2), linear in the codes so it commutes with the ×255
    notes = []
    outside = int(np.count_nonzero(((v < 0) | (v > CODE_MAX)).any(axis=-1)))
    if outside:
        notes.append(f"{outside} pixel(s) lie outside [0, 255]; histograms and NGTDM clip them")

    mean, std, correlation, slope, dy = _moments(v, y, notes)
    constant = std["Y"] < CONSTANT_SIGMA_CODES

    bin_width = (CODE_MAX + 1) / bins
    edges = -0.5 + bin_width * np.arange(bins + 1)
    histograms = {n: Histogram(_histogram(v[:, k], -0.5, bin_width, bins), edges)
                  for k, n in enumerate(CHANNELS)}
    histograms["Y"] = Histogram(_histogram(y, -0.5, bin_width, bins), edges)
    strength = half_maximum_width(histograms["Y"].counts, histograms["Y"].centres, smoothing)
    if constant:
        strength = TextureStrength(0.0, mean["Y"], mean["Y"], strength.peak, strength.half_maximum,
                                   strength.smoothing_sigma_bins, bin_width, 1, strength.smoothed)
    elif strength.segments > 1:
        notes.append(f"the luminance histogram has {strength.segments} stretches above half its "
                     "peak: W_Y spans the outermost crossings")

    ngtdm = _ngtdm_of(a, mask, levels, d, neighbourhood, notes)
    density = {} if constant else {n: _density(dy, v[:, k]) for k, n in enumerate(CHANNELS)}
    return TextureAnalysis(
        pixels=int(y.size),
        shape=tuple(a.shape[:-1]),
        mean=mean,
        std=std,
        correlation=correlation,
        slope=slope,
        histograms=histograms,
        texture_strength=strength,
        ngtdm=ngtdm,
        constant=constant,
        notes=notes,
        density=density,
    )


def _moments(v, y, notes):
    """``(mean, std, correlation, slope, Y − mean Y)`` of the codes ``v`` ``(N, 3)`` and their
    luminance ``y``, by channel name; a constant region or channel gets NaN and a note."""
    mean = {n: float(v[:, k].mean()) for k, n in enumerate(CHANNELS)}
    mean["Y"] = float(y.mean())
    dy = y - mean["Y"]
    dv = v - v.mean(axis=0)
    var_y = float(np.dot(dy, dy)) / dy.size
    var_v = np.einsum("ij,ij->j", dv, dv) / dy.size
    cov = dv.T @ dy / dy.size
    std = {n: math.sqrt(var_v[k]) for k, n in enumerate(CHANNELS)}
    std["Y"] = math.sqrt(var_y)
    constant = std["Y"] < CONSTANT_SIGMA_CODES
    correlation, slope = {}, {}
    for k, n in enumerate(CHANNELS):
        ok = not constant and std[n] >= CONSTANT_SIGMA_CODES
        correlation[n] = float(cov[k] / math.sqrt(var_v[k] * var_y)) if ok else math.nan
        slope[n] = float(cov[k] / var_y) if not constant else math.nan
    if constant:
        notes.append("the region is constant (σ_Y = 0): W_Y = 0, correlations undefined")
    else:
        flat = [n for n in CHANNELS if math.isnan(correlation[n])]
        if flat:
            notes.append(f"channel(s) {', '.join(flat)} are constant: "
                         "their correlation is undefined")
    return mean, std, correlation, slope, dy


def _ngtdm_of(a, mask, levels, d, neighbourhood, notes) -> dict | None:
    if a.ndim != 3:
        notes.append(f"NGTDM skipped: it needs an image (H, W, 3), not {a.shape}")
        return None
    y = luma_601(a)  # Y in [0, 1] ↔ [0, 255] codes
    if mask is not None:  # pixels outside the mask may hold anything, NaN included
        y = np.where(mask & np.isfinite(y), y, 0.0)
    grey = quantise_levels(y, levels)
    matrix = ngtdm_matrix(grey, mask, d, neighbourhood)
    params = {
        "grey_levels": int(levels),
        "quantisation": "luminance Y, equal bins over [0, 255], grey tones 0 .. levels-1",
        "d": int(d),
        "window": f"{2 * d + 1}x{2 * d + 1} without the centre",
        "neighbourhood": neighbourhood,
        "valid_pixels": matrix.valid_pixels,
        "grey_tones_present": int(matrix.tones.size),
        "reference": "Amadasun & King 1989, IEEE Trans. SMC 19(5) 1264-1274",
    }
    if matrix.valid_pixels == 0:
        notes.append(f"NGTDM skipped: no pixel has a usable {2 * d + 1}x{2 * d + 1} "
                     f"neighbourhood ({neighbourhood}) in the region")
        return None
    features = ngtdm_features(matrix)
    if math.isinf(features["coarseness"]):
        notes.append("NGTDM coarseness is infinite (no grey-tone differences in the region)")
    return {**features, **params}
