"""What a colour known only by its coordinates will look like under another light: the most likely
colour and the ΔE00 radius that holds the truth with 95 % probability, learnt from measured
reflectances.

A colour ``x₁ = A₁ r`` under illuminant 1 is the colour of many reflectances ``r`` (its metamers);
under illuminant 2 they spread over the metamer mismatch region.  Real surfaces fill that region
very unevenly, so the prediction is a conditional expectation under a prior over real spectra
(docs/whatif.md):

* the prior is a mixture of Gaussians over reflectances on 380–780 nm at 5 nm, fitted on
  measured spectra (``scripts/fit_whatif_model.py``; the data and their licences are in
  ``showroom/colour/data/WHATIF_MODEL.md``): ``r ~ Σ πₖ N(μₖ, Σₖ)``, each ``Σₖ`` a low-rank
  principal-component part plus an isotropic residual;
* conditioning a Gaussian on the linear constraint ``A₁ r = x₁`` (Rasmussen & Williams 2006,
  eq. A.6) gives per component the mean ``μₖ + Σₖ A₁ᵀ Sₖ⁻¹ (x₁ − A₁ μₖ)`` and the covariance
  ``Σₖ − Σₖ A₁ᵀ Sₖ⁻¹ A₁ Σₖ``, with ``Sₖ = A₁ Σₖ A₁ᵀ + σ² I``; the component weights become
  ``πₖ N(x₁; A₁ μₖ, Sₖ)`` normalised (Bishop 2006, §9.2).  Under illuminant 2 every component is a
  Gaussian in XYZ, so the whole computation is on 3 × 3 matrices;
* ``xyz`` is the mixture's mean colour under illuminant 2; ``radius`` grows with the 95 %
  quantile ``q`` of the ΔE00 from it to colours drawn from the likeliest components (fixed draws,
  so the answer is repeatable), their covariances widened: ``radius = c · q^γ``, the spread, ``c``
  and ``γ`` calibrated by cross-validation on the training spectra (a split-conformal quantile of
  the held-out folds' ``error / q^γ``; ``γ < 1`` because the model's own spread overstates how
  much the real error varies from colour to colour).

The operators ``A`` are colour-science's ASTM E308 integration of a reflectance on that grid
(``msds_to_XYZ`` of the unit spectra), normalised so that the perfect white has Y = 1, so a
colour computed by ``sd_to_XYZ(...) / 100`` is read exactly as colour-science integrates it.
The physical limit (every reflectance in [0, 1], :mod:`showroom.synthesis.metamerism`) is the
absolute bound; ``showroom.predict_colour(..., bound=True)`` adds it.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, validate_choice
from .cie import illuminant_names, observer_name
from .difference import delta_E
from .science import colour_science, range_warnings_quiet
from .spaces import XYZ_to_Lab

__all__ = ["WAVELENGTHS", "MODEL_FILE", "Prediction", "SpectralPrior", "load_prior",
           "resolve_light", "reflectance_operator", "predict_colour"]

WAVELENGTHS = np.arange(380.0, 781.0, 5.0)
MODEL_FILE = "whatif_model.npz"
# The source colour is taken as known to this (XYZ, white Y = 1): the σ of the constraint.
NOISE = 2e-4
# The radius: the 95 % quantile over DRAWS colours from each of the TOP likeliest components.
COVERAGE = 0.95
DRAWS = 48
TOP = 4


@dataclass(frozen=True)
class SpectralPrior:
    """A mixture of Gaussians over reflectances on :data:`WAVELENGTHS`.

    Component ``k`` is ``N(mean + basis·means[k], basis·covs[k]·basisᵀ + tau·(I − basis·basisᵀ))``
    with weight ``weights[k]``.  The 95 % radius draws from each component's conditional
    covariance times ``spread²``; the draws' quantile ``q`` becomes ``radius_scale · q^radius_power``
    (all three calibrated by cross-validation); ``info`` is the provenance (data, licences,
    figures) of the fitting script.
    """

    mean: np.ndarray
    basis: np.ndarray
    tau: float
    weights: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    radius_scale: float = 1.0
    spread: float = 1.0
    radius_power: float = 1.0
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        w = len(WAVELENGTHS)
        k, d = np.shape(self.means)
        if (np.shape(self.mean) != (w,) or np.shape(self.basis) != (w, d)
                or np.shape(self.weights) != (k,) or np.shape(self.covs) != (k, d, d)):
            raise ValueError("inconsistent spectral prior arrays")

    def project(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A μₖ (K, 3), A Σₖ Bᵀ (K, 3, 3))`` for operators ``A``, ``B`` of shape ``(3, W)``."""
        AP, BP = A @ self.basis, B @ self.basis
        mu = A @ self.mean + self.means @ AP.T
        resid = A @ B.T - AP @ BP.T  # A (I − P Pᵀ) Bᵀ
        cov = np.einsum("id,kde,je->kij", AP, self.covs, BP) + self.tau * resid
        return mu, cov


