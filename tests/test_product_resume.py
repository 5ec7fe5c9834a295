"""A product run killed part-way resumes: the rerun into the same ``-o`` reuses the renders the
killed run finished and renders only the rest, and what it writes is what a clean run writes
(docs/outputs.md §Resume; showroom.pipeline.resume).

The end-to-end case runs the generated cushion three times at 16×12 px, 3 spp (a run killed with
SIGKILL once two renders are finished, a clean run, the rerun).  The other cases need no
renderer: the key, the cell store's round trip and its life beside the output.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from showroom.app.cli import main
from showroom.model.materials import Texture
from showroom.pipeline import output, resume
from showroom.render.protocol import RenderResult

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["product", "cushion", "-c", "navy=lab:25,2,-25", "-c", "sage=lch:58,20,140",
        "-c", "rust=lab:45,35,40", "--illuminant", "D65,A", "--size", "16x12", "--spp", "3"]
RENDERS = 1 + 3 * 2  # the original under D65 and each colourway x light, physically (at least)


def _finished(store: Path) -> int:
    """The finished cells of ``store``: folders named by a key (64 hex digits) holding their
    ``cell.json``; not a ``KEY.PID.tmp`` folder, whose ``cell.json`` is written just before
    its rename (a kill in between leaves it: counting it made the count one more than the
    rerun could reuse)."""
    if not store.is_dir():
        return 0
    return sum(1 for p in store.glob("*/cell.json")
               if re.fullmatch(r"[0-9a-f]{64}", p.parent.name))


@pytest.fixture(scope="module")
def runs(llvm, asset_cache, tmp_path_factory):
    """A run killed after two renders, a clean run and the rerun: ``(clean, resumed, killed
    cells, printed by the rerun, renders the rerun made)``.  All three in the session's asset
    cache (tests/conftest.py): its generated fabric, meshes and spectral tables are made once
    (the cells of the renders are beside the output, not in it)."""
    base = tmp_path_factory.mktemp("resume")
    mp = pytest.MonkeyPatch()
    try:
        out = base / "out"
        env = {**os.environ, "XDG_CACHE_HOME": str(asset_cache)}
        log = (base / "killed.log").open("wb")
        proc = subprocess.Popen([sys.executable, "-m", "showroom", *ARGS[:2], "-o", str(out),
                                 *ARGS[2:]], env=env, stdout=log, stderr=log)
        store = base / f".out.{proc.pid}.cells"
        while _finished(store) < 2 and proc.poll() is None:
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        log.close()
        assert proc.returncode == -signal.SIGKILL, (base / "killed.log").read_text()
        killed = _finished(store)
        assert not out.exists() and (base / f".out.{proc.pid}.partial").is_dir()
        # the clean run after the killed one, whose generated fabric photo (the asset cache) it
        # shares: a first run reports how the photo was made, a later one only its file
        clean = base / "clean"
        assert main([*ARGS[:2], "-o", str(clean), *ARGS[2:]]) == 0

        made = []
        real = resume.render_scene

        def counted(scene, **options):
            made.append(options.get("backend", "mitsuba"))
            return real(scene, **options)

        mp.setattr(resume, "render_scene", counted)
        import io
        from contextlib import redirect_stdout

        buf = io.StringIO()
        with redirect_stdout(buf):
            assert main([*ARGS[:2], "-o", str(out), *ARGS[2:]]) == 0
        yield clean, out, killed, buf.getvalue(), len(made)
    finally:
        mp.undo()


def test_the_rerun_reuses_what_the_killed_run_finished(runs):
    clean, out, killed, printed, made = runs
    assert 2 <= killed < RENDERS
    said = re.search(r"resumed: (\d+) of (\d+) renders from the interrupted run", printed)
    assert said, printed
    reused, total = map(int, said.groups())
    assert total >= RENDERS and reused >= killed and made == total - reused
    res = json.loads((out / "results.json").read_text())
    assert said.group(0) in " ".join(res["notes"])
    assert said.group(0) in (out / "index.html").read_text(encoding="utf-8")
    # nothing left beside the output: the killed run's staging folder and the store are gone
    assert sorted(p.name for p in out.parent.iterdir() if p.name.startswith(".out")) == []


def _close(a, b, where: str) -> None:
    """The same JSON, numbers within the renders' float noise (same seeds, other threads)."""
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _close(a[k], b[k], f"{where}/{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{where}/{i}")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-5, abs=1e-6), where
    else:
        assert a == b, where


