"""How well a colour-difference formula predicts what people see: PF/3 (6.6), STRESS, COMBVD.

For pairs ``i = 1..N`` with computed differences ``ΔE_i`` and visual differences ``ΔV_i``:

PF/3 (the chapter's (6.6); Guan & Luo 1999, Color Res. Appl. 24, 331–343)::

    PF/3 = 100 [(γ − 1) + V_AB + CV/100] / 3
    log10 γ = √( mean[(log10(ΔE_i/ΔV_i) − mean(log10(ΔE/ΔV)))²] )
    V_AB    = √( mean[(ΔE_i − F ΔV_i)² / (ΔE_i F ΔV_i)] ),   F = √( Σ(ΔE_i/ΔV_i) / Σ(ΔV_i/ΔE_i) )
    CV      = 100 √( mean[(ΔE_i − f ΔV_i)²] ) / mean(ΔE),    f = Σ ΔE_i ΔV_i / Σ ΔV_i²

(0 for perfect agreement; γ, V_AB and CV each measure the scatter of ``ΔE`` about a line
through the origin, in different ways).

STRESS (García, Huertas, Melgosa & Cui 2007, JOSA A 24(7), 1823–1829; CIE 217:2016)::

    STRESS = 100 √( Σ(ΔE_i − F1 ΔV_i)² / Σ F1² ΔV_i² ),   F1 = Σ ΔE_i² / Σ ΔE_i ΔV_i

Relation PF/3 ↔ STRESS (an identity, derived here): with ``θ`` the angle between the vectors
``ΔE`` and ``ΔV``, ``STRESS = 100 sin θ`` (so it is symmetric in ΔE and ΔV) and
``CV = STRESS · rms(ΔE) / mean(ΔE)``: PF/3's CV term is STRESS scaled by ``rms/mean ≥ 1`` of the
computed differences, and PF/3 adds two ratio-based scatter terms to it.  :func:`cv_from_stress`.

Weights (``w_i``) enter every sum and mean as frequency weights; the combined COMBVD figures use
the data-set weights with which CIEDE2000 was developed (:data:`COMBVD_WEIGHTS`).

The visual data (``../shared/data/colour-difference-combvd``, the COMBVD sets as used by
Melgosa, Huertas & Berns 2008, JOSA A 25(7), 1828–1834): each file has XYZ (scale 100), its
reference white, pairs of indices and ΔV.  The first colour of a pair is the standard (it is the
colour centre that repeats across its pairs), so the asymmetric ΔE94 and CMC take it as their
reference; CIELAB is computed per file with the file's own white.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..colour.difference import delta_E
from ..colour.spaces import XYZ_to_Lab
from ..errors import InputError, validate_choice

__all__ = [
    "stress",
    "stress_F1",
    "PF3Result",
    "pf3",
    "cv_from_stress",
    "stress_significance",
    "VisualDataSet",
    "load_visual_dataset",
    "COMBVD_FILES",
    "COMBVD_WEIGHTS",
    "COMBVD_SOURCE",
    "load_combvd",
    "PERFORMANCE_FORMULAS",
    "formula_differences",
    "evaluate_formulas",
    "REFERENCE_STRESS",
]


# --- indices -----------------------------------------------------------------------------------


def _pairs(dE, dV, weights, positive: bool):
    e = np.asarray(dE, dtype=np.float64).ravel()
    v = np.asarray(dV, dtype=np.float64).ravel()
    if e.shape != v.shape:
        raise InputError(f"{e.size} computed but {v.size} visual differences")
    if e.size < 2:
        raise InputError("a performance index needs at least two colour pairs")
    w = np.ones_like(e) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if w.size == 1:
        w = np.full_like(e, w[0])
    if w.shape != e.shape:
        raise InputError(f"{w.size} weights for {e.size} colour pairs")
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(v)) and np.all(np.isfinite(w))):
        raise InputError("colour differences and weights must be finite")
    if np.any(w < 0) or not np.any(w > 0):
        raise InputError("weights must be non-negative and not all zero")
    if positive and (np.any(e <= 0) or np.any(v <= 0)):
        raise InputError("PF/3 needs positive ΔE and ΔV for every pair (it uses ΔE/ΔV and logs)")
    if not positive and (np.any(e < 0) or np.any(v < 0)):
        raise InputError("colour differences cannot be negative")
    return e, v, w


def stress_F1(dE, dV, weights=None) -> float:
    """García et al. (2007)'s scale factor ``F1 = Σ ΔE² / Σ ΔE ΔV``."""
    e, v, w = _pairs(dE, dV, weights, positive=False)
    ev = float(np.sum(w * e * v))
    if ev <= 0:
        raise InputError("ΔE and ΔV have no overlap (Σ ΔE ΔV = 0): STRESS is undefined")
    return float(np.sum(w * e * e)) / ev


