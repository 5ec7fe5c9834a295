"""The recolour kernels are compiled once and then loaded from numba's on-disk cache
(showroom/kernels/jit.py, ``cache=True``), also where the package folder is not the cache's: with
``NUMBA_CACHE_DIR`` (where numba puts it for a package it cannot write into, as an installed
one in a system folder) a first process saves the machine code there and a second loads it
instead of compiling, with the same result.  numba's own cache log (``NUMBA_DEBUG_CACHE``) says
which; the server's warm-up (showroom/app/server/warmup.py) relies on this."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow

SCRIPT = """
import numpy as np
from showroom.kernels.colour_table import counted_colours
img = (np.arange(6 * 5 * 3).reshape(6, 5, 3) % 7).astype(np.uint8)
mask = np.zeros((6, 5), bool); mask[1:4] = True
with counted_colours(img, mask) as (keys, counts, _):
    print("RESULT", sorted(zip(keys.tolist(), counts.tolist())))
"""


def _run(cache) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_DEBUG_CACHE="1")
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


def test_a_second_process_loads_the_kernels_it_did_not_compile(tmp_path):
    first = _run(tmp_path / "numba")
    assert f"data saved to '{tmp_path / 'numba'}" in first
    second = _run(tmp_path / "numba")
    assert f"data loaded from '{tmp_path / 'numba'}" in second
    assert "data saved to" not in second
    result = [line for line in first.splitlines() if line.startswith("RESULT")]
    assert result and result == [line for line in second.splitlines()
                                 if line.startswith("RESULT")]
