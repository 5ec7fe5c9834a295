"""The body colour ``V_B`` of an object from its photograph (chapter §6.5.2, (6.11)).

1. ``R_B``: the pixels whose angle to ``V_S`` is largest — by default the 10 % of the usable pixels
   (not clipped, not too dark) farthest from the illuminant colour, where the body term dominates.
2. The slopes ``η21 = G/R`` and ``η31 = B/R`` of the line through the origin that fits ``R_B`` best
   in the orthogonal (total least squares) sense: the principal eigenvector ``u`` of ``Σ v vᵀ``.
3. The chromaticity (6.11) ``V_B = (1, η21, η31)/(1 + η21 + η31)`` (``= u/Σu``, also defined where
   ``u_R = 0``).
4. ``V_BR``: the ``R_B`` pixel with the largest ``α`` once ``V_B`` is known, which fixes the
   magnitude of the body colour for the synthesis (:mod:`showroom.synthesis.transfer`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..shading import angle_to, separate
from .illuminant_colour import DARK_LEVEL, linear_clip_level

__all__ = [
    "DEFAULT_FRACTION",
    "MIN_BODY_ANGLE",
    "BodyColour",
    "BodySelection",
    "usable_pixels",
    "select_body_pixels",
    "line_from_moments",
    "fit_line_through_origin",
    "body_chromaticity",
    "check_body_count",
    "check_body_angle",
    "refuse_no_usable",
    "body_colour_from",
    "estimate_body_colour",
]

DEFAULT_FRACTION = 0.10  # the chapter's 10 % of pixels with the largest angle to V_S (§6.5.2)
# A fitted V_B closer than this to V_S is the light's own colour: no body colour was found.  The
# chromaticity noise of 8-bit pixels of moderate brightness is about 1°.
MIN_BODY_ANGLE = 2.0
MIN_BODY_PIXELS = 3  # a line through the origin needs a few points to be a fit
SCATTER_SAMPLES = 5000  # R_B pixels kept for the plot of Fig. 6.12


@dataclass(frozen=True)
class BodySelection:
    """Which pixels a separation fits the body colour to (§6.5.2): the ``fraction`` of usable
    pixels with the largest angle to V_S; usable means below ``clip_level`` (``None``: the
    encoding's clip level) and above ``dark_level``; ``weights`` of the channels in the
    non-negative fit of α and β (``None``: equal); a fitted V_B within ``min_angle`` degrees
    of V_S is refused as the light's own colour."""

    fraction: float = DEFAULT_FRACTION
    clip_level: float | None = None
    dark_level: float = DARK_LEVEL
    weights: ArrayLike | None = None
    min_angle: float = MIN_BODY_ANGLE


@dataclass(frozen=True)
class BodyColour:
    """The body colour of one region.

    ``V_B`` is the chromaticity (6.11) (components sum to 1); ``eta`` is ``(η21, η31)`` (``inf``
    where the fitted line has no red component); ``V_BR`` the ``R_B`` pixel with the largest
    ``α``, ``alpha_R`` that ``α`` (so ``alpha_R·V_B`` is the body part of ``V_BR``);
    ``min_angle`` the smallest angle to ``V_S`` within ``R_B`` in degrees; ``line_rms`` the rms
    orthogonal distance of ``R_B`` from the line relative to the rms pixel length; ``samples``
    up to 5000 ``R_B`` pixels for plotting.
    """

    V_B: np.ndarray
    eta: tuple[float, float]
    V_BR: np.ndarray
    alpha_R: float
    pixels: int
    usable_pixels: int
    fraction: float
    min_angle: float
    angle_to_V_S: float
    line_rms: float
    samples: np.ndarray

    @property
    def body_at_VBR(self) -> np.ndarray:
        """``alpha_R·V_B``: the body term of the brightest body pixel, the magnitude anchor."""
        return self.alpha_R * self.V_B

    def to_dict(self) -> dict:
        return {
            "V_B": [float(v) for v in self.V_B],
            "eta21": float(self.eta[0]),
            "eta31": float(self.eta[1]),
            "V_BR": [float(v) for v in self.V_BR],
            "alpha_R": float(self.alpha_R),
            "R_B_pixels": self.pixels,
            "usable_pixels": self.usable_pixels,
            "fraction": self.fraction,
            "R_B_min_angle_deg": round(float(self.min_angle), 4),
            "V_B_angle_to_V_S_deg": round(float(self.angle_to_V_S), 4),
            "line_rms": float(self.line_rms),
        }


def _flat(linear, mask):
    v = np.asarray(linear)
    if v.shape[-1:] != (3,) or v.ndim < 2:
        raise InputError(f"expected linear RGB pixels (..., 3), not shape {v.shape}")
    if mask is None:
        return v.reshape(-1, 3)
    m = np.asarray(mask, dtype=bool)
    if m.shape != v.shape[:-1]:
        raise InputError(f"mask shape {m.shape} does not match the image {v.shape[:-1]}")
    return v[m]


def usable_pixels(px: np.ndarray, clip_level: float, dark_level: float) -> np.ndarray:
    """Boolean ``(N,)``: not clipped (every channel below ``clip_level``) and not too dark."""
    return (px < clip_level).all(axis=1) & (px.max(axis=1) >= dark_level)


def select_body_pixels(px: np.ndarray, illuminant, fraction: float = DEFAULT_FRACTION,
                       usable: np.ndarray | None = None) -> np.ndarray:
    """Indices into ``px`` ``(N, 3)`` of ``R_B``: the ``ceil(fraction·n)`` usable pixels with the
    largest angle to ``V_S`` (ties at the threshold taken in raster order: the count is exact)."""
    if not 0 < fraction <= 1:
        raise InputError(f"the R_B fraction must lie in (0, 1], not {fraction}")
    idx = np.flatnonzero(usable) if usable is not None else np.arange(len(px))
    if idx.size == 0:
        return idx
    ang = angle_to(px[idx], illuminant)
    k = max(int(np.ceil(fraction * idx.size)), 1)
    if k >= idx.size:
        return idx
    t = np.partition(ang, idx.size - k)[idx.size - k]  # the k-th largest angle
    take = ang > t
    ties = np.flatnonzero(ang == t)[: k - int(take.sum())]  # in raster order
    take[ties] = True
    return idx[take]


def line_from_moments(S) -> tuple[np.ndarray, float]:
    """The orthogonal least-squares line through the origin from ``S = Σ v vᵀ`` ``(3, 3)``: its
    unit direction ``u`` (non-negative, the principal eigenvector) and the rms orthogonal distance
    relative to the rms length of the pixels."""
    S = np.asarray(S, dtype=np.float64)
    evals, evecs = np.linalg.eigh(S)
    u = evecs[:, -1]
    u = u if u.sum() >= 0 else -u
    # Non-negative data give a non-negative principal vector (Perron-Frobenius); clear rounding.
    u = np.clip(u, 0.0, None)
    u = u / np.linalg.norm(u)
    total = float(np.trace(S))
    rms = float(np.sqrt(max(total - float(u @ S @ u), 0.0) / total)) if total > 0 else 0.0
    return u, rms


def fit_line_through_origin(px: np.ndarray) -> tuple[np.ndarray, float]:
    """Orthogonal least-squares line through the origin of pixels ``(N, 3)``: the unit direction
    ``u`` ``(3,)`` (the principal eigenvector of ``Σ v vᵀ``) and the relative rms distance."""
    v = np.asarray(px, dtype=np.float64)
    return line_from_moments(v.T @ v)


def body_chromaticity(direction) -> tuple[np.ndarray, tuple[float, float]]:
    """(6.11): ``V_B = (1, η21, η31)/(1 + η21 + η31)`` from a line direction; returns
    ``(V_B, (η21, η31))`` with ``η`` infinite where the line has no red component."""
    u = np.asarray(direction, dtype=np.float64)
    if u[0] > 0:
        eta = (float(u[1] / u[0]), float(u[2] / u[0]))
        vb = np.array([1.0, eta[0], eta[1]]) / (1.0 + eta[0] + eta[1])
    else:
        eta = (float("inf"), float("inf"))
        vb = u / u.sum()
    return vb, eta


def check_body_count(n: int, fraction: float) -> None:
    """Refuse a body-colour estimate on fewer than :data:`MIN_BODY_PIXELS` pixels."""
    if n < MIN_BODY_PIXELS:
        raise InputError(f"only {n} body-colour pixel(s) at fraction {fraction:g}; "
                         "raise --fraction or enlarge the region")


def check_body_angle(vb, s, min_angle: float) -> float:
    """The fitted body colour's angle to V_S (degrees); refused below ``min_angle``."""
    theta = float(angle_to(vb[None], s)[0])
    if not theta >= min_angle:
        raise InputError(
            f"no body-colour pixels: the region's colours lie along the illuminant colour V_S "
            f"(fitted body colour {theta:.2f}° from it, < {min_angle:g}°): the object is grey or "
            "white like the light, or V_S is wrong; give the right V_S (--white-box, "
            "--illuminant-colour) or a region with the object's colour"
        )
    return theta


def refuse_no_usable(n_usable: int, n_pixels: int, n_clipped: int, dark_level: float) -> None:
    """Refuse a region with fewer than :data:`MIN_BODY_PIXELS` usable pixels, saying how many
    of its ``n_pixels`` are clipped and how many too dark."""
    if n_usable < MIN_BODY_PIXELS:
        raise InputError(
            f"no body-colour pixels: of {n_pixels} pixels {n_clipped} are clipped and "
            f"{n_pixels - n_clipped - n_usable} too dark (largest channel < {dark_level:g}); "
            "expose the object properly or choose a region that shows its colour"
        )


def body_colour_from(rb: np.ndarray, moments, illuminant, fraction: float, usable: int,
                     weights=None, min_angle: float = MIN_BODY_ANGLE,
                     brightest=None) -> BodyColour:
    """Steps 2–4 from ``R_B``: the body colour of pixels ``rb`` ``(M, 3)`` (float64) with
    ``moments`` ``Σ v vᵀ`` ``(3, 3)`` of them, ``usable`` the region's usable pixel count.

    ``brightest(V_B) -> (α_R, index)`` finds ``V_BR`` (default: :func:`showroom.shading.separate`
    on ``rb``); the fused path passes its kernel.  Refuses too few pixels and a body colour
    along ``V_S``.
    """
    s = np.asarray(illuminant, dtype=np.float64)
    check_body_count(len(rb), fraction)
    u, rms = line_from_moments(moments)
    vb, eta = body_chromaticity(u)
    theta = check_body_angle(vb, s, min_angle)
    if brightest is None:
        alpha, _ = separate(rb, vb, s, weights)
        j = int(np.argmax(alpha))
        alpha_R = alpha[j]
    else:
        alpha_R, j = brightest(vb)
    step = max(len(rb) // SCATTER_SAMPLES, 1)
    return BodyColour(
        V_B=vb, eta=eta, V_BR=rb[j].copy(), alpha_R=float(alpha_R), pixels=len(rb),
        usable_pixels=usable, fraction=float(fraction),
        min_angle=float(angle_to(rb, s).min()), angle_to_V_S=theta, line_rms=rms,
        samples=rb[::step][:SCATTER_SAMPLES].copy(),
    )


def estimate_body_colour(linear, illuminant, fraction: float = DEFAULT_FRACTION, mask=None,
                         clip_level: float | None = None, dark_level: float = DARK_LEVEL,
                         weights=None, min_angle: float = MIN_BODY_ANGLE) -> BodyColour:
    """``V_B``, ``η``, ``V_BR`` of the region ``mask`` of linear ``(..., 3)`` pixels.

    ``illuminant`` is ``V_S`` ``(3,)``; ``clip_level`` is in linear units (default: 0.99 of full
    scale in sRGB).  Raises :class:`InputError` where there are no body-colour pixels: none usable
    (all clipped or dark), too few, or all along ``V_S`` (a grey or white object, or a wrong
    ``V_S``).
    """
    s = np.asarray(illuminant, dtype=np.float64)
    px = _flat(linear, mask)
    if not np.all(np.isfinite(px)):
        raise InputError("the pixels contain NaN or infinite values; clean the image first")
    clip = linear_clip_level("srgb") if clip_level is None else float(clip_level)
    ok = usable_pixels(px, clip, dark_level)
    n_ok = int(ok.sum())
    if n_ok < MIN_BODY_PIXELS:
        refuse_no_usable(n_ok, len(px), int((px >= clip).any(axis=1).sum()), dark_level)
    sel = select_body_pixels(px, s, fraction, ok)
    rb = px[sel].astype(np.float64)
    return body_colour_from(rb, rb.T @ rb, s, fraction, n_ok, weights, min_angle)