def test_the_resumed_output_is_a_clean_runs(runs):
    from showroom.io.images import read_image

    clean, out, *_ = runs
    files = sorted(p.relative_to(clean).as_posix() for p in clean.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    for name in files:
        a, b = clean / name, out / name
        if name.endswith(".exr"):  # its header holds the time it was written
            x = np.asarray(read_image(a).rgb, np.float64)
            y = np.asarray(read_image(b).rgb, np.float64)
            assert np.abs(x - y).max() <= 1e-5 * max(1.0, np.abs(x).max()), name
        elif name.endswith(".png"):
            x, y = (np.asarray(read_image(p).float_rgb()) for p in (a, b))
            assert np.abs(x - y).max() <= 1.0 / 255 + 1e-9, name  # one code at most
        elif name.endswith(".glb"):
            assert a.read_bytes() == b.read_bytes(), name
    ra, rb = (json.loads((p / "results.json").read_text()) for p in (clean, out))
    for r in (ra, rb):
        del r["seconds"], r["profile"]
    rb["notes"] = [n for n in rb["notes"] if not n.startswith("resumed: ")]
    _close(ra, rb, "results.json")


# --- no renderer: the key, the cells, the store beside the output --------------------------------

def test_the_key_follows_what_the_render_depends_on(tmp_path):
    from showroom.io.scene_toml import load_scene

    scene = load_scene(ROOT / "showroom" / "scenes" / "cups.toml")
    again = load_scene(ROOT / "showroom" / "scenes" / "cups.toml")
    key = resume.render_key(scene, {"variant": "llvm_ad_spectral"})
    assert key == resume.render_key(again, {"variant": "llvm_ad_spectral"})
    assert re.fullmatch(r"[0-9a-f]{64}", key)
    for other, options in ((scene.with_render(spp=scene.render.spp + 1), {}),
                           (scene.with_render(seed=scene.render.seed + 1), {}),
                           (scene, {"variant": "scalar_spectral"}),
                           (scene, {"halves": True})):
        assert resume.render_key(other, {"variant": "llvm_ad_spectral", **options}) != key
    # a file the scene names counts by its bytes, not its name
    f, g = tmp_path / "a.png", tmp_path / "b.png"
    f.write_bytes(b"one")
    g.write_bytes(b"one")
    assert resume.render_key(Texture(path=f), {}) == resume.render_key(Texture(path=g), {})
    f.write_bytes(b"two")
    os.utime(f, ns=(1, 1))  # a new mtime: the digest is not taken from a stale cache entry
    assert resume.render_key(Texture(path=f), {}) != resume.render_key(Texture(path=g), {})
    # where the run kept its generated assets is not in the key (the files it names are)
    a, b = tmp_path / "assets-a", tmp_path / "assets-b"
    a.mkdir()
    b.mkdir()
    assert resume.render_key(dataclasses.replace(scene, assets=a), {}) == \
        resume.render_key(dataclasses.replace(scene, assets=b), {}) == \
        resume.render_key(dataclasses.replace(scene, assets=None), {})


def test_the_key_of_a_texture_is_the_same_from_disk_and_from_the_caches(tmp_path):
    """A colourway's texture keys by its bytes whether this process decoded it, was told its
    codes (remember_texture) or has forgotten both: the killed run's fresh process and a rerun
    in a process with warm caches compute the same key."""
    from PIL import Image as PILImage

    from showroom.render.mitsuba.materials import TextureReader, forget_materials, \
        remember_texture

    codes = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3) * 3
    path = tmp_path / "navy.png"
    PILImage.fromarray(codes).save(path)
    tex = Texture(path=path)
    forget_materials()
    cold = resume.render_key(tex, {})
    remember_texture(path, codes)
    TextureReader().pixels(tex)
    warm = resume.render_key(tex, {})
    forget_materials()
    TextureReader().pixels(tex)  # decoded from the file
    assert cold == warm == resume.render_key(tex, {})
    copy = tmp_path / "elsewhere" / "navy.png"  # another run's folder: the same bytes
    copy.parent.mkdir()
    copy.write_bytes(path.read_bytes())
    assert resume.render_key(Texture(path=copy), {}) == cold
    forget_materials()


def _result(seed: int) -> RenderResult:
    rng = np.random.default_rng(seed)
    return RenderResult(
        xyz=rng.random((4, 5, 3), dtype=np.float32), backend="mitsuba", variant="v", spp=4,
        width=5, height=4, seed=seed, timings={"render": 1.5}, notes=("a note",),
        extra={"halves": [rng.random((4, 5, 3)), rng.random((4, 5, 3))], "half_spp": [2, 2],
               "load": "loaded"})


