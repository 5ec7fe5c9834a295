"""The metamer mismatch region: where a colour known only by its coordinates can go under
another light.

A colour given as XYZ (or CIELAB, hex) under illuminant 1 is the colour of every reflectance
``r(λ) ∈ [0, 1]`` with ``A₁ r = XYZ₁`` (its metamers).  Under illuminant 2 those metamers take the
colours ``{A₂ r}``: a convex body, the *metamer mismatch region* (Logvinenko, Funt & Godau 2014,
"Metamer mismatching", IEEE Trans. Image Process. 23(1) 34-43).  Its boundary is found by linear
programming: for each direction ``d``, ``max dᵀA₂r`` subject to ``A₁r = XYZ₁``, ``0 ≤ r ≤ 1``
gives the support point in ``d`` (the optimal ``r`` is the bang-bang reflectance of their
theory, 0 or 1 at almost every wavelength).  A prediction of the colour under illuminant 2 (a 3×3
relight, a CAT, a recovered smooth spectrum) lies inside the region exactly when some reflectance
has both colours: a second LP, which :func:`inside` solves.

Every reflectance in [0, 1] includes spiky, square-wave ones no dye makes; the *natural* region
adds linear bounds on the reflectance's slope and curvature per 5 nm step, the largest found
among the 24 ColorChecker and the 99 CIE 224:2017 samples (colour-science's tables,
:func:`natural_bounds`): still an LP, and the spread a real surface of that colour can show.
Both are reported: the first is the hard limit (outside it no reflectance at all gives that
colour), the second the practical one.

Spectra are taken on 380-780 nm at 5 nm; ``A_k = x̄ S_k / Σ ȳ S_k`` (the white at Y = 1), the
convention of :mod:`showroom.synthesis.spectral`.  Colour differences are CIEDE2000 relative to
illuminant 2's white.  :func:`mismatch_extent` is what the cross-validation and the reports use.
"""

from __future__ import annotations

import functools

import numpy as np

from ..colour.cie import observer_name
from ..colour.science import colour_science
from ..errors import InputError
from .spectral import training_spectra
from .upsampling import upsample_XYZ

__all__ = ["WAVELENGTHS", "DIRECTIONS", "mismatch_region", "mismatch_extent", "inside",
           "smooth_prediction", "natural_bounds", "mismatch_bound"]

WAVELENGTHS = np.arange(380.0, 781.0, 5.0)
# Support directions (a Fibonacci sphere): enough that the largest ΔE00 of the sampled boundary
# is within a few per cent of the body's.
DIRECTIONS = 128
# A prediction within this (L∞, XYZ with the white at Y = 1) of a metamer's colour is inside.
INSIDE_TOLERANCE = 2e-4


def _observer(observer) -> str:
    return observer_name(observer)


def _sd(illuminant):
    colour = colour_science()
    if isinstance(illuminant, str):
        key = {k.lower(): k for k in colour.SDS_ILLUMINANTS}.get(illuminant.strip().lower())
        if key is None:
            raise InputError(f"unknown illuminant {illuminant!r}; choose a CIE name such as "
                             "D65, A, D50, FL11")
        return colour.SDS_ILLUMINANTS[key], key
    return illuminant, getattr(illuminant, "name", "illuminant")


@functools.lru_cache(maxsize=64)
def _weights_named(illuminant: str, observer: str) -> np.ndarray:
    return _weights(_sd(illuminant)[0], observer)


def _weights(sd, observer: str) -> np.ndarray:
    """``A (3, W)``: XYZ of a reflectance on :data:`WAVELENGTHS` under ``sd``, white Y = 1."""
    colour = colour_science()
    cmfs = colour.MSDS_CMFS[observer]
    wl = WAVELENGTHS
    cmf = np.stack([np.interp(wl, cmfs.wavelengths, cmfs.values[:, j]) for j in range(3)])
    s = np.interp(wl, sd.wavelengths, sd.values)
    A = cmf * s
    return A / A[1].sum()


