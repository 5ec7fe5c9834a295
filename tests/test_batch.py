"""``showroom batch``: a catalogue on a Dask LocalCluster of two workers and on the process pool
(same seeds, same images), the content cache (a rerun renders nothing, a changed colourway only
its jobs, a corrupt output is redone), a worker killed mid-run, a kill -9 of the whole command,
and the cross-validation ΔE against colour-science.

Renders are 32 × 24 pixels at 4 samples per pixel; they skip where Mitsuba's LLVM variant is
not available.  The Dask cluster is started once for the module.
"""

from __future__ import annotations

import functools
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from showroom.app.batch_executors import DaskExecutor, LocalPool
from showroom.app.batch import check_cached, run_batch
from showroom.app.batch_worker import render_job
from showroom.validate.crossval_product import frame_delta_e
from showroom.app.batch_catalogue import load_catalogue
from conftest import shared_file
from scene_texts import patch_scene_toml
from showroom.app.cli import main
from showroom.errors import InputError

import colour
import distributed  # noqa: F401 - a hard dependency: a broken install fails here

ROOT = Path(__file__).resolve().parents[1]
CIE_2 = "CIE 1931 2 Degree Standard Observer"

# Three head-on patches (white, red, blue) in a constant light of radiance 1/π (a white diffuser
# at Y = 1); image 32 × 24, the patches' centres at pixels x = 8, 16, 24, y = 12.
SCENE = patch_scene_toml(width=32, height=24, spp=4)

CATALOGUE = """
[catalogue]
name = "patches"
illuminants = ["D65", "A"]

[[products]]
name = "patches"
scene = "patches.toml"
colourways = ["default", "all-red", { name = "teal", dyes = { blue = "colorchecker:cyan" } }]
"""



@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("catalogue")
    (folder / "patches.toml").write_text(SCENE)
    (folder / "cat.toml").write_text(CATALOGUE)
    return folder


@pytest.fixture(scope="module")
def dask_two(llvm):
    executor = DaskExecutor.local(2, threads=1, retries=2)
    yield executor
    executor.close()


@pytest.fixture(scope="module")
def dask_run(dask_two, inputs, tmp_path_factory):
    """The catalogue rendered once on the cluster (the later tests start from it)."""
    out = tmp_path_factory.mktemp("dask") / "out"
    summary = run_batch(load_catalogue(inputs / "cat.toml"), out, dask_two, progress=False)
    return out, summary


def _xyz(path) -> np.ndarray:
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    data = np.asarray(inp.read_image(0, 0, 0, 3, "float"))
    inp.close()
    return data


def _outputs(out: Path) -> list[Path]:
    return sorted(p for p in (out / "renders").rglob("*") if p.is_file())


def kill_once(job, threads, *, marker, victim):
    """A render that kills its own worker process (SIGKILL) the first time it meets ``victim``."""
    if job.id == victim and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return render_job(job, threads)


def kill_always(job, threads, *, victim):
    """A render that kills its worker process every time it meets ``victim``."""
    if job.id == victim:
        os.kill(os.getpid(), signal.SIGKILL)
    return render_job(job, threads)


def fail_one(job, threads, *, victim):
    """A render that fails (a user error) for ``victim``."""
    if job.id == victim:
        raise InputError("a dye that cannot be rendered")
    return render_job(job, threads)


# --- the cluster, the cache ----------------------------------------------------------------------


