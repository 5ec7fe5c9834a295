"""Installed like a library: a non-editable wheel, run from another folder.

The wheel is built from this checkout and installed without its dependencies into a fresh virtual
environment that sees the test environment's third-party packages (not its editable showroom);
then ``showroom demo`` runs from a folder outside the checkout.  A bundled file read through a
path of the repository (``parents[2] / "scenes"``) instead of the package fails here.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory):
    work = tmp_path_factory.mktemp("wheel")
    # Built from a copy of the files git knows (tracked, or new and not ignored): a build/ folder
    # left in the checkout by an earlier build would otherwise ship modules since deleted.
    src = work / "src"
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                            capture_output=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: the files to build from are not known")
    listed = listed.stdout.decode().split("\0")
    for name in filter(None, listed):
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(work / "dist"), str(src)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-2000:]
    wheel = next((work / "dist").glob("showroom-*.whl"))
    env_dir = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True)
    py = env_dir / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                              "['purelib'])"], capture_output=True, text=True,
                             check=True).stdout.strip()
    # The test environment's third-party packages, added as a plain path: a plain path in a .pth
    # file is not scanned for .pth files itself, so the editable install's finder stays out.
    deps = [p for p in {*site.getsitepackages(), sysconfig.get_paths()["purelib"]}
            if Path(p).is_dir()]
    Path(purelib, "test-deps.pth").write_text("\n".join(deps) + "\n")
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install",
                              "--no-deps", "-q", str(wheel)], capture_output=True, text=True)
    if install.returncode != 0:  # pip < 22.3 has no --python: install with the target's own
        install = subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "-q",
                                  str(wheel)], capture_output=True, text=True)
    assert install.returncode == 0, install.stderr[-2000:]
    return env_dir, work


def test_wheel_imports_the_installed_copy(wheel_env):
    env_dir, work = wheel_env
    out = subprocess.run([str(env_dir / "bin" / "python"), "-c",
                          "import showroom, pathlib; print(pathlib.Path(showroom.__file__))"],
                         cwd=work, capture_output=True, text=True, check=True).stdout.strip()
    assert str(env_dir) in out and str(ROOT) not in out
    # the wheel holds the package's modules and nothing else (no module since deleted)
    installed = {p.relative_to(Path(out).parent.parent).as_posix()
                 for p in Path(out).parent.rglob("*.py")}
    source = {p.relative_to(ROOT).as_posix() for p in (ROOT / "showroom").rglob("*.py")
              if "__pycache__" not in p.parts}
    assert installed == source


def test_demo_runs_from_a_wheel_outside_the_checkout(wheel_env):
    env_dir, work = wheel_env
    run_dir = work / "elsewhere"
    run_dir.mkdir()
    env = {**os.environ, "PATH": f"{env_dir / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.pop("PYTHONPATH", None)
    r = subprocess.run(["showroom", "demo", "-o", "demo", "--size", "64", "--products",
                        "none"], cwd=run_dir, env=env, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    results = json.loads((run_dir / "demo" / "results.json").read_text())
    assert results, "the demo wrote an empty results.json"
    assert (run_dir / "demo" / "index.html").is_file()