def _A(illuminant, observer):
    obs = _observer(observer)
    if isinstance(illuminant, str):
        return _weights_named(_sd(illuminant)[1], obs), _sd(illuminant)[1]
    return _weights(illuminant, obs), _sd(illuminant)[1]


def _fibonacci(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5 ** 0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)


@functools.lru_cache(maxsize=1)
def natural_bounds() -> tuple[float, float]:
    """``(slope, curvature)``: the largest ``|Δr|`` and ``|Δ²r|`` per 5 nm step over
    380-780 nm among the ColorChecker (Ohta) and CIE 224:2017 reflectances."""
    d1 = d2 = 0.0
    for name in ("colorchecker", "cie2017"):
        for sd in training_spectra(name):
            r = np.interp(WAVELENGTHS, sd.wavelengths, sd.values)
            d1 = max(d1, float(np.abs(np.diff(r)).max()))
            d2 = max(d2, float(np.abs(np.diff(r, 2)).max()))
    return d1, d2


def _smoothness_rows(natural: bool):
    """``(A_ub, b_ub)`` of the natural region's slope and curvature bounds (None: all)."""
    if not natural:
        return None, None
    W = len(WAVELENGTHS)
    d1, d2 = natural_bounds()
    D1 = np.diff(np.eye(W), axis=0)
    D2 = np.diff(np.eye(W), 2, axis=0)
    A = np.vstack([D1, -D1, D2, -D2])
    b = np.concatenate([np.full(2 * len(D1), d1), np.full(2 * len(D2), d2)])
    return A, b


def _check_xyz(xyz) -> np.ndarray:
    v = np.asarray(xyz, dtype=np.float64).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.any(v < 0) or v[1] > 1.0 + 1e-9:
        raise InputError(f"XYZ {np.asarray(xyz).tolist()}: expected three finite non-negative "
                         "numbers with 0 <= Y <= 1 (the white at Y = 1)")
    return v


def mismatch_region(xyz_under_1, illuminant_1="D65", illuminant_2="A", observer="10",
                    directions: int = DIRECTIONS, natural: bool = False):
    """Support points ``(K, 3)`` (XYZ under illuminant 2, white Y = 1) of the metamer mismatch
    region of ``xyz_under_1`` and the reflectances ``(K, W)`` that reach them.

    With ``natural``, only reflectances within :func:`natural_bounds` count.  Raises
    :class:`InputError` where no such reflectance has that colour under illuminant 1 (a colour
    outside the object-colour solid)."""
    from scipy.optimize import linprog

    xyz1 = _check_xyz(xyz_under_1)
    A1, name1 = _A(illuminant_1, observer)
    A2, _ = _A(illuminant_2, observer)
    W = A1.shape[1]
    A_ub, b_ub = _smoothness_rows(natural)
    points, refl = [], []
    for d in _fibonacci(int(directions)):
        res = linprog(-(d @ A2), A_ub=A_ub, b_ub=b_ub, A_eq=A1, b_eq=xyz1, bounds=(0.0, 1.0),
                      method="highs")
        if res.status == 2:
            what = ("a reflectance as smooth as real surfaces' (natural_bounds)" if natural
                    else "a reflectance between 0 and 1")
            raise InputError(f"XYZ {np.round(xyz1, 5).tolist()} is no surface colour under "
                             f"{name1}: no {what} has it (outside the object-colour solid)")
        if res.status != 0:
            continue
        r = np.clip(res.x, 0.0, 1.0)
        points.append(A2 @ r)
        refl.append(r)
    if not points:
        raise InputError("the metamer mismatch region could not be computed (no LP converged)")
    assert W == len(WAVELENGTHS)
    return np.asarray(points), np.asarray(refl)


def _lab(xyz, A) -> np.ndarray:
    colour = colour_science()
    white = A.sum(axis=1)
    return colour.XYZ_to_Lab(np.asarray(xyz, dtype=np.float64), colour.XYZ_to_xy(white))


def _dE00(a, b) -> np.ndarray:
    return np.asarray(colour_science().delta_E(a, b, method="CIE 2000"), dtype=np.float64)


