"""The measured fidelity of the page's views: how far the 3-D view (WebGL) and the pyrender
preview of a product lie from its physical render, per light, as the fidelity benchmark measured
them (``benchmarks/bench_web_fidelity.py`` writes ``benchmarks/results/web_fidelity.json``: the
fabric region's mean colour, CIEDE2000, same camera, light and colourway).

:func:`product_fidelity` is the ``fidelity`` field of ``GET /api/products/{id}``, the figure the
page states beside each view ("within x ΔE00 of the physical render"); None where the product was
not measured or the results file is not here (an installed package without the repository)."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

__all__ = ["RESULTS_FILE", "fidelity_records", "product_fidelity", "webgl_note"]

# showroom/app/server/fidelity.py → the repository's benchmarks/results (docs/benchmarks.md).
RESULTS_FILE = Path(__file__).resolve().parents[3] / "benchmarks" / "results" / "web_fidelity.json"
_SOURCE = "benchmarks/results/web_fidelity.json"


@functools.lru_cache(maxsize=4)
def _read(path: str, _mtime_ns: int) -> tuple[dict, ...]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return ()
    figures = doc.get("figures") if isinstance(doc, dict) else None
    if not isinstance(figures, list):
        return ()
    return tuple(r for r in figures if isinstance(r, dict) and "region_mean_dE00" in r)


def fidelity_records(path: Path = RESULTS_FILE) -> tuple[dict, ...]:
    """The results file's records (``product``, ``file``, ``illuminant``, ``view``,
    ``region_mean_dE00``, …); empty where it is missing or unreadable."""
    try:
        mtime = Path(path).stat().st_mtime_ns
    except OSError:
        return ()
    return _read(str(path), mtime)


def _text(value: float) -> str:
    return f"within {value:.1f} ΔE00 of the physical render"


def product_fidelity(product: Any, path: Path = RESULTS_FILE) -> dict | None:
    """``{"source", "views": {view: {illuminant: {"region_mean_dE00", "pixel_mean_dE00",
    "text"}}}}`` for a catalogue product (matched by its file's name), or None."""
    name = Path(str(getattr(product, "path", "") or "")).name
    views: dict[str, dict[str, dict]] = {}
    for r in fidelity_records(path):
        if not name or r.get("file") != name or r.get("region_mean_dE00") is None:
            continue
        value = float(r["region_mean_dE00"])
        views.setdefault(str(r.get("view")), {})[str(r.get("illuminant"))] = {
            "region_mean_dE00": value, "pixel_mean_dE00": r.get("pixel_mean_dE00"),
            "colour": r.get("colour"), "text": _text(value)}
    if not views:
        return None
    return {"source": _SOURCE, "measure": "the fabric region's mean colour, CIEDE2000, against "
            "the physical render (Mitsuba, spectral) from the same camera, light and colourway",
            "views": views}


def webgl_note(product: Any, illuminant: str, path: Path = RESULTS_FILE) -> str:
    """The 3-D view's ``X-Showroom-Note``: its measured figure under ``illuminant`` where the
    benchmark has one."""
    fid = product_fidelity(product, path)
    got = (fid or {}).get("views", {}).get("webgl", {}).get(illuminant)
    head = "3-D view (WebGL) lit by the physical studio's lights"
    if got is None:
        return f"{head}: not measured for this product under {illuminant}; RGB, no metamerism"
    return (f"{head}: fabric {got['text'].replace('ΔE00', 'dE00')} under {illuminant}; RGB, "
            "no metamerism")
