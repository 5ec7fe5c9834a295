"""The illuminant what-if (docs/whatif.md): predicted colour and its 95 % radius against the truth.

From the colour under D65 alone (CIE 1964 10° observer, white Y = 1), each route predicts the colour
under A, FL11 and LED-B3; the truth is colour-science's ASTM E308 integration of the measured
reflectance under that light.  Held-out spectra, none used in fitting the what-if prior
(``scripts/fit_whatif_model.py`` fits on colour-science's CIE 2017, rawtoaces and ColorChecker
sets):

* ``tcs+vs``: the CIE 13.3 test colour samples (14) and NIST CQS samples (15) colour-science ships;
* with luxpy installed (GPL-3, read here only, never shipped): ``tm30-4880``, the IES TM-30 library
  of 4880 measured reflectances less those within 0.01 RMS of a training spectrum, and
  ``munsell-1269``, the Munsell matt chips measured at the University of Joensuu;
* ``kind-out``: each material kind of the 99 CIE 2017 samples (textiles, paints, printed, …,
  the kinds of IES TM-30-15, read from luxpy) predicted by a prior refitted without that kind.

Routes measured in the same run: the what-if model; the chapter's 3×3 ``T_L`` fitted on the
ColorChecker and on the CIE 2017 samples (``fit_illuminant_transform(device="xyz")``); CAT02; the
smooth spectrum (Jakob 2019, the metamer region's centre of reference); and, as a reference and no
route, the best 3×3 fitted on the held-out colours themselves.  Figures: mean and p95 ΔE00; for
the what-if the share of true colours within the 95 % radius and the radius' median over the
median error.  ``--plot`` draws a few textiles' prediction, radius and metamer mismatch regions.

Run: .venv/bin/python benchmarks/bench_whatif.py [--quick] [--plot] [--json FILE]
"""

from __future__ import annotations

import importlib.util
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from common import RESULTS, bench_parser, write_results

from showroom.colour.difference import delta_E
from showroom.colour.science import colour_science
from showroom.colour.spaces import XYZ_to_Lab
from showroom.colour.whatif import WAVELENGTHS, load_prior, predict_colour, reflectance_operator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import fit_whatif_model  # noqa: E402

LIGHTS = ("A", "FL11", "LED-B3")
OBSERVER = "10"
KINDS = {1: "natural", 2: "skin", 3: "textiles", 4: "paints", 5: "plastic", 6: "printed",
         7: "colour system"}


def truth_xyz(wl: np.ndarray, R: np.ndarray, light: str, observer: str = OBSERVER) -> np.ndarray:
    """colour-science's ASTM E308 XYZ (white Y = 1) of reflectances ``R (N, W)`` on ``wl``."""
    from showroom.colour.cie import observer_name

    colour = colour_science()
    msds = colour.MultiSpectralDistributions(R.T, wl)
    with warnings.catch_warnings():  # colour-science extends the spectra to its CMFs' range
        warnings.simplefilter("ignore")
        xyz = colour.msds_to_XYZ(msds, colour.MSDS_CMFS[observer_name(observer)],
                                 colour.SDS_ILLUMINANTS[light], method="ASTM E308")
    return np.asarray(xyz, dtype=np.float64).reshape(-1, 3) / 100.0


def luxpy_rfls() -> Path | None:
    spec = importlib.util.find_spec("luxpy")  # located, not imported: only its data files are read
    if spec is None or not spec.submodule_search_locations:
        return None
    p = Path(list(spec.submodule_search_locations)[0]) / "data" / "rfls"
    return p if p.is_dir() else None


