"""The HTML report of ``showroom crossval``: images side by side, ΔE heat maps, tables, a plot.

:func:`write_report` writes into an existing folder (the command builds it beside the final one and
renames it into place): ``index.html``, ``results.json``, ``images/``, ``maps/`` and
``plots/summary.png``.  Device images are shown as sRGB (linear sRGB clipped to [0, 1], encoded):
the camera's view with its white balance fixed at D65, so renders under A look orange.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..colour.difference import delta_E
from ..colour.encoding import srgb_encode
from ..io.atomic import atomic_path
from ..io.images import write_image
from ..io.jsonio import write_json
from ..io.report import Report
from .compare import write_delta_e_map
from .scene_white import device_Lab

__all__ = ["write_report", "write_summary_plot"]

# Heat-map ranges, fixed per experiment so that maps compare at a glance.
_VMAX = {"cups": 2.0, "whatif": 3.0, "fabric": 3.0, "yarn": 4.0}


def _display(linear) -> np.ndarray:

    return srgb_encode(np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0))


def _save(folder: Path, rel: str, encoded) -> Path:

    path = folder / rel
    write_image(path, np.asarray(encoded, dtype=np.float64), bit_depth="uint8", encoding="srgb")
    return path


def _map(folder: Path, rel: str, dE, mask, vmax, title) -> Path:

    return write_delta_e_map(folder / rel, dE, mask=mask, vmax=vmax, title=title)


def _f(v, digits: int = 3) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def _part(s: dict, variant: str, part: str) -> str:
    v = s["variants"].get(variant, {}).get(f"on_{part}_wall")
    if not v:
        return ""
    return (f" (the '{variant}' transfer judged on the {part} wall alone: off-diagonal mean "
            f"{v['offdiag_mean']:.2f}, max {v['offdiag_max']:.2f} ΔE94, {v['pixels']} pixels)")


def _cups(report, folder: Path, s: dict, imgs: dict) -> None:

    names = s["colourways"]
    report.heading("a. Cups: dichromatic transfer against renders (Table 6.3)")
    light = s["light"]
    report.paragraph(
        f"One cup geometry in four ColorChecker colours as plastic, {s['size'][0]}×{s['size'][1]} "
        f"px at {s['spp']} spp, compared on {s['binning']}×{s['binning']}-binned pixels "
        f"({s['pixels']} of them on the outer wall). Rows: source; columns: target. Each entry is "
        "the mean ΔE94 (graphic-arts weights) between the rendered target and the target "
        "synthesised from the source by the dichromatic pipeline (source α, β; target body colour "
        "from the target render's own separation). V_S is known from the scene's lights "
        f"({', '.join(f'{v:.4f}' for v in light['V_S'])}, linear sRGB); CIELAB is relative to a "
        f"white diffuser at the cup facing the key light (Y = {light['white_Y']:.3f} on the "
        "render's scale).")
    rows = [[src] + [s["matrix"][i][j] for j in range(len(names))] for i, src in enumerate(names)]
    rows.append(["noise floor"] + [s["noise_floor_per_target"][t] for t in names])
    report.heading(f"Outer wall (headline): off-diagonal mean {s['offdiag_mean']:.3f}, max "
                   f"{s['offdiag_max']:.3f}, noise floor {s['noise_floor']:.3f}", 3)
    report.table(["source \\ target", *names], rows)
    g = s["goal"]
    report.paragraph(
        f"Goal: noise floor ≤ {g['noise_floor']} ({s['noise_floor']:.3f}), off-diagonal mean ≤ "
        f"floor + {g['offdiag_mean_above_floor']} ({s['offdiag_mean']:.3f} ≤ "
        f"{s['noise_floor'] + g['offdiag_mean_above_floor']:.3f}), max ≤ floor + "
        f"{g['offdiag_max_above_floor']} ({s['offdiag_max']:.3f} ≤ "
        f"{s['noise_floor'] + g['offdiag_max_above_floor']:.3f}): "
        f"{'met' if s['goal_met'] else 'not met'}. The chapter: off-diagonal mean "
        f"{s['chapter']['offdiag_mean']}, max {s['chapter']['offdiag_max']}. {s['noise_method']}.")
    report.heading("Regions of the cup", 3)
    vrows = [[k, v["regions"], v["pixels"], v["offdiag_mean"], v["offdiag_max"], v["diag_mean"],
              v["noise_floor"], "yes" if v["goal_met"] else "no"]
             for k, v in s["variants"].items()]
    report.table(["region", "regions", "pixels", "off-diag mean", "off-diag max", "diagonal mean",
                  "noise floor", "goal met"], vrows)
    share = ", ".join(f"{c} {100 * v:.0f} %" for c, v in s["whole_R_B_on_inner_wall"].items())
    report.paragraph(
        "'whole' separates every cup pixel as one region (the chapter's protocol); 'segmented' "
        "separates the outer and the inner wall apart (§6.5 step 7). The inner wall is lit by the "
        "cup's own reflected light as well as the lamps: its body colour is the dye's spectrum "
        "times itself, more saturated, outside the one-V_B dichromatic model. R_B (the 10 % of "
        "pixels farthest from V_S) then falls on the inner wall — share of the whole-cup R_B on "
        f"the inner wall: {share} — and V_B is the interreflected colour, wrong for the outer "
        f"wall{_part(s, 'whole', 'outer')}. Separated apart, the inner wall still misfits"
        f"{_part(s, 'segmented', 'inner')}: its chromaticity changes with the number of bounces "
        "and its highlights mirror the cup's own coloured wall, not the lamps.", note=True)
    renders, masks, synth = imgs["renders"], imgs["masks"], imgs["synth"]
    figs = [(_save(folder, f"images/cups/{c}.png", _display(renders[c])), f"{c} (render)")
            for c in names]
    overlay = _display(renders[names[0]]) * 0.35
    overlay[masks["outer"]] = (0.1, 0.8, 0.3)
    overlay[masks["inner"]] = (0.9, 0.2, 0.8)
    figs.append((_save(folder, "images/cups/regions.png", overlay),
                 "regions: outer wall (green), inner wall (magenta)"))
    report.figures(figs)
    lit = imgs["light"]
    for variant in ("outer", "whole"):
        if variant not in synth:
            continue
        ev = imgs["evaluate"][variant]
        matrix = np.array(s["variants"][variant]["matrix"])
        figs = []
        for j, t in enumerate(names):
            col = [matrix[i, j] if i != j else -1 for i in range(len(names))]
            src = names[int(np.argmax(col))]
            img = synth[variant][(src, t)]
            dE = np.zeros(ev.shape)
            dE[ev] = delta_E(device_Lab(renders[t][ev], lit), device_Lab(img[ev], lit), "CIE 1994")
            figs.append((_save(folder, f"images/cups/{variant}_{src}_to_{t}.png", _display(img)),
                         f"{t} from {src} ({variant})"))
            figs.append((_map(folder, f"maps/cups/{variant}_{src}_to_{t}_dE94.png", dE, ev,
                              _VMAX["cups"], f"ΔE94 {src}→{t}, {variant}"),
                         f"ΔE94 map, mean {matrix[names.index(src), j]:.2f}"))
        report.heading(f"Worst source for each target, region '{variant}'", 3)
        report.figures(figs)


def _whatif(report, folder: Path, s: dict, imgs: dict) -> None:
    report.heading("b. Illuminant what-if: A and FL11 predicted from the D65 render")
    report.paragraph(
        f"Each cup rendered under D65 and under {', '.join(s['targets'])}; the D65 render is "
        "carried to the target light by each method and compared with the target render "
        f"({s['metric']}). Body pixels: the outer wall where the interface reflection carries "
        f"under {100 * s['body_highlight_share']:.0f} % of the luminance. {s['training_note']}.")
    report.table(["method", "what it does"], [[k, v] for k, v in s["methods"].items()])
    for c, entry in s["colourways"].items():
        for tgt, res in entry.items():
            report.heading(f"{c} cup, D65 → {tgt}", 3)
            report.table(["method", "ΔE00 cup", "ΔE00 body", "ΔE00 cup p95"],
                         [[m, v["cup"], v["body"], v["cup_p95"]]
                          for m, v in res["methods"].items()],
                         best_col_min=True)
            mm = res.get("metamer_mismatch")
            if mm:
                report.paragraph(
                    f"Metamer mismatch region of the dye's colour known only by its D65 "
                    f"coordinates ({mm['method']}): under {tgt} its metamers reach "
                    f"{mm['max_dE00_from_centre']:.1f} ΔE00 from the region's centre and "
                    f"{mm['max_dE00_from_smooth']:.1f} from the smooth-spectrum guess (diameter "
                    f"{mm['diameter_dE00']:.1f}); natural metamers (slopes and curvatures "
                    "within those of real reflectances) "
                    + (f"reach {mm['natural']['max_dE00_from_smooth']:.1f} from the guess"
                       if "error" not in mm["natural"] else mm["natural"]["error"])
                    + ". A route inside is as good as coordinates allow; one outside is wrong "
                    "for every reflectance; a wide region says: measure the spectrum.")
                nat = mm["natural"].get("predictions", {})
                report.table(["route (flat colour)", "inside", "inside (natural)",
                              "ΔE00 to smooth guess", "ΔE00 outside"],
                             [[k, "yes" if v["inside"] else "no",
                               ("yes" if nat[k]["inside"] else "no") if k in nat else "-",
                               v["dE00_to_smooth"], v["dE00_outside"]]
                              for k, v in mm["predictions"].items()])
            im = imgs[c][tgt]
            figs = [(_save(folder, f"images/whatif/{c}_D65.png", _display(imgs[c]["source"])),
                     f"{c}, D65 render"),
                    (_save(folder, f"images/whatif/{c}_{tgt}.png", _display(im["truth"])),
                     f"{c}, {tgt} render")]
            for m in ("3x3", "root-polynomial", "spectral"):
                figs.append((_save(folder, f"images/whatif/{c}_{tgt}_{m}.png",
                                   _display(im["predictions"][m])), f"{tgt} by {m}"))
            report.figures(figs)
            report.figures([(_map(folder, f"maps/whatif/{c}_{tgt}_{m}_dE00.png", im["maps"][m],
                                  im["cup"], _VMAX["whatif"], f"ΔE00 {m}, D65→{tgt}"),
                             f"ΔE00 {m}: mean {res['methods'][m]['cup']:.2f} on the cup")
                            for m in ("3x3", "root-polynomial", "cat", "whatif", "spectral")
                            if m in res["methods"]])


def _fabric(report, folder: Path, s: dict, imgs: dict) -> None:
    report.heading("c. 2-D fabric mapping, β = 0 sanity check: an α·R swatch in two dyes")
    report.paragraph(
        f"{s.get('label', '')}. "
        f"The {s['weave']} swatch of the swatch board rendered alone ({s['frame']}, "
        f"{s['size'][0]}×{s['size'][1]} px, {s['spp']} spp) in its own dye ({s['source']}) and in "
        "each target colourway's dye; every 2-D mapping method maps the source render to the "
        "target render's mean colour, compared pixel by pixel (CIELAB of the sRGB values, D65, "
        "2°). "
        f"Default method: {s['default_method']}.")
    for tgt, e in s["targets"].items():
        report.heading(f"{s['source']} → {tgt} ({e['dye']})", 3)
        rows = [[m, v["dE00"], v["dE76"], v["dE00_p95"], v["clipped_pixels"]]
                for m, v in e["methods"].items()]
        rows.append(["noise floor (second seed)", e["noise_floor"]["dE00"],
                     e["noise_floor"]["dE76"], "", ""])
        report.table(["method", "mean ΔE00", "mean ΔE*ab", "ΔE00 p95", "clipped px"], rows,
                     best_col_min=True)
        im = imgs["targets"][tgt]
        best = e["best_method"]
        figs = [(_save(folder, f"images/fabric/{s['source']}.png", imgs["source"]),
                 f"{s['source']} (render)"),
                (_save(folder, f"images/fabric/{tgt}.png", im["truth"]), f"{tgt} (render)")]
        for m in dict.fromkeys((s["default_method"], best)):
            figs.append((_save(folder, f"images/fabric/{tgt}_{m}.png", im["mapped"][m]),
                         f"{tgt} by {m}"))
            figs.append((_map(folder, f"maps/fabric/{tgt}_{m}_dE00.png", im["maps"][m], None,
                              _VMAX["fabric"], f"ΔE00 {m} vs render"),
                         f"ΔE00 {m}: mean {e['methods'][m]['dE00']:.2f}"))
        report.figures(figs)


def _yarn(report, folder: Path, s: dict, imgs: dict) -> None:
    report.heading("c2. 2-D fabric mapping against yarn-level renders")
    report.paragraph(
        f"Woven (plain, twill, satin) and jersey-knit swatches of fibre curves on a backing, "
        f"{s['size'][0]}×{s['size'][1]} px at {s['spp']} spp, lit like a scanner (uniform "
        f"hemisphere) and like a showroom (key light at 45°, uniform fill). Truth: {s['truth']}. "
        f"Each method maps the {s['source']} render to the target's mean colour; the "
        f"dichromatic transfer is shown for the lit case. Noise floor: the two half-sample "
        f"truths' ΔE00 / √2. Near pairs: mean colours within {s['pair_limit_dE76']:.0f} ΔE*ab. "
        f"Default method: {s['default_method']}.")
    summ = s["summary"]
    report.table(["method", "mean ΔE00 (all)", "mean ΔE00 (near pairs)",
                  "worst excess over floor (near)"],
                 [[m, v["mean_dE00"], v["mean_dE00_near"], v["max_excess_near"]]
                  for m, v in summ["methods"].items()], best_col_min=True)
    goal = summ["default_goal_met"]
    report.paragraph(
        f"Ranking by mean ΔE00: {' < '.join(summ['ranking'])}. Goal (default within noise floor "
        f"+ 0.5 ΔE00 on every near pair): "
        f"{'no near pairs' if goal is None else 'met' if goal else 'not met'}.")
    for key, case in s["cases"].items():
        report.heading(f"{case['fabric']}, {case['lighting']}", 3)
        names = list(next(iter(case["targets"].values()))["methods"])
        rows = []
        for tgt, e in case["targets"].items():
            for m in names:
                v = e["methods"][m]
                rows.append([f"→ {tgt} ({e['pair_dE76']:.0f} ΔE*ab)", m, v["dE00"],
                             v["dE00_p95"], v["dE76"]])
            rows.append([f"→ {tgt}", "noise floor", e["noise_floor"]["dE00"],
                         e["noise_floor"]["dE00_p95"], e["noise_floor"]["dE76"]])
        report.table(["pair", "method", "mean ΔE00", "ΔE00 p95", "mean ΔE*ab"], rows)
        st = case["statistics"]
        report.paragraph(
            f"Source texture: W_Y {st['W_Y']:.1f}, slopes R/G/B "
            f"{st['slope']['R']:.2f}/{st['slope']['G']:.2f}/{st['slope']['B']:.2f}, m p5–p95 "
            f"{st['m']['p5']:.2f}–{st['m']['p95']:.2f}; light after 1, 2, 3 dye interactions: "
            f"{', '.join(f'{100 * v:.0f} %' for v in case['bounce_shares'][1:4])}.", note=True)
        im = imgs[key]
        base = f"images/yarn/{case['fabric']}_{case['lighting']}"
        figs = [(_save(folder, f"{base}_{s['source']}.png", im["source"]),
                 f"{s['source']} (render)")]
        for tgt, t in im["targets"].items():
            e = case["targets"][tgt]
            figs.append((_save(folder, f"{base}_{tgt}.png", t["truth"]), f"{tgt} (render)"))
            for m in dict.fromkeys((s["default_method"], e["best_method"])):
                figs.append((_map(folder, f"maps/yarn/{case['fabric']}_{case['lighting']}_{tgt}_"
                                          f"{m.replace(' ', '_')}.png", t["maps"][m], None,
                                  _VMAX["yarn"], f"ΔE00 {m}"),
                             f"→ {tgt}, {m}: mean {e['methods'][m]['dE00']:.2f}"))
        report.figures(figs)


def _patches(report, s: dict) -> None:
    report.heading("d. The renderer's own colorimetry: flat ColorChecker patches")
    report.paragraph(
        f"24 ColorChecker reflectances and a perfect white as flat head-on patches "
        f"({s['spp']} spp, "
        f"{s['film']}) against {s['reference']}; ΔE00 relative to each light's white. Worst: "
        f"{s['max_dE00']:.3f}.")
    report.table(["illuminant", "max ΔE00", "mean ΔE00", "white ΔE00"],
                 [[k, v["max_dE00"], v["mean_dE00"], v["white_dE00"]]
                  for k, v in s["illuminants"].items()])


def write_summary_plot(path, summary: dict) -> Path:
    """Four panels: the cups matrix, the cups regions against the noise floor, the what-if
    methods and the 2-D methods."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure


    cups, whatif, fabric = summary["cups"], summary["whatif"], summary["fabric"]
    fig = Figure(figsize=(16, 4.2), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 4)
    names = cups["colourways"]
    m = np.array(cups["matrix"])
    ax = axes[0]
    im = ax.imshow(m, cmap=matplotlib.colormaps["viridis"], vmin=0)
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(j, i, f"{m[i, j]:.2f}", ha="center", va="center", fontsize=8,
                    color="w" if m[i, j] < 0.6 * m.max() else "k")
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("target")
    ax.set_ylabel("source")
    ax.set_title(f"cups, outer wall: mean ΔE94 (floor {cups['noise_floor']:.2f})", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.046)
    ax = axes[1]
    variants = cups["variants"]
    x = np.arange(len(variants))
    ax.bar(x - 0.2, [v["offdiag_mean"] for v in variants.values()], 0.4, label="off-diag mean")
    ax.bar(x + 0.2, [v["offdiag_max"] for v in variants.values()], 0.4, label="off-diag max")
    ax.plot(x, [v["noise_floor"] for v in variants.values()], "k_", ms=30, mew=2,
            label="noise floor")
    ax.axhline(cups["chapter"]["offdiag_mean"], color="0.5", ls="--", lw=1, label="chapter mean")
    ax.set_xticks(x, list(variants))
    ax.set_ylabel("ΔE94")
    ax.set_title("cups: region of the cup", fontsize=9)
    ax.legend(fontsize=7)
    ax = axes[2]
    methods = [k for k in whatif["methods"] if k != "none"]
    groups = [(c, t) for c, e in whatif["colourways"].items() for t in e]
    width = 0.8 / max(len(groups), 1)
    for k, (c, t) in enumerate(groups):
        vals = [whatif["colourways"][c][t]["methods"][mm]["body"] for mm in methods]
        ax.bar(np.arange(len(methods)) + (k - (len(groups) - 1) / 2) * width, vals, width,
               label=f"{c}, {t}")
    ax.set_xticks(range(len(methods)), methods, rotation=20, fontsize=8)
    ax.set_ylabel("mean ΔE00, body pixels")
    ax.set_title("what-if from D65", fontsize=9)
    ax.legend(fontsize=7)
    ax = axes[3]
    mnames = fabric["methods"]
    tg = list(fabric["targets"])
    width = 0.8 / max(len(tg), 1)
    for k, t in enumerate(tg):
        vals = [fabric["targets"][t]["methods"][mm]["dE00"] for mm in mnames]
        ax.bar(np.arange(len(mnames)) + (k - (len(tg) - 1) / 2) * width, vals, width,
               label=f"→ {t}")
    floors = [fabric["targets"][t]["noise_floor"]["dE00"] for t in tg]
    ax.axhline(float(np.mean(floors)), color="k", lw=1, ls=":", label="noise floor")
    ax.set_xticks(range(len(mnames)), mnames, rotation=20, fontsize=8)
    ax.set_ylabel("mean ΔE00")
    ax.set_title(f"2-D: {fabric['weave']} {fabric['source']} → targets", fontsize=9)
    ax.legend(fontsize=7)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(str(tmp), format="png")
    return path


def write_report(result, folder) -> Path:
    """Write the report of a :class:`~showroom.validate.crossval.CrossvalResult` into
    ``folder``; returns the path of ``index.html``."""
    folder = Path(folder)
    s = result.summary
    report = Report("showroom crossval: the image pipeline against physical renders", folder)
    st = s["settings"]
    report.paragraph(
        f"Mitsuba 3 ({s['variant']}) renders are the ground truth: no formula of the image "
        f"pipeline wrote them. Device: {s['device']}. {s['renders']} renders, "
        f"{s['timings_s']['total']:.0f} s in all ({s['timings_s']['render']:.0f} s rendering)"
        + (" — quick setting: tiny renders, coarse numbers." if st["quick"] else "."))
    plot = write_summary_plot(folder / "plots" / "summary.png", s)
    report.figures([(plot, "summary")], wide=True)
    _cups(report, folder, s["cups"], result.images["cups"])
    _whatif(report, folder, s["whatif"], result.images["whatif"])
    _fabric(report, folder, s["fabric"], result.images["fabric"])
    if "yarn" in s:
        _yarn(report, folder, s["yarn"], result.images["yarn"])
    _patches(report, s["patches"])
    write_json(folder / "results.json", s)
    return report.write()
