"""The tree stays lint-clean and the package type-checks (configuration in pyproject.toml).

ruff and mypy are test dependencies (the ``test`` extra), so these run wherever the suite runs;
``make lint`` runs the same two commands by hand.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)


def test_ruff_finds_nothing():
    out = _run("ruff", "check", "--no-cache", "showroom", "tests", "benchmarks", "scripts")
    assert out.returncode == 0, out.stdout + out.stderr


def test_ruff_sees_a_planted_finding(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import os\n")
    out = _run("ruff", "check", "--no-cache", "--config", str(ROOT / "pyproject.toml"), str(bad))
    assert out.returncode == 1 and "F401" in out.stdout


def test_package_type_checks():
    out = _run("mypy", "--cache-dir", str(ROOT / ".mypy_cache"))
    assert out.returncode == 0, out.stdout + out.stderr
