"""The package's one bounded, thread-safe memo of recent values (least recently used dropped
first): the decoded textures, derived maps and translated materials a process keeps between runs
of the same product (docs/architecture.md §Layers).  A value is made outside the lock (two
threads may both make it; the later one kept), so a slow decoding never holds other readers up."""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any, Hashable

__all__ = ["LruCache"]

_MISSING = object()


class LruCache:
    """The last ``kept`` values put, by key; :meth:`get` counts as a use (the value moves to
    the recent end), :meth:`put` drops the least recently used beyond ``kept``."""

    def __init__(self, kept: int):
        self.kept = int(kept)
        self._items: OrderedDict = OrderedDict()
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
        """Keep ``value`` for ``key`` (the oldest beyond ``kept`` dropped); returns ``value``."""
        with self._lock:
            self._items[key] = value
            while len(self._items) > self.kept:
                self._items.popitem(last=False)
        return value

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        return len(self._items)