@pytest.mark.slow
def test_dask_cluster_renders_the_catalogue(dask_run):
    out, summary = dask_run
    assert (summary.jobs, summary.rendered, summary.cached, summary.failed) == (6, 6, 0, 0)
    assert summary.executor.startswith("Dask LocalCluster, 2 worker")
    names = sorted(p.relative_to(out).as_posix() for p in _outputs(out))
    assert names == sorted(f"renders/patches/{cw}/default/{ill}.{ext}"
                           for cw in ("default", "all-red", "teal") for ill in ("D65", "A")
                           for ext in ("exr", "png", "json"))
    # The white patch at colour-science's XYZ of the white 9.5 reflectance under D65 (white Y=1).
    ref = colour.sd_to_XYZ(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["white 9.5 (.05 D)"],
                           colour.MSDS_CMFS[CIE_2], colour.SDS_ILLUMINANTS["D65"]) / 100
    xyz = _xyz(out / "renders/patches/default/default/D65.exr")
    np.testing.assert_allclose(xyz[10:14, 6:10].reshape(-1, 3).mean(0), ref, rtol=0.05)
    manifest = json.loads((out / "manifest.json").read_text())
    assert [r["status"] for r in manifest["outputs"]] == ["rendered"] * 6
    r = manifest["outputs"][0]
    assert r["id"] == "patches/default/default/D65" and r["job_hash"] and r["render_s"] > 0
    assert set(r["inputs"]) >= {"geometry", "materials", "illuminant", "camera", "render",
                                "settings", "colourway", "source", "files"}
    assert r["outputs"]["exr"]["sha256"] and r["render"]["mitsuba_variant"] == "llvm_ad_spectral"
    rows = (out / "manifest.csv").read_text().splitlines()
    assert len(rows) == 7 and rows[0].startswith("id,product,colourway,view,illuminant,status")
    sheet = (out / "index.html").read_text()
    assert sheet.count("<img ") == 6 and "<th>D65</th><th>A</th>" in sheet


@pytest.mark.slow
def test_a_rerun_renders_nothing(dask_run, inputs):
    out, _ = dask_run
    summary = run_batch(load_catalogue(inputs / "cat.toml"), out, executor=None, progress=False)
    assert (summary.rendered, summary.cached) == (0, 6)  # no executor was even started


@pytest.mark.slow
def test_a_changed_colourway_rerenders_only_its_jobs(dask_two, dask_run, inputs):
    out, _ = dask_run
    (inputs / "cat.toml").write_text(CATALOGUE.replace("colorchecker:cyan", "colorchecker:green"))
    try:
        summary = run_batch(load_catalogue(inputs / "cat.toml"), out, dask_two, progress=False)
    finally:
        (inputs / "cat.toml").write_text(CATALOGUE)
    rendered = [r["id"] for r in summary.records if r["status"] == "rendered"]
    assert rendered == ["patches/teal/default/D65", "patches/teal/default/A"]
    assert summary.redone == {"changed": 2}


@pytest.mark.slow
def test_a_corrupt_cache_entry_is_detected_and_redone(dask_two, dask_run, inputs):
    out, _ = dask_run
    catalogue = load_catalogue(inputs / "cat.toml")
    base = out / "renders/patches/all-red/default"
    exr = base / "A.exr"
    exr.write_bytes(exr.read_bytes()[:100])  # truncated
    png = base / "D65.png"
    data = bytearray(png.read_bytes())
    data[60] ^= 0xFF  # one byte garbled, same size
    png.write_bytes(bytes(data))
    (out / "renders/patches/default/default/A.json").write_text("{not json")
    assert [check_cached(j, out)[1] for j in catalogue.jobs].count("corrupt") == 3
    summary = run_batch(catalogue, out, dask_two, progress=False)
    # (and teal's two, changed back by the test before when it ran)
    assert summary.redone["corrupt"] == 3 and summary.rendered == sum(summary.redone.values())
    assert all(check_cached(j, out)[1] == "cached" for j in catalogue.jobs)


@pytest.mark.slow
def test_a_worker_killed_mid_run_has_its_task_retried(dask_two, inputs, tmp_path):
    catalogue = load_catalogue(inputs / "cat.toml")
    marker = tmp_path / "killed"
    fn = functools.partial(kill_once, marker=str(marker), victim="patches/all-red/default/A")
    summary = run_batch(catalogue, tmp_path / "out", dask_two, progress=False, render_fn=fn)
    assert marker.exists()  # the worker did die
    assert (summary.rendered, summary.failed) == (6, 0)
    victim = next(r for r in summary.records if r["id"] == "patches/all-red/default/A")
    assert not victim["worker"].endswith(f":{marker.read_text()}")  # rendered by another process
    assert all(check_cached(j, tmp_path / "out")[1] == "cached" for j in catalogue.jobs)


