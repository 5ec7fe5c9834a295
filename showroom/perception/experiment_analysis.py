"""Psychophysics kit, part three: the analysis of the answers and its figures.

A grade ``G`` becomes ``ΔV = P(G)`` through the third-order polynomial fitted to the displayed
grey-scale steps (Shen & Xin §6.4.2, :func:`showroom.perception.greyscale.fit_grade_polynomial`);
``ΔV_t,W`` (6.7) is the mean over observers and repeats; ``K_W`` (6.8) the ratio of a textured
pair's ΔV_t,W to the flat pair's of the same centre and ``|ΔL*|`` (both signs pooled); the
Table 6.2 slopes are straight lines of ``K_W`` and ``ΔV_t,W`` against ``W_Y``, pooled and per
centre; observer accuracy is PF/3 (6.6) of an observer's ΔV against the panel mean,
repeatability PF/3 between an observer's sittings.  Figs 6.9 and 6.10 are drawn from the result
(:func:`write_experiment_plots`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_path
from .greyscale import fit_grade_polynomial, grade_to_delta_V
from .performance import pf3, stress
from .texture_difference import delta_V_tw, fit_kw_relation, parametric_factor_kw

__all__ = ["ExperimentAnalysis", "analyse_experiment", "PLOT_NAMES", "write_experiment_plots"]


def _line(x, y) -> dict | None:
    """Least-squares straight line ``y = intercept + slope·x`` with r and the slope's SE."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.size < 2 or np.ptp(x) == 0:
        return None
    from scipy.stats import linregress

    fit = linregress(x, y)
    r = float(fit.rvalue) if np.ptp(y) > 0 else None
    se = float(fit.stderr) if x.size > 2 else None
    return {"slope": float(fit.slope), "intercept": float(fit.intercept), "r": r,
            "slope_stderr": se, "n": int(x.size),
            "W_Y_range": [float(x.min()), float(x.max())]}


def _pf3_or_none(a, b, what: str, notes: list) -> dict | None:

    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    keep = (a > 0) & (b > 0)
    if (~keep).any():
        notes.append(f"{what}: {int((~keep).sum())} pair(s) with ΔV ≤ 0 (grade 5) left out of "
                     "PF/3, which takes ratios and logarithms")
    if keep.sum() < 2:
        notes.append(f"{what}: fewer than two pairs with ΔV > 0; PF/3 not computed")
        return None
    p = pf3(a[keep], b[keep])
    return {"PF3": p.PF3, "gamma": p.gamma, "V_AB": p.V_AB, "CV": p.CV,
            "STRESS": stress(a[keep], b[keep]), "n": p.n}