@functools.cache
def load_prior() -> SpectralPrior:
    """The shipped prior (``showroom/colour/data/whatif_model.npz``, read-only)."""
    from importlib.resources import files

    with files(__package__).joinpath("data", MODEL_FILE).open("rb") as fh, \
            np.load(fh, allow_pickle=False) as z:
        arrays = {k: np.array(z[k]) for k in z.files}
    for a in arrays.values():
        a.setflags(write=False)
    return SpectralPrior(mean=arrays["mean"], basis=arrays["basis"], tau=float(arrays["tau"]),
                         weights=arrays["weights"], means=arrays["means"], covs=arrays["covs"],
                         radius_scale=float(arrays["radius_scale"]),
                         spread=float(arrays["spread"]),
                         radius_power=float(arrays["radius_power"]),
                         info=json.loads(str(arrays["info"])))


@dataclass(frozen=True)
class Prediction:
    """The what-if of :func:`predict_colour`.

    ``xyz`` (…, 3): the most likely colour under the target, its white at Y = 1; ``lab`` its
    CIELAB (target white); ``radius`` (…): the CIEDE2000 distance from ``xyz`` that holds the
    true colour with 95 % probability; ``bound`` (…) or None: the largest ΔE00 from ``xyz`` to
    the physical metamer mismatch region (every reflectance in [0, 1]), the absolute limit.
    """

    xyz: np.ndarray
    lab: np.ndarray
    radius: np.ndarray
    source: str
    target: str
    observer: str
    bound: np.ndarray | None = None

    def describe(self, i: int = 0) -> str:
        """One line for colour ``i``: its CIELAB and the likely range."""
        lab = np.reshape(self.lab, (-1, 3))[i]
        r = float(np.reshape(self.radius, -1)[i])
        text = (f"under {self.target}: L* {lab[0]:.1f} a* {lab[1]:.1f} b* {lab[2]:.1f}, "
                f"likely within ±{r:.1f} ΔE00")
        if self.bound is not None:
            text += f" (physically at most {float(np.reshape(self.bound, -1)[i]):.1f})"
        return text


