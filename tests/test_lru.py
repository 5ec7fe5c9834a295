"""showroom.lru.LruCache: its bound in entries and in bytes (least recently used dropped first)."""

from __future__ import annotations

import numpy as np

from showroom.lru import TEXTURE_BYTES, LruCache, value_nbytes

MB = 2**20


def block(mb: int) -> np.ndarray:
    return np.zeros(mb * MB, dtype=np.uint8)


def test_count_bound_drops_least_recently_used():
    c = LruCache(2)
    c.put("a", 1)
    c.put("b", 2)
    assert c.get("a") == 1  # a is now the most recent
    c.put("c", 3)
    assert c.get("b") is None and c.get("a") == 1 and c.get("c") == 3
    assert len(c) == 2


def test_byte_bound_evicts_in_lru_order():
    c = LruCache(100, max_bytes=10 * MB)
    for k in "abc":
        c.put(k, block(3))  # 9 MB
    assert c.nbytes == 9 * MB
    c.get("a")  # b is now the least recently used, then c
    c.put("d", block(3))  # 12 MB > 10: b goes
    assert c.get("b") is None and all(c.get(k) is not None for k in "acd")
    c.put("e", block(5))  # 14 MB: the two least recently used (a, then c) go
    assert [k for k in "abcde" if c.get(k) is not None] == ["d", "e"]
    assert c.nbytes == 8 * MB and len(c) == 2


def test_entry_larger_than_budget_is_not_kept_and_others_stay():
    c = LruCache(8, max_bytes=4 * MB)
    small = c.put("small", block(1))
    big = block(5)
    assert c.put("big", big) is big  # returned for its caller to use ...
    assert c.get("big") is None  # ... but not kept
    assert c.get("small") is small and c.nbytes == 1 * MB


def test_putting_a_key_again_replaces_its_size():
    c = LruCache(8, max_bytes=10 * MB)
    c.put("a", block(6))
    c.put("a", block(2))
    c.put("b", block(7))  # 9 MB with the new a: both stay
    assert c.get("a").nbytes == 2 * MB and c.get("b") is not None and c.nbytes == 9 * MB
    c.put("a", block(20))  # too large: not kept, nor its earlier value
    assert c.get("a") is None and c.nbytes == 7 * MB
    c.clear()
    assert len(c) == 0 and c.nbytes == 0


def test_two_shoe_textures_over_a_small_budget_leave_one():
    # a 2048² RGBA float32 texture: 2048 * 2048 * 4 channels * 4 bytes = 64 MiB
    c = LruCache(16, max_bytes=100 * MB)
    first = c.put("navy", np.zeros((2048, 2048, 4), np.float32))
    assert first.nbytes == 64 * MB
    second = c.put("sage", np.zeros((2048, 2048, 4), np.float32))
    assert len(c) == 1 and c.get("navy") is None and c.get("sage") is second
    assert c.nbytes == 64 * MB


def test_texture_budget_keeps_a_products_textures_and_a_few_colourways():
    # the knit shoe: five 2048² RGB float32 maps (48 MiB each) and two colourways of one run
    assert TEXTURE_BYTES >= 7 * 2048 * 2048 * 3 * 4
    assert TEXTURE_BYTES < 16 * 2048 * 2048 * 3 * 4  # not the 16 a count bound allowed


def test_sizes_of_nested_values_and_a_size_function():
    a = np.zeros(1000, np.float32)  # 4000 bytes
    material = ({"type": "x", "base": {"bitmap": a, "raw": False}, "n": [a[:10]]}, ("note",), 3)
    assert value_nbytes(material) == 4000 + 40
    assert value_nbytes("text") == 0 and value_nbytes(1.5) == 0
    c = LruCache(8, max_bytes=10, size=len)
    c.put("a", "abcdef")
    c.put("b", "ghijk")  # 11 > 10: a goes
    assert c.get("a") is None and c.get("b") == "ghijk" and c.nbytes == 5


def test_without_a_byte_bound_only_the_count_holds():
    c = LruCache(3)
    for k in "abc":
        c.put(k, block(50))
    assert len(c) == 3 and c.nbytes == 0