@pytest.mark.slow
def test_a_failed_job_is_reported_and_rendered_by_the_next_run(dask_two, inputs, tmp_path):
    catalogue = load_catalogue(inputs / "cat.toml")
    fn = functools.partial(fail_one, victim="patches/teal/default/A")
    summary = run_batch(catalogue, tmp_path / "out", dask_two, progress=False, render_fn=fn)
    assert (summary.rendered, summary.failed) == (5, 1)
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    bad = [r for r in manifest["outputs"] if r["status"] == "failed"]
    assert [r["id"] for r in bad] == ["patches/teal/default/A"]
    assert "a dye that cannot be rendered" in bad[0]["error"]
    assert '<td class="failed">' in (tmp_path / "out" / "index.html").read_text()
    again = run_batch(catalogue, tmp_path / "out", dask_two, progress=False)
    assert (again.rendered, again.cached, again.failed) == (1, 5, 0)


@pytest.mark.slow
def test_an_existing_scheduler_by_address(dask_two, inputs, tmp_path):
    one = tmp_path / "one.toml"
    one.write_text(CATALOGUE.replace('["D65", "A"]', '["D50"]').replace(
        'scene = "patches.toml"', f'scene = "{inputs / "patches.toml"}"').replace(
        '"default", "all-red", ', ""))
    with DaskExecutor.connect(dask_two.cluster.scheduler_address) as ex:
        summary = run_batch(load_catalogue(one), tmp_path / "out", ex, progress=False)
    assert (summary.rendered, summary.failed) == (1, 0)
    assert summary.executor == f"Dask scheduler {dask_two.cluster.scheduler_address}"
    assert dask_two.client.status == "running"  # closing our client leaves the cluster up


@pytest.mark.slow
def test_the_process_pool_retries_a_dead_worker_and_matches_dask(dask_run, inputs, tmp_path):
    out_dask, _ = dask_run
    catalogue = load_catalogue(inputs / "cat.toml")
    marker = tmp_path / "killed"
    fn = functools.partial(kill_once, marker=str(marker), victim="patches/teal/default/D65")
    with LocalPool(2) as pool:
        summary = run_batch(catalogue, tmp_path / "out", pool, progress=False, render_fn=fn)
    assert marker.exists() and (summary.rendered, summary.failed) == (6, 0)
    # Same seeds, same images: the XYZ of every output equal to the last bit on both executors.
    for job in catalogue.jobs:
        a = _xyz(out_dask / f"{job.stem}.exr")
        b = _xyz(tmp_path / "out" / f"{job.stem}.exr")
        assert np.array_equal(a, b), job.id


@pytest.mark.slow
def test_the_process_pool_gives_up_on_a_job_that_always_kills_its_worker(llvm, inputs, tmp_path):
    two = tmp_path / "two.toml"
    two.write_text(CATALOGUE.replace('["D65", "A"]', '["D65"]').replace(
        'scene = "patches.toml"', f'scene = "{inputs / "patches.toml"}"').replace(
        '"default", "all-red", ', '"all-red", '))
    catalogue = load_catalogue(two)
    fn = functools.partial(kill_always, victim="patches/teal/default/D65")
    with LocalPool(2) as pool:
        summary = run_batch(catalogue, tmp_path / "out", pool, progress=False, render_fn=fn,
                            retries=1)
    by_id = {r["id"]: r for r in summary.records}
    assert by_id["patches/all-red/default/D65"]["status"] == "rendered"  # its neighbour is fine
    bad = by_id["patches/teal/default/D65"]
    assert bad["status"] == "failed" and "died 2 times" in bad["error"]


# --- kill -9 of the command ----------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    import psutil

    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


