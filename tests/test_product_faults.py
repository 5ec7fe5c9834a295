"""Faults lose nothing (docs/outputs.md, showroom.pipeline.output): ``kill -9`` of a product run
at any moment leaves the previous complete output or none, and a rerun starts clean; a write
without room (``ulimit -f``) gives one line naming the output and leaves no partial file; two
runs into one ``-o`` cannot interleave — the second refuses with one line.

Every run is a subprocess of ``showroom product cushion`` at 16×12 px, 2 spp.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ARGS = ["product", "cushion", "-c", "navy=lab:25,2,-25", "--illuminant", "D65,A", "--size",
        "16x12", "--spp", "2"]


def _env(cache: Path) -> dict:
    return {**os.environ, "XDG_CACHE_HOME": str(cache), "PYTHONUNBUFFERED": "1"}


def _cmd(out: Path) -> list[str]:
    return [sys.executable, "-m", "showroom", *ARGS, "-o", str(out)]


def _complete(out: Path) -> bool:
    """A whole product output: results.json and every file it names."""
    res = json.loads((out / "results.json").read_text())
    names = [r[k] for r in res["renders"] for k in ("mask", "physical", "png") if k in r]
    names += [r["map"] for r in res["crossval"]] + ["index.html", "measured_mask.png"]
    return all((out / n).is_file() for n in names) and len(names) > 5


def _leftovers(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}."))


@pytest.fixture(scope="module")
def previous(llvm, tmp_path_factory):
    """``(cache, out)``: one complete output made before the faults (its assets cached)."""
    base = tmp_path_factory.mktemp("faults")
    out = base / "cushion"
    r = subprocess.run(_cmd(out), env=_env(base / "cache"), capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    assert _complete(out) and _leftovers(out) == []
    return base / "cache", out


@pytest.mark.parametrize("limit_kib", [300, 20])
def test_a_write_without_room_is_one_line_and_keeps_the_previous_output(previous, limit_kib):
    cache, out = previous
    before = (out / "results.json").read_bytes()

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_kib * 1024, resource.RLIM_INFINITY))

    r = subprocess.run(_cmd(out), env=_env(cache), capture_output=True, text=True, timeout=600,
                       preexec_fn=limit)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith(f"showroom product: error: {out}: ") and \
        "file-size limit" in lines[0] and "previous output is kept" in lines[0], lines[0]
    assert ".partial" not in lines[0] and "Traceback" not in r.stderr
    assert _leftovers(out) == [] and (out / "results.json").read_bytes() == before


def test_a_second_run_into_the_same_folder_refuses_while_the_first_writes(previous, tmp_path):
    cache, _ = previous
    out = tmp_path / "shared"
    first = subprocess.Popen(_cmd(out), env=_env(cache), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    lock = out.with_name(f".{out.name}.lock")
    deadline = time.monotonic() + 120
    while not (lock.is_file() and lock.read_text().strip() == str(first.pid)):
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.05)
    second = subprocess.run(_cmd(out), env=_env(cache), capture_output=True, text=True,
                            timeout=600)
    lines = second.stderr.strip().splitlines()
    assert second.returncode == 2 and len(lines) == 1, second.stderr
    assert f"another showroom run (process {first.pid}) is writing this folder" in lines[0]
    assert first.wait(timeout=600) == 0, first.communicate()
    assert _complete(out) and _leftovers(out) == []


@pytest.mark.parametrize("delay", [0.0, 1.5])
def test_kill_9_leaves_the_previous_output_or_none_and_a_rerun_is_clean(previous, delay):
    cache, out = previous
    before = (out / "results.json").read_bytes()
    run = subprocess.Popen(_cmd(out), env=_env(cache), stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    staging = out.with_name(f".{out.name}.{run.pid}.partial")
    deadline = time.monotonic() + 120
    while not staging.exists() and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(delay)
    run.send_signal(signal.SIGKILL)
    run.wait()
    # either the run had finished (a new complete output) or the previous one stands
    assert _complete(out)
    if run.returncode == -signal.SIGKILL and staging.exists():
        assert (out / "results.json").read_bytes() == before
    r = subprocess.run(_cmd(out), env=_env(cache), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert _complete(out) and _leftovers(out) == []  # the killed run's folders are gone


KILL_BETWEEN_RENAMES = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    from showroom.pipeline import output

    out = Path(sys.argv[1])
    tmp = output.prepare_output(out)
    (tmp / "results.json").write_text('{"run": "new"}')
    real, calls = os.replace, []

    def replace(a, b):  # the first rename (OUT -> .OUT.PID.old) done, then killed
        calls.append(a)
        real(a, b)
        os.kill(os.getpid(), signal.SIGKILL)

    output.os.replace = replace
    output.finish_output(tmp, out)
""")


def test_a_kill_between_the_two_renames_gives_the_previous_output_back(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "results.json").write_text('{"run": "old"}')
    r = subprocess.run([sys.executable, "-c", KILL_BETWEEN_RENAMES, str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == -signal.SIGKILL, r.stderr
    assert not out.exists()  # none: never a half folder under the name
    assert any(n.endswith(".old") for n in _leftovers(out))
    from showroom.pipeline.output import abandon_output, prepare_output

    tmp = prepare_output(out)  # the next run puts the previous output back first
    assert json.loads((out / "results.json").read_text()) == {"run": "old"}
    abandon_output(tmp, out, RuntimeError("test"))
    assert _leftovers(out) == []
