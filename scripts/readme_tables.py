"""Check the figures the README and docs/guide.md quote against benchmarks/results/*.json.

Every benchmark writes its figures, with the machine, the date and the commit, to
``benchmarks/results/NAME.json`` (``benchmarks/common.py: write_results``).  This script knows
where each figure the README quotes comes from, formats the measured value the way the README
writes it, and reports every figure that the README does not show as measured:

    .venv/bin/python scripts/readme_tables.py            # check; exit 1 on a mismatch
    .venv/bin/python scripts/readme_tables.py --list     # every figure, its source and value

A figure whose results file is absent (its benchmark not run on this machine yet) is listed as
"not measured here" and does not fail the check.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
# Where the figures stand: the README (the short version) and the guide (the full reference).
DOCUMENTS = (ROOT / "README.md", ROOT / "docs" / "guide.md")


def documents() -> str:
    """The text the figures are looked for in: the README and the guide, one after the other."""
    return "\n".join(p.read_text(encoding="utf-8") for p in DOCUMENTS)


def _row(rows: list[dict], **match: str) -> dict:
    for r in rows:
        if all(r.get(k) == v for k, v in match.items()):
            return r
    raise KeyError(f"no row with {match}")


@dataclass(frozen=True)
class Figure:
    """One number the README quotes: the results file, how to read it, how the README writes it."""

    name: str
    results: str  # benchmarks/results/<results>.json
    value: Callable[[dict], float] | None  # figures → the number
    decimals: int
    context: str  # text the README has around it, "{}" where the number stands
    # figures → the README's text itself, where it is more than one number (a table row)
    text: Callable[[dict], str] | None = None


def _illuminant(target: str, route: str, key: str) -> Callable[[dict], float]:
    return lambda f: _row(f["rows"], device="xyz", target=target, route=route)[key]


def _speed(image: str, method: str) -> Callable[[dict], float]:
    return lambda f: f["images"][image]["methods"][method]["ratio_to_copy"]


_SPEED_ROWS = (("uint8", "8-bit"), ("uint16", "16-bit"), ("half", "half, linear"))


def _web(product: str, illuminant: str, view: str,
         key: str = "region_mean_dE00") -> Callable[[Any], Any]:
    """A record of benchmarks/results/web_fidelity.json (its figures: a list of records)."""
    return lambda f: _row(f, product=product, illuminant=illuminant, view=view)[key]


_WEB_ROWS = (("materials-variants-shoe", "shoe, Beach knit"),
             ("glam-velvet-sofa", "sofa, Pale Pink velvet"),
             ("sheen-chair", "chair, Mango velvet"),
             ("clearcoat-wicker", "wicker (preview only)"))
_WEB_LIGHTS = ("D65", "A", "FL11")


def _web_row(product: str, label: str) -> Callable[[Any], str]:
    """The guide's row of one product's fabric-region mean ΔE00 per view and light (– where
    the view was not measured: the wicker's page)."""
    def cell(f: Any, ill: str, view: str) -> str:
        found = [r for r in f if r.get("product") == product and r.get("illuminant") == ill
                 and r.get("view") == view and r.get("region_mean_dE00") is not None]
        return f"{found[0]['region_mean_dE00']:.2f}" if found else "–"

    def row(f: Any) -> str:
        cells = [cell(f, ill, view) for view in ("webgl", "preview") for ill in _WEB_LIGHTS]
        return f"| {label} | " + " | ".join(cells) + " |"
    return row


def _stress(formula: str) -> Callable[[dict], float]:
    return lambda f: _row(f["rows"], dataset="combined", formula=formula)["STRESS"]


# The what-if table (README "What-if under another light"): one row per held-out set and light,
# every cell formatted as the README writes it.
_WHATIF_SETS = (("tcs+vs", "TCS + VS"), ("tm30-4880", "IES TM-30"), ("munsell-1269", "Munsell"))
_WHATIF_LIGHTS = ("A", "FL11", "LED-B3")


def _whatif_row(key: str, label: str, light: str) -> Callable[[dict], str]:
    def row(f: dict) -> str:
        s = f["sets"][key]
        r = s[light]
        w = r["what-if"]
        cells = [f"{label} ({s['n']})", light, f"{w['mean']:.2f} / {w['p95']:.2f}",
                 f"{100 * w['coverage_95']:.1f} %", f"{w['radius_over_median_error']:.1f}",
                 f"{r['3x3 colorchecker']['mean']:.2f}", f"{r['smooth (Jakob 2019)']['mean']:.2f}",
                 f"{r['reference: best 3x3 on these']['mean']:.2f}"]
        return "| " + " | ".join(cells) + " |"
    return row


# The what-if relight table (README, after the what-if table): held-out sets and the crossval cups.
_RELIGHT_LIGHTS = ("A", "FL11")


def _relight_row(key: str, label: str, light: str) -> Callable[[dict], str]:
    def row(f: dict) -> str:
        s = f["sets"][key]
        r = s[light]
        cells = [f"{label} ({s['n']})", light, f"{r['one colour']['3x3']:.2f}",
                 f"{r['one colour']['whatif']:.2f}", f"{r['chart']['whatif']:.2f}"]
        return "| " + " | ".join(cells) + " |"
    return row


def _render_relight_row(label: str, section: str, name: str, light: str,
                        field: str) -> Callable[[dict], str]:
    """A relight row of a rendered object (the crossval cups, the product's cushion): the 3×3
    and the what-if ΔE00 of ``field`` for colourway ``name`` of ``section`` under ``light``."""
    def row(f: dict) -> str:
        m = f[section]["colourways"][name][light]
        return f"| {label} | {light} | {m['3x3'][field]:.2f} | {m['whatif'][field]:.2f} | |"
    return row


def _product_speed_row(product: str) -> Callable[[dict], str]:
    """The guide's row of one product's wait against its Mitsuba sampling alone
    (bench_product.py at 192², 32 spp)."""
    def row(f: Any) -> str:  # the figures: a list of records
        r = _row(f, product=product)
        return (f"| {product} | {r['total_s']:.2f} | {r['mitsuba_sampling_s']:.2f} | "
                f"{r['total_over_sampling']:.2f}× | {r['second_colourway_s']:.2f} | "
                f"{r['second_colourway_sampling_s']:.2f} | {r['second_over_sampling']:.2f}× |")
    return row


FIGURES: tuple[Figure, ...] = (
    Figure("WebGL worst fabric mean", "web_fidelity",
           lambda f: max(r["region_mean_dE00"] for r in f if r["view"] == "webgl"
                         and r["illuminant"] in ("D65", "A")), 2,
           "its fabric lies within {} ΔE00"),
    Figure("WebGL shoe sole L*", "web_fidelity",
           lambda f: _web("materials-variants-shoe", "D65", "webgl", "sole_L")(f)["webgl"], 2,
           "sole is L* {} on"),
    Figure("physical shoe sole L*", "web_fidelity",
           lambda f: _web("materials-variants-shoe", "D65", "webgl", "sole_L")(f)["physical"], 2,
           "against {}."),
    *(Figure(f"web fidelity {label}", "web_fidelity", None, 2, "{}", text=_web_row(product, label))
      for product, label in _WEB_ROWS),
    Figure("T_L 3×3 D65→A in sample", "illuminant", _illuminant("A", "3x3", "in_sample_mean"),
           2, "| {} / "),
    Figure("T_L 3×3 D65→A out of sample", "illuminant",
           _illuminant("A", "3x3", "out_of_sample_mean"), 2, " / {} (max"),
    Figure("T_L 3×3 D65→A out of sample, max", "illuminant",
           _illuminant("A", "3x3", "out_of_sample_max"), 1, "(max {})"),
    Figure("root-polynomial 2 out of sample", "illuminant",
           _illuminant("A", "root-polynomial 2", "out_of_sample_mean"), 2, "out of sample | {} |"),
    Figure("spectral (Otsu 2018) D65→A", "illuminant",
           _illuminant("A", "spectral, Otsu 2018", "out_of_sample_mean"), 2, "| {} / "),
    Figure("spectral (Otsu 2018) D65→FL11", "illuminant",
           _illuminant("FL11", "spectral, Otsu 2018", "out_of_sample_mean"), 2, " / {} |"),
    Figure("3×3 D65→D50 in sample", "illuminant", _illuminant("D50", "3x3", "in_sample_mean"),
           2, "| {} (chapter: 0.385)"),
    Figure("root-polynomial fitted on the test colours, A", "illuminant",
           _illuminant("A", "reference: rp3 fit on 99", "out_of_sample_mean"), 2, "leaves {} (A)"),
    Figure("root-polynomial fitted on the test colours, FL11", "illuminant",
           _illuminant("FL11", "reference: rp3 fit on 99", "out_of_sample_mean"), 2,
           "and {} (FL11)"),
    Figure("coffee self-transfer, one body colour", "coffee",
           lambda f: f["self_dE00_dichromatic"]["mean"], 2, "| {} / "),
    Figure("STRESS CIELAB, combined", "formula_performance", _stress("CIELAB"), 1, "CIELAB {},"),
    Figure("STRESS CIE94, combined", "formula_performance", _stress("CIE94"), 1, "CIE94 {},"),
    Figure("STRESS CIEDE2000, combined", "formula_performance", _stress("CIEDE2000"), 1,
           "CIEDE2000 {},"),
    Figure("STRESS CMC(1:1), combined", "formula_performance", _stress("CMC(1:1)"), 1,
           "CMC(1:1) {} "),
    Figure("wicker self-reproduction, interreflection", "mapping_quality",
           lambda f: f["self_reproduction"]["wicker"]["interreflection"], 2, "**{}**"),
    Figure("wicker self-reproduction, scaled (6.4)", "mapping_quality",
           lambda f: f["self_reproduction"]["wicker"]["scaled"], 2, "| {} |"),
) + tuple(
    Figure(f"recolour speed, {label} {method}", "recolour_speed", _speed(image, method), 1,
           f"| {label} | `{method}` | {{}}× |")
    for image, label in _SPEED_ROWS
    for method in ("additive", "scaled", "linear", "interreflection")
) + tuple(
    Figure(f"what-if {label} {light}", "whatif", None, 0, "{}",
           text=_whatif_row(key, label, light))
    for key, label in _WHATIF_SETS
    for light in _WHATIF_LIGHTS
) + tuple(
    Figure(f"what-if relight {label} {light}", "whatif_relight", None, 0, "{}",
           text=_relight_row(key, label, light))
    for key, label in _WHATIF_SETS
    for light in _RELIGHT_LIGHTS
) + tuple(
    Figure(f"what-if relight {cup} cup {light}", "whatif_relight", None, 0, "{}",
           text=_render_relight_row(f"{cup} cup render", "cups", cup, light, "cup"))
    for cup in ("red", "yellow")
    for light in _RELIGHT_LIGHTS
) + tuple(
    Figure(f"what-if relight {cw} cushion {light}", "whatif_relight", None, 0, "{}",
           text=_render_relight_row(f"{cw} cushion render (product)", "product", cw, light,
                                    "dE00_mean"))
    for cw in ("navy", "sage")
    for light in _RELIGHT_LIGHTS
) + tuple(
    Figure(f"product run {product} at 192²: total and second colourway against sampling alone",
           "product_192",
           None, 1, "{}", text=_product_speed_row(product))
    for product in ("shoe", "sofa", "chair")
)


def _load(name: str) -> dict | None:
    path = RESULTS / f"{name}.json"
    if not path.exists():
        return None
    return json.loads(path.read_text(encoding="utf-8"))


def check(readme: str, figures: tuple[Figure, ...] = FIGURES) -> list[tuple[Figure, str, str]]:
    """``(figure, measured text, status)`` for every figure: ``ok``, ``MISMATCH`` or
    ``not measured here``."""
    out = []
    cache: dict[str, dict | None] = {}
    for fig in figures:
        if fig.results not in cache:
            cache[fig.results] = _load(fig.results)
        record = cache[fig.results]
        if record is None:
            out.append((fig, "", "not measured here"))
            continue
        if fig.text is not None:
            text = fig.text(record["figures"])
        elif fig.value is not None:
            text = f"{fig.value(record['figures']):.{fig.decimals}f}"
        else:
            raise ValueError(f"figure {fig.name!r} has neither a value nor a text")
        out.append((fig, text, "ok" if fig.context.format(text) in readme else "MISMATCH"))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--readme", help="one file to check instead of the README and the guide")
    ap.add_argument("--list", action="store_true", help="list every figure, not only mismatches")
    args = ap.parse_args(argv)
    readme = Path(args.readme).read_text(encoding="utf-8") if args.readme else documents()
    rows = check(readme)
    bad = [r for r in rows if r[2] == "MISMATCH"]
    for fig, text, status in rows:
        if args.list or status == "MISMATCH":
            record = _load(fig.results) or {}
            print(f"{status:18s} {fig.name}: measured {text or '-'} "
                  f"(benchmarks/results/{fig.results}.json, commit {record.get('commit', '-')}); "
                  f"the docs should read {fig.context.format(text)!r}" if text else
                  f"{status:18s} {fig.name} (run benchmarks/bench_{fig.results}.py)")
    measured = sum(r[2] != "not measured here" for r in rows)
    print(f"{len(rows) - len(bad) - (len(rows) - measured)} of {measured} measured figures match "
          f"the README and the guide; {len(rows) - measured} not measured here")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