@pytest.mark.slow
def test_kill_9_of_the_batch_then_a_rerun_completes_with_no_corrupt_file(llvm, inputs, tmp_path):
    import psutil

    cat = tmp_path / "big.toml"
    cat.write_text(CATALOGUE.replace('["D65", "A"]', '["D65", "A", "FL11", "D50", "LED-B3"]')
                   .replace('scene = "patches.toml"', f'scene = "{inputs / "patches.toml"}"'))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "showroom", "batch", str(cat), "-o", str(out), "--workers", "2"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not list((out / "renders").rglob("*.json")) and time.monotonic() < deadline:
            assert proc.poll() is None, "the batch ended before its first output"
            time.sleep(0.05)
        workers = _children(proc.pid)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    # Nothing visible is half-written: every EXR and PNG reads, every sidecar parses.
    done = _outputs(out)
    assert done and len(done) < 3 * 15
    for p in done:
        if p.name.startswith("."):
            continue
        if p.suffix == ".json":
            json.loads(p.read_text())
        else:
            assert _xyz(p).shape == (24, 32, 3)
    # The pool's workers follow their parent out.
    deadline = time.monotonic() + 10
    while any(psutil.pid_exists(w) and psutil.Process(w).status() != psutil.STATUS_ZOMBIE
              for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [w for w in workers if psutil.pid_exists(w)
                and psutil.Process(w).status() != psutil.STATUS_ZOMBIE]
    planted = done[0].with_name(f".{done[0].name}.999.partial{done[0].suffix}")
    planted.write_bytes(b"half a file")  # what a kill during a write leaves
    rerun = subprocess.run(cmd + ["--json"], cwd=ROOT, capture_output=True, text=True,
                           timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    summary = json.loads(rerun.stdout)
    assert summary["jobs"] == 15 and summary["failed"] == 0
    assert summary["cached"] >= 1 and summary["rendered"] + summary["cached"] == 15
    catalogue = load_catalogue(cat)
    assert all(check_cached(j, out)[1] == "cached" for j in catalogue.jobs)
    hidden = [p.name for p in out.rglob(".*") if p.is_file()]
    assert sorted(hidden) == [".showroom-batch", ".showroom-batch.lock"]  # temporaries cleaned


# --- cross-validation ΔE, command-line errors ----------------------------------------------------


def test_frame_delta_e_matches_colour_science():
    xy = colour.CCS_ILLUMINANTS[CIE_2]["A"]
    white = colour.xy_to_XYZ(xy)  # Y = 1
    lab = np.array([[95.0, 3.0, -2.0], [40.0, 20.0, 10.0]])
    ref = np.zeros((4, 4, 3))
    ref[:2] = white * 2.0  # the brightest surfaces: white at Y = 2
    ref[2] = colour.Lab_to_XYZ([40.0, 0.0, 0.0], xy) * 2.0
    sample = ref.copy()
    sample[:2] = colour.Lab_to_XYZ(lab[0], xy) * 2.0
    sample[2] = colour.Lab_to_XYZ(lab[1], xy) * 2.0
    sample[3] = 5.0  # under 1 % of the white in the reference: not counted
    dE = np.concatenate([np.full(8, colour.delta_E([100.0, 0, 0], lab[0], "CIE 2000")),
                         np.full(4, colour.delta_E([40.0, 0, 0], lab[1], "CIE 2000"))])
    got = frame_delta_e(ref, sample, xy)
    assert got["pixels"] == 12 and got["white_Y"] == pytest.approx(2.0)
    assert got["dE00_mean"] == pytest.approx(dE.mean(), rel=1e-9)
    assert got["dE00_p95"] == pytest.approx(np.percentile(dE, 95), rel=1e-9)
    half = frame_delta_e(ref, sample, xy, 1 / math.sqrt(2))
    assert half["dE00_mean"] == pytest.approx(dE.mean() / math.sqrt(2), rel=1e-9)
    assert frame_delta_e(ref, ref, xy)["dE00_mean"] == 0.0


def test_crossval_over_a_region_and_of_its_means_match_colour_science():
    # Over a region the statistics take its lit pixels only, and the ΔE00 of the region's mean
    # colours is colour-science's between the two mean XYZ in the same CIELAB.
    xy = colour.CCS_ILLUMINANTS[CIE_2]["D65"]
    rng = np.random.default_rng(3)
    ref = rng.uniform(0.05, 0.9, (6, 8, 3))
    sample = ref * rng.uniform(0.9, 1.1, ref.shape)
    region = np.zeros((6, 8), bool)
    region[1:4, 2:7] = True
    got = frame_delta_e(ref, sample, xy, region=region)
    white_Y = np.percentile(ref[..., 1], 99)

    def lab(x):
        return colour.XYZ_to_Lab(np.asarray(x) / white_Y, xy)

    dE = colour.delta_E(lab(ref[region]), lab(sample[region]), "CIE 2000")
    assert got["pixels"] == 15
    assert got["dE00_mean"] == pytest.approx(dE.mean(), rel=1e-9)
    want = colour.delta_E(lab(ref[region].mean(0)), lab(sample[region].mean(0)), "CIE 2000")
    assert got["dE00_of_means"] == pytest.approx(want, rel=1e-9)
    assert "dE00_of_means" not in frame_delta_e(ref, sample, xy)
    empty = frame_delta_e(ref, sample, xy, region=np.zeros((6, 8), bool))
    assert empty["pixels"] == 0 and empty["dE00_mean"] is None


def test_crossval_separates_what_the_srgb_gamut_cannot_show():
    # A reference whose region lies outside the sRGB gamut (a negative linear red), sampled by
    # an RGB renderer that shows its gamut-clipped colour: the ΔE00 of the means is all gamut
    # (colour-science's sRGB matrices), and 0 against the clipped reference.
    from showroom.app.batch import _crossval_caption

    xy = colour.CCS_ILLUMINANTS[CIE_2]["D65"]
    rgb = np.full((4, 5, 3), 0.6)
    rgb[1:3, 1:4] = [-0.08, 0.45, 0.12]
    ref = colour.RGB_to_XYZ(rgb, "sRGB")
    sample = colour.RGB_to_XYZ(np.maximum(rgb, 0.0), "sRGB")
    region = np.zeros((4, 5), bool)
    region[1:3, 1:4] = True
    got = frame_delta_e(ref, sample, xy, region=region)
    white_Y = np.percentile(ref[..., 1], 99)

    def lab(x):
        return colour.XYZ_to_Lab(np.asarray(x) / white_Y, xy)

    want = colour.delta_E(lab(ref[region].mean(0)), lab(sample[region].mean(0)), "CIE 2000")
    assert want > 3
    assert got["dE00_of_means"] == pytest.approx(want, rel=1e-6)
    assert got["gamut_dE00_of_means"] == pytest.approx(want, rel=1e-6)
    assert got["dE00_of_means_in_gamut"] == pytest.approx(0.0, abs=1e-6)
    caption = _crossval_caption(got)
    assert f"of the means {want:.2f} (0.00 within sRGB" in caption
    inside = frame_delta_e(sample, sample, xy, region=region)
    assert inside["gamut_dE00_of_means"] == pytest.approx(0.0, abs=1e-9)
    assert "within sRGB" not in _crossval_caption(inside)


def test_preview_crossval_of_a_studio_product_leaves_its_floor_out(tmp_path):
    # The product's pixels are those whose every ray meets the product; the stage floor (where
    # a rasteriser's per-vertex shadows differ from the physical render most) is not among them.
    from showroom.app.batch_worker import product_region
    from showroom.pipeline.studio import STAGE_FLOOR, studio_scene
    from showroom.render.mitsuba.masks import primary_hits
    from showroom.io.scene_toml import load_scene

    chair = shared_file("sheen-chair", "SheenChair.glb")
    scene, _ = studio_scene(chair, "chair", tmp_path)
    scene = scene.with_size(40, 32)
    region = product_region(scene)
    hits = primary_hits(scene, k=3)
    floor = hits.names.index(next(n for n in hits.names if n.endswith(STAGE_FLOOR)))
    assert region.shape == (32, 40) and 0.1 < region.mean() < 0.9
    on_product = (hits.shape >= 0) & (hits.shape != floor)
    np.testing.assert_array_equal(region, on_product.all(axis=-1))
    assert product_region(load_scene(ROOT / "showroom" / "scenes" / "cups.toml")) is None  # no studio stage


def test_cli_errors_are_one_line_with_status_2(inputs, tmp_path, capsys):
    bad = inputs / "bad.toml"
    bad.write_text(CATALOGUE.replace('"all-red"', '"purple"'))
    assert main(["batch", str(bad), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "unknown colourway 'purple'" in err
    assert not (tmp_path / "o").exists()
    assert main(["batch", str(inputs / "cat.toml"), "-o", str(tmp_path / "o"), "--workers",
                 "0"]) == 2
    assert "--workers 0" in capsys.readouterr().err
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    assert main(["batch", str(inputs / "cat.toml"), "-o", str(tmp_path / "mine")]) == 2
    assert "not written by 'showroom batch'" in capsys.readouterr().err
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep"


def test_dry_run_lists_jobs_and_writes_nothing(inputs, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["batch", str(inputs / "cat.toml"), "-o", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "to render  patches/teal/default/A" in text and "6 jobs, 6 to render" in text
    assert not out.exists()


def test_the_contact_sheet_gives_the_whatif_of_a_dye_under_another_light(inputs, tmp_path):
    """The teal colourway (colorchecker:cyan on the blue patch) under A: the what-if radius of
    the dye's D65 colour (docs/whatif.md), as ``showroom.predict_colour`` gives it from the
    colour colour-science integrates; none under D65, none for colourways without dyes."""
    import re

    import showroom
    from showroom.app.batch import write_contact_sheet

    cat = load_catalogue(inputs / "cat.toml")
    records = [{"id": j.id, "product": j.product, "colourway": j.colourway, "view": j.view,
                "illuminant": j.illuminant, "status": "done", "render_s": 0.5,
                "outputs": {"png": {"path": f"{j.stem}.png"}}} for j in cat.jobs]
    summary = {"jobs": len(records), "rendered": 0, "cached": 0, "failed": 0,
               "executor": "none", "wall_s": 0.0}
    page = write_contact_sheet(tmp_path, cat, records, summary).read_text(encoding="utf-8")
    obs = "CIE 1964 10 Degree Standard Observer"
    cyan = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["cyan"]
    shape = colour.SpectralShape(380, 780, 5)
    with colour.utilities.suppress_warnings(colour_usage_warnings=True,
                                            colour_runtime_warnings=True):
        xyz = colour.sd_to_XYZ(cyan, colour.MSDS_CMFS[obs], colour.SDS_ILLUMINANTS["D65"],
                               method="ASTM E308", shape=shape) / 100
    r = float(showroom.predict_colour(xyz, "D65", "A").radius)
    captions = re.findall(r'alt="([^"]+)"></a><br><span class="cap">([^<]*)</span>', page)
    assert len(captions) == 6
    for job_id, cap in captions:
        if job_id == "patches/teal/default/A":
            assert f"what-if from D65: ±{r:.1f} ΔE00" in cap
        else:
            assert "what-if" not in cap, job_id


def test_a_second_batch_on_the_same_folder_is_locked_out(inputs, tmp_path, capsys):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    (out / ".showroom-batch").write_text("")
    with open(out / ".showroom-batch.lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        assert main(["batch", str(inputs / "cat.toml"), "-o", str(out)]) == 2
    assert "another 'showroom batch' is writing" in capsys.readouterr().err
    assert not (out / "renders").exists()


def test_an_unreachable_scheduler_is_a_user_error():
    with pytest.raises(InputError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:1"):
        DaskExecutor.connect("tcp://127.0.0.1:1", timeout=1)


def test_thumbnails_are_box_filtered():
    from showroom.app.batch import _thumbnail

    xyz = np.arange(8 * 6 * 3, dtype=np.float64).reshape(6, 8, 3)
    assert _thumbnail(xyz, 8) is None  # already small enough
    t = _thumbnail(xyz, 4)  # 2 × 2 blocks
    assert t.shape == (3, 4, 3)
    np.testing.assert_array_equal(t[1, 2], (xyz[2, 4] + xyz[2, 5] + xyz[3, 4] + xyz[3, 5]) / 4)