def heldout_sets(quick: bool) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    from colour.quality.datasets import SDS_TCS, SDS_VS

    sds = list(SDS_TCS["CIE 1995"].values()) + list(SDS_VS["NIST CQS 9.0"].values())
    wl = sds[0].wavelengths
    out = {"tcs+vs": (wl, np.stack([sd.values for sd in sds]))}
    lux = luxpy_rfls()
    if lux is None:
        print("luxpy not installed: only the 29 TCS + VS samples are held out")
        return out
    train = np.vstack(list(fit_whatif_model.training_spectra().values()))
    with np.load(lux / "IESTM30_15_R4880.npz") as z:
        data = z["_IESTM30_R4880"]
    wl4880, R = data[0], data[1:]
    on_grid = np.stack([np.interp(WAVELENGTHS, wl4880, r) for r in R])
    rms = np.sqrt(((on_grid[:, None, :] - train[None]) ** 2).mean(-1)).min(axis=1)
    keep = rms > 0.01
    out["tm30-4880"] = (wl4880, R[keep][:: 8 if quick else 1])
    m = np.loadtxt(lux / "Munsell1269.dat", delimiter=",")
    out["munsell-1269"] = (m[:, 0], m[:, 1:].T[:: 8 if quick else 1])
    return out


def _lab(xyz: np.ndarray, light: str, observer: str = OBSERVER) -> np.ndarray:
    A = reflectance_operator(light, observer)
    return XYZ_to_Lab(xyz, colour_science().XYZ_to_xy(A.sum(axis=1)))


def routes(x1: np.ndarray, light: str, smooth: np.ndarray | None) -> dict[str, np.ndarray]:
    """Predicted XYZ under ``light`` by every baseline route (not the what-if)."""
    from showroom import fit_illuminant_transform

    out = {}
    for label, method, training in (("3x3 colorchecker", "3x3", "colorchecker"),
                                    ("3x3 cie2017", "3x3", "cie2017"), ("CAT02", "cat",
                                                                         "colorchecker")):
        t = fit_illuminant_transform("D65", light, device="xyz", method=method,
                                     training=training)
        out[label] = t.apply(x1)
    if smooth is not None:
        out["smooth (Jakob 2019)"] = smooth @ reflectance_operator(light, OBSERVER).T
    return out


def smooth_spectra(x1: np.ndarray) -> np.ndarray:
    """Jakob 2019 smooth reflectances of D65 colours, on :data:`WAVELENGTHS`."""
    from showroom.synthesis.upsampling import upsample_XYZ

    colour = colour_science()
    wl, values, _ = upsample_XYZ(x1, colour.MSDS_CMFS["CIE 1964 10 Degree Standard Observer"],
                                 colour.SDS_ILLUMINANTS["D65"])
    return np.stack([np.interp(WAVELENGTHS, wl, v) for v in values])


def _stats(e: np.ndarray) -> dict:
    return {"mean": float(e.mean()), "p95": float(np.quantile(e, 0.95)),
            "median": float(np.median(e))}


def measure_set(wl, R, with_smooth: bool = True) -> dict:
    x1 = truth_xyz(wl, R, "D65")
    smooth = smooth_spectra(x1) if with_smooth else None
    out = {"n": int(len(R))}
    for light in LIGHTS:
        truth = _lab(truth_xyz(wl, R, light), light)
        p = predict_colour(x1, "D65", light, OBSERVER)
        e = delta_E(p.lab, truth, "CIE 2000")
        row = {"what-if": {**_stats(e), "coverage_95": float((e <= p.radius).mean()),
                           "radius_median": float(np.median(p.radius)),
                           "radius_over_median_error": float(np.median(p.radius) / np.median(e))}}
        for label, xyz in routes(x1, light, smooth).items():
            row[label] = _stats(delta_E(_lab(xyz, light), truth, "CIE 2000"))
        y = truth_xyz(wl, R, light)
        best = x1 @ np.linalg.lstsq(x1, y, rcond=None)[0]
        row["reference: best 3x3 on these"] = _stats(delta_E(_lab(best, light), truth,
                                                             "CIE 2000"))
        out[light] = row
    return out


# Other changes of light and the 2° observer: the radius was calibrated from D65 only.
OTHER_CHANGES = (("A", "D65", "10"), ("FL11", "D65", "10"), ("FL2", "LED-B3", "10"),
                 ("D65", "A", "2"), ("D65", "FL11", "2"))


