"""The product flow's on-disk cache of slow steps (showroom.pipeline.disk_cache): a step runs
once for the same files, parameters and code; a file whose content changes, a damaged entry or a
changed algorithm run it again; concurrent callers share one run."""

from __future__ import annotations

import json
import threading
import time

import pytest

from showroom.io.digest import gltf_files
from showroom.pipeline import disk_cache

MODULE = "showroom.region.combine"


@pytest.fixture(autouse=True)
def cache_home(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    return tmp_path / "xdg"


def _counting(value):
    calls = []

    def compute():
        calls.append(1)
        return value
    return compute, calls


def test_a_step_runs_once_for_the_same_content(tmp_path, cache_home):
    f = tmp_path / "a.glb"
    f.write_bytes(b"first")
    compute, calls = _counting({"mask": [1, 2, 3]})
    assert disk_cache.cached("t", MODULE, [f], {"n": 1}, compute) == {"mask": [1, 2, 3]}
    assert disk_cache.cached("t", MODULE, [f], {"n": 1}, compute) == {"mask": [1, 2, 3]}
    assert len(calls) == 1
    assert list((cache_home / "showroom" / "steps" / "t").glob("*.pickle"))
    disk_cache.cached("t", MODULE, [f], {"n": 2}, compute)  # other parameters: another run
    assert len(calls) == 2


def test_a_changed_file_runs_it_again(tmp_path):
    f = tmp_path / "a.glb"
    f.write_bytes(b"first")
    compute, calls = _counting(1)
    disk_cache.cached("t", MODULE, [f], {}, compute)
    time.sleep(0.01)
    f.write_bytes(b"second, longer")
    disk_cache.cached("t", MODULE, [f], {}, compute)
    assert len(calls) == 2


def test_a_damaged_entry_runs_it_again(tmp_path, cache_home):
    f = tmp_path / "a.glb"
    f.write_bytes(b"x")
    compute, calls = _counting([7])
    disk_cache.cached("t", MODULE, [f], {}, compute)
    for entry in (cache_home / "showroom" / "steps" / "t").glob("*.pickle"):
        entry.write_bytes(b"not a pickle")
    assert disk_cache.cached("t", MODULE, [f], {}, compute) == [7]
    assert len(calls) == 2


def test_changed_code_is_another_key(tmp_path, monkeypatch):
    f = tmp_path / "a.glb"
    f.write_bytes(b"x")
    compute, calls = _counting(0)
    disk_cache.cached("t", MODULE, [f], {}, compute)
    monkeypatch.setitem(disk_cache._CODE, MODULE, "another algorithm")
    disk_cache.cached("t", MODULE, [f], {}, compute)
    assert len(calls) == 2


def test_concurrent_callers_share_one_run(tmp_path):
    f = tmp_path / "a.glb"
    f.write_bytes(b"x")
    calls = []

    def slow():
        calls.append(1)
        time.sleep(0.3)
        return "done"
    out = []
    threads = [threading.Thread(target=lambda: out.append(
        disk_cache.cached("t", MODULE, [f], {}, slow))) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert out == ["done"] * 3 and len(calls) == 1


def test_an_unwritable_cache_still_computes(tmp_path, monkeypatch):
    f = tmp_path / "a.glb"
    f.write_bytes(b"x")
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setattr(disk_cache, "cache_dir", lambda: blocker / "steps")
    compute, calls = _counting(5)
    assert disk_cache.cached("t", MODULE, [f], {}, compute) == 5
    assert disk_cache.cached("t", MODULE, [f], {}, compute) == 5
    assert len(calls) == 2


def test_the_files_of_a_gltf_are_its_buffers_and_images(tmp_path):
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": "mesh%20data.bin"}],
           "images": [{"uri": "tex.png"}, {"uri": "data:image/png;base64,AAAA"},
                      {"bufferView": 0}]}
    g = tmp_path / "p.gltf"
    g.write_text(json.dumps(doc))
    (tmp_path / "mesh data.bin").write_bytes(b"\0")
    (tmp_path / "tex.png").write_bytes(b"\0")
    assert [p.name for p in gltf_files(g)] == ["p.gltf", "mesh data.bin", "tex.png"]
    assert gltf_files(tmp_path / "x.glb") == [tmp_path / "x.glb"]


def test_the_code_of_the_region_step():
    names = {p.relative_to(p.parents[1]).as_posix() for p in disk_cache.code_files(MODULE)}
    # what auto_texture_region runs: its charts, colourway and texture cues, the statistics
    assert {"region/combine.py", "region/charts.py", "region/variants.py",
            "texture/ngtdm.py", "synthesis/clustering.py"} <= names
    assert not any(n.startswith(("app/", "render/")) for n in names)


def test_a_step_keeps_its_most_recent_entries(tmp_path, cache_home, monkeypatch):
    monkeypatch.setattr(disk_cache, "KEEP", 3)
    f = tmp_path / "a.glb"
    f.write_bytes(b"x")
    for n in range(5):
        disk_cache.cached("t", MODULE, [f], {"n": n}, lambda: n)
        time.sleep(0.01)
    folder = cache_home / "showroom" / "steps" / "t"
    assert len(list(folder.glob("*.pickle"))) == 3
    compute, calls = _counting(4)
    disk_cache.cached("t", MODULE, [f], {"n": 4}, compute)  # the newest is kept
    disk_cache.cached("t", MODULE, [f], {"n": 0}, compute)  # the oldest is gone
    assert len(calls) == 1