def smooth_prediction(xyz_under_1, illuminant_1="D65", illuminant_2="A", observer="10"):
    """XYZ under illuminant 2 of the smooth reflectance recovered from ``xyz_under_1`` (Jakob &
    Hanika 2019 through :mod:`showroom.synthesis.upsampling`), and that reflectance on
    :data:`WAVELENGTHS`."""
    colour = colour_science()
    xyz1 = _check_xyz(xyz_under_1)
    obs = _observer(observer)
    sd1 = _sd(illuminant_1)[0]
    wl, values, _ = upsample_XYZ(xyz1, colour.MSDS_CMFS[obs], sd1)
    r = np.interp(WAVELENGTHS, wl, values[0])
    A2, _ = _A(illuminant_2, observer)
    return A2 @ r, r


def inside(xyz_predicted_under_2, xyz_under_1, illuminant_1="D65", illuminant_2="A",
           observer="10", tolerance: float = INSIDE_TOLERANCE,
           natural: bool = False) -> tuple[bool, float]:
    """Whether some reflectance in [0, 1] (with ``natural``, within :func:`natural_bounds`) has
    colour ``xyz_under_1`` under illuminant 1 *and* ``xyz_predicted_under_2`` under illuminant
    2: ``(inside, slack)``, ``slack`` the smallest L∞ miss in XYZ (white Y = 1) of both
    conditions together (0 inside)."""
    from scipy.optimize import linprog

    xyz1 = _check_xyz(xyz_under_1)
    xyz2 = np.asarray(xyz_predicted_under_2, dtype=np.float64).reshape(3)
    A1, _ = _A(illuminant_1, observer)
    A2, _ = _A(illuminant_2, observer)
    W = A1.shape[1]
    A = np.vstack([A1, A2])
    b = np.concatenate([xyz1, xyz2])
    # minimise t  s.t.  -t <= A r - b <= t,  0 <= r <= 1,  t >= 0
    c = np.zeros(W + 1)
    c[-1] = 1.0
    ones = np.ones((6, 1))
    A_ub = np.vstack([np.hstack([A, -ones]), np.hstack([-A, -ones])])
    b_ub = np.concatenate([b, -b])
    S, sb = _smoothness_rows(natural)
    if S is not None:
        A_ub = np.vstack([A_ub, np.hstack([S, np.zeros((len(S), 1))])])
        b_ub = np.concatenate([b_ub, sb])
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=[(0.0, 1.0)] * W + [(0.0, None)],
                  method="highs")
    slack = float(res.fun) if res.status == 0 else float("inf")
    return bool(slack <= tolerance), slack


def _summary(pts, A2, smooth, xyz1, illuminant_1, illuminant_2, observer, predicted,
             natural) -> dict:
    lab_pts = _lab(pts, A2)
    centre = _lab(pts.mean(axis=0), A2)
    d_centre = _dE00(np.broadcast_to(centre, lab_pts.shape), lab_pts)
    d_smooth = _dE00(np.broadcast_to(smooth, lab_pts.shape), lab_pts)
    ii, jj = np.triu_indices(len(lab_pts), 1)
    diameter = float(_dE00(lab_pts[ii], lab_pts[jj]).max()) if len(ii) else 0.0
    out = {"centre_Lab": centre.tolist(),
           "max_dE00_from_centre": float(d_centre.max()),
           "max_dE00_from_smooth": float(d_smooth.max()),
           "diameter_dE00": diameter, "support_points": int(len(pts)), "predictions": {}}
    for name, xyz2 in (predicted or {}).items():
        ok, slack = inside(xyz2, xyz1, illuminant_1, illuminant_2, observer, natural=natural)
        lab = _lab(np.asarray(xyz2, dtype=np.float64), A2)
        outside = 0.0 if ok else float(_dE00(np.broadcast_to(lab, lab_pts.shape), lab_pts).min())
        out["predictions"][name] = {"inside": ok, "slack_XYZ": slack,
                                    "dE00_to_smooth": float(_dE00(lab, smooth)),
                                    "dE00_outside": outside}
    return out


