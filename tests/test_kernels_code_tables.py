"""kernels.code_tables.lookup_channels: each code's value from its channel's table, against
numpy's take of the same tables."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.mark.parametrize("dtype, channels", [(np.uint8, 3), (np.uint16, 3), (np.uint8, 4),
                                             (np.uint16, 1)])
def test_lookup_channels_is_numpys_take_channel_by_channel(dtype, channels):
    from showroom.kernels.code_tables import lookup_channels

    rng = np.random.default_rng(17)
    n = np.iinfo(dtype).max + 1
    tables = rng.random((channels, n)).astype(np.float32)
    codes = rng.integers(0, n, (37, 23, channels), dtype=dtype)
    want = np.stack([tables[c].take(codes[..., c]) for c in range(channels)], axis=-1)
    got = lookup_channels(codes, tables)
    assert got.dtype == np.float32 and got.shape == codes.shape
    assert np.array_equal(got, want)


def test_lookup_channels_refuses_a_table_too_short_for_the_codes():
    from showroom.kernels.code_tables import lookup_channels

    with pytest.raises(ValueError, match="do not fit"):
        lookup_channels(np.zeros((4, 4, 3), np.uint16), np.zeros((3, 256), np.float32))
