"""The value checks and the read-only mapping that every dataclass of :mod:`showroom.model` uses.

Each check raises :class:`~showroom.errors.InputError` with a message naming the value, which
:mod:`showroom.io.scene_toml` locates in the scene file; :func:`set_fields` stores normalised
values on a frozen dataclass from its ``__post_init__``.
"""

from __future__ import annotations

import math
from typing import Mapping

from ..errors import InputError

__all__ = ["FrozenDict", "frozen", "set_fields", "vector", "finite"]


def vector(value, n: int, what: str) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` finite floats; ``what`` names it in the error."""
    try:
        v = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be {n} numbers") from None
    if len(v) != n or not all(math.isfinite(x) for x in v):
        raise InputError(f"{what} must be {n} finite numbers, not {list(value)!r}")
    return v


def finite(value, what: str, lo: float | None = None, hi: float | None = None,
           open_lo: bool = False) -> float:
    """``value`` as a finite float inside ``[lo, hi]`` (``(lo, hi]`` with ``open_lo``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number, not {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{what} must be finite, not {value!r}")
    if lo is not None and (v < lo or (open_lo and v == lo)):
        raise InputError(f"{what} must be {'>' if open_lo else '>='} {lo:g}, not {v:g}")
    if hi is not None and v > hi:
        raise InputError(f"{what} must be <= {hi:g}, not {v:g}")
    return v


class FrozenDict(dict):
    """A read-only dict.  Unlike ``types.MappingProxyType`` it pickles, so a scene can travel to
    a Dask worker."""

    def _read_only(self, *args, **kwargs):
        raise TypeError("a scene's mappings are read-only; use the Scene.with_* methods")

    __setitem__ = __delitem__ = __ior__ = _read_only
    clear = pop = popitem = setdefault = update = _read_only

    def __reduce__(self):
        return (FrozenDict, (dict(self),))

    def __repr__(self) -> str:
        return f"FrozenDict({dict.__repr__(self)})"


def frozen(mapping) -> Mapping:
    """A :class:`FrozenDict` copy of ``mapping`` (None: an empty one)."""
    return FrozenDict(mapping or {})


def set_fields(obj, **values) -> None:
    """Set fields of a frozen dataclass (from its ``__post_init__``, after checking them)."""
    for k, v in values.items():
        object.__setattr__(obj, k, v)
