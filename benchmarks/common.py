"""Shared pieces of the benchmarks: where the real data are, a timer, the results file, and
the loopback address, a free port and headless Chromium of the benchmarks that serve the page."""

from __future__ import annotations

import argparse
import socket
import time
from pathlib import Path

from showroom.io.jsonio import to_jsonable, write_json

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


HOST = "127.0.0.1"  # the benchmarks' servers listen on the loopback interface only
# Headless Chromium as the benchmarks drive the page (tests/conftest.py's settings): WebGL in
# software (SwiftShader), no network of its own.
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]


def free_port() -> int:
    """A TCP port on :data:`HOST` that nothing listens on now."""
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def bench_parser(doc: str | None, json: bool = True) -> argparse.ArgumentParser:
    """A benchmark's command line: its description the first paragraph of its docstring
    (``doc``), and with ``json`` the option ``--json FILE``, the file :func:`write_results`
    (``also``) writes the figures to beside benchmarks/results/NAME.json."""
    ap = argparse.ArgumentParser(description=(doc or "").split("\n\n")[0])
    if json:
        ap.add_argument("--json", type=Path, metavar="FILE",
                        help="also write the figures to this file")
    return ap


def shared(*parts: str) -> Path | None:
    p = SHARED_DATA.joinpath(*parts)
    return p if p.exists() else None


def best_of(fn, repeat: int = 5) -> float:
    """Best wall time of ``repeat`` calls, in seconds."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def load_average() -> str:
    """The 1-, 5- and 15-minute load averages ("n/a" where the system keeps none): the machine is
    shared with other work, so each benchmark prints and records it beside its timings."""
    import os

    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover
        return "n/a"


RESULTS = Path(__file__).resolve().parent / "results"


def _commit() -> str:
    import subprocess

    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=RESULTS.parent,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_results(name: str, figures: dict, also: str | Path | None = None) -> Path:
    """Write one benchmark's figures to ``benchmarks/results/NAME.json`` with the machine, the date
    and the commit, atomically; the README's tables are taken from these files (checked by
    scripts/readme_tables.py).  Numpy values become plain JSON (NaN: null); ``also`` (a
    benchmark's ``--json FILE``) gets the figures alone as well."""
    import datetime
    import json
    import os
    import platform

    RESULTS.mkdir(exist_ok=True)
    record = {
        "benchmark": name,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "commit": _commit(),
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(),
                    "processor": platform.processor() or platform.machine(),
                    "python": platform.python_version()},
        "figures": to_jsonable(figures),
    }
    path = RESULTS / f"{name}.json"
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text(json.dumps(record, indent=2, default=float) + "\n")
    os.replace(tmp, path)
    print(f"results: benchmarks/results/{path.name}")
    if also:
        write_json(also, record["figures"])
    return path
