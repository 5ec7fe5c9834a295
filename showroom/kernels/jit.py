"""numba's settings for the fused kernels, argued once (docs/architecture.md §Kernels).

:data:`jit` is every kernel's: parallel over rows (``prange``), ``fastmath`` (reassociation lets
LLVM vectorise sums; no infinities or NaNs reach a kernel: arguments are validated before a
call), cached on disk (``cache=True``: the next process loads the machine code instead of
compiling it), and ``error_model="numpy"`` (no Python-style checks such as division by zero in
the loops, which would keep LLVM from optimising them).  :data:`inline` is the row functions' a
kernel calls: inlined into the caller, so a flag passed as a constant (``use_mask``) is folded and
each case gets its own loop.  :func:`serial_copy` compiles a kernel again without threads.

The serial kernels (:data:`serial`, :data:`exact_serial`) release the interpreter's lock while
they run (``nogil``): they touch no Python object, and a product run calls them in one thread
while others work beside it (the previews, the checks, a server's requests), which would
otherwise wait for the lock through a texture-sized loop.  The parallel ones keep it: under
numba's fallback threading layer (``workqueue``, where neither OpenMP nor TBB is there) two
threads must not run parallel kernels at once, and the lock keeps a Python caller's other
threads out of theirs meanwhile.

numba keys its disk cache on a kernel's bytecode and its file's time stamp, not on these
settings: a kernel cached before a setting changed keeps the old one until its module changes or
its cache (``__pycache__/*.nbi``, ``*.nbc``) is removed.

:data:`exact_jit`, :data:`exact_inline` and :data:`exact_serial` are the same without
``fastmath`` and with Python's error model, for kernels whose results must equal numpy's to the
bit and which test for NaN and infinity themselves (colour transfer's: ``fastmath`` assumes
neither occurs and would fold ``np.isfinite`` away).
"""

from __future__ import annotations

import types

import numba as nb

jit = nb.njit(parallel=True, fastmath=True, cache=True, error_model="numpy")
inline = nb.njit(inline="always", fastmath=True, error_model="numpy")
serial = nb.njit(fastmath=True, cache=True, error_model="numpy", nogil=True)
exact_jit = nb.njit(parallel=True, cache=True)
exact_inline = nb.njit(inline="always")
exact_serial = nb.njit(cache=True, nogil=True)


def threads() -> int:
    """numba's worker threads (``NUMBA_NUM_THREADS`` or the cores)."""
    return int(nb.get_num_threads())


def serial_copy(f):
    """``f`` (a plain function written for :data:`jit`) compiled without threads, under its own
    name so that numba's cache keeps both.  For per-colour work on few colours: entering a
    parallel region waits for every worker thread, up to a scheduler time slice (~20 ms measured)
    on a machine whose cores are busy, far more than the work."""
    g = types.FunctionType(f.__code__, f.__globals__, f.__name__ + "_serial", f.__defaults__,
                           f.__closure__)
    g.__qualname__ = f.__qualname__ + "_serial"
    return serial(g)