def stress(dE, dV, weights=None) -> float:
    """STRESS (García, Huertas, Melgosa & Cui 2007) in [0, 100]; 0 for ``ΔE ∝ ΔV``."""
    e, v, w = _pairs(dE, dV, weights, positive=False)
    F1 = stress_F1(e, v, w)
    den = float(np.sum(w * (F1 * v) ** 2))
    return 100.0 * math.sqrt(max(float(np.sum(w * (e - F1 * v) ** 2)), 0.0) / den)


@dataclass(frozen=True)
class PF3Result:
    """PF/3 (6.6) and its three parts (Guan & Luo 1999), with the scale factors used."""
    PF3: float
    gamma: float
    V_AB: float
    CV: float
    F: float  # V_AB's scale factor
    f: float  # CV's scale factor
    n: int

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def pf3(dE, dV, weights=None) -> PF3Result:
    """PF/3 (6.6) ``= 100[(γ − 1) + V_AB + CV/100]/3`` of computed vs visual differences."""
    e, v, w = _pairs(dE, dV, weights, positive=True)
    W = float(w.sum())

    def mean(x):
        return float(np.sum(w * x)) / W

    ratio = e / v
    log_r = np.log10(ratio)
    gamma = 10.0 ** math.sqrt(mean((log_r - mean(log_r)) ** 2))
    F = math.sqrt(float(np.sum(w * ratio)) / float(np.sum(w / ratio)))
    V_AB = math.sqrt(max(mean((e - F * v) ** 2 / (e * F * v)), 0.0))
    f = float(np.sum(w * e * v)) / float(np.sum(w * v * v))
    CV = 100.0 * math.sqrt(mean((e - f * v) ** 2)) / mean(e)
    value = 100.0 * ((gamma - 1.0) + V_AB + CV / 100.0) / 3.0
    return PF3Result(value, gamma, V_AB, CV, F, f, int(e.size))


def cv_from_stress(stress_value: float, dE, weights=None) -> float:
    """PF/3's CV from STRESS: ``CV = STRESS · rms(ΔE) / mean(ΔE)`` (module docstring)."""
    e = np.asarray(dE, dtype=np.float64).ravel()
    w = np.ones_like(e) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    W = float(w.sum())
    rms = math.sqrt(float(np.sum(w * e * e)) / W)
    return float(stress_value) * rms / (float(np.sum(w * e)) / W)


def stress_significance(stress_a: float, stress_b: float, n: int,
                        confidence: float = 0.95) -> dict:
    """Is formula A significantly different from B on the same ``n`` pairs? (García et al. 2007)

    ``F = (STRESS_A / STRESS_B)²`` against the two-tailed F distribution with ``(n−1, n−1)``
    degrees of freedom: inside ``[F_C, 1/F_C]`` (``F_C`` its ``(1 − confidence)/2`` quantile) the
    two are not significantly different; below, A is significantly better; above, B is.
    """
    from scipy.stats import f as f_dist

    if not (stress_a >= 0 and stress_b > 0):
        raise InputError("STRESS values must be non-negative (and B's positive)")
    if int(n) != n or n < 3:
        raise InputError(f"the number of colour pairs must be an integer ≥ 3, not {n!r}")
    if not 0 < confidence < 1:
        raise InputError(f"confidence must lie in (0, 1), not {confidence!r}")
    F = (stress_a / stress_b) ** 2
    lo = float(f_dist.ppf((1 - confidence) / 2, n - 1, n - 1))
    verdict = "A better" if F < lo else "B better" if F > 1 / lo else "not significant"
    return {"F": F, "interval": [lo, 1 / lo], "confidence": confidence, "n": int(n),
            "verdict": verdict}


# --- visual data -------------------------------------------------------------------------------


@dataclass(frozen=True)
class VisualDataSet:
    """Colour pairs with visual differences: CIELAB ``(n, 2, 3)`` (standard first) and ``ΔV``."""
    name: str
    Lab: np.ndarray
    delta_V: np.ndarray
    parts: tuple[str, ...]
    reference_whites: tuple[tuple[float, float, float], ...]
    conditions: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        return int(self.delta_V.size)


