"""The package's one bounded, thread-safe memo of recent values (least recently used dropped
first): the decoded textures, derived maps and translated materials a process keeps between runs
of the same product (docs/architecture.md §Layers).  A value is made outside the lock (two
threads may both make it; the later one kept), so a slow decoding never holds other readers up.

A cache is bounded by its number of entries and, where it is given ``max_bytes``, by the bytes
its values hold as well: a long-lived process (a server, the batch runner) meets a new colourway
texture file with every run, and 2048² float32 pixels are 50 MB whatever their number."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Any, Hashable

import numpy as np

__all__ = ["LruCache", "TEXTURE_BYTES", "value_nbytes"]

_MISSING = object()

# The bytes each cache of decoded textures (and of the maps and materials made of them) keeps:
# a product's own textures and a few colourways' (the knit shoe's five 2048² maps as float32 RGB
# are 250 MB, each colourway's recoloured base colour 50 more), not every colourway a long-lived
# process has met, whose files are gone once a run's folder is renamed into place.
TEXTURE_BYTES = 512 * 2**20


def value_nbytes(value: Any) -> int:
    """The bytes of the numpy arrays in ``value``: an array's ``nbytes``, the sum over a tuple's,
    list's or set's items and a dict's values (nested as a translated material is); anything else
    (a float, a string, a Mitsuba object) 0.  An array two entries share counts in each."""
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    if isinstance(value, dict):
        return sum(value_nbytes(v) for v in value.values())
    if isinstance(value, (tuple, list, set, frozenset)):
        return sum(value_nbytes(v) for v in value)
    return 0


class LruCache:
    """The last ``kept`` values put, by key; :meth:`get` counts as a use (the value moves to
    the recent end), :meth:`put` drops the least recently used beyond ``kept``.

    With ``max_bytes``, :meth:`put` also drops the least recently used until the values' sizes
    (``size(value)``, by default :func:`value_nbytes`) add up to ``max_bytes`` or less.  A value
    larger than ``max_bytes`` on its own is not kept (and neither is the key's earlier value):
    the bound holds always, the others stay, and :meth:`put` still returns the value for its
    caller to use."""

    def __init__(self, kept: int, max_bytes: int | None = None,
                 size: Callable[[Any], int] = value_nbytes):
        self.kept = int(kept)
        self.max_bytes = None if max_bytes is None else int(max_bytes)
        self._size = size
        self._items: OrderedDict = OrderedDict()
        self._sizes: dict = {}
        self._bytes = 0
        self._lock = threading.Lock()

    def get(self, key: Hashable, default: Any = None) -> Any:
        """The value kept for ``key`` (now the most recent), or ``default``."""
        with self._lock:
            got = self._items.get(key, _MISSING)
            if got is _MISSING:
                return default
            self._items.move_to_end(key)
            return got

    def put(self, key: Hashable, value: Any) -> Any:
        """Keep ``value`` for ``key`` (the oldest beyond ``kept``, or beyond ``max_bytes``,
        dropped); returns ``value``."""
        n = int(self._size(value)) if self.max_bytes is not None else 0
        with self._lock:
            self._drop(key)
            if self.max_bytes is not None and n > self.max_bytes:
                return value
            self._items[key] = value
            self._sizes[key] = n
            self._bytes += n
            while len(self._items) > self.kept or (
                    self.max_bytes is not None and self._bytes > self.max_bytes):
                self._drop(next(iter(self._items)))
        return value

    def _drop(self, key: Hashable) -> None:
        """Forget ``key`` if kept (the lock held)."""
        if self._items.pop(key, _MISSING) is not _MISSING:
            self._bytes -= self._sizes.pop(key)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self._sizes.clear()
            self._bytes = 0

    @property
    def nbytes(self) -> int:
        """The sizes of the values kept, added up (0 without ``max_bytes``: not measured)."""
        return self._bytes

    def __len__(self) -> int:
        return len(self._items)