@dataclass
class ExperimentAnalysis:
    """The result of :func:`analyse_experiment` (see its docstring); ``to_dict`` for JSON."""
    polynomial: dict
    observers: list[str]
    pairs: list[dict]
    K_W: list[dict]
    slopes: dict
    observer_accuracy: dict
    repeatability: dict
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def analyse_experiment(design: dict, answers: dict[str, list[dict]],
                       notes: Iterable[str] = ()) -> ExperimentAnalysis:
    """Grades → ΔV, ΔV_t,W (6.7), K_W (6.8), Table 6.2 slopes, accuracy and repeatability.

    ``answers`` maps observer → records ``{"pair", "repeat", "grade"}``.  The grade → ΔV cubic is
    fitted on the grey-scale pairs' displayed ΔE*ab.  Slopes are ordinary least-squares lines
    through the (W_Y, K_W) points of every texture including the flat one (W_Y 0, K_W 1 by (6.8));
    ``anchored`` is the line through (0, 1) (:func:`fit_kw_relation`).
    """
    notes = list(notes)
    if not answers:
        raise InputError("no answers to analyse: answers/ holds no observer's file")
    gs = design["grey_scale"]["pairs"]
    poly = fit_grade_polynomial([g["grade"] for g in gs], [g["delta_E_displayed"] for g in gs],
                                3, source="cubic least squares on the displayed ISO 105-A02 "
                                "grey-scale pairs (grade, ΔE*ab) (Shen & Xin §6.4.2)")
    by_pair: dict[str, list[float]] = {p["id"]: [] for p in design["pairs"]}
    per_obs: dict[str, dict[str, dict[int, float]]] = {}
    for obs, records in answers.items():
        per_obs[obs] = {}
        visual = grade_to_delta_V([r["grade"] for r in records], poly)
        for r, v in zip(records, visual):
            by_pair[r["pair"]].append(r["grade"])
            per_obs[obs].setdefault(r["pair"], {})[r["repeat"]] = float(v)

    pair_rows = []
    groups: dict[tuple, list[float]] = {}
    info = {p["id"]: p for p in design["pairs"]}
    for p in design["pairs"]:
        g = by_pair[p["id"]]
        if not g:
            notes.append(f"pair {p['id']}: no gradings")
            continue
        pair_rows.append({"id": p["id"], "centre": p["centre"], "texture": p["texture"],
                          "delta_L": p["delta_L"], "W_Y": p["W_Y"], "n": len(g),
                          "mean_grade": float(np.mean(g)),
                          "delta_V_tw": delta_V_tw(g, poly),
                          "delta_E": p["delta_E_displayed"]["CIE 1976"]})
        groups.setdefault((p["centre"], p["texture"], abs(p["delta_L"])), []).extend(g)

    flat_id = next(t for t, v in design["textures"].items() if v["kind"] == "flat")
    kw_rows = []
    for (centre, texture, mag), g in groups.items():
        solid = groups.get((centre, flat_id, mag))
        dv = delta_V_tw(g, poly)
        row = {"centre": centre, "texture": texture, "abs_delta_L": mag,
               "W_Y": design["textures"][texture]["W_Y_by_centre"][centre], "n": len(g),
               "delta_V_tw": dv, "delta_V_t0": None, "K_W": None}
        if solid is None:
            notes.append(f"{centre} × {texture}: the flat pair was not graded; no K_W")
        else:
            d0 = delta_V_tw(solid, poly)
            row["delta_V_t0"] = d0
            if d0 > 0:
                row["K_W"] = float(parametric_factor_kw(dv, d0))
            else:
                notes.append(f"{centre} |ΔL*| {mag:g}: the flat pair's ΔV_t,0 ≤ 0; no K_W")
        kw_rows.append(row)
    kw_rows.sort(key=lambda r: (list(design["centres"]).index(r["centre"]),
                                -r["abs_delta_L"], r["W_Y"]))

    slopes = _slopes(kw_rows, list(design["centres"]))
    observers, accuracy, repeatability = _observer_agreement(per_obs, info, notes)
    return ExperimentAnalysis(poly.to_dict(), observers, pair_rows, kw_rows, slopes, accuracy,
                              repeatability, notes)


def _slopes(kw_rows: list[dict], centres: list[str]) -> dict:
    """Table 6.2: least-squares lines of K_W and of ΔV_t,W against W_Y, pooled and by centre."""
    slopes: dict[str, Any] = {
        "method": "least-squares line against W_Y (6.5), every texture including the flat one; "
                  "'anchored': K_W through (0, 1) (6.8)",
        "K_W": {}, "delta_V_tw": {}}
    scopes = ["pooled"] + centres
    for scope in scopes:
        rows = [r for r in kw_rows if r["K_W"] is not None and scope in ("pooled", r["centre"])]
        fit = _line([r["W_Y"] for r in rows], [r["K_W"] for r in rows])
        if fit is not None:
            try:
                rel = fit_kw_relation([r["W_Y"] for r in rows], [r["K_W"] for r in rows],
                                      centre=scope)
                fit["anchored_slope"] = rel.slope
            except InputError:
                fit["anchored_slope"] = None
            slopes["K_W"][scope] = fit
        for mag in sorted({r["abs_delta_L"] for r in kw_rows}, reverse=True):
            rows = [r for r in kw_rows if r["abs_delta_L"] == mag
                    and scope in ("pooled", r["centre"])]
            fit = _line([r["W_Y"] for r in rows], [r["delta_V_tw"] for r in rows])
            if fit is not None:
                slopes["delta_V_tw"].setdefault(f"{mag:g}", {})[scope] = fit

    return slopes