def load_visual_dataset(path, name: str | None = None) -> VisualDataSet:
    """One visual data file (the COMBVD JSON form: ``xyz``, ``reference_white``, ``pairs``, ``dv``).

    CIELAB is computed (CIE 15:2004) with the file's reference white; XYZ on the scale where that
    white has Y = 100.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("no such file", path) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a readable JSON file ({exc})", path) from None
    missing = [k for k in ("xyz", "reference_white", "pairs", "dv") if k not in data]
    if missing:
        raise InputError(f"missing key(s) {', '.join(missing)}", path)
    try:
        xyz = np.asarray(data["xyz"], dtype=np.float64)
        white = np.asarray(data["reference_white"], dtype=np.float64)
        pairs = np.asarray(data["pairs"])
        dv = np.asarray(data["dv"], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError("xyz, reference_white, pairs and dv must be numeric arrays",
                         path) from None
    if xyz.ndim != 2 or xyz.shape[1] != 3 or white.shape != (3,):
        raise InputError(f"xyz must be (n, 3) and reference_white (3,), not {xyz.shape} and "
                         f"{white.shape}", path)
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.dtype.kind not in "iu":
        raise InputError("pairs must be a list of [standard, sample] index pairs", path)
    if dv.shape != (pairs.shape[0],):
        raise InputError(f"{dv.size} visual differences for {pairs.shape[0]} pairs", path)
    if pairs.size and (pairs.min() < 0 or pairs.max() >= xyz.shape[0]):
        raise InputError(f"pair indices must lie in 0..{xyz.shape[0] - 1}", path)
    if not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(dv)) and np.all(white > 0)):
        raise InputError("xyz and dv must be finite and the reference white positive", path)
    wp = white[:2] / white.sum()
    lab = XYZ_to_Lab(xyz / white[1], wp)
    conditions = {k: v for k, v in data.items() if k not in ("xyz", "pairs", "dv")}
    return VisualDataSet(
        name or path.stem, lab[pairs], dv, (path.name,), (tuple(white.tolist()),), conditions,
    )


COMBVD_SOURCE = ("COMBVD as used by Melgosa, Huertas & Berns (2008), JOSA A 25(7), 1828-1834; "
                 "files from iitpvisionlab/vsl_ial (MIT)")
# Data set → its files.  BFD-P is three parts, each with its own reference white (its
# bfd_p_README); the parts that are present are combined.
COMBVD_FILES = {
    "BFD-P": ("bfd-d65.json", "bfd-c.json", "bfd-m.json"),
    "Leeds": ("leeds.json",),
    "RIT-DuPont": ("rit-dupont.json",),
    "Witt": ("witt.json",),
}
# Weights of the data sets in the combined set with which CIEDE2000 was developed (Luo, Cui &
# Rigg 2001; Melgosa et al. 2008 Table 1), the same as colorio's COMBVD (coloria-dev/coloria).
COMBVD_WEIGHTS = {"BFD-P": 1.0, "Leeds": 9.0, "RIT-DuPont": 9.0, "Witt": 7.0}
# Pairs in each complete data set (Melgosa et al. 2008): BFD-P 2776 of which the D65 part has 2028.
_COMBVD_PAIRS = {"BFD-P": 2776, "Leeds": 307, "RIT-DuPont": 312, "Witt": 418}


def load_combvd(folder) -> dict[str, VisualDataSet]:
    """The COMBVD data sets found in ``folder`` (name → :class:`VisualDataSet`)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("no such folder of visual data", folder)
    out = {}
    for name, files in COMBVD_FILES.items():
        parts = [load_visual_dataset(folder / f) for f in files if (folder / f).exists()]
        if not parts:
            continue
        notes = []
        absent = [f for f in files if not (folder / f).exists()]
        if absent:
            notes.append(f"{name} incomplete: {', '.join(absent)} absent")
        ds = VisualDataSet(
            name,
            np.concatenate([p.Lab for p in parts]),
            np.concatenate([p.delta_V for p in parts]),
            tuple(f for p in parts for f in p.parts),
            tuple(w for p in parts for w in p.reference_whites),
            parts[0].conditions if len(parts) == 1 else {p.parts[0]: p.conditions for p in parts},
            tuple(notes),
        )
        expected = _COMBVD_PAIRS[name]
        if ds.n != expected:
            ds = VisualDataSet(ds.name, ds.Lab, ds.delta_V, ds.parts, ds.reference_whites,
                               ds.conditions,
                               ds.notes + (f"{ds.n} of the {expected} pairs of the full set",))
        out[name] = ds
    if not out:
        names = ", ".join(f for v in COMBVD_FILES.values() for f in v)
        raise InputError(f"no COMBVD files ({names}) in the folder", folder)
    return out


