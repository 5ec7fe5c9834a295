"""Catalogue rendering, the executors: a process pool on this machine, or Dask.

:class:`LocalPool` (default) and :class:`DaskExecutor` run a function over jobs and yield the
outcomes as they come; a worker that dies is handled as :mod:`showroom.app.batch`'s docstring
describes (the pool rebuilt and the running jobs retried one at a time; Dask reschedules).
:func:`open_executor` picks one from the command line's options.
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from .batch_worker import watch_parent

if TYPE_CHECKING:
    from concurrent.futures import ProcessPoolExecutor

__all__ = ["WorkerLost", "LocalPool", "DaskExecutor", "open_executor"]

log = logging.getLogger("showroom")


class WorkerLost(RuntimeError):
    """A job's worker process died more often than the retries allow."""


def _pool_init(parent: int) -> None:
    watch_parent(parent)


def _pool_task(fn, job, threads: int, marks: str):
    # A file, not a queue: written before the job runs, it survives the process's death.
    Path(marks, hashlib.sha1(job.stem.encode()).hexdigest()).touch()
    return fn(job, threads)


class LocalPool:
    """``workers`` spawned processes on this machine (default: one per CPU this process may
    use); kept between :meth:`run` calls until :meth:`close`.

    A worker that dies breaks a ``ProcessPoolExecutor`` and every job running in it; the pool
    is rebuilt, the jobs that had not started are resubmitted, and those that were running are
    run again one at a time, so that a job that kills its worker is told from its neighbours:
    it is retried ``retries`` times, then reported as failed (:class:`WorkerLost`).
    """

    def __init__(self, workers: int | None = None, threads: int = 1):
        if workers is None:
            workers = (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                       else os.cpu_count()) or 1
        self.workers = int(workers)
        self.threads = int(threads)
        if self.workers < 1 or self.threads < 1:
            raise InputError("workers and threads must be at least 1")
        self._pool: ProcessPoolExecutor | None = None
        self._marks: str | None = None

    def describe(self) -> str:
        return f"process pool, {self.workers} worker(s) × {self.threads} thread(s)"

    def _ensure(self) -> ProcessPoolExecutor:
        if self._pool is None:
            import multiprocessing
            import tempfile
            from concurrent.futures import ProcessPoolExecutor

            self._marks = tempfile.mkdtemp(prefix="showroom-pool-")
            self._pool = ProcessPoolExecutor(self.workers,
                                             mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_pool_init, initargs=(os.getpid(),))
        return self._pool

    def _submit(self, fn, job):
        return self._ensure().submit(_pool_task, fn, job, self.threads, self._marks)

    def _started(self) -> set[str]:
        return set(os.listdir(self._marks)) if self._marks else set()

    def run(self, fn, jobs, retries: int = 2):
        """Yield ``(job, RenderOutcome | exception)`` as jobs finish."""
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        def mark(job):
            return hashlib.sha1(job.stem.encode()).hexdigest()

        pending: list[Any] = list(jobs)
        suspects: list[Any] = []
        reruns: dict[str, int] = {}
        while pending or suspects:
            if suspects:  # alone in the pool: a death now is this job's own
                job = suspects.pop(0)
                reruns[job.stem] = reruns.get(job.stem, 0) + 1
                try:
                    outcome = self._submit(fn, job).result()
                except BrokenProcessPool:
                    self.close()
                    if reruns[job.stem] >= retries:
                        yield job, WorkerLost(f"its worker process died "
                                              f"{reruns[job.stem] + 1} times")
                    else:
                        suspects.insert(0, job)
                    continue
                except Exception as exc:  # noqa: BLE001 - the job's own error: a failure
                    outcome = exc
                yield job, outcome
                continue
            self._ensure()
            marks = self._marks
            assert marks is not None  # made with the pool
            for name in os.listdir(marks):  # marks of earlier runs: nothing runs now
                os.unlink(os.path.join(marks, name))
            futures = {self._submit(fn, job): job for job in pending}
            done: set[str] = set()
            try:
                for fut in as_completed(futures):
                    job = futures[fut]
                    error = fut.exception()
                    if isinstance(error, BrokenProcessPool):
                        raise error
                    done.add(job.stem)
                    yield job, (error if error is not None else fut.result())
                pending = []
            except BrokenProcessPool:
                started = self._started()
                self.close()
                lost = [j for j in pending if j.stem not in done]
                running = [j for j in lost if mark(j) in started]
                pending = [j for j in lost if mark(j) not in started]
                if retries < 1:
                    for j in running:
                        yield j, WorkerLost("a worker process died while it ran (no retries)")
                else:
                    suspects = running
                log.warning("a worker process died; %d job(s) that were running are run again "
                            "one at a time, %d resubmitted", len(suspects), len(pending))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._marks is not None:
            import shutil

            shutil.rmtree(self._marks, ignore_errors=True)
            self._marks = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class DaskExecutor:
    """``dask.distributed``: ``client`` an existing ``distributed.Client``; :meth:`local` starts
    a LocalCluster, :meth:`connect` joins a scheduler."""

    def __init__(self, client=None, threads: int = 1, cluster=None, label: str = "Dask",
                 start=None):
        self._client, self.threads, self.cluster, self.label = client, int(threads), cluster, label
        self._start = start  # makes (client, cluster) on first use: nothing to render, no cluster

    @property
    def client(self):
        if self._client is None and self._start is not None:
            self._client, self.cluster = self._start()
        return self._client

    @classmethod
    def local(cls, workers: int, threads: int = 1, retries: int = 2) -> "DaskExecutor":
        """A LocalCluster of ``workers`` processes, one task thread each, on loopback; a worker
        that dies is restarted by its nanny and its tasks rescheduled (``retries`` times)."""
        import dask
        from distributed import Client, LocalCluster

        if workers < 1:
            raise InputError(f"--dask-local {workers}: needs at least 1 worker")

        def start():
            # distributed logs its cluster's every step at INFO: keep to warnings.
            logging.getLogger("distributed").setLevel(logging.WARNING)
            with dask.config.set({"distributed.scheduler.allowed-failures": int(retries)}):
                cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1,
                                       processes=True, host="127.0.0.1",
                                       dashboard_address="127.0.0.1:0",
                                       silence_logs=logging.WARNING)
            return Client(cluster), cluster

        return cls(None, threads, None,
                   f"Dask LocalCluster, {workers} worker(s) × {threads} thread(s)", start)

    @classmethod
    def connect(cls, address: str, threads: int = 1, timeout: float = 15) -> "DaskExecutor":
        """Join the scheduler at ``address``; its own ``allowed-failures`` decides how often a
        task whose worker died is retried."""
        from distributed import Client

        try:
            client = Client(address, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {address} ({exc})") from None
        return cls(client, threads, None, f"Dask scheduler {address}")

    def describe(self) -> str:
        return self.label

    def run(self, fn, jobs, retries: int = 2):
        import uuid

        from distributed import as_completed

        run = uuid.uuid4().hex[:8]
        by_key: dict[str, Any] = {}
        futures: list[Any] = []
        for job in jobs:
            fut = self.client.submit(fn, job, self.threads, pure=False,
                                     key=f"showroom-{run}-{len(futures)}-{job.digest[:16]}")
            by_key[fut.key] = job
            futures.append(fut)
        for fut in as_completed(futures):
            job = by_key[fut.key]
            try:
                outcome = fut.result()
            except Exception as exc:  # noqa: BLE001 - the task raised, or KilledWorker: a failure
                outcome = exc
            yield job, outcome
            fut.release()

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
        if self.cluster is not None:
            self.cluster.close()
        self._client = self.cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def open_executor(workers: int | None = None, *, scheduler: str | None = None,
                  dask_local: int | None = None, threads: int = 1,
                  retries: int = 2) -> Any:
    """The executor the command line asks for (a process pool unless Dask is named)."""
    if scheduler is not None and dask_local is not None:
        raise InputError("give --scheduler or --dask-local, not both")
    if scheduler is not None:
        return DaskExecutor.connect(scheduler, threads)
    if dask_local is not None:
        return DaskExecutor.local(dask_local, threads, retries)
    return LocalPool(workers, threads)
