"""One piece of a product run's work in a thread of its own while the grid renders (Mitsuba
releases the GIL while it samples; docs/architecture.md §Layers): the side checks, the GLB export
and the previews (:class:`~showroom.pipeline.previews.PreviewWork`) each run in one."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable

__all__ = ["Background"]


class Background:
    """``fn(*args)`` in a thread of its own (named ``name``) from now on; :meth:`result` waits
    for it (its error raised there), :meth:`cancel` after a failure elsewhere; ``seconds``: its
    time in that thread."""

    def __init__(self, fn: Callable, *args: Any, name: str = "background"):
        self.seconds = 0.0
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)
        self._future = self._pool.submit(self._run, fn, *args)

    def _run(self, fn: Callable, *args: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args)
        finally:
            self.seconds = time.perf_counter() - t0

    def result(self) -> Any:
        """``fn``'s value, once it has returned (its error raised here)."""
        try:
            return self._future.result()
        finally:
            self._pool.shutdown(wait=True)

    def cancel(self) -> None:
        """Wait for the thread to stop, its error dropped."""
        self._pool.shutdown(wait=True, cancel_futures=True)
