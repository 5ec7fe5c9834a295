"""One loaded Mitsuba scene for the consecutive jobs of a worker: ``showroom batch``'s workers
(``app/batch_worker.py``) and the web showroom's render worker (``app/server/worker.py``).

The truth for every render is the same job rendered alone (``render_scene`` without a session,
the scene loaded for it) with the same seed: with one Dr.Jit thread, as a batch worker renders,
the pixels must be equal to the last bit.  The loads are counted by the session each worker
keeps (``stats["loads"]``) and, through the process pool, by the sidecars' ``render.scene_load``:
one load per scene structure, the other jobs written into the loaded scene.  Renders are
32 × 24 pixels at 4 samples per pixel (the patches scene of the batch tests).
"""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from scene_texts import patch_scene_toml

# Two colourways of one structure (teal changes one dye) and one of another (all-red leaves two
# materials unused) × two lights.
CATALOGUE = """
[catalogue]
name = "patches"
illuminants = ["D65", "A"]
crossval = "{crossval}"

[[products]]
name = "patches"
scene = "patches.toml"
colourways = [{colourways}]
"""
TEAL = '{ name = "teal", dyes = { blue = "colorchecker:cyan" } }'


@pytest.fixture
def one_thread(llvm, monkeypatch):
    """Dr.Jit on one thread (a batch worker's default: the film summed in a fixed order), a
    fresh worker session; the process's thread count restored after."""
    import drjit as dr

    from showroom.app import batch_worker

    before = dr.thread_count()
    monkeypatch.setattr(batch_worker, "_LOCAL", threading.local())
    monkeypatch.setitem(batch_worker._WORKER, "threads", None)
    dr.set_thread_count(1)
    yield llvm
    dr.set_thread_count(before)


def _catalogue(tmp_path, colourways: str, crossval: str = "none"):
    from showroom.app.batch_catalogue import load_catalogue

    (tmp_path / "patches.toml").write_text(patch_scene_toml(width=32, height=24, spp=4))
    (tmp_path / "cat.toml").write_text(CATALOGUE.format(colourways=colourways,
                                                        crossval=crossval))
    return load_catalogue(tmp_path / "cat.toml")


def _alone(scene, **kw):
    from showroom.render.backends import render_scene

    return render_scene(scene, backend="mitsuba", progress=False, **kw)


def _exr(path) -> np.ndarray:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return np.asarray(buf.get_pixels(oiio.FLOAT))


def test_batch_jobs_share_one_load_per_structure_and_equal_renders_alone(one_thread, tmp_path):
    from showroom.app.batch_worker import render_job, worker_session

    catalogue = _catalogue(tmp_path, f'"default", {TEAL}, "all-red"', crossval="noise")
    assert [j.id for j in catalogue.jobs][:2] == ["patches/default/default/D65",
                                                   "patches/default/default/A"]
    loads = []
    for job in catalogue.jobs:
        got = render_job(job, 1)
        assert got.error is None, got.error
        loads.append(got.load)
        alone = _alone(job.scene)
        assert np.array_equal(got.xyz, alone.xyz), job.id
        # the noise estimate's second seed, rendered in the same loaded scene, as if alone
        other = _alone(job.scene.with_seed(job.scene.render.seed + 1))
        from showroom.validate.crossval_product import frame_delta_e

        want = frame_delta_e(alone.xyz, other.xyz, job.white_xy, 1 / np.sqrt(2))
        assert got.crossval["dE00_mean"] == want["dE00_mean"] and want["dE00_mean"] > 0
    # default, teal: one structure (1 load, 3 updates); all-red: another (1 load, 1 update);
    # each noise render an update of its job's own scene.
    assert loads == ["loaded", "updated", "updated", "updated", "loaded", "updated"]
    stats = worker_session().stats
    assert stats["loads"] == 2 and stats["updates"] == 4 + 6
    # teal's cells differ from default's (the dye was written into the loaded scene)
    teal = render_job(catalogue.job("patches/teal/default/D65"), 1).xyz
    default = render_job(catalogue.job("patches/default/default/D65"), 1).xyz
    assert np.abs(teal - default).max() > 0.01


def test_a_job_without_the_session_loads_its_own_scene(one_thread, tmp_path):
    from showroom.app.batch_worker import render_job, worker_session

    job = _catalogue(tmp_path, f'"default", {TEAL}').jobs[1]
    got = render_job(job, 1, session=False)
    assert got.load is None and worker_session().stats["loads"] == 0
    assert np.array_equal(got.xyz, _alone(job.scene).xyz)