def test_a_kept_render_comes_back_exactly(tmp_path, monkeypatch):
    made = []

    def fake(scene, **options):
        made.append(options)
        return _result(len(made))

    monkeypatch.setattr(resume, "render_scene", fake)
    out = tmp_path / "out"
    tmp = output.prepare_output(out)
    try:
        cells = resume.RenderCells(tmp)
        assert cells.store == tmp.with_name(f".out.{os.getpid()}.cells")
        first = cells.render(Texture(path=tmp_path / "x"), variant="v", session=object())
        second = resume.RenderCells(tmp).render(Texture(path=tmp_path / "x"), variant="v",
                                                progress=False)  # session/progress: not keyed
        assert len(made) == 1
        assert second.xyz.dtype == first.xyz.dtype and np.array_equal(second.xyz, first.xyz)
        for a, b in zip(first.extra["halves"], second.extra["halves"]):
            assert a.dtype == b.dtype and np.array_equal(a, b)
        assert second.extra["half_spp"] == [2, 2] and second.notes == ("a note",)
        assert second.timings["render"] == 0.0  # nothing sampled by this run
        # a damaged cell is rendered again
        (next(cells.store.glob("*/cell.json"))).write_text("{", encoding="utf-8")
        resume.RenderCells(tmp).render(Texture(path=tmp_path / "x"), variant="v")
        assert len(made) == 2
    finally:
        output.finish_output(tmp, out)
    assert not tmp.with_name(f".out.{os.getpid()}.cells").exists()  # finished: store removed


class _Killed(BaseException):
    """A kill, for a test: not an Exception, so nothing between it and the test runs."""


def test_a_cell_killed_before_its_rename_is_neither_counted_nor_reused(tmp_path, monkeypatch):
    """The window the end-to-end case can fall into: the second render's ``cell.json`` written
    in its ``.tmp`` folder and the process killed before the rename.  One render is finished:
    the rerun says it took over one, reuses one and renders the other again."""
    made = []

    def fake(scene, **options):
        made.append(scene)
        return _result(len(made))

    monkeypatch.setattr(resume, "render_scene", fake)
    real_replace = os.replace
    calls = []

    def killed_at_the_second_rename(src, dst):
        if str(src).endswith(".tmp"):
            calls.append(src)
            if len(calls) == 2:
                raise _Killed
        return real_replace(src, dst)

    out = tmp_path / "out"
    tmp = output.prepare_output(out)
    try:
        first, second = Texture(path=tmp_path / "x"), Texture(path=tmp_path / "y")
        cells = resume.RenderCells(tmp)
        monkeypatch.setattr(os, "replace", killed_at_the_second_rename)
        cells.render(first)
        with pytest.raises(_Killed):
            cells.render(second)
        monkeypatch.setattr(os, "replace", real_replace)
        store = cells.store
        assert store is not None
        assert len(list(store.glob("*/cell.json"))) == 2  # the unrenamed one holds its record
        assert _finished(store) == 1
        rerun = resume.RenderCells(tmp)
        assert rerun.taken_over == 1
        rerun.render(first)
        rerun.render(second)
        assert (rerun.reused, rerun.made, len(made)) == (1, 1, 3)
        assert rerun.summary() == ("resumed: 1 of 2 renders from the interrupted run (the same "
                                   "inputs and code), 1 rendered now")
    finally:
        output.finish_output(tmp, out)
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".out.")]


def test_a_folder_that_is_not_a_staging_folder_keeps_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(resume, "render_scene", lambda scene, **o: _result(1))
    cells = resume.RenderCells(tmp_path)
    assert cells.store is None
    cells.render(Texture(path=tmp_path / "x"))
    assert list(tmp_path.iterdir()) == [] and cells.summary() is None


def test_the_store_outlives_a_kill_and_an_interruption_only(tmp_path):
    out = tmp_path / "out"
    killed = tmp_path / ".out.999999.cells" / "k"  # what a killed process left
    killed.mkdir(parents=True)
    (killed / "cell.json").write_text("{}")
    (tmp_path / ".out.999999.partial").mkdir()
    tmp = output.prepare_output(out)
    mine = output.cells_path(tmp)
    assert mine is not None and (mine / "k" / "cell.json").is_file()  # taken over
    assert not (tmp_path / ".out.999999.partial").exists()
    assert "other inputs" in str(resume.RenderCells(tmp).summary())
    output.abandon_output(tmp, out, KeyboardInterrupt())
    assert (mine / "k").is_dir()  # Ctrl-C: kept for the rerun
    tmp = output.prepare_output(out)
    assert (output.cells_path(tmp) / "k").is_dir()  # type: ignore[operator]
    output.abandon_output(tmp, out, ValueError("a failure"))
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".out.")]
