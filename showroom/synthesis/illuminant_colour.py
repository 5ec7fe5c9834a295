"""The illuminant colour ``V_S`` seen by the device (chapter §6.5.2, step 1 of docs/architecture.md §Synthesis).

Three sources, and the result always says which was used:

* a **white patch** in the image, given as a box ``(x0, y0, x1, y1)`` or a mask: the mean of its
  unclipped pixels.  A patch that is clipped, missing, too dark or far from any light's colour is
  reported (an :class:`~showroom.errors.InputError` where it cannot be used, a note otherwise);
* a **user value** (three linear device values);
* an **estimate** by a named method of :data:`ESTIMATION_METHODS` (the dichromatic line on the
  Planckian/daylight locus, max-RGB, grey world, the dichromatic-plane intersection), dispatched by
  :func:`estimate_illuminant_colour`.  The default, :data:`DEFAULT_ESTIMATE`, is the most accurate
  on physically rendered glossy objects and a photographed glazed cup
  (``benchmarks/bench_illuminant_estimate.py``).

All functions take linear device values ``(H, W, 3)`` or ``(N, 3)`` and never modify them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..colour.encoding import srgb_decode
from ..colour.science import colour_science
from ..errors import InputError
from .clustering import SEED, kmeans_features
from .spectral import illuminant_response

__all__ = [
    "FULL_SCALE_CLIP",
    "linear_clip_level",
    "DARK_LEVEL",
    "IlluminantColour",
    "from_white_patch",
    "from_user",
    "box_mask",
    "parse_box",
    "EstimationMethod",
    "ESTIMATION_METHODS",
    "DEFAULT_ESTIMATE",
    "estimate_illuminant_colour",
    "chromaticity",
    "kmeans_chromaticity",
]

# A channel at or above 0.99 of full scale (in the stored encoding) counts as clipped: the sensor
# or the 8-bit quantiser has saturated and the pixel no longer obeys (6.10).
FULL_SCALE_CLIP = 0.99
# Pixels whose largest linear channel is below this are too dark to carry a colour (≈ code 25 of
# 255 after sRGB encoding, where one code step moves the chromaticity by several per cent).
DARK_LEVEL = 0.01
# A white patch with more than this fraction of clipped pixels has lost its brightest part: the
# mean of the rest is biased, so it is refused.
MAX_CLIPPED_FRACTION = 0.25
# Distance of the patch's rgb chromaticity (r, g, b)/(r+g+b) from (1/3, 1/3, 1/3) in linear sRGB:
# CIE A is 0.40 and warm white LEDs (LED-B1, LED-V1) 0.42 there, D50 0.11, FL11 0.22.  Beyond
# ``NON_NEUTRAL_ERROR`` no common light source gives that colour (a coloured surface, not a white
# one, was chosen); beyond ``NON_NEUTRAL_NOTE`` the result says the light is coloured.
NON_NEUTRAL_NOTE = 0.15
NON_NEUTRAL_ERROR = 0.45
# Chromaticity spread (standard deviation of r, g) within a patch beyond which it is not uniform.
NON_UNIFORM = 0.03


def linear_clip_level(encoding: str = "srgb") -> float:
    """:data:`FULL_SCALE_CLIP` in linear units for an image stored in ``encoding``."""
    if encoding == "srgb":
        return float(srgb_decode(FULL_SCALE_CLIP))
    return FULL_SCALE_CLIP


def chromaticity(rgb) -> np.ndarray:
    """``(r, g, b)/(r + g + b)`` of linear values ``(..., 3)``; black gives (1/3, 1/3, 1/3)."""
    v = np.asarray(rgb, dtype=np.float64)
    s = v.sum(axis=-1, keepdims=True)
    safe = np.where(s > 0, s, 1.0)
    return np.where(s > 0, v / safe, 1.0 / 3.0)


def kmeans_chromaticity(px, k: int | str = "auto", k_max: int = 6, seed: int = SEED):
    """:func:`~showroom.synthesis.clustering.kmeans_features` of linear pixels ``(N, 3)`` in
    ``(r, g)`` chromaticity."""
    v = np.asarray(px, dtype=np.float64).reshape(-1, 3)
    return kmeans_features(chromaticity(v)[:, :2], k, k_max, seed)


@dataclass(frozen=True)
class IlluminantColour:
    """``V_S`` ``(3,)`` in linear device values, with how it was obtained."""

    rgb: np.ndarray
    method: str
    reference: str = ""
    pixels: int = 0
    clipped_pixels: int = 0
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def chromaticity(self) -> np.ndarray:
        return chromaticity(self.rgb)

    def to_dict(self) -> dict:
        return {
            "V_S": [float(v) for v in self.rgb],
            "chromaticity": [round(float(v), 6) for v in self.chromaticity],
            "method": self.method,
            "reference": self.reference,
            "pixels": self.pixels,
            "clipped_pixels": self.clipped_pixels,
            "notes": list(self.notes),
        }


def _pixels(linear) -> np.ndarray:
    v = np.asarray(linear)
    if v.ndim < 2 or v.shape[-1] != 3:
        raise InputError(f"expected linear RGB pixels (..., 3), not shape {v.shape}")
    return v


def _neutrality_notes(rgb, what: str) -> list[str]:
    c = chromaticity(rgb)
    d = float(np.linalg.norm(c - 1 / 3))
    if d > NON_NEUTRAL_ERROR:
        raise InputError(
            f"{what} is strongly coloured (rgb chromaticity {np.round(c, 3).tolist()}, distance "
            f"{d:.2f} from neutral; no common light is this far): it is not a white surface; "
            "choose a white or grey patch, or give --illuminant-colour"
        )
    if d > NON_NEUTRAL_NOTE:
        return [f"{what} is not neutral (rgb chromaticity {np.round(c, 3).tolist()}): a coloured "
                "light, or a tinted patch; check the patch is white or grey"]
    return []


def parse_box(text: str) -> tuple[int, int, int, int]:
    """``"x0,y0,x1,y1"`` (pixels, x1 and y1 exclusive) → a tuple of four integers."""
    try:
        vals = [int(float(p)) for p in str(text).split(",")]
    except ValueError:
        raise InputError(f"box {text!r}: expected x0,y0,x1,y1 in pixels") from None
    if len(vals) != 4:
        raise InputError(f"box {text!r}: expected four numbers x0,y0,x1,y1")
    return tuple(vals)  # type: ignore[return-value]


def box_mask(shape: tuple[int, int], box) -> np.ndarray:
    """A boolean ``(H, W)`` mask of ``box = (x0, y0, x1, y1)`` (x1, y1 exclusive)."""
    x0, y0, x1, y1 = (int(b) for b in box)
    h, w = shape
    if not (0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h):
        raise InputError(
            f"white box {x0},{y0},{x1},{y1} is empty or outside the {w}x{h} image "
            "(x0 < x1 <= width, y0 < y1 <= height)"
        )
    m = np.zeros(shape, dtype=bool)
    m[y0:y1, x0:x1] = True
    return m


def from_white_patch(linear, box=None, mask=None, clip_level: float | None = None,
                     dark_level: float = DARK_LEVEL,
                     max_clipped_fraction: float = MAX_CLIPPED_FRACTION) -> IlluminantColour:
    """``V_S`` as the mean of the unclipped pixels of a white patch (a box or a mask).

    ``clip_level`` is in linear units (default :func:`linear_clip_level` of sRGB); a pixel with any
    channel at or above it is clipped.  Raises :class:`InputError` for a missing or empty patch, one
    clipped in more than ``max_clipped_fraction`` of its pixels, one too dark to carry a colour, or
    one coloured beyond any light; notes a partly clipped, non-neutral or non-uniform patch.
    """
    v = _pixels(linear)
    if (box is None) == (mask is None):
        raise InputError("give the white patch as a box or as a mask (one of them)")
    if v.ndim != 3:
        raise InputError("a white patch needs an (H, W, 3) image")
    if box is not None:
        m = box_mask(v.shape[:2], box)
        what = "white box " + ",".join(str(int(b)) for b in box)
    else:
        m = np.asarray(mask, dtype=bool)
        if m.shape != v.shape[:2]:
            raise InputError(f"white mask is {m.shape[1]}x{m.shape[0]} but the image is "
                             f"{v.shape[1]}x{v.shape[0]}")
        what = "white mask"
    if not m.any():
        raise InputError(f"{what} selects no pixels: there is no white patch to measure")
    px = v[m].astype(np.float64)
    if not np.all(np.isfinite(px)):
        raise InputError(f"{what} contains NaN or infinite values")
    clip = linear_clip_level("srgb") if clip_level is None else float(clip_level)
    clipped = (px >= clip).any(axis=1)
    n, nc = len(px), int(clipped.sum())
    if nc == n:
        raise InputError(
            f"{what} is clipped in all {n} pixels (a channel at ≥ {FULL_SCALE_CLIP:g} of full "
            "scale): its colour is lost; photograph it less exposed or give --illuminant-colour"
        )
    if nc > max_clipped_fraction * n:
        raise InputError(
            f"{what} is clipped in {nc} of {n} pixels ({100 * nc / n:.0f} % > "
            f"{100 * max_clipped_fraction:.0f} %, a channel at ≥ {FULL_SCALE_CLIP:g} of full "
            "scale): the mean of the rest is biased; photograph it less exposed, move the box "
            "or give --illuminant-colour"
        )
    good = px[~clipped]
    rgb = good.mean(axis=0)
    if not rgb.max() >= dark_level:
        raise InputError(
            f"{what} is too dark (largest mean linear channel {rgb.max():.4f} < {dark_level:g}): "
            "its colour is mostly noise; is the box on the white patch?  Or give "
            "--illuminant-colour"
        )
    notes = []
    if nc:
        notes.append(f"{what}: {nc} of {n} pixels clipped and left out of the mean")
    notes += _neutrality_notes(rgb, what)
    spread = chromaticity(good)[:, :2].std(axis=0).max()
    if spread > NON_UNIFORM:
        notes.append(f"{what} is not uniform (chromaticity spread {spread:.3f}): it may cover "
                     "more than the white patch")
    return IlluminantColour(rgb, f"white patch ({what})", "chapter §6.5.2: V_S from a white "
                            "reference in the scene", n, nc, tuple(notes))


def from_user(values) -> IlluminantColour:
    """``V_S`` given by the user: three non-negative linear device values, not all zero."""
    if isinstance(values, str):
        try:
            values = [float(p) for p in values.split(",")]
        except ValueError:
            raise InputError(f"illuminant colour {values!r}: expected r,g,b") from None
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.any(v < 0) or not v.max() > 0:
        raise InputError(f"illuminant colour {np.asarray(values).tolist()}: expected three "
                         "non-negative linear values r,g,b, not all zero")
    return IlluminantColour(v, "user value", "", 0, 0, tuple(_neutrality_notes(v, "the given V_S")))


# --- estimates ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class EstimationMethod:
    """A named estimate ``fn(pixels (N, 3), **params) -> (V_S (3,), notes)`` with its source."""

    name: str
    fn: Callable
    reference: str
    summary: str


def _usable(px: np.ndarray, clip_level: float, dark_level: float) -> np.ndarray:
    keep = (px < clip_level).all(axis=1) & (px.max(axis=1) >= dark_level)
    if not keep.any():
        raise InputError("no usable pixels to estimate the illuminant colour from (all are "
                         "clipped or too dark); give a white patch or --illuminant-colour")
    return px[keep]


# Grey world fails on a scene of one colour: it returns that colour as the light's.  One colour:
# this share of the usable pixels lies within ONE_COLOUR_RADIUS of their median rg chromaticity,
# and that median is this far from neutral (a grey scene is what grey world assumes).
ONE_COLOUR_SHARE = 0.8
ONE_COLOUR_RADIUS = 0.05
ONE_COLOUR_OFF_NEUTRAL = 0.05


def _one_colour(good) -> tuple[bool, np.ndarray, float]:
    c = chromaticity(good)[:, :2]
    med = np.median(c, axis=0)
    share = float((np.linalg.norm(c - med, axis=1) <= ONE_COLOUR_RADIUS).mean())
    off = float(np.linalg.norm(med - 1 / 3))
    return share >= ONE_COLOUR_SHARE and off > ONE_COLOUR_OFF_NEUTRAL, med, share


def _grey_world(px, clip_level, dark_level):
    # Buchsbaum (1980): the scene's mean reflectance is grey, so the mean pixel has the light's
    # colour.
    good = _usable(px, clip_level, dark_level)
    notes = [f"mean of {len(good)} unclipped pixels"]
    one, med, share = _one_colour(good)
    if one:
        notes.append(
            f"warning: the scene is essentially one colour ({100 * share:.0f} % of the pixels "
            f"within {ONE_COLOUR_RADIUS} of rg chromaticity {np.round(med, 3).tolist()}): grey "
            "world then returns the object's colour as the light's; use --estimate "
            "dichromatic-locus, a white patch or --illuminant-colour")
    return good.mean(axis=0), notes


def _max_rgb(px, clip_level, dark_level):
    # Land & McCann (1971), the white-patch retinex: the brightest response in each channel is
    # that of a white (or a specular highlight).  Clipped pixels are left out (their maxima are
    # lost).
    good = _usable(px, clip_level, dark_level)
    return good.max(axis=0), [f"per-channel maximum of {len(good)} unclipped pixels"]


def _dichromatic_planes(px, clip_level, dark_level, k=None, min_pixels=50):
    # Tominaga & Wandell (1989), the RGB form of Lee (1986)'s chromaticity-line intersection: the
    # pixels of each surface span the plane of its V_B and V_S, so V_S is the direction common to
    # all planes: the eigenvector of Σ_k w_k n_k n_kᵀ with the smallest eigenvalue (n_k the planes'
    # normals, w_k how well each surface fills a plane rather than a line).
    good = _usable(px, clip_level, dark_level)
    one_surface = ("the dichromatic-planes estimate needs at least two differently coloured "
                   "surfaces with highlights, and {what}; for a single-coloured object use "
                   "--estimate dichromatic-locus (its highlights' line on the daylight locus), or "
                   "give a white patch or --illuminant-colour")
    if len(good) < 2 * min_pixels:
        raise InputError(one_surface.format(what=f"only {len(good)} pixels are usable"))
    # One colour: the pixels' directions all but coincide (no second surface, no highlight).
    u = good / np.linalg.norm(good, axis=1, keepdims=True)
    ev = np.linalg.eigvalsh(u.T @ u / len(u))
    if ev[1] < ONE_DIRECTION_RATIO * ev[2]:
        raise InputError(one_surface.format(what="these pixels are nearly all one colour (one surface)"))
    labels, centres, _ = kmeans_chromaticity(good, k=k if k is not None else "auto", k_max=4)
    normals, weights = [], []
    for j in range(len(centres)):
        sel = good[labels == j]
        if len(sel) < min_pixels:
            continue
        evals, evecs = np.linalg.eigh(sel.T @ sel / len(sel))  # ascending
        planarity = (evals[1] - evals[0]) / max(evals[2], 1e-300)  # 0 for a line or a blob
        if not (np.all(np.isfinite(evecs[:, 0])) and np.isfinite(planarity)):
            continue
        # A cluster without highlights is a blob of noise around its body colour: its "plane" is
        # random and is left out (it would meet any other plane somewhere).
        us = sel / np.linalg.norm(sel, axis=1, keepdims=True)
        ev_u = np.linalg.eigvalsh(us.T @ us / len(us))
        if not ev_u[1] >= PLANE_CONDITION * max(ev_u[0], 1e-300):
            continue
        normals.append(evecs[:, 0])
        weights.append(planarity)
    if len(normals) < 2:
        raise InputError(one_surface.format(
            what=f"{len(normals)} colour cluster{'' if len(normals) == 1 else 's'} here show"
                 f"{'s' if len(normals) == 1 else ''} a highlight's plane"))
    n = np.asarray(normals)
    w = np.asarray(weights)
    # Clusters of one surface (its body and its highlights split by k-means) share one plane:
    # their normals agree, and the "intersection" is noise.  Two surfaces' planes differ by more.
    cos = np.abs(n @ n.T)
    if np.min(cos) > np.cos(np.radians(SAME_PLANE_DEG)):
        raise InputError(one_surface.format(
            what=f"the {len(n)} colour clusters here lie in one plane (within {SAME_PLANE_DEG}°: "
                 "one surface)"))
    M = (n * w[:, None]).T @ n
    evals, evecs = np.linalg.eigh(M)
    if not evals[1] > 1e-6 * max(evals[2], 1e-300):
        raise InputError("the surfaces' dichromatic planes are parallel: their intersection (V_S) "
                         "is undetermined; use --estimate dichromatic-locus, or give a white patch "
                         "or --illuminant-colour")
    s = evecs[:, 0]
    s = s if s.sum() >= 0 else -s
    if np.any(s < -1e-3 * np.abs(s).max()):
        raise InputError("the dichromatic planes meet outside the positive colours (no common "
                         "highlight colour); give a white patch or --illuminant-colour")
    s = np.clip(s, 0, None)
    return s * (good.max() / s.max()), [f"{len(normals)} surfaces from k-means in chromaticity"]


# Dichromatic planes of clusters within this angle of each other are one surface's.
SAME_PLANE_DEG = 2.0
# The pixels are one colour where, in the second moments of their directions, the middle
# eigenvalue is below this share of the largest (one direction, a spread of about 2.5°).
ONE_DIRECTION_RATIO = 2e-3


# --- the dichromatic line on the Planckian / daylight locus --------------------------------------

# The locus sampled uniformly in mired (10^6 / T) from 1667 K to 25 000 K: Planck's law below
# 4000 K, the CIE daylight series (CIE 15:2018 §3.1) from 4000 K up.
LOCUS_KELVIN = (1667.0, 25000.0)
DAYLIGHT_FROM_K = 4000.0
_LOCUS_SAMPLES = 240


def _locus_device(device: str = "srgb"):
    """``(kelvin (n,), responses (n, 3) at unit luminance, kinds)`` of the locus in ``device``."""
    return _locus_cached(device)


def _locus_cached_impl(device):
    colour = colour_science()
    mired = np.linspace(1e6 / LOCUS_KELVIN[0], 1e6 / LOCUS_KELVIN[1], _LOCUS_SAMPLES)
    kelvin = 1e6 / mired
    shape = colour.SpectralShape(360, 830, 5)
    out = []
    for T in kelvin:
        if T < DAYLIGHT_FROM_K:
            sd = colour.sd_blackbody(T, shape)
        else:
            xy = colour.temperature.CCT_to_xy_CIE_D(min(T, 25000.0))
            sd = colour.sd_CIE_illuminant_D_series(xy, shape=shape)
        out.append(illuminant_response(sd, device))
    v = np.asarray(out, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    kinds = np.where(kelvin < DAYLIGHT_FROM_K, "Planckian", "daylight")
    return kelvin, v, kinds


_LOCUS_CACHE: dict = {}


def _locus_cached(device):
    if device not in _LOCUS_CACHE:
        _LOCUS_CACHE[device] = _locus_cached_impl(device)
    return _LOCUS_CACHE[device]


# Where the plane crosses the locus at less than this angle the crossing point is ill-determined
# (Finlayson & Schaefer: yellow and blue surfaces, whose lines run along the locus).
SHALLOW_CROSSING_DEG = 10.0
# The pixels fill a plane (not a line smeared by noise) when its second eigenvalue is this many
# times the third.
PLANE_CONDITION = 10.0


def _angle_deg(u, v) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(u @ v, -1.0, 1.0)))


def _dichromatic_locus(px, clip_level, dark_level, device="srgb", min_highlights=5):
    # Finlayson & Schaefer (2001): the pixels of one glossy surface lie on the line from its body
    # colour V_B towards the light's V_S (Shafer 1985's dichromatic model, a plane through the
    # origin in RGB); V_S is where that line crosses the locus of plausible lights (Planckian /
    # daylight).  The line is taken through the body direction (the median pixel direction) and
    # the pixels that leave it *towards* the locus, the highlights: an object's interreflections
    # (its light bounced off itself, more saturated) leave it away from the locus and do not
    # tilt the line.  Of the locus's crossings, the first beyond the brightest highlight is the
    # light (a highlight is a mixture of body and light, so it lies between them).
    good = _usable(px, clip_level, dark_level)
    if len(good) < 20:
        raise InputError(f"the dichromatic-locus estimate needs a glossy object's pixels; only "
                         f"{len(good)} are usable: give a white patch or --illuminant-colour")
    u = good / np.linalg.norm(good, axis=1, keepdims=True)
    b = np.median(u, axis=0)
    b /= np.linalg.norm(b)
    kelvin, L, kinds = _locus_device(device)
    to_body = _angle_deg(u, b)
    # The body cluster's spread (noise, texture): 1.4826·MAD is σ for Gaussian scatter.
    sigma = 1.4826 * float(np.median(to_body))
    margin = max(0.5, 3.0 * sigma)
    b, h, lean, how = _dichromatic_line(u, b, L, to_body, margin, min_highlights)
    n = np.cross(b, h)
    # The highlights' reach: a high quantile, not the maximum (stray pixels of other surfaces).
    reach = float(np.quantile(lean, 0.95))
    notes = [f"{len(good)} unclipped pixels; the dichromatic line from {how}, highlights "
             f"reaching {reach:.1f}° from the body colour"]
    v = _light_on_locus((kelvin, L, kinds), b, h, n, reach, margin, notes)
    s = np.clip(v, 0, None)
    return s * (good.max() / s.max()), notes


def _dichromatic_line(u, b, L, to_body, margin: float, min_highlights: int):
    """``(b, h, lean, how)``: the dichromatic plane of unit pixels ``u`` as the body direction
    ``b`` and the unit direction ``h`` towards the highlights, each highlight's angle from the
    body colour in that plane (``lean``, degrees) and how the plane was found."""
    locus_b = float(_angle_deg(L, b).min())
    locus_u = _angle_deg(u, L.T).min(axis=1) if len(u) * len(L) < 5e7 else np.array(
        [_angle_deg(L, x).min() for x in u])
    high = (locus_u < locus_b - margin) & (to_body > margin)
    if high.sum() >= min_highlights:
        # The line through the body direction and the stronger half of the highlights: the
        # faint ones lean as much from the body colour's own spread (shading, a glaze's varying
        # thickness) as from the light.
        high &= to_body >= np.quantile(to_body[high], 0.5)
        p = u[high] - (u[high] @ b)[:, None] * b
        evals, evecs = np.linalg.eigh(p.T @ p)
        h = evecs[:, 2]
        h = h if (p @ h).sum() >= 0 else -h
        h -= (h @ b) * b
        h /= np.linalg.norm(h)
        lean = np.degrees(np.arctan2(p @ h, u[high] @ b))
        return b, h, lean, f"{int(high.sum())} highlight pixels"
    # Highlights within the body's own scatter (faint, soft ones): the plane of all the
    # pixels, the two largest eigenvectors of their second moments (Tominaga & Wandell 1989).
    evals, evecs = np.linalg.eigh(u.T @ u / len(u))
    if not (evals[1] > PLANE_CONDITION * max(evals[0], 1e-300)
            and evals[1] > 1e-8 * evals[2]):
        raise InputError(
            "the dichromatic-locus estimate needs highlights: the pixels barely leave the "
            "body colour (no pixel leans towards any daylight or incandescent light beyond "
            f"the {margin:.1f}° scatter, and they fill no plane); a matte object, or its "
            "highlights clipped: give a white patch or --illuminant-colour")
    b = evecs[:, 2] if evecs[:, 2].sum() >= 0 else -evecs[:, 2]
    h = np.cross(evecs[:, 0], b)
    th = np.degrees(np.arctan2(u @ h, u @ b))
    med = np.median(th)
    if np.quantile(th, 0.99) - med < med - np.quantile(th, 0.01):
        h, th = -h, -th
    return b, h, th[th > med], "the plane of all pixels (no highlight beyond the body's scatter)"


def _light_on_locus(locus, b, h, n, reach: float, margin: float, notes: list) -> np.ndarray:
    """The locus point where the dichromatic plane (normal ``n``, spanned by ``b`` and ``h``)
    crosses it, the first crossing beyond the highlights' ``reach``; the nearest locus point
    where the plane misses it.  What was chosen, and why, goes into ``notes``."""
    kelvin, L, kinds = locus
    f = L @ n
    roots = []
    for i in np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) <= 0):
        t = f[i] / (f[i] - f[i + 1]) if f[i] != f[i + 1] else 0.0
        v = (1 - t) * L[i] + t * L[i + 1]
        T = 1e6 / ((1 - t) * 1e6 / kelvin[i] + t * 1e6 / kelvin[i + 1])
        tangent = L[i + 1] - L[i]
        tangent /= max(np.linalg.norm(tangent), 1e-300)
        crossing = float(np.degrees(np.arcsin(min(abs(tangent @ n), 1.0))))
        ang = float(np.degrees(np.arctan2(v @ h, v @ b)))
        roots.append((v, T, crossing, ang, str(kinds[i])))
    if not roots:
        nearest = int(np.argmin(np.abs(f)))
        T = float(kelvin[nearest])
        miss = float(np.degrees(np.arcsin(min(abs(f[nearest]), 1.0))))
        notes.append(f"the dichromatic line misses the locus (by {miss:.1f}° at its nearest, "
                     f"{T:.0f} K): that nearest light is used; the light may not be a daylight "
                     "or incandescent one")
        return L[nearest]
    beyond = [r for r in roots if r[3] >= reach - margin]
    v, T, crossing, ang, kind = min(beyond or roots, key=lambda r: abs(r[3] - reach))
    if not beyond:
        notes.append("no locus crossing lies beyond the highlights; the nearest is used")
    elif len(roots) > 1:
        notes.append(f"the dichromatic line crosses the locus {len(roots)} times; the first "
                     "beyond the highlights is taken")
    notes.append(f"on the {kind} locus at {T:.0f} K (crossing at {crossing:.0f}°)")
    if crossing < SHALLOW_CROSSING_DEG:
        notes.append(f"the dichromatic line runs nearly along the locus (crossing at "
                     f"{crossing:.0f}° < {SHALLOW_CROSSING_DEG:.0f}°): the light's colour is "
                     "uncertain along the locus; a white patch is safer")
    return v


ESTIMATION_METHODS: dict[str, EstimationMethod] = {
    m.name: m
    for m in (
        EstimationMethod("dichromatic-locus", _dichromatic_locus,
                         "Finlayson & Schaefer (2001), IJCV 42(3) 127-144; Shafer (1985)",
                         "the highlights' dichromatic line where it crosses the Planckian/"
                         "daylight locus: one glossy surface is enough"),
        EstimationMethod("max-rgb", _max_rgb, "Land & McCann (1971), J. Opt. Soc. Am. 61(1) 1-11",
                         "white-patch retinex: per-channel maximum of the unclipped pixels"),
        EstimationMethod("grey-world", _grey_world,
                         "Buchsbaum (1980), J. Franklin Inst. 310(1) 1-26",
                         "the mean of the unclipped pixels"),
        EstimationMethod("dichromatic-planes", _dichromatic_planes,
                         "Tominaga & Wandell (1989), JOSA A 6(4) 576-584; Lee (1986), JOSA A 3(10)"
                         " 1694-1699", "intersection of the surfaces' dichromatic planes"),
    )
}
DEFAULT_ESTIMATE = "dichromatic-locus"


def estimate_illuminant_colour(linear, method: str = DEFAULT_ESTIMATE, mask=None,
                               clip_level: float | None = None, dark_level: float = DARK_LEVEL,
                               **params) -> IlluminantColour:
    """Estimate ``V_S`` from the image (or the region of ``mask``) by a named method.

    ``method`` is one of :data:`ESTIMATION_METHODS`; an unknown name is an :class:`InputError`
    that lists the choices.
    """
    key = str(method).strip().lower()
    if key not in ESTIMATION_METHODS:
        raise InputError(f"unknown illuminant-colour estimate {method!r}; choose one of: "
                         f"{', '.join(ESTIMATION_METHODS)}")
    m = ESTIMATION_METHODS[key]
    v = _pixels(linear)
    px = v[np.asarray(mask, dtype=bool)] if mask is not None else v.reshape(-1, 3)
    px = px.astype(np.float64)
    if not np.all(np.isfinite(px)):
        raise InputError("the pixels contain NaN or infinite values; clean the image first")
    clip = linear_clip_level("srgb") if clip_level is None else float(clip_level)
    rgb, notes = m.fn(px, clip, dark_level, **params)
    rgb = np.asarray(rgb, dtype=np.float64)
    if not (rgb.shape == (3,) and np.all(np.isfinite(rgb)) and np.all(rgb >= 0)
            and rgb.max() > 0):
        raise InputError(f"the {m.name} estimate found no illuminant colour in these pixels; "
                         "try another --estimate, a white patch or --illuminant-colour")
    try:
        notes = list(notes) + _neutrality_notes(rgb, f"the {m.name} estimate")
    except InputError as exc:
        why = [n[len("warning: "):] for n in notes if n.startswith("warning: ")]
        if not why:
            raise
        raise InputError(f"{exc}; {'; '.join(why)}") from None
    return IlluminantColour(np.asarray(rgb, dtype=np.float64), f"estimate: {m.name}", m.reference,
                            len(px), 0, tuple(notes))