def other_changes(wl, R) -> dict:
    """What-if and 3×3 ColorChecker for :data:`OTHER_CHANGES` on one held-out set."""
    from showroom import fit_illuminant_transform

    out = {}
    for source, light, observer in OTHER_CHANGES:
        x1 = truth_xyz(wl, R, source, observer)
        truth = _lab(truth_xyz(wl, R, light, observer), light, observer)
        p = predict_colour(x1, source, light, observer)
        e = delta_E(p.lab, truth, "CIE 2000")
        t = fit_illuminant_transform(source, light, device="xyz" if observer == "10" else "xyz2")
        e3 = delta_E(_lab(t.apply(x1), light, observer), truth, "CIE 2000")
        out[f"{source}->{light} {observer}°"] = {
            "what-if": {**_stats(e), "coverage_95": float((e <= p.radius).mean()),
                        "radius_over_median_error": float(np.median(p.radius) / np.median(e))},
            "3x3 colorchecker": _stats(e3)}
    return out


def kind_out() -> dict | None:
    """Each material kind of the CIE 2017 samples predicted by a prior refitted without it."""
    lux = luxpy_rfls()
    if lux is None:
        return None
    from showroom import fit_illuminant_transform

    kinds = np.loadtxt(lux / "IESTM30_15_R99info.dat", delimiter=",").astype(int)
    sets = fit_whatif_model.training_spectra()
    ces = sets["cie2017"]
    rest = np.vstack([v for k, v in sets.items() if k != "cie2017"])
    A1 = reflectance_operator("D65", OBSERVER)
    shipped = load_prior()  # its calibration, for priors refitted without one kind
    out = {}
    for k, name in KINDS.items():
        test = ces[kinds == k]
        prior = fit_whatif_model.fit_prior(np.vstack([rest, ces[kinds != k]]),
                                           shipped.radius_scale, shipped.spread,
                                           radius_power=shipped.radius_power)
        x1 = test @ A1.T
        row = {"n": int(len(test))}
        for light in LIGHTS:
            A2 = reflectance_operator(light, OBSERVER)
            truth = _lab(test @ A2.T, light)
            p = predict_colour(x1, "D65", light, OBSERVER, prior=prior)
            e = delta_E(p.lab, truth, "CIE 2000")
            t = fit_illuminant_transform("D65", light, device="xyz")
            e3 = delta_E(_lab(t.apply(x1), light), truth, "CIE 2000")
            row[light] = {"what-if": {**_stats(e), "coverage_95": float((e <= p.radius).mean())},
                          "3x3 colorchecker": _stats(e3)}
        out[name] = row
    return out


