"""Yarn-level fabric swatches: woven (plain, twill, satin) and jersey-knit cloth as fibre curves.

Every yarn is a ply of twisted strands and every strand a bundle of fibres, each fibre a Mitsuba
``bsplinecurve`` (a smooth tube along cubic B-spline control points, each with its radius).  A
woven yarn's centreline undulates over and under the crossing yarns as the weave's interlacing
matrix (:func:`showroom.assets.weaves.weave_matrix`) says, by a cosine profile between crossing
centres; a jersey course follows the parametric loop of a plain weft knit

    x(t) = w·(t/2π + a·sin 2t),  y(t) = −h·cos t,  z(t) = −d·cos 2t,

one loop per 2π, successive courses ``h·course_overlap`` apart so that each loop's head passes
behind the legs of the loop above (a parametric jersey loop as in Kaldor, James & Marschner 2008,
"Simulating knitted cloth at the yarn level", Fig. 2).  The cloth lies on a backing plane and is
seen from straight above through an orthographic camera, lit like a flatbed scanner (a uniform
hemisphere: ``scanner``) or like a showroom (a key light at 45° from the normal with a weak
uniform fill: ``showroom``).

**The bounce stack.**  Where every fibre and the backing carry the same dye ``R(λ)`` (times a
neutral fibre albedo ``a_f``) and every light the same spectrum ``E(λ)``, a light path that met
the dye ``n`` times carries ``E(λ)·R(λ)^n``: a pixel is ``E(λ)·P_p(R(λ))`` with ``P_p`` a
polynomial of degree ≤ ``depth`` whose coefficients (the light after exactly ``n`` dye
interactions) do not depend on λ.  With Russian roulette off and the same seed, the path tracer
draws the same paths whatever the (uniform) albedo ``r``, so each *sample* is that polynomial in
``r``: :func:`render_stack` renders the geometry at ``depth + 1`` uniform albedos ``r_k`` (the
Chebyshev nodes of [0, 1]) in a flat spectrum, and for any dye :meth:`BounceStack.xyz` is the
exact Lagrange interpolation ``Σ_k P_p(r_k)·∫E·cmf·L_k(R(λ))dλ`` — every dye from one set of
renders, pixel-aligned, with the same noise.  A white rough-specular lobe (``specular`` > 0,
mixed by ``blendbsdf``) keeps the premise (its interactions carry ``r^0``), so the lit case can
have a sheen.  ``tests/test_yarn.py`` checks the interpolation against an off-node render and
against a direct spectral render of a dye.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from ..colour.cie import observer_name
from ..errors import InputError
from ..render.mitsuba.render import load_scene, look_at, render_xyz, xyz_film_dict
from ..render.mitsuba.spectra import (
    MITSUBA_RANGE,
    emitter_samples,
    extend_to_range,
    illuminant_dict,
    reflectance_dict,
    trapezoid,
)
from ..render.mitsuba.variants import select_variant
from .weave_patterns import weave_matrix

__all__ = [
    "FABRICS",
    "LIGHTINGS",
    "YarnModel",
    "DEFAULT_MODEL",
    "Swatch",
    "UNTUNED_MODEL",
    "yarn_centrelines",
    "fabric_fibres",
    "write_curves",
    "swatch_dict",
    "chebyshev_nodes",
    "lagrange_basis",
    "BounceStack",
    "render_stack",
    "render_direct",
    "dye_weights",
    "default_cache_dir",
]

FABRICS = ("plain", "twill", "satin", "jersey")
# The weave matrices (1 = warp over weft) of the woven fabrics; jersey is knitted.
WOVEN = {"plain": "plain", "twill": "twill:2/2", "satin": "satin:5/2"}
LIGHTINGS = ("scanner", "showroom")
# Showroom lighting: a key light 45° from the normal and a uniform fill, as shares of a white
# diffuser's luminance facing up (key + fill = 1).
KEY_ANGLE_DEG = 45.0
KEY_AZIMUTH_DEG = 30.0
FILL_SHARE = 0.2


@dataclass(frozen=True)
class YarnModel:
    """The physical parameters of the yarn model (lengths in yarn pitches: the distance between
    neighbouring parallel yarns, or a knit's stitch width).

    ``yarn_radius`` of a yarn; ``plies`` twisted strands of ``fibres`` fibres each, filling the
    ply's cross-section with ``packing`` (the fibre area fraction, so fibre radius
    ``r_ply·sqrt(packing/fibres)``); ``twist`` turns of the plies about the yarn per pitch and
    ``fibre_twist`` turns of the fibres about their ply (opposite hand, as in a plied yarn);
    ``crimp`` the weave's undulation amplitude as a share of the yarn radius; ``flatten`` the
    yarn's cross-section aspect (height/width) where it is pressed in the cloth; ``wander`` the
    fibres' random radial displacement as a share of the ply radius (hairiness); ``albedo_spread``
    the fibre-to-fibre neutral albedo variation (fibres fall in ``ALBEDO_CLASSES`` classes of
    albedo ``1 − spread·u``, ``u`` in [0, 1]); ``specular`` the weight of a white rough-specular
    lobe of roughness ``roughness`` (0: matte fibres); ``backing_gap`` the gap between the
    lowest yarn and the backing; ``depth`` the dye interactions a path may have (the stack
    holds ``depth + 1`` renders).
    """
    yarn_radius: float = 0.4
    plies: int = 3
    fibres: int = 7
    packing: float = 0.6
    twist: float = 0.8
    fibre_twist: float = 1.6
    crimp: float = 0.8
    flatten: float = 0.6
    wander: float = 0.15
    albedo_spread: float = 0.0
    specular: float = 0.08
    roughness: float = 0.3
    backing_gap: float = 0.3
    depth: int = 6

    def __post_init__(self):
        checks = [
            (0.1 <= self.yarn_radius <= 0.6, "yarn_radius must lie in 0.1–0.6 pitches"),
            (1 <= self.plies <= 6, "plies must be 1–6"),
            (1 <= self.fibres <= 64, "fibres must be 1–64 per ply"),
            (0.05 <= self.packing <= 0.9, "packing must lie in 0.05–0.9"),
            (0 <= self.crimp <= 1.5, "crimp must lie in 0–1.5 yarn radii"),
            (0.3 <= self.flatten <= 1.0, "flatten must lie in 0.3–1"),
            (0 <= self.wander <= 0.5, "wander must lie in 0–0.5"),
            (0 <= self.albedo_spread < 1, "albedo_spread must lie in 0–1"),
            (0 <= self.specular <= 0.5, "specular must lie in 0–0.5"),
            (0.01 <= self.roughness <= 1, "roughness must lie in 0.01–1"),
            (1 <= self.depth <= 16, "depth must be 1–16"),
        ]
        for ok, msg in checks:
            if not ok:
                raise InputError(f"yarn model: {msg}")

    def to_dict(self) -> dict:
        return asdict(self)


# Tuned toward the real textures' statistics (benchmarks/bench_yarn.py --tune: W_Y, the channel
# slopes and the spread of m of the shoe knit and the wicker) from the first guess UNTUNED_MODEL:
# faster twist, thinner yarns over a deeper backing, uniform fibres and a stronger sheen.
DEFAULT_MODEL = YarnModel()
UNTUNED_MODEL = YarnModel(yarn_radius=0.48, twist=0.4, fibre_twist=0.8, albedo_spread=0.3,
                          specular=0.04, backing_gap=0.15)
ALBEDO_CLASSES = 3
# Control points per yarn pitch along a fibre: a fibre turns about its ply fibre_twist times per
# pitch and about the yarn twist times; 16 points per pitch keep ≥ 8 per turn.
POINTS_PER_PITCH = 16
# Bumped whenever the generated geometry changes, so that cached curves and stacks are redone.
GEOMETRY_VERSION = 2


@dataclass(frozen=True)
class Swatch:
    """One rendered swatch: ``fabric`` (of :data:`FABRICS`) under ``lighting`` (of
    :data:`LIGHTINGS`), a ``size`` × ``size`` picture at ``spp`` samples per pixel, of the yarn
    ``model``, covering ``[−half, half]²`` pitches, its fibres placed by ``seed``."""
    fabric: str
    lighting: str
    size: int = 64
    spp: int = 64
    model: YarnModel = DEFAULT_MODEL
    half: float = 3.0
    seed: int = 0


# --- geometry -----------------------------------------------------------------------------------


def _frames(c: np.ndarray):
    """Unit tangents and a parallel-transported normal/binormal along a polyline ``(n, 3)``
    (Bishop frames: no twist of their own, so the yarn's twist is only the one asked for)."""
    t = np.gradient(c, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    ref = np.array([0.0, 0.0, 1.0]) if abs(t[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    n = np.empty_like(c)
    n0 = ref - t[0] * (ref @ t[0])
    n[0] = n0 / np.linalg.norm(n0)
    for i in range(1, len(c)):
        v = n[i - 1] - t[i] * (n[i - 1] @ t[i])
        n[i] = v / np.linalg.norm(v)
    b = np.cross(t, n)
    return t, n, b


def _sunflower(k: int, rng) -> np.ndarray:
    """``k`` points evenly spread over the unit disk (Vogel's sunflower spiral), radius ≤ 1."""
    i = np.arange(k) + 0.5
    rad = np.sqrt(i / k)
    ang = i * math.pi * (3 - math.sqrt(5)) + rng.uniform(0, 2 * math.pi)
    return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)


def _yarn_fibres(centre: np.ndarray, s: np.ndarray, model: YarnModel, rng, up=None):
    """Fibre control points ``[(n, 4) x y z radius]`` of one yarn along ``centre`` ``(n, 3)``
    at arc length ``s`` (pitches); ``up`` the direction the yarn's cross-section is flattened in
    (the cloth's normal, None: round)."""
    _, n, b = _frames(centre)
    if up is not None:  # turn the frame so that b is as close to 'up' as it can be
        u = np.asarray(up, dtype=np.float64)
        ang = np.arctan2(n @ u, b @ u)
        cs, sn = np.cos(ang)[:, None], np.sin(ang)[:, None]
        n, b = cs * n - sn * b, sn * n + cs * b
    ry = model.yarn_radius
    plies = model.plies
    r_ply = ry if plies == 1 else ry / (1 + 1 / math.sin(math.pi / plies)) if plies > 2 else ry / 2
    ply_orbit = 0.0 if plies == 1 else ry - r_ply
    r_f = r_ply * math.sqrt(model.packing / model.fibres)
    squash = model.flatten if up is not None else 1.0
    out = []
    for p in range(plies):
        theta = 2 * math.pi * (model.twist * s + p / plies)
        spots = _sunflower(model.fibres, rng) * max(r_ply - r_f, 0.0)
        for f in range(model.fibres):
            rho0 = np.hypot(*spots[f])
            phi0 = math.atan2(spots[f][1], spots[f][0])
            rho = rho0 * (1 + model.wander * np.cumsum(rng.normal(0, 0.08, len(s))).clip(-2, 2))
            rho = np.clip(rho, 0.0, r_ply * (1 + model.wander))
            phi = phi0 + theta - 2 * math.pi * model.fibre_twist * s
            ox = ply_orbit * np.cos(theta) + rho * np.cos(phi)
            oy = ply_orbit * np.sin(theta) + rho * np.sin(phi)
            pts = centre + ox[:, None] * n + (squash * oy)[:, None] * b
            out.append(np.c_[pts, np.full(len(s), r_f)])
    return out


def _crossing_profile(states: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Height in [−1, 1] along a yarn that is over (1) or under (0) at crossings 0, 1, …;
    ``t`` in crossing units (crossing k at t = k), cosine between crossing centres."""
    z = np.where(states > 0, 1.0, -1.0)
    k = np.floor(t).astype(int)
    f = t - k
    a, b = z[k % len(z)], z[(k + 1) % len(z)]
    w = 0.5 - 0.5 * np.cos(math.pi * f)
    return a + (b - a) * w


def _woven(fabric: str, model: YarnModel, half: float, rng):
    """Centrelines ``[(kind, index, points (n, 3), arc length (n,))]`` of the warp ends (along y
    at x = index) and weft picks (along x at y = index), and the backing height."""
    m = weave_matrix(WOVEN[fabric])  # (R picks, C ends), 1 = warp over weft
    rows, cols = m.shape
    reach = half + 2.0
    n_lo, n_hi = -int(math.ceil(reach)), int(math.ceil(reach))
    s = np.arange(n_lo * POINTS_PER_PITCH, n_hi * POINTS_PER_PITCH + 1) / POINTS_PER_PITCH
    amp = model.crimp * model.yarn_radius * model.flatten
    lines = []
    for j in range(n_lo, n_hi + 1):  # warp ends along y at x = j
        states = np.array([m[i % rows, j % cols] for i in range(n_lo - 1, n_hi + 2)])
        z = amp * _crossing_profile(states, s - (n_lo - 1))
        x = j + 0.04 * np.cumsum(rng.normal(0, 0.05, len(s)))
        lines.append(("warp", j, np.c_[x, s, z], s))
    for i in range(n_lo, n_hi + 1):  # weft picks along x at y = i
        states = np.array([1 - m[i % rows, j % cols] for j in range(n_lo - 1, n_hi + 2)])
        z = amp * _crossing_profile(states, s - (n_lo - 1))
        y = i + 0.04 * np.cumsum(rng.normal(0, 0.05, len(s)))
        lines.append(("weft", i, np.c_[s, y, z], s))
    floor = -(amp + model.yarn_radius * model.flatten + model.backing_gap)
    return lines, floor


# Jersey loop shape (stitch width units): the legs' lean a, the loop height h (half of the
# loop's extent up the wale), the loop's depth d, and the course spacing as a share of 2h.
JERSEY_LEAN = 0.25
JERSEY_HEIGHT = 0.8
JERSEY_DEPTH = 1.0
JERSEY_COURSE = 0.55
# The stitch width in yarn pitches (a knitting yarn's diameter is about a third of it).
JERSEY_WIDTH = 2.6


def _jersey(model: YarnModel, half: float, rng):
    """Centrelines of the courses (see :func:`_woven`) and the backing height."""
    w = JERSEY_WIDTH
    reach = half + 2.0 * w
    spacing = 2 * JERSEY_HEIGHT * JERSEY_COURSE * w
    n_loops = int(math.ceil(2 * reach / w)) + 1
    per_loop = int(POINTS_PER_PITCH * w * 2.5)
    t = np.arange(n_loops * per_loop + 1) * (2 * math.pi / per_loop)
    depth = JERSEY_DEPTH * model.yarn_radius
    lines = []
    n_courses = int(math.ceil(reach / spacing)) + 1
    for k in range(-n_courses, n_courses + 1):
        x = w * (t / (2 * math.pi) + JERSEY_LEAN * np.sin(2 * t)) - reach
        y = -JERSEY_HEIGHT * w * np.cos(t) + k * spacing
        z = -depth * np.cos(2 * t)
        c = np.c_[x, y, z]
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))]
        lines.append(("course", k, c, s))
    floor = -(depth + model.yarn_radius + model.backing_gap)
    return lines, floor


def yarn_centrelines(fabric: str, model: YarnModel = DEFAULT_MODEL, half: float = 3.0,
                     seed: int = 0):
    """The yarns' centrelines ``[(kind, index, points (n, 3), arc length (n,))]`` (kind
    ``warp``, ``weft`` or ``course``) and the backing height."""
    if fabric not in FABRICS:
        raise InputError(f"unknown yarn fabric {fabric!r}; choose one of: {', '.join(FABRICS)}")
    rng = np.random.default_rng(np.random.PCG64(seed))
    if fabric == "jersey":
        return _jersey(model, half, rng)
    return _woven(fabric, model, half, rng)


def fabric_fibres(fabric: str, model: YarnModel = DEFAULT_MODEL, half: float = 3.0,
                  seed: int = 0):
    """The fibres of a swatch that covers ``[−half, half]²`` pitches (with a margin), and the
    height of its backing: ``(fibres, floor)`` with ``fibres`` a list of ``(n, 4)`` control-point
    arrays (x, y, z, radius; cloth in the xy-plane, its face towards +z)."""
    lines, floor = yarn_centrelines(fabric, model, half, seed)
    rng = np.random.default_rng(np.random.PCG64([seed, 1]))
    up = None if fabric == "jersey" else (0, 0, 1)
    fibres = []
    for _, _, c, s in lines:
        fibres += _yarn_fibres(c, s, model, rng, up=up)
    return fibres, floor


def write_curves(path: Path, fibres) -> None:
    """A Mitsuba curve file: one control point ``x y z radius`` a line, a blank line between
    curves (src/shapes/bsplinecurve.cpp's format)."""
    lines = []
    for f in fibres:
        lines.append("\n".join(f"{x:.6g} {y:.6g} {z:.6g} {r:.6g}" for x, y, z, r in f))
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text("\n\n".join(lines) + "\n")
    os.replace(tmp, path)


# --- Mitsuba scene ------------------------------------------------------------------------------


def default_cache_dir() -> Path:
    """Where curve files and stacks are kept: ``$SHOWROOM_YARN_CACHE``, else
    ``$XDG_CACHE_HOME/showroom/yarn`` (``~/.cache/showroom/yarn``)."""
    env = os.environ.get("SHOWROOM_YARN_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "showroom" / "yarn"


def _geometry_key(fabric, model, half, seed) -> str:
    text = json.dumps({"fabric": fabric, "model": model.to_dict(), "half": half, "seed": seed,
                       "version": GEOMETRY_VERSION}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def curve_files(fabric, model, half, seed, cache: Path) -> tuple[list[Path], float]:
    """Curve files, one per fibre-albedo class (written once, then reused), and the backing
    height."""
    key = _geometry_key(fabric, model, half, seed)
    folder = cache / f"curves-{fabric}-{key}"
    meta = folder / "floor.json"
    classes = ALBEDO_CLASSES if model.albedo_spread > 0 else 1
    paths = [folder / f"fibres{k}.txt" for k in range(classes)]
    if meta.exists() and all(p.exists() for p in paths):
        return paths, float(json.loads(meta.read_text())["floor"])
    fibres, floor = fabric_fibres(fabric, model, half, seed)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(np.random.PCG64([seed, 7]))
    cls = rng.integers(0, classes, len(fibres))
    for k, p in enumerate(paths):
        write_curves(p, [f for f, c in zip(fibres, cls) if c == k])
    meta.write_text(json.dumps({"floor": floor, "fibres": len(fibres)}))
    return paths, floor


def class_albedos(model: YarnModel) -> np.ndarray:
    """The neutral albedo of each fibre class: ``1 − spread·u`` for u evenly in [0, 1]."""
    if model.albedo_spread <= 0:
        return np.ones(1)
    return 1.0 - model.albedo_spread * np.linspace(0.0, 1.0, ALBEDO_CLASSES)


def _fibre_bsdf(reflectance, model: YarnModel):
    diffuse = {"type": "diffuse", "reflectance": reflectance}
    if model.specular <= 0:
        return diffuse
    return {"type": "blendbsdf", "weight": float(model.specular), "bsdf_0": diffuse,
            "bsdf_1": {"type": "roughconductor", "material": "none", "distribution": "ggx",
                       "alpha": float(model.roughness)}}


def _scale_spectrum(spec: dict, k: float) -> dict:
    if spec["type"] == "uniform":
        return {"type": "uniform", "value": spec["value"] * k}
    values = [float(v) * k for v in str(spec["values"]).split(",")]
    return {**spec, "values": ", ".join(f"{v:.8g}" for v in values)}


def swatch_dict(swatch: Swatch, *, reflectance=None, illuminant=None,
                cache: Path | None = None) -> dict:
    """A Mitsuba scene dict of the swatch: ``reflectance`` a Mitsuba spectrum dict of the dye
    (default uniform 1), ``illuminant`` the lights' spectrum as a dict at luminance weight 1
    (default uniform 1).  Russian roulette is off so that paths do not depend on the albedo."""
    fabric, lighting, size, spp = swatch.fabric, swatch.lighting, swatch.size, swatch.spp
    model, half, seed = swatch.model, swatch.half, swatch.seed
    if lighting not in LIGHTINGS:
        raise InputError(f"unknown lighting {lighting!r}; choose one of: {', '.join(LIGHTINGS)}")
    cache = default_cache_dir() if cache is None else Path(cache)
    refl = reflectance if reflectance is not None else {"type": "uniform", "value": 1.0}
    ill = illuminant if illuminant is not None else {"type": "uniform", "value": 1.0}
    paths, floor = curve_files(fabric, model, half, seed, cache)
    cam = look_at((0, 0, 20), (0, 0, 0), (0, 1, 0)) @ np.diag([half, half, 1.0, 1.0])
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": model.depth + 1,
                       "rr_depth": model.depth + 2},
        "sensor": {"type": "orthographic", "to_world": cam,
                   "film": xyz_film_dict(size, size),
                   "sampler": {"type": "multijitter", "sample_count": int(spp)}},
        "backing": {"type": "rectangle",
                    "to_world": np.array([[40, 0, 0, 0], [0, 40, 0, 0], [0, 0, 1, floor],
                                          [0, 0, 0, 1]], dtype=np.float64),
                    "bsdf": _fibre_bsdf(refl, replace(model, specular=0.0))},
    }
    for k, (p, a) in enumerate(zip(paths, class_albedos(model))):
        d[f"fibres{k}"] = {"type": "bsplinecurve", "filename": str(p),
                           "bsdf": _fibre_bsdf(_scale_spectrum(refl, a), model)}
    if lighting == "scanner":
        d["fill"] = {"type": "constant", "radiance": _scale_spectrum(ill, 1 / math.pi)}
    else:
        th, az = math.radians(KEY_ANGLE_DEG), math.radians(KEY_AZIMUTH_DEG)
        direction = [-math.sin(th) * math.cos(az), -math.sin(th) * math.sin(az), -math.cos(th)]
        d["key"] = {"type": "directional", "direction": direction,
                    "irradiance": _scale_spectrum(ill, (1 - FILL_SHARE) / math.cos(th))}
        d["fill"] = {"type": "constant", "radiance": _scale_spectrum(ill, FILL_SHARE / math.pi)}
    return d


# --- the bounce stack ---------------------------------------------------------------------------


def chebyshev_nodes(k: int) -> np.ndarray:
    """The ``k`` Chebyshev nodes of the first kind mapped to [0, 1], increasing."""
    i = np.arange(k)
    return np.sort(0.5 - 0.5 * np.cos((2 * i + 1) * math.pi / (2 * k)))


def lagrange_basis(nodes: np.ndarray, x) -> np.ndarray:
    """``L_k(x)`` ``(..., K)``: the Lagrange basis polynomials of ``nodes`` at ``x``."""
    x = np.asarray(x, dtype=np.float64)[..., None]
    nodes = np.asarray(nodes, dtype=np.float64)
    out = np.ones(x.shape[:-1] + (len(nodes),))
    for j, xj in enumerate(nodes):
        others = np.delete(nodes, j)
        out[..., j] = np.prod((x - others) / (xj - others), axis=-1)
    return out


def _grid_1nm():

    lo, hi = MITSUBA_RANGE
    return np.arange(lo, hi + 0.5, 1.0)


def dye_weights(nodes, reflectance, illuminant="D65", observer=2) -> np.ndarray:
    """``(K, 3)``: ``∫E(λ)·cmf(λ)·L_k(R(λ))dλ / ∫ȳ dλ`` on the 1 nm grid with linear
    interpolation and end values held, as the specfilm sees spectra (``reflectance`` a
    :class:`showroom.model.Spectrum` or ``(wavelengths, values)``; ``illuminant`` a CIE
    name, at luminance weight 1)."""
    import colour


    grid = _grid_1nm()
    w, v = (reflectance.wavelengths, reflectance.values) if hasattr(reflectance, "values") \
        else reflectance
    w, v = extend_to_range(np.asarray(w, float), np.asarray(v, float))
    r = np.interp(grid, w, v)
    ew, ev = extend_to_range(*emitter_samples(illuminant))
    e = np.interp(grid, ew, ev)
    cmfs = colour.MSDS_CMFS[observer_name(observer)]
    cmf = np.stack([np.interp(grid, cmfs.wavelengths, cmfs.values[:, k], left=0, right=0)
                    for k in range(3)], axis=1)
    norm = trapezoid(cmf[:, 1], grid)
    basis = lagrange_basis(nodes, r)  # (λ, K)
    return np.stack([trapezoid((e * basis[:, k])[:, None] * cmf, grid, axis=0) / norm
                     for k in range(len(nodes))])


@dataclass
class BounceStack:
    """The renders ``P_p(r_k)`` ``(K, H, W)`` of one swatch at the uniform albedos ``nodes``
    (two halves of the samples, ``halves`` ``(2, K, H, W)``, whose mean is ``images``), with
    what made them."""
    nodes: np.ndarray
    halves: np.ndarray
    meta: dict

    @property
    def images(self) -> np.ndarray:
        return self.halves.mean(axis=0)

    def xyz(self, reflectance, illuminant="D65", half: int | None = None) -> np.ndarray:
        """The swatch dyed ``reflectance`` under ``illuminant``: XYZ ``(H, W, 3)``, white = 1
        (``half`` 0 or 1: from that half of the samples only)."""
        w = dye_weights(self.nodes, reflectance, illuminant)
        imgs = self.images if half is None else self.halves[half]
        return np.einsum("khw,kc->hwc", imgs, w)

    def bounce_shares(self) -> np.ndarray:
        """Share of a white (r = 1) swatch's mean luminance after exactly n = 0…K−1 dye
        interactions (the polynomial's coefficients of the mean image)."""
        mean = self.images.reshape(len(self.nodes), -1).mean(axis=1)
        coeffs = np.linalg.solve(np.vander(self.nodes, increasing=True), mean)
        return coeffs / coeffs.sum()


def _stack_key(swatch: Swatch, variant) -> str:
    text = json.dumps({"fabric": swatch.fabric, "lighting": swatch.lighting,
                       "size": int(swatch.size), "spp": int(swatch.spp),
                       "model": swatch.model.to_dict(), "half": swatch.half, "seed": swatch.seed,
                       "variant": variant, "version": GEOMETRY_VERSION}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def render_stack(swatch: Swatch, *, variant: str | None = None, cache: Path | None = None,
                 use_cache: bool = True, on_render=None) -> BounceStack:
    """Render (or load from the cache) the bounce stack of a swatch: ``depth + 1`` renders at
    Chebyshev albedos, each in two halves of ``spp // 2`` samples with seeds ``2·seed`` and
    ``2·seed + 1`` (the halves measure the noise).  ``on_render(label, seconds)`` is called
    after each render."""
    import time


    fabric, lighting, size, spp = swatch.fabric, swatch.lighting, swatch.size, swatch.spp
    model, half, seed = swatch.model, swatch.half, swatch.seed
    if int(spp) < 2:
        raise InputError("the bounce stack needs at least 2 samples per pixel (two halves)")
    variant = select_variant(variant)
    cache = default_cache_dir() if cache is None else Path(cache)
    nodes = chebyshev_nodes(model.depth + 1)
    key = _stack_key(swatch, variant)
    path = cache / f"stack-{fabric}-{lighting}-{size}-{key}.npz"
    if use_cache and path.exists():
        with np.load(path) as z:
            return BounceStack(z["nodes"], z["halves"], json.loads(str(z["meta"])))
    halves = np.zeros((2, len(nodes), int(size), int(size)))
    seconds = 0.0
    for k, r in enumerate(nodes):
        d = swatch_dict(replace(swatch, spp=spp // 2),
                        reflectance={"type": "uniform", "value": float(r)}, cache=cache)
        scene = load_scene(d, variant)
        for h in range(2):
            t0 = time.perf_counter()
            xyz = render_xyz(scene, spp // 2, seed=2 * seed + h, progress=False)
            dt = time.perf_counter() - t0
            seconds += dt
            halves[h, k] = xyz[..., 1]
            if on_render is not None:
                on_render(f"{fabric} {lighting} r={r:.3f} half {h}", dt)
    meta = {"fabric": fabric, "lighting": lighting, "size": int(size), "spp": int(spp),
            "model": model.to_dict(), "half": half, "seed": seed, "variant": variant,
            "render_seconds": seconds, "renders": 2 * len(nodes)}
    stack = BounceStack(nodes, halves, meta)
    if use_cache:
        cache.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.partial.npz")
        np.savez_compressed(tmp, nodes=nodes, halves=halves, meta=json.dumps(meta))
        os.replace(tmp, path)
    return stack


def render_direct(swatch: Swatch, reflectance, illuminant="D65", *, render_seed: int = 0,
                  variant: str | None = None, cache: Path | None = None) -> np.ndarray:
    """One ordinary spectral render of the swatch in a dye (the check of the stack): XYZ
    ``(H, W, 3)``, a white diffuser facing up at Y = 1."""
    select_variant(variant)
    if isinstance(reflectance, (int, float)):
        refl = {"type": "uniform", "value": float(reflectance)}
    else:
        refl = reflectance_dict(reflectance.wavelengths, reflectance.values)
    ill = illuminant_dict(illuminant, 1.0) if isinstance(illuminant, str) else illuminant
    d = swatch_dict(swatch, reflectance=refl, illuminant=ill, cache=cache)
    return render_xyz(d, swatch.spp, seed=render_seed, progress=False, variant=variant)