def test_a_failed_job_drops_the_loaded_scene(one_thread, tmp_path, monkeypatch):
    """A render that stops half-way (here a NaN film, a user error) leaves nothing of its scene
    behind: the next job loads afresh and renders as alone."""
    from showroom.app import batch_worker
    from showroom.render.mitsuba import backend as mitsuba_backend

    jobs = _catalogue(tmp_path, f'"default", {TEAL}').jobs
    assert batch_worker.render_job(jobs[0], 1).load == "loaded"
    real = mitsuba_backend.render_xyz  # the name the Mitsuba back-end calls
    monkeypatch.setattr(mitsuba_backend, "render_xyz",
                        lambda *a, **k: real(*a, **k) * np.float32("nan"))
    bad = batch_worker.render_job(jobs[1], 1)
    assert bad.xyz is None and "NaN" in bad.error
    monkeypatch.setattr(mitsuba_backend, "render_xyz", real)
    again = batch_worker.render_job(jobs[2], 1)
    assert again.load == "loaded" and np.array_equal(again.xyz, _alone(jobs[2].scene).xyz)


@pytest.mark.slow
def test_the_process_pool_loads_once_and_writes_the_renders_alone(one_thread, tmp_path):
    """Through ``run_batch`` on a one-worker pool: one load for the 2 × 2 grid (the sidecars
    say so), every EXR the render of its job alone, and a rerun finds everything cached."""
    from showroom.app.batch_executors import LocalPool
    from showroom.app.batch import run_batch

    catalogue = _catalogue(tmp_path, f'"default", {TEAL}')
    out = tmp_path / "out"
    with LocalPool(1) as pool:
        summary = run_batch(catalogue, out, pool, progress=False)
    assert (summary.rendered, summary.failed) == (4, 0)
    sides = [json.loads((out / f"{j.stem}.json").read_text()) for j in catalogue.jobs]
    assert [s["render"]["scene_load"] for s in sides] == ["loaded"] + ["updated"] * 3
    assert len({s["worker"] for s in sides}) == 1
    for job in catalogue.jobs:
        assert np.array_equal(_exr(out / f"{job.stem}.exr"), _alone(job.scene).xyz), job.id
    again = run_batch(catalogue, out, progress=False)
    assert (again.rendered, again.cached) == (0, 4)


# --- the web showroom's render worker ------------------------------------------------------------


def test_server_jobs_share_one_load_and_equal_renders_alone(one_thread, tmp_path, monkeypatch):
    """Two jobs (two colours on the blue patch) under two lights in two passes each: one load in
    the worker process, each light's EXR the sample-weighted mean of its passes rendered alone."""
    from showroom.app.server import worker
    from showroom.app.server.catalogue import recolour
    from showroom.app.server.choices import parse_colour, resolve_illuminant
    from showroom.io.scene_toml import load_scene

    monkeypatch.setattr(worker, "_SESSION", {})
    monkeypatch.setattr(worker, "_PASS_SAMPLES", 32 * 24 * 2)  # 2 passes of 2 spp
    (tmp_path / "patches.toml").write_text(patch_scene_toml(width=32, height=24, spp=4))
    base = load_scene(tmp_path / "patches.toml")
    lights = [resolve_illuminant("D65"), resolve_illuminant("A")]
    renders = {}
    for colour in ("colorchecker:cyan", "colorchecker:orange"):
        scene, _ = recolour(base, ["blue"], parse_colour(colour).dye, tmp_path / "alpha")
        folder = tmp_path / colour.split(":")[1]
        folder.mkdir()
        payload = {"scene": scene, "illuminants": lights, "objects": (), "width": 32,
                   "height": 24, "spp": 4, "seed": 5, "tolerance": 1.0}
        report = worker.run_render_job(str(folder), payload)
        assert report["render"]["passes"] == 2 and report["render"]["spp"] == 4
        for i, light in enumerate(lights, 1):
            passes = [_alone(scene, illuminant=light.spectrum, spp=2, size=(32, 24), seed=5 + k)
                      for k in range(2)]
            want = ((passes[0].xyz.astype(np.float64) * 2 + passes[1].xyz * 2) / 4)
            got = _exr(folder / f"render-{i}.exr")
            assert np.array_equal(got, want.astype(np.float32)), (colour, light.key)
            renders[colour, light.key] = got
    stats = worker.worker_session().stats
    assert stats["loads"] == 1 and stats["updates"] == 2 * 2 * 2 - 1
    assert np.abs(renders["colorchecker:cyan", "D65"]
                  - renders["colorchecker:orange", "D65"]).max() > 0.01
