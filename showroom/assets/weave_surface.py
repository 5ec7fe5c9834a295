"""The surface of a woven cloth: height, normal, α and β maps built from a weave matrix, with
periodic seeded noise.

Part of the woven-fabric generator: :mod:`showroom.assets.weaves` says what each map means and
re-exports every name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .weave_patterns import float_lengths, parse_pattern, weave_matrix

__all__ = ["ALPHA_PNG_SCALE", "WeaveMaps", "YarnLook", "weave_maps", "normals_from_height"]

# The 16-bit α PNG stores α / ALPHA_PNG_SCALE (code 65535 ↔ α = 2).
ALPHA_PNG_SCALE = 2.0


# --- noise -------------------------------------------------------------------------------------


def _periodic_noise(rng, shape, along: float, across: float, angle: float) -> np.ndarray:
    """Unit-variance Gaussian noise, periodic over ``shape``, with correlation lengths ``along``
    and ``across`` (pixels) and the long axis at ``angle`` radians from the image's +x axis."""
    h, w = shape
    ky = np.fft.fftfreq(h)[:, None] * 2 * np.pi
    kx = np.fft.rfftfreq(w)[None, :] * 2 * np.pi
    c, s = math.cos(angle), math.sin(angle)
    k_along = kx * c + ky * s
    k_across = -kx * s + ky * c
    gain = np.exp(-0.5 * ((k_along * along) ** 2 + (k_across * across) ** 2))
    field_ = np.fft.irfft2(np.fft.rfft2(rng.standard_normal(shape)) * gain, s=shape)
    return (field_ - field_.mean()) / max(float(field_.std()), 1e-12)


def _yarn_noise(rng, n_yarns: int, length: int, corr: float) -> np.ndarray:
    """Unit-variance smooth noise ``(n_yarns, length)``, periodic along each yarn."""
    k = np.fft.rfftfreq(length)[None, :] * 2 * np.pi
    f = np.fft.irfft(np.fft.rfft(rng.standard_normal((n_yarns, length)), axis=1)
                     * np.exp(-0.5 * (k * corr) ** 2), n=length, axis=1)
    return (f - f.mean()) / max(float(f.std()), 1e-12)


def _blur_periodic(a: np.ndarray, sigma: float) -> np.ndarray:
    h, w = a.shape
    ky = np.fft.fftfreq(h)[:, None] * 2 * np.pi
    kx = np.fft.rfftfreq(w)[None, :] * 2 * np.pi
    return np.fft.irfft2(np.fft.rfft2(a) * np.exp(-0.5 * sigma**2 * (kx**2 + ky**2)), s=a.shape)


# --- maps --------------------------------------------------------------------------------------


@dataclass
class WeaveMaps:
    """The maps of one woven fabric (see the module docstring for their scales).

    ``layer`` is ``(H, W)`` int8: 1 where a warp end is on top, 2 a weft pick, 0 the interstices
    (a mask for yarn-dyed colourways).  ``pitch`` is the yarn spacing ``(along y, along x)`` in
    pixels; ``repeats`` the number of weave repeats ``(down, across)`` in the image.
    """

    pattern: str
    matrix: np.ndarray
    height: np.ndarray
    normal: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    layer: np.ndarray
    pitch: tuple[float, float]
    repeats: tuple[int, int]
    seed: int
    normal_strength: float
    params: dict = field(default_factory=dict)