def mismatch_extent(xyz_under_1, illuminant_1="D65", illuminant_2="A", observer="10",
                    predicted: dict | None = None, directions: int = DIRECTIONS) -> dict:
    """The metamer mismatch region of a colour known by its coordinates, in ΔE00 under
    illuminant 2.

    ``xyz_under_1``: XYZ under ``illuminant_1`` (white Y = 1, ``observer``); ``predicted``: name →
    XYZ under ``illuminant_2`` of routes to judge.  Returns a JSON-ready dict, for the region of
    every reflectance in [0, 1] (top level) and for the ``natural`` region (its own dict of the
    same keys, or ``{"error": …}`` where no natural reflectance has the colour):

    * ``centre_Lab`` — CIELAB of the mean of the region's support points;
    * ``smooth_Lab`` — CIELAB of the smooth (Jakob 2019) spectrum's colour, the renderer's guess;
    * ``max_dE00_from_centre``, ``max_dE00_from_smooth`` — the region's reach from each;
    * ``diameter_dE00`` — the largest ΔE00 between two support points;
    * ``predictions`` — per route: ``inside`` (a metamer has that colour; as good as the data
      allow), ``dE00_to_smooth``, ``dE00_outside`` (ΔE00 to the nearest support point, 0 inside).
    """
    xyz1 = _check_xyz(xyz_under_1)
    A2, name2 = _A(illuminant_2, observer)
    _, name1 = _A(illuminant_1, observer)
    smooth_xyz, _ = smooth_prediction(xyz1, illuminant_1, illuminant_2, observer)
    smooth = _lab(smooth_xyz, A2)
    pts, _ = mismatch_region(xyz1, illuminant_1, illuminant_2, observer, directions)
    out = {
        "illuminant_1": name1, "illuminant_2": name2, "observer": _observer(observer),
        "XYZ_1": xyz1.tolist(), "smooth_Lab": smooth.tolist(),
        "method": ("linear programming over reflectances in [0, 1] (Logvinenko, Funt & Godau "
                   "2014), support points in %d directions" % int(directions)),
        **_summary(pts, A2, smooth, xyz1, illuminant_1, illuminant_2, observer, predicted,
                   False),
    }
    d1, d2 = natural_bounds()
    try:
        npts, _ = mismatch_region(xyz1, illuminant_1, illuminant_2, observer, directions,
                                  natural=True)
        nat = _summary(npts, A2, smooth, xyz1, illuminant_1, illuminant_2, observer, predicted,
                       True)
    except InputError as exc:
        nat = {"error": str(exc)}
    nat["bounds"] = {"slope_per_5nm": d1, "curvature_per_5nm": d2,
                     "from": "ColorChecker (Ohta) and CIE 224:2017 samples"}
    out["natural"] = nat
    return out


def mismatch_bound(xyz_under_1, xyz_predicted_under_2, illuminant_1="D65", illuminant_2="A",
                   observer="10", directions: int = 64, natural: bool = False) -> np.ndarray:
    """The largest ΔE00 from each prediction ``(N, 3)`` under illuminant 2 to the metamer
    mismatch region of its colour ``(N, 3)`` under illuminant 1: the absolute limit of the
    error (no reflectance in [0, 1] lies further).  NaN where the colour is no surface colour
    (outside the object-colour solid)."""
    x1 = np.asarray(xyz_under_1, dtype=np.float64).reshape(-1, 3)
    x2 = np.asarray(xyz_predicted_under_2, dtype=np.float64).reshape(-1, 3)
    A2, _ = _A(illuminant_2, observer)
    lab2 = _lab(x2, A2)
    out = np.full(len(x1), np.nan)
    for i, (a, lab) in enumerate(zip(x1, lab2)):
        try:
            pts, _ = mismatch_region(a, illuminant_1, illuminant_2, observer, directions, natural)
        except InputError:
            continue
        lab_pts = _lab(pts, A2)
        out[i] = float(_dE00(np.broadcast_to(lab, lab_pts.shape), lab_pts).max())
    return out
