"""The 3-D view's traced visibility is kept on disk by content (app/server/view_visibility.py,
:mod:`showroom.pipeline.disk_cache`): a server started later, its memory empty, reads what an
earlier one traced instead of tracing it again, and a file whose bytes changed is traced anew.
A small box written here (trimesh) on the studio's stage; the tracing needs Mitsuba's LLVM
variant (the ``llvm`` fixture)."""

from __future__ import annotations

import numpy as np
import pytest


def _box(path, extents) -> None:
    import trimesh

    trimesh.creation.box(extents=extents).export(path)


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    """view_visibility with an empty cache on disk (``XDG_CACHE_HOME`` of this test) and in
    memory, its tracer counted: ``(module, the list of files traced)``."""
    import showroom.app.server.view_visibility as vv
    from showroom.lru import LruCache

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(vv, "_TRACED", LruCache(8))
    traced = []
    trace = vv._trace

    def counted(path):
        traced.append(path)
        return trace(path)

    monkeypatch.setattr(vv, "_trace", counted)
    return vv, traced


def _same(a, b) -> bool:
    (va, sa), (vb, sb) = a, b
    return (va.keys() == vb.keys() and all(np.array_equal(va[k], vb[k]) for k in va)
            and sa == sb)


def test_a_later_server_reads_the_traced_stage_from_disk_and_a_changed_file_is_traced_anew(
        llvm, fresh, monkeypatch, tmp_path):
    from showroom.lru import LruCache
    from showroom.pipeline.disk_cache import cache_dir

    vv, traced = fresh
    path = tmp_path / "box.glb"
    _box(path, (0.2, 0.1, 0.3))
    first = vv.traced_parts(path)
    assert first is not None and len(traced) == 1
    vis, studio = first
    assert set(vis) == {(0, 0)} and "floor" in studio
    entries = list((cache_dir() / vv.TRACE_STEP).glob("*.pickle"))
    assert len(entries) == 1, entries
    # the same process: its memory
    assert vv.traced_parts(path) is first and len(traced) == 1
    # a later server: its memory empty, the disk's entry read, nothing traced
    monkeypatch.setattr(vv, "_TRACED", LruCache(8))
    again = vv.traced_parts(path)
    assert len(traced) == 1 and again is not first and _same(again, first)
    # the file's bytes changed (a taller box): traced anew, a second entry
    monkeypatch.setattr(vv, "_TRACED", LruCache(8))
    _box(path, (0.2, 0.4, 0.3))
    changed = vv.traced_parts(path)
    assert len(traced) == 2 and changed is not None and not _same(changed, first)
    assert changed[1]["floorPoint"][1] == pytest.approx(-0.2, abs=1e-6)  # the box's bottom
    assert first[1]["floorPoint"][1] == pytest.approx(-0.05, abs=1e-6)
    assert len(list((cache_dir() / vv.TRACE_STEP).glob("*.pickle"))) == 2


def test_a_damaged_entry_is_traced_again(llvm, fresh, monkeypatch, tmp_path):
    from showroom.lru import LruCache
    from showroom.pipeline.disk_cache import cache_dir

    vv, traced = fresh
    path = tmp_path / "box.glb"
    _box(path, (0.2, 0.1, 0.3))
    first = vv.traced_parts(path)
    (entry,) = (cache_dir() / vv.TRACE_STEP).glob("*.pickle")
    entry.write_bytes(entry.read_bytes()[:20])  # cut short
    monkeypatch.setattr(vv, "_TRACED", LruCache(8))
    again = vv.traced_parts(path)
    assert len(traced) == 2 and _same(again, first)


def test_nothing_is_kept_on_disk_where_nothing_could_be_traced(fresh, monkeypatch, tmp_path):
    """No tracer here (Mitsuba's import failing): the GLB goes without, and no entry says so
    for a later server that has one."""
    from showroom.pipeline.disk_cache import cache_dir

    vv, traced = fresh

    def no_tracer(*args, **kwargs):
        raise ImportError("no Mitsuba here")

    monkeypatch.setattr(vv, "bake_visibility", no_tracer)
    path = tmp_path / "box.glb"
    _box(path, (0.2, 0.1, 0.3))
    assert vv.traced_parts(path) is None and len(traced) == 1
    assert not list((cache_dir() / vv.TRACE_STEP).glob("*.pickle"))