def _observer_agreement(per_obs: dict, info: dict, notes: list[str]):
    """``(observers, accuracy, repeatability)``: PF/3 of each observer against the panel and
    between their own sittings."""
    # Observer accuracy: PF/3 of each observer's ΔV (mean of repeats) against the panel's mean.
    observers = sorted(per_obs)
    obs_mean = {o: {pid: float(np.mean(list(reps.values()))) for pid, reps in per_obs[o].items()}
                for o in observers}
    panel = {pid: float(np.mean([obs_mean[o][pid] for o in observers if pid in obs_mean[o]]))
             for pid in info if any(pid in obs_mean[o] for o in observers)}
    accuracy = {}
    for o in observers:
        pids = sorted(obs_mean[o])
        accuracy[o] = _pf3_or_none([obs_mean[o][p] for p in pids], [panel[p] for p in pids],
                                   f"accuracy of {o}", notes)
    if len(observers) == 1:
        notes.append("one observer: accuracy against the panel mean is 0 by construction")
    # Repeatability: PF/3 between sittings (each pair of sittings, averaged).
    repeatability = {}
    for o in observers:
        sittings = sorted({r for reps in per_obs[o].values() for r in reps})
        results = []
        for i, a in enumerate(sittings):
            for b in sittings[i + 1:]:
                pids = sorted(p for p, reps in per_obs[o].items() if a in reps and b in reps)
                res = _pf3_or_none([per_obs[o][p][a] for p in pids],
                                   [per_obs[o][p][b] for p in pids],
                                   f"repeatability of {o} (sittings {a}, {b})", notes)
                if res is not None:
                    results.append({"sittings": [a, b], **res})
        repeatability[o] = ({"PF3": float(np.mean([r["PF3"] for r in results])),
                             "between": results} if results else None)
    return observers, accuracy, repeatability


# --- plots (Figs 6.9, 6.10) ---------------------------------------------------------------------

_CENTRE_COLOURS = {"grey": "#606060", "red": "#c0392b", "yellow": "#d4a017", "green": "#27ae60",
                   "blue": "#2e6fd8"}
PLOT_NAMES = ("fig6_9_KW_vs_WY.png", "fig6_10_dVtw_vs_WY.png")


def write_experiment_plots(analysis: ExperimentAnalysis, folder: str | Path) -> list[Path]:
    """Fig. 6.9 (K_W against W_Y) and Fig. 6.10 (ΔV_t,W against W_Y), per centre with lines."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure


    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mags = sorted({r["abs_delta_L"] for r in analysis.K_W}, reverse=True)
    main = f"{mags[0]:g}" if mags else None
    specs = [
        (PLOT_NAMES[0], "K_W", analysis.slopes["K_W"], "K_W (6.8)",
         "Fig. 6.9: parametric factor K_W against texture strength"),
        (PLOT_NAMES[1], "delta_V_tw", analysis.slopes["delta_V_tw"].get(main, {}),
         "ΔV_t,W (6.7)", f"Fig. 6.10: visual difference ΔV_t,W (|ΔL*| {main}) against W_Y"),
    ]
    written = []
    for name, key, fits, ylabel, title in specs:
        fig = Figure(figsize=(6.4, 4.6), dpi=110, layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        rows = [r for r in analysis.K_W if r[key] is not None
                and (key == "K_W" or f"{r['abs_delta_L']:g}" == main)]
        xmax = max([r["W_Y"] for r in rows] + [1.0])
        xs = np.linspace(0, xmax * 1.05, 50)
        for centre in dict.fromkeys(r["centre"] for r in rows):
            colour = _CENTRE_COLOURS.get(centre, None)
            pts = [r for r in rows if r["centre"] == centre]
            ax.plot([r["W_Y"] for r in pts], [r[key] for r in pts], "o", color=colour,
                    label=centre)
            fit = fits.get(centre)
            if fit:  # drawn over the centre's own W_Y range only
                xc = np.linspace(0, max(r["W_Y"] for r in pts), 20)
                ax.plot(xc, fit["intercept"] + fit["slope"] * xc, "-", color=colour, lw=1)
        if fits.get("pooled"):
            f = fits["pooled"]
            ax.plot(xs, f["intercept"] + f["slope"] * xs, "k--", lw=1.2,
                    label=f"pooled: slope {10 * f['slope']:+.3f} per 10 W_Y")
        ax.set_xlabel("texture strength W_Y (6.5), 8-bit code values")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8)
        with atomic_path(folder / name) as tmp:
            fig.savefig(tmp, format="png")
        written.append(folder / name)
    return written