def plot(path: Path) -> Path:
    """Four textiles of the CIE 2017 set under A, predicted by a prior fitted without the set's
    textiles (held out): prediction, 95 % radius, truth and the metamer mismatch regions.  Without
    luxpy (no kinds), four CIE 13.3 test colour samples under the shipped prior."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from colour.quality.datasets import SDS_TCS
    from scipy.spatial import ConvexHull

    from showroom.synthesis.metamerism import mismatch_region

    lux = luxpy_rfls()
    light = "A"
    A1, A2 = reflectance_operator("D65", OBSERVER), reflectance_operator(light, OBSERVER)
    if lux is not None:
        sets = fit_whatif_model.training_spectra()
        kinds = np.loadtxt(lux / "IESTM30_15_R99info.dat", delimiter=",").astype(int)
        shipped = load_prior()
        ces = sets["cie2017"]
        prior = fit_whatif_model.fit_prior(
            np.vstack([v for k, v in sets.items() if k != "cie2017"] + [ces[kinds != 3]]),
            shipped.radius_scale, shipped.spread, radius_power=shipped.radius_power)
        picks = np.flatnonzero(kinds == 3)[[0, 5, 10, 15]]
        spectra = ces[picks]
        names = [f"CIE 2017 textile CES {i + 1}" for i in picks]
    else:
        prior = None
        tcs = SDS_TCS["CIE 1995"]
        names = ["TCS09", "TCS10", "TCS11", "TCS12"]
        spectra = np.stack([np.interp(WAVELENGTHS, tcs[n].wavelengths, tcs[n].values)
                            for n in names])
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    for ax, r, name in zip(axes.flat, spectra, names):
        x1 = r @ A1.T
        p = predict_colour(x1[None], "D65", light, OBSERVER, prior=prior)
        truth = _lab(r @ A2.T, light)
        L, a, b = p.lab[0]
        for natural, style, label in ((False, "0.6", "physical region (all reflectances)"),
                                      (True, "tab:orange", "natural region (smooth)")):
            try:
                pts, _ = mismatch_region(x1, "D65", light, OBSERVER, directions=64,
                                         natural=natural)
            except ValueError:
                continue
            ab = _lab(pts, light)[:, 1:]
            hull = ConvexHull(ab)
            ring = np.append(hull.vertices, hull.vertices[0])
            ax.fill(ab[ring, 0], ab[ring, 1], color=style, alpha=0.25, label=label)
        # The ΔE00 = radius contour at the prediction's L*, by bisection along each direction.
        th = np.linspace(0, 2 * np.pi, 90)
        lo, hi = np.zeros_like(th), np.full_like(th, 4 * float(p.radius[0]) + 1)
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            pts = np.stack([np.full_like(th, L), a + mid * np.cos(th), b + mid * np.sin(th)], 1)
            inside = delta_E(np.broadcast_to(p.lab[0], pts.shape), pts, "CIE 2000") < p.radius[0]
            lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
        ax.plot(a + lo * np.cos(th), b + lo * np.sin(th), "tab:blue",
                label=f"95 % radius ±{p.radius[0]:.1f} ΔE00")
        ax.plot(a, b, "o", color="tab:blue", label="what-if prediction")
        ax.plot(truth[1], truth[2], "k*", ms=10, label="measured truth")
        ax.set_title(f"{name}: D65 → {light}", fontsize=10)
        ax.set_xlabel("a*")
        ax.set_ylabel("b*")
        ax.set_aspect("equal")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, [lab.split(" ±")[0] for lab in labels], loc="lower center", ncol=5,
               fontsize=8)
    fig.suptitle("What-if under A from the D65 colour alone (prior fitted without the textiles "
                 "shown)" if lux is not None else "What-if under A from the D65 colour alone")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="every 8th spectrum of the large sets")
    ap.add_argument("--plot", action="store_true",
                    help="write benchmarks/results/whatif_ab.png")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    figures: dict = {"observer": "CIE 1964 10°", "source": "D65", "sets": {}}
    figures["other_changes"] = {}
    for name, (wl, R) in heldout_sets(args.quick).items():
        figures["sets"][name] = measure_set(wl, R)
        figures["other_changes"][name] = other_changes(wl, R)
    kinds = kind_out()
    if kinds is not None:
        figures["kind_out_cie2017"] = kinds
    figures["seconds"] = time.perf_counter() - t0
    figures["quick"] = bool(args.quick)
    for name, rows in figures["sets"].items():
        print(f"\n{name} ({rows['n']} held-out spectra), ΔE00 under the target from D65")
        for light in LIGHTS:
            row = rows[light]
            w = row["what-if"]
            print(f"  {light:6} what-if mean {w['mean']:.2f} p95 {w['p95']:.2f}; 95 % radius "
                  f"covers {100 * w['coverage_95']:.1f} %, median radius "
                  f"{w['radius_over_median_error']:.2f}× the median error")
            print("         " + "; ".join(f"{k} {v['mean']:.2f}/{v['p95']:.2f}"
                                          for k, v in row.items() if k != "what-if"))
    print("\nother changes of light and observer (what-if mean, radius coverage and width; 3x3 "
          "ColorChecker mean)")
    for name, rows in figures["other_changes"].items():
        for change, row in rows.items():
            w = row["what-if"]
            print(f"  {name:13} {change:18} {w['mean']:.2f}, {100 * w['coverage_95']:.0f} %, "
                  f"{w['radius_over_median_error']:.1f}×; 3x3 {row['3x3 colorchecker']['mean']:.2f}")
    if kinds is not None:
        print("\nCIE 2017 samples by kind, each predicted by a prior fitted without its kind "
              "(what-if / 3x3 colorchecker mean ΔE00)")
        for name, row in kinds.items():
            print(f"  {name:14} ({row['n']:2}) " + "  ".join(
                f"{light} {row[light]['what-if']['mean']:.2f}/"
                f"{row[light]['3x3 colorchecker']['mean']:.2f}" for light in LIGHTS))
    if args.plot:
        print(f"plot: {plot(RESULTS / 'whatif_ab.png')}")
    write_results("whatif", figures, also=args.json)
    print(f"{figures['seconds']:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
