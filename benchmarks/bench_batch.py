"""Catalogue rendering: scaling from 1 to 2 workers; scheduling + transfer overhead per task.

a. Scaling (goal ≥ 85 %).  A catalogue of the cups in 4 colourways × 4 illuminants (16 jobs,
   ``--size`` at ``--spp``) through :func:`showroom.app.batch.run_batch` (cache check, render,
   EXR + PNG + sidecar, manifest, contact sheet) on 1 and on 2 workers, each executor warm (started
   and every job rendered once, so that process start-up and JIT compilation are left out), a fresh
   output folder each run; efficiency = T(1) / (2 · T(2)); best of ``--repeat``; for a Dask
   LocalCluster and for the process pool.  The CPU cores our processes got (their CPU seconds
   over the wall) show how much of the two cores other load left us.
b. Overhead per task (goal ≤ 5 %).  The same small renders (``--small`` at ``--small-spp``, the 16
   jobs) in this process (:func:`render_job`, one Dr.Jit thread as a worker has, warm): t_in per
   task; then through Dask on a warm 1-worker LocalCluster, all submitted at once and gathered
   as they finish (pipelined): t_dask = wall / tasks; overhead = (t_dask − t_in) / t_in.  Also
   one task at a time (submit, wait, submit: the full round-trip latency), and the whole engine
   (run_batch on the 1-worker cluster) against render + write in this process.  Paired, less
   sensitive to other load: each Dask run's wall against the seconds its worker spent inside
   render_job in that same run.

Other agents' tests share these 2 cores: every number is a best-of, rounds interleave the
alternatives, and the load average is printed.
Run: .venv/bin/python benchmarks/bench_batch.py [--repeat 3] [--json FILE]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from common import bench_parser, load_average, write_results


ROOT = Path(__file__).resolve().parents[1]
CATALOGUE = """
[catalogue]
name = "bench"
illuminants = ["D65", "A", "FL11", "D50"]

[render]
width = {w}
height = {h}
spp = {spp}