def normals_from_height(height, strength: float) -> np.ndarray:
    """Unit tangent-space normals ``(H, W, 3)`` of a periodic height map ``(H, W)``.

    The surface is ``z = strength·height`` in pixel units; slopes by periodic central differences;
    ``n ∝ (−∂z/∂x, +∂z/∂row, 1)``, i.e. +Y points up the image (OpenGL/glTF normal maps).
    """
    z = np.asarray(height, dtype=np.float64) * float(strength)
    dzdx = (np.roll(z, -1, axis=1) - np.roll(z, 1, axis=1)) * 0.5
    dzdrow = (np.roll(z, -1, axis=0) - np.roll(z, 1, axis=0)) * 0.5
    n = np.stack([-dzdx, dzdrow, np.ones_like(z)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _whole(count: float, multiple: int) -> int:
    return max(multiple, multiple * int(round(count / multiple)))


@dataclass(frozen=True)
class YarnLook:
    """How the yarns of a woven cloth look (the defaults are the project's fabrics).

    ``yarn_width`` the yarn diameter as a fraction of the spacing (cover; the rest is
    interstice); ``undulation`` the crimp amplitude relative to the yarn radius (≥ 0.5 keeps the
    over yarn on top); ``irregularity`` the scale of the yarn-to-yarn and along-yarn variation
    (0 = perfectly regular yarns); ``fibre_noise`` the relative amplitude of the fibre streaks in
    α; ``twist_angle`` the surface fibre angle to the yarn axis in degrees (Z twist);
    ``anisotropy`` the relative brightness of warp over weft floats: fibres scatter more across
    their axis than along it, so under a scanner's light bar (here: light sweeping along the
    warp) the two yarn systems differ; this is what makes a twill line or a diamond visible in a
    scan.
    """
    yarn_width: float = 0.86
    undulation: float = 0.6
    irregularity: float = 1.0
    fibre_noise: float = 0.08
    twist_angle: float = 28.0
    anisotropy: float = 0.06


@dataclass
class _Surface:
    """The relief of a weave and what α and β need of it: the yarn on top (``layer``,
    ``warp_top``, ``weft_top``), its cross-section ``cross``, twist ``ridge``, brightness
    ``bright`` and float length ``flen`` under each pixel; ``pitch`` (py, px)."""
    height: np.ndarray
    layer: np.ndarray
    warp_top: np.ndarray
    cross: np.ndarray
    ridge: np.ndarray
    bright: np.ndarray
    flen: np.ndarray
    pitch: tuple[float, float]


def weave_maps(
    pattern: str,
    size: float | tuple[int, int] = (512, 512),
    yarn_px: float = 12.0,
    seed: int = 0,
    *,
    repeat_px: float | None = None,
    look: YarnLook = YarnLook(),
    normal_strength: float | None = None,
) -> WeaveMaps:
    """Height, normal, α and β maps of a woven fabric.

    Parameters
    ----------
    pattern : str
        A weave of :data:`WEAVES`, e.g. ``"plain"``, ``"twill:3/1"``, ``"satin"``, ``"rhomb"``.
    size : int or (H, W)
        Image size in pixels.
    yarn_px : float
        Yarn spacing in pixels (the same thread count for every weave); rounded so that a whole
        number of repeats fills the image (the maps tile).  ``repeat_px`` instead sets the size of
        one weave repeat.
    seed : int
        Seed of the ``numpy.random.Generator`` behind all irregularity.
    look : YarnLook
        The yarns' width, crimp, irregularity, fibre streaks, twist and anisotropy.
    normal_strength : float, optional
        Relief of the full height range in pixels for the normal map (default half the spacing).
    """
    h, w = ((size, size) if isinstance(size, (int, float, np.integer, np.floating))
            else (int(size[0]), int(size[1])))
    if h < 8 or w < 8:
        raise InputError(f"size {w}x{h}: a weave map needs at least 8x8 pixels")
    if not (yarn_px > 0 and 0.3 <= look.yarn_width <= 1.0 and look.undulation >= 0):
        raise InputError("yarn_px must be positive and yarn_width in 0.3-1.0")
    matrix = weave_matrix(pattern)
    canonical = parse_pattern(pattern)[2]
    r_rep, c_rep = matrix.shape
    if repeat_px is not None:
        yarn_px = float(repeat_px) / max(r_rep, c_rep)
    n_weft, n_warp = _whole(h / yarn_px, r_rep), _whole(w / yarn_px, c_rep)
    rng = np.random.Generator(np.random.PCG64(seed))
    surface = _surface(rng, matrix, (n_weft, n_warp), (h, w), look)
    alpha = _alpha(rng, surface, look)
    # β: sheen on the crests, stronger on long floats (straighter fibres, coherent highlight).
    flen = surface.flen
    beta = np.where(surface.layer > 0,
                    surface.cross**8 * (0.3 + 0.7 * np.clip((flen - 1) / 3, 0, 1)), 0.0)
    beta = np.clip(_blur_periodic(beta, 0.5), 0, 1)

    py, px = surface.pitch
    strength = 0.5 * (px + py) * 0.5 if normal_strength is None else float(normal_strength)
    return WeaveMaps(
        pattern=canonical,
        matrix=matrix,
        height=surface.height,
        normal=normals_from_height(surface.height, strength),
        alpha=alpha,
        beta=beta,
        layer=surface.layer,
        pitch=(py, px),
        repeats=(n_weft // r_rep, n_warp // c_rep),
        seed=int(seed),
        normal_strength=strength,
        params=dict(yarn_width=look.yarn_width, undulation=float(look.undulation),
                    irregularity=float(look.irregularity), fibre_noise=look.fibre_noise,
                    twist_angle=look.twist_angle, anisotropy=look.anisotropy),
    )


def _yarn_variation(rng, counts, shape, pitch, look: YarnLook):
    """Irregularity along each yarn, smooth and periodic: ``(width, wander, brightness)`` of
    the warp ends ``(n_warp, H)`` and of the weft picks ``(n_weft, W)`` (drawn in that order)."""
    (n_weft, n_warp), (h, w), (py, px) = counts, shape, pitch
    irr = float(look.irregularity)
    warp_width = look.yarn_width * (1 + 0.05 * irr * _yarn_noise(rng, n_warp, h, 1.5 * py))
    warp_wander = 0.035 * irr * _yarn_noise(rng, n_warp, h, 2.0 * py)
    warp_bright = 1 + 0.035 * irr * (_yarn_noise(rng, n_warp, h, 3.0 * py)
                                     + rng.standard_normal((n_warp, 1)))
    weft_width = look.yarn_width * (1 + 0.05 * irr * _yarn_noise(rng, n_weft, w, 1.5 * px))
    weft_wander = 0.035 * irr * _yarn_noise(rng, n_weft, w, 2.0 * px)
    weft_bright = 1 + 0.035 * irr * (_yarn_noise(rng, n_weft, w, 3.0 * px)
                                     + rng.standard_normal((n_weft, 1)))
    return (warp_width, warp_wander, warp_bright), (weft_width, weft_wander, weft_bright)


def _surface(rng, matrix, counts, shape, look: YarnLook) -> _Surface:
    """The weave's relief: crimped elliptical yarns with twist ridges over a floor."""
    (n_weft, n_warp), (h, w) = counts, shape
    r_rep, c_rep = matrix.shape
    py, px = h / n_weft, w / n_warp
    # Yarn coordinates in units of the spacing: u across the warp ends, v across the weft picks.
    u = (np.arange(w) + 0.5) / px
    v = (np.arange(h) + 0.5) / py
    j = np.floor(u).astype(int)  # warp end under each column of pixels
    i = np.floor(v).astype(int)  # weft pick under each row of pixels
    warp, weft = _yarn_variation(rng, counts, shape, (py, px), look)
    (warp_width, warp_wander, warp_bright), (weft_width, weft_wander, weft_bright) = warp, weft

    # Cell values carried along the yarns: at crossing centres exactly, cosine in between.
    tv, tu = v - 0.5, u - 0.5
    i0, j0 = np.floor(tv).astype(int), np.floor(tu).astype(int)
    fv = (0.5 - 0.5 * np.cos(np.pi * (tv - i0)))[:, None]
    fu = (0.5 - 0.5 * np.cos(np.pi * (tu - j0)))[None, :]
    ii, jj = (i % r_rep)[:, None], (j % c_rep)[None, :]

    def along_warp(cells):  # (R, C) → (H, W), varying down each warp end
        return (cells[(i0 % r_rep)[:, None], jj] * (1 - fv)
                + cells[((i0 + 1) % r_rep)[:, None], jj] * fv)

    def along_weft(cells):  # (R, C) → (H, W), varying along each weft pick
        return (cells[ii, (j0 % c_rep)[None, :]] * (1 - fu)
                + cells[ii, ((j0 + 1) % c_rep)[None, :]] * fu)

    # Crimp: +1 over / −1 under at the crossing centres (the weft's side is the warp's opposite).
    side = 2.0 * matrix - 1.0
    z_warp, z_weft = along_warp(side), along_weft(-side)
    # Floats are not pinched by interlacings, so they flatten and spread (up to +12 % at 4 ends).
    warp_len, weft_len = float_lengths(matrix)
    spread_warp = along_warp(1 + 0.04 * np.clip(warp_len - 1, 0, 3))
    spread_weft = along_weft(1 + 0.04 * np.clip(weft_len - 1, 0, 3))

    # Normalised distance from the yarn axis (|d| < 1 inside the yarn).
    half_warp = 0.5 * np.minimum(warp_width[j, :].T * spread_warp, 1.0)
    half_weft = 0.5 * np.minimum(weft_width[i, :] * spread_weft, 1.0)
    d_warp = ((u - j - 0.5)[None, :] - warp_wander[j, :].T) / half_warp
    d_weft = ((v - i - 0.5)[:, None] - weft_wander[i, :]) / half_weft
    c_warp = np.sqrt(np.clip(1 - d_warp**2, 0, None))  # elliptical cross-section
    c_weft = np.sqrt(np.clip(1 - d_weft**2, 0, None))
    in_warp, in_weft = np.abs(d_warp) < 1, np.abs(d_weft) < 1

    # Twist ridges: a helix on each yarn, period ~0.45 spacing (whole periods fit the image).
    tan_t = math.tan(math.radians(look.twist_angle))
    per_v = n_weft / round(n_weft / 0.45)
    per_u = n_warp / round(n_warp / 0.45)
    ridge_warp = np.cos(2 * np.pi * (v[:, None] - tan_t * d_warp * half_warp) / per_v)
    ridge_weft = np.cos(2 * np.pi * (u[None, :] + tan_t * d_weft * half_weft) / per_u)

    a = float(look.undulation)
    surf_warp = np.where(in_warp, a * z_warp + c_warp * (1 + 0.04 * ridge_warp), -np.inf)
    surf_weft = np.where(in_weft, a * z_weft + c_weft * (1 + 0.04 * ridge_weft), -np.inf)
    floor = -a - 0.35
    top = np.maximum(np.maximum(surf_warp, surf_weft), floor)
    warp_top = in_warp & (surf_warp >= surf_weft)
    weft_top = in_weft & ~warp_top
    layer = np.where(warp_top, 1, np.where(weft_top, 2, 0)).astype(np.int8)
    height = (top - floor) / (a + 1.04 - floor)
    height = _blur_periodic(np.clip(height, 0, 1), 0.6)  # anti-alias the yarn edges
    height = np.clip(height, 0.0, 1.0)
    rows, cols = np.arange(h)[:, None], np.arange(w)[None, :]
    return _Surface(
        height=height, layer=layer, warp_top=warp_top,
        cross=np.where(warp_top, c_warp, np.where(weft_top, c_weft, 0.0)),
        ridge=np.where(warp_top, ridge_warp, ridge_weft),
        bright=np.where(warp_top, warp_bright[j[None, :], rows].reshape(h, w),
                        weft_bright[i[:, None], cols].reshape(h, w)),
        flen=np.where(warp_top, warp_len[ii, jj], weft_len[ii, jj]),
        pitch=(py, px))


def _alpha(rng, s: _Surface, look: YarnLook) -> np.ndarray:
    """α: diffuse sky on the cylindrical section, occlusion by the neighbours, fibres, yarn
    colour; mean 1, kept under the 16-bit PNG's range."""
    (h, w), (py, px) = s.height.shape, s.pitch
    sky = 0.35 + 0.65 * s.cross**0.7  # (1 + n_z)/2-like fall-off towards the yarn edges
    occlusion = np.exp(-3.0 * np.clip(_blur_periodic(s.height, 0.35 * (px + py)) - s.height, 0,
                                      None))
    twist = math.radians(look.twist_angle)
    fib_warp = _periodic_noise(rng, (h, w), 0.55 * py, 0.6, math.pi / 2 - twist)
    fib_weft = _periodic_noise(rng, (h, w), 0.55 * px, 0.6, -twist)
    grain = np.where(s.warp_top, fib_warp, fib_weft)
    anisotropy = look.anisotropy
    system = np.where(s.warp_top, 1 + 0.5 * anisotropy, 1 - 0.5 * anisotropy)
    yarn_alpha = (sky * s.bright * system * (1 + look.fibre_noise * grain)
                  * (1 + 0.05 * s.ridge))
    alpha = np.where(s.layer > 0, yarn_alpha, 0.12) * occlusion
    alpha = _blur_periodic(alpha, 0.5)
    alpha = np.clip(alpha / alpha.mean(), 0.0, None)
    if alpha.max() >= ALPHA_PNG_SCALE:
        alpha = np.minimum(alpha, ALPHA_PNG_SCALE * (1 - 1e-6))
    return alpha