def resolve_light(illuminant: object) -> tuple[str, Any]:
    """``(name, SpectralDistribution)`` of a CIE illuminant name (any case, as ``showroom
    illuminant`` takes them), a colour-science ``SpectralDistribution`` or an ``(M, 2)`` array of
    wavelength (nm) and relative power.  An unknown name raises :class:`InputError`."""
    colour = colour_science()
    if isinstance(illuminant, str):
        name = validate_choice(illuminant, illuminant_names(), "illuminant")
        return name, colour.SDS_ILLUMINANTS[name]
    if hasattr(illuminant, "wavelengths") and hasattr(illuminant, "values"):
        return str(getattr(illuminant, "name", "illuminant")), illuminant
    if isinstance(illuminant, np.ndarray) or isinstance(illuminant, (list, tuple)):
        a = np.asarray(illuminant, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 2 or len(a) < 2:
            raise ValueError(f"an illuminant array must be (M, 2) wavelength, power; not "
                             f"shape {a.shape}")
        if not np.all(np.isfinite(a)) or np.any(np.diff(a[:, 0]) <= 0) or np.any(a[:, 1] < 0):
            raise ValueError("an illuminant array needs increasing wavelengths and finite "
                             "non-negative power")
        if not np.any(a[:, 1] > 0):
            raise ValueError("the illuminant array has no power")
        return "illuminant", colour.SpectralDistribution(a[:, 1], a[:, 0], name="illuminant")
    raise TypeError(f"illuminant must be a name, a SpectralDistribution or an (M, 2) array, not "
                    f"{type(illuminant).__name__}")


def _operator(sd: Any, observer: str) -> np.ndarray:
    colour = colour_science()
    eye = colour.MultiSpectralDistributions(np.eye(len(WAVELENGTHS)), WAVELENGTHS)
    with range_warnings_quiet():
        xyz = colour.msds_to_XYZ(eye, colour.MSDS_CMFS[observer], sd, method="ASTM E308",
                                 shape=colour.SpectralShape(380, 780, 5))
    A = np.asarray(xyz, dtype=np.float64).reshape(len(WAVELENGTHS), 3).T / 100.0
    if not np.all(np.isfinite(A)) or A[1].sum() <= 0:
        raise InputError("the illuminant has no power the observer sees in 380-780 nm")
    return A / A[1].sum()  # the perfect white at Y = 1 (ASTM E308's k)


@functools.lru_cache(maxsize=64)
def _operator_named(name: str, observer: str) -> np.ndarray:
    A = _operator(colour_science().SDS_ILLUMINANTS[name], observer)
    A.setflags(write=False)
    return A


def reflectance_operator(illuminant: object = "D65", observer: str | int = "10") -> np.ndarray:
    """``A (3, 81)``: XYZ (white Y = 1) of a reflectance on :data:`WAVELENGTHS` under the
    illuminant, by colour-science's ASTM E308-15 integration."""
    obs = observer_name(observer)
    if isinstance(illuminant, str):
        return _operator_named(resolve_light(illuminant)[0], obs)
    return _operator(resolve_light(illuminant)[1], obs)


def _check_xyz(xyz: object) -> np.ndarray:
    if isinstance(xyz, (str, bytes)) or xyz is None:
        raise TypeError(f"xyz must be an (N, 3) array of numbers, not {type(xyz).__name__}")
    try:
        v = np.asarray(xyz, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError("xyz must be an (N, 3) array of numbers") from None
    if v.ndim == 0 or v.shape[-1] != 3:
        raise ValueError(f"xyz must be (N, 3) (or (3,)) values, not shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("xyz contains NaN or infinite values")
    if np.any(v < -1e-6):
        raise ValueError("xyz must be non-negative (XYZ relative to the source white, Y = 1)")
    return v


def _white_xy(A: np.ndarray) -> np.ndarray:
    return np.asarray(colour_science().XYZ_to_xy(A.sum(axis=1)))


def _posterior(prior: SpectralPrior, x1: np.ndarray, A1: np.ndarray, A2: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per colour and component: weights (N, K), target means (N, K, 3); covariances (K, 3, 3)."""
    mu1, S = prior.project(A1, A1)
    mu2, C21 = prior.project(A2, A1)
    _, C22 = prior.project(A2, A2)
    S = S + NOISE ** 2 * np.eye(3)
    Si = np.linalg.inv(S)
    gain = C21 @ Si                                     # (K, 3, 3): A₂ Σₖ A₁ᵀ Sₖ⁻¹
    dx = x1[:, None, :] - mu1[None]                     # (N, K, 3)
    means = mu2[None] + np.einsum("kij,nkj->nki", gain, dx)
    covs = C22 - gain @ np.transpose(C21, (0, 2, 1))    # A₂ Σₖ A₂ᵀ − gain · A₁ Σₖ A₂ᵀ
    covs = 0.5 * (covs + np.transpose(covs, (0, 2, 1)))
    logw = (np.log(prior.weights)[None] - 0.5 * np.einsum("nki,kij,nkj->nk", dx, Si, dx)
            - 0.5 * np.linalg.slogdet(S)[1][None])
    logw -= logw.max(axis=1, keepdims=True)
    w = np.exp(logw)
    return w / w.sum(axis=1, keepdims=True), means, covs


def _draws() -> np.ndarray:
    return np.random.default_rng(20261224).standard_normal((DRAWS, 3))


def _radius(w: np.ndarray, means: np.ndarray, covs: np.ndarray, lab: np.ndarray,
            white_xy: np.ndarray) -> np.ndarray:
    """The weighted 95 % quantile of ΔE00 from ``lab`` to draws of the TOP components."""
    n, k = w.shape
    top = np.argsort(-w, axis=1)[:, : min(TOP, k)]
    wt = np.take_along_axis(w, top, 1)
    wt /= wt.sum(axis=1, keepdims=True)
    vals, vecs = np.linalg.eigh(covs)
    roots = vecs * np.sqrt(np.clip(vals, 0.0, None))[:, None, :]   # Σ^½ (K, 3, 3)
    draws = _draws()
    pts = (np.take_along_axis(means, top[..., None], 1)[:, :, None, :]
           + np.einsum("nkij,mj->nkmi", roots[top], draws))       # (N, T, M, 3)
    lab_pts = XYZ_to_Lab(pts.reshape(-1, 3), white_xy).reshape(pts.shape)
    d = delta_E(np.broadcast_to(lab[:, None, None, :], lab_pts.shape), lab_pts, "CIE 2000")
    d = d.reshape(n, -1)
    wd = np.repeat(wt / len(draws), len(draws), axis=1)
    order = np.argsort(d, axis=1)
    d_sorted = np.take_along_axis(d, order, 1)
    cum = np.take_along_axis(wd, order, 1).cumsum(axis=1)
    i = np.minimum((cum < COVERAGE).sum(axis=1), d.shape[1] - 1)
    return d_sorted[np.arange(n), i]


def predict_colour(xyz: ArrayLike, source: object = "D65", target: object = "A",
                   observer: str | int = "10", *, prior: SpectralPrior | None = None,
                   radius: bool = True) -> Prediction:
    """The most likely colour of a surface under ``target`` from its colour under ``source``,
    and the ΔE00 radius that holds the true colour with 95 % probability.

    Parameters
    ----------
    xyz : (N, 3) or (3,) array_like
        CIE XYZ under ``source`` for ``observer``, relative to the source white (Y = 1).
    source, target : str, SpectralDistribution or (M, 2) array
        CIE illuminant names as ``showroom illuminant`` takes them (``D65``, ``A``, ``FL11``,
        ``LED-B3``, …, any case), colour-science spectra, or wavelength/power arrays.
    observer : str or int
        ``"10"`` (CIE 1964, the textile default) or ``"2"`` (CIE 1931).
    prior : SpectralPrior, optional
        The reflectance prior; default the shipped one (:func:`load_prior`).
    radius : bool
        Compute the 95 % radius (the costlier part); ``False`` leaves it NaN.

    Returns
    -------
    Prediction
        ``xyz`` (same shape as the input, target white Y = 1), ``lab``, ``radius`` (ΔE00).

    Raises
    ------
    TypeError, ValueError
        ``xyz`` is not numbers of shape (…, 3), or is negative or not finite.
    InputError
        An unknown illuminant or observer name.

    References
    ----------
    Logvinenko, Funt & Godau (2014), "Metamer mismatching", IEEE Trans. Image Process. 23(1);
    Rasmussen & Williams (2006), *Gaussian Processes for Machine Learning*, eq. A.6;
    Bishop (2006), *Pattern Recognition and Machine Learning*, §9.2; ASTM E308-15.

    Examples
    --------
    The CIE 13.3 test colour sample 9 (a strong red; not among the training spectra) seen under
    D65, predicted under tungsten light; its measured colour there is L* 47.4, a* 55.8, b* 41.4,
    1.3 ΔE00 from the prediction, inside the radius:

    >>> p = predict_colour([0.1897, 0.1078, 0.0436], "D65", "A")
    >>> p.lab.round(0) + 0.0
    array([ 47.,  53.,  42.])
    >>> p.radius.shape, bool(1.3 < p.radius < 5.0)
    ((), True)
    """
    v = _check_xyz(xyz)
    obs = observer_name(observer)
    src_name, src_sd = resolve_light(source)
    tgt_name, tgt_sd = resolve_light(target)
    A1 = _operator_named(src_name, obs) if isinstance(source, str) else _operator(src_sd, obs)
    A2 = _operator_named(tgt_name, obs) if isinstance(target, str) else _operator(tgt_sd, obs)
    p = load_prior() if prior is None else prior
    if not isinstance(p, SpectralPrior):
        raise TypeError(f"prior must be a SpectralPrior, not {type(p).__name__}")
    flat = v.reshape(-1, 3)
    w, means, covs = _posterior(p, flat, A1, A2)
    xyz2 = np.clip(np.einsum("nk,nki->ni", w, means), 0.0, None)
    white = _white_xy(A2)
    lab = XYZ_to_Lab(xyz2, white)
    r = (p.radius_scale * _radius(w, means, covs * p.spread ** 2, lab, white) ** p.radius_power
         if radius and len(flat)
         else np.full(len(flat), np.nan))
    lead = v.shape[:-1]
    return Prediction(xyz=xyz2.reshape(v.shape), lab=lab.reshape(v.shape),
                      radius=np.asarray(r).reshape(lead), source=src_name, target=tgt_name,
                      observer=obs)