[[products]]
name = "cups"
scene = "{scene}"
colourways = ["red", "green", "blue", "yellow"]
"""


def _catalogue(folder: Path, size: str, spp: int):
    from showroom.app.batch_catalogue import load_catalogue

    w, h = (int(v) for v in size.lower().split("x"))
    path = folder / f"bench-{w}x{h}-{spp}.toml"
    path.write_text(CATALOGUE.format(w=w, h=h, spp=spp,
                                     scene=(ROOT / "showroom" / "scenes" / "cups.toml").as_posix()))
    return load_catalogue(path)


def _cpu_s() -> float:
    """User + system CPU seconds of this process and all its children (the workers)."""
    import psutil

    total = 0.0
    me = psutil.Process()
    for p in [me, *me.children(recursive=True)]:
        try:
            t = p.cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system
    return total


def _timed_batch(catalogue, executor, folder: Path) -> tuple[float, float, float]:
    """(wall seconds, CPU cores our processes got on average, Σ worker seconds in render_job)."""
    from showroom.app.batch import run_batch

    c, t = _cpu_s(), time.perf_counter()
    s = run_batch(catalogue, folder, executor, progress=False)
    wall = time.perf_counter() - t
    assert s.rendered == len(catalogue.jobs) and s.failed == 0, s
    return wall, (_cpu_s() - c) / wall, sum(r["worker_s"] for r in s.records)


def scaling(catalogue, folder: Path, repeat: int, kinds=("dask", "pool")) -> dict:
    from showroom.app.batch_executors import DaskExecutor, LocalPool

    out = {}
    for kind in kinds:
        execs = {n: (DaskExecutor.local(n) if kind == "dask" else LocalPool(n)) for n in (1, 2)}
        try:
            t0 = time.perf_counter()
            for n, ex in execs.items():  # warm: processes started, every kernel compiled once
                _timed_batch(catalogue, ex, folder / f"{kind}-warm-{n}")
            warm_s = time.perf_counter() - t0
            best = {1: (float("inf"), 0.0, 0.0), 2: (float("inf"), 0.0, 0.0)}
            for r in range(repeat):
                for n, ex in execs.items():
                    run = _timed_batch(catalogue, ex, folder / f"{kind}-{n}-{r}")
                    best[n] = min(best[n], run)
        finally:
            for ex in execs.values():
                ex.close()
        out[kind] = {"t1_s": best[1][0], "t2_s": best[2][0], "speedup": best[1][0] / best[2][0],
                     "efficiency": best[1][0] / (2 * best[2][0]), "warm_up_s": warm_s,
                     "cores_1": best[1][1], "cores_2": best[2][1],
                     "per_job_1_worker_s": best[1][0] / len(catalogue.jobs)}
    return out


def overhead(catalogue, folder: Path, repeat: int) -> dict:
    from distributed import as_completed

    from showroom.app.batch_executors import DaskExecutor
    from showroom.app.batch import _prepare_worker, _write_outputs
    from showroom.app.batch_worker import render_job

    jobs = list(catalogue.jobs)
    _prepare_worker(1)  # one Dr.Jit thread here too, as in a worker
    for job in jobs:  # warm: kernels compiled (or found in Dr.Jit's cache)
        render_job(job, 1)
    ex = DaskExecutor.local(1)
    client = ex.client
    inf = float("inf")
    best = dict.fromkeys(("in_process", "dask_pipelined", "dask_one_at_a_time",
                          "engine_in_process", "engine_dask"), inf)
    # Paired: the same run's wall against the time its worker spent inside render_job.
    paired = dict.fromkeys(("dask_pipelined", "dask_one_at_a_time", "engine_dask"), inf)
    try:
        for job in jobs:
            client.submit(render_job, job, 1, pure=False).result()
        for r in range(repeat):
            t = time.perf_counter()
            for job in jobs:
                render_job(job, 1)
            best["in_process"] = min(best["in_process"], time.perf_counter() - t)

            t = time.perf_counter()
            futures = [client.submit(render_job, job, 1, pure=False) for job in jobs]
            inside = sum(f.result().worker_s for f in as_completed(futures))
            wall = time.perf_counter() - t
            best["dask_pipelined"] = min(best["dask_pipelined"], wall)
            paired["dask_pipelined"] = min(paired["dask_pipelined"], (wall - inside) / inside)
            del futures

            t, inside = time.perf_counter(), 0.0
            for job in jobs:
                inside += client.submit(render_job, job, 1, pure=False).result().worker_s
            wall = time.perf_counter() - t
            best["dask_one_at_a_time"] = min(best["dask_one_at_a_time"], wall)
            paired["dask_one_at_a_time"] = min(paired["dask_one_at_a_time"],
                                               (wall - inside) / inside)

            out = folder / f"engine-local-{r}"
            t = time.perf_counter()
            for job in jobs:
                _write_outputs(job, render_job(job, 1), out)
            best["engine_in_process"] = min(best["engine_in_process"], time.perf_counter() - t)

            wall, _, inside = _timed_batch(catalogue, ex, folder / f"engine-dask-{r}")
            best["engine_dask"] = min(best["engine_dask"], wall)
            paired["engine_dask"] = min(paired["engine_dask"], (wall - inside) / inside)
    finally:
        ex.close()
    n = len(jobs)
    per = {k: v / n for k, v in best.items()}
    t_in = per["in_process"]
    return {"tasks": n, "per_task_s": per,
            "overhead_pipelined": (per["dask_pipelined"] - t_in) / t_in,
            "overhead_one_at_a_time": (per["dask_one_at_a_time"] - t_in) / t_in,
            "overhead_engine": (per["engine_dask"] - per["engine_in_process"])
            / per["engine_in_process"], "paired": paired}


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--size", default="96x72", help="scaling renders, WxH")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--small", default="64x48", help="overhead renders, WxH")
    ap.add_argument("--small-spp", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--part", choices=("a", "b", "ab"), default="ab", help="which measurements")
    ap.add_argument("--executors", default="dask,pool", help="for a: dask, pool or both")
    args = ap.parse_args(argv)
    import logging

    logging.basicConfig(level=logging.WARNING)
    print(f"load average at start: {load_average()} (2 cores; other agents' tests may be running)")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        a = b = None
        big = _catalogue(folder, args.size, args.spp)
        a = (scaling(big, folder, args.repeat, args.executors.split(","))
             if "a" in args.part else {})
        if a:
            print(f"load average after a: {load_average()}")
        for kind, v in a.items():
            print(f"a. {kind:>4}: {len(big.jobs)} jobs {args.size} at {args.spp} spp: 1 worker "
                  f"{v['t1_s']:.2f} s ({v['per_job_1_worker_s']:.3f} s/job), 2 workers "
                  f"{v['t2_s']:.2f} s: speed-up {v['speedup']:.2f}x, efficiency "
                  f"{100 * v['efficiency']:.0f} % (goal >= 85 %); CPU cores our processes got: "
                  f"{v['cores_1']:.2f} and {v['cores_2']:.2f}; warm-up {v['warm_up_s']:.1f} s")
        if "b" not in args.part:
            return _finish(args, a, b)
        small = _catalogue(folder, args.small, args.small_spp)
        b = overhead(small, folder, args.repeat)
        p = b["per_task_s"]
        print(f"b. {b['tasks']} renders {args.small} at {args.small_spp} spp, per task: in "
              f"process {1000 * p['in_process']:.1f} ms; Dask pipelined "
              f"{1000 * p['dask_pipelined']:.1f} ms -> overhead "
              f"{100 * b['overhead_pipelined']:.1f} % (goal <= 5 %); one at a time "
              f"{1000 * p['dask_one_at_a_time']:.1f} ms -> "
              f"{100 * b['overhead_one_at_a_time']:.1f} %")
        print(f"   whole engine (cache check, render, EXR+PNG+sidecar, manifest): in process "
              f"{1000 * p['engine_in_process']:.1f} ms, run_batch on Dask "
              f"{1000 * p['engine_dask']:.1f} ms -> {100 * b['overhead_engine']:.1f} %")
        q = b["paired"]
        print(f"   paired (a run's wall against its worker's time inside render_job, best of "
              f"{args.repeat}): pipelined {100 * q['dask_pipelined']:.1f} %, one at a time "
              f"{100 * q['dask_one_at_a_time']:.1f} %, whole engine {100 * q['engine_dask']:.1f} %")
    return _finish(args, a, b)


def _finish(args, a, b) -> int:
    print(f"load average at end: {load_average()}")
    write_results("batch", {"scaling": a, "overhead": b, "load_average_end": load_average()},
                  also=args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
