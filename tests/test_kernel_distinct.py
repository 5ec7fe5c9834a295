"""kernels/distinct.distinct_rows against numpy's own ``np.unique(axis=0)`` (the sorted distinct
rows; here in order of first occurrence) and the rows rebuilt from the inverse, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from showroom.kernels.distinct import distinct_rows


@pytest.mark.parametrize("n, colours", [(1, 1), (50_000, 7), (20_000, 15_000)])
def test_distinct_rows_match_numpy_unique(n, colours):
    rng = np.random.default_rng(n)
    palette = rng.random((colours, 3)).astype(np.float32)
    rows = palette[rng.integers(0, colours, n)]
    distinct, inverse = distinct_rows(rows)
    want = np.unique(rows, axis=0)
    assert len(distinct) == len(want)
    assert np.array_equal(np.unique(distinct, axis=0), want)
    assert np.array_equal(distinct[inverse], rows)
    # in order of first occurrence
    _, first = np.unique(inverse, return_index=True)
    assert np.all(np.diff(first) > 0)


def test_rows_that_differ_in_a_bit_stay_apart():
    rows = np.array([[0.0, 1.0, 2.0], [-0.0, 1.0, 2.0], [0.0, 1.0, 2.0],
                     [0.0, 1.0, np.nextafter(np.float32(2.0), np.float32(3.0))]], np.float32)
    distinct, inverse = distinct_rows(rows)
    assert len(distinct) == 3 and list(inverse) == [0, 1, 0, 2]
    with pytest.raises(ValueError):
        distinct_rows(rows.astype(np.float64))
