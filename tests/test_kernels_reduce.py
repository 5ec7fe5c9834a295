"""kernels.reduce.block_means: each block's mean in linear light, against numpy and the sRGB
decoding formula of IEC 61966-2-1 written out here (not the kernels' tables)."""

from __future__ import annotations

import numpy as np
import pytest


def _decode(codes):
    v = codes / 255.0
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


@pytest.mark.parametrize("shape, factor", [((64, 48, 3), 4), ((30, 21, 4), 2), ((9, 9, 3), 3)])
def test_block_means_are_linear_light_means(shape, factor):
    from showroom.kernels.reduce import block_means

    codes = np.random.default_rng(7).integers(0, 256, shape, dtype=np.uint8)
    got = block_means(codes, factor)
    hh, ww = shape[0] // factor, shape[1] // factor
    block = codes[:hh * factor, :ww * factor].astype(np.float64)
    lin = np.concatenate([_decode(block[..., :3]), block[..., 3:]], axis=-1)
    want = lin.reshape(hh, factor, ww, factor, shape[2]).mean(axis=(1, 3))
    assert got.shape == (hh, ww, shape[2])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("dtype, channels", [(np.uint8, 3), (np.uint16, 3), (np.uint8, 1)])
def test_block_means_of_a_table_are_the_means_of_the_looked_up_values(dtype, channels):
    from showroom.kernels.reduce import block_means

    rng = np.random.default_rng(11)
    n = np.iinfo(dtype).max + 1
    table = rng.random(n) ** 2.2  # any value per code, not a decoding
    codes = rng.integers(0, n, (64, 40, channels), dtype=dtype)
    got = block_means(codes, 4, table)
    want = table[codes].reshape(16, 4, 10, 4, channels).mean(axis=(1, 3))
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=0)


def test_masked_table_mean_is_the_mean_of_the_regions_looked_up_values():
    from showroom.kernels.reduce import masked_table_mean

    rng = np.random.default_rng(13)
    table = rng.random(256)
    codes = rng.integers(0, 256, (50, 70, 3), dtype=np.uint8)
    mask = rng.random((50, 70)) < 0.3
    want = table[codes[mask]].mean(axis=0)  # numpy's, of the gathered values
    np.testing.assert_allclose(masked_table_mean(codes, mask, table), want, rtol=1e-14, atol=0)
    assert np.all(np.isnan(masked_table_mean(codes, np.zeros((50, 70), bool), table)))