# Formula name → (showroom.colour.difference.delta_E method, keyword arguments).  CIE94 and CIEDE2000
# with their reference-condition weights (kL = kC = kH = 1); CMC(1:1) is the perceptibility
# setting that fits these threshold-to-small-difference data, CMC(2:1) the textile acceptability
# one.
PERFORMANCE_FORMULAS = {
    "CIELAB": ("CIE 1976", {}),
    "CIE94": ("CIE 1994", {}),
    "CIEDE2000": ("CIE 2000", {}),
    "CMC(1:1)": ("CMC", {"l": 1.0, "c": 1.0}),
    "CMC(2:1)": ("CMC", {"l": 2.0, "c": 1.0}),
}


def formula_differences(dataset: VisualDataSet, formula: str) -> np.ndarray:
    """ΔE of every pair of ``dataset`` by a :data:`PERFORMANCE_FORMULAS` name (standard first)."""
    formula = validate_choice(formula, PERFORMANCE_FORMULAS, "formula", fold=str)
    method, kwargs = PERFORMANCE_FORMULAS[formula]
    return np.asarray(delta_E(dataset.Lab[:, 0], dataset.Lab[:, 1], method, **kwargs))


def evaluate_formulas(datasets: dict[str, VisualDataSet], formulas=None,
                      weights: dict | None = None) -> list[dict]:
    """STRESS and PF/3 of each formula on each data set and on their weighted combination.

    Rows ``{"dataset", "formula", "n", "STRESS", "PF3", "gamma", "V_AB", "CV"}``; the combined
    row (``dataset = "combined"``) weights each set's pairs by ``weights`` (default
    :data:`COMBVD_WEIGHTS`, 1 for a set it does not name).
    """
    formulas = list(PERFORMANCE_FORMULAS) if formulas is None else list(formulas)
    weights = COMBVD_WEIGHTS if weights is None else weights
    rows = []
    for formula in formulas:
        all_e, all_v, all_w = [], [], []
        for name, ds in datasets.items():
            e = formula_differences(ds, formula)
            rows.append(_row(name, formula, e, ds.delta_V, None))
            all_e.append(e)
            all_v.append(ds.delta_V)
            all_w.append(np.full(ds.n, float(weights.get(name, 1.0))))
        if len(datasets) > 1:
            rows.append(_row("combined", formula, np.concatenate(all_e), np.concatenate(all_v),
                             np.concatenate(all_w)))
    return rows


def _row(name, formula, e, v, w) -> dict:
    p = pf3(e, v, w)
    return {"dataset": name, "formula": formula, "n": int(e.size), "STRESS": stress(e, v, w),
            "PF3": p.PF3, "gamma": p.gamma, "V_AB": p.V_AB, "CV": p.CV}


# STRESS figures from outside this project to compare with: (formula, data set) → (value,
# source).  colorio's are an independent implementation on the same published data (its tests
# assert them); Helmlab's README tabulates STRESS on the full 3813-pair COMBVD (unweighted;
# which CMC l:c it used is not stated).
REFERENCE_STRESS = {
    ("CIELAB", "Witt"): (51.98, "colorio tests (coloria-dev/coloria test/data/test_witt.py)"),
    ("CIELAB", "RIT-DuPont"): (
        32.85, "colorio tests (coloria-dev/coloria test/data/test_rit_dupont.py)"),
    ("CIELAB", "COMBVD"): (
        43.95, "colorio tests (coloria-dev/coloria test/data/test_combvd.py; weights 1/9/9/7, "
        "all of BFD-P)"),
    ("CIEDE2000", "COMBVD 3813"): (
        29.18, "Helmlab README (Grkmyldz148/helmlab; the COM-corrected COMBVD of CIE TC 1-81, "
        "unweighted), 3813 pairs"),
    ("CIE94", "COMBVD 3813"): (33.59, "Helmlab README, 3813 pairs"),
    ("CMC", "COMBVD 3813"): (34.04, "Helmlab README, 3813 pairs"),
    ("CIELAB", "COMBVD 3813"): (42.80, "Helmlab README, 3813 pairs"),
}
