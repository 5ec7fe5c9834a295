"""The figures the README and docs/guide.md quote are the ones in benchmarks/results
(scripts/readme_tables.py)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("readme_tables", ROOT / "scripts" / "readme_tables.py")
readme_tables = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = readme_tables  # dataclasses look their module up
spec.loader.exec_module(readme_tables)


def test_readme_figures_match_the_results_files():
    rows = readme_tables.check(readme_tables.documents())
    bad = [f"{fig.name}: measured {text}, README should read {fig.context.format(text)!r}"
           for fig, text, status in rows if status == "MISMATCH"]
    assert bad == []
    assert any(status == "ok" for _, _, status in rows)  # the committed results are read


def test_a_changed_figure_is_caught():
    readme = readme_tables.documents()
    rows = readme_tables.check(readme)
    fig, text, status = next(r for r in rows if r[2] == "ok")
    wrong = readme.replace(fig.context.format(text), fig.context.format("9" * len(text)))
    statuses = {f.name: s for f, _, s in readme_tables.check(wrong)}
    assert statuses[fig.name] == "MISMATCH"
