"""Weave matrices: the interlacing of warp and weft for the named weaves, and their float lengths.

Part of the woven-fabric generator: :mod:`showroom.assets.weaves` says what each map means and
re-exports every name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import InputError

__all__ = ["WEAVES", "WeaveSpec", "weave_matrix", "float_lengths", "MAX_REPEAT"]

# The textbook constructions (Z. J. Grosicki, Watson's Textile Design and Colour, 7th ed., 1975):
# twills shift one end per pick, regular satins by a move number coprime with the ends, and
# diamonds point a twill's draft in both directions.
MAX_REPEAT = 64  # ends in one repeat; larger weaves are beyond a dobby loom and this generator


def _twill(over: int, under: int) -> np.ndarray:
    """An ``over/under`` warp twill: each pick shifts the warp floats one end to the right."""
    n = over + under
    i, j = np.indices((n, n))
    return (((j - i) % n) < over).astype(np.uint8)


def _satin(ends: int, move: int) -> np.ndarray:
    """A regular warp-faced satin: one weft stitch per pick, displaced ``move`` ends each pick."""
    if ends < 5 or not 1 < move < ends - 1 or math.gcd(ends, move) != 1:
        raise InputError(
            f"satin {ends}/{move}: a regular satin needs at least 5 ends and a move number "
            f"coprime with them, other than 1 and ends-1 (e.g. 5/2, 5/3, 8/3)"
        )
    i, j = np.indices((ends, ends))
    return ((j != (i * move) % ends)).astype(np.uint8)


def _pointed(n: int, run: int) -> np.ndarray:
    """A point draft: ends 0, 1, …, run-1, run-2, …, 1 of an ``n``-end base (period 2·run − 2)."""
    k = np.arange(2 * run - 2)
    return np.where(k < run, k, 2 * (run - 1) - k) % n


def _rhomb(over: int, under: int, run: int) -> np.ndarray:
    """A diamond (rhomb) twill: an ``over/under`` twill pointed in both warp and weft."""
    if run < 3:
        raise InputError(f"rhomb run {run}: the point draft needs a run of at least 3 ends")
    base = _twill(over, under)
    p = _pointed(over + under, run)
    return base[np.ix_(p, p)]


@dataclass(frozen=True)
class WeaveSpec:
    """A weave family: ``build(*numbers)`` → matrix; ``default`` its parameters as written."""

    name: str
    build: Callable[..., np.ndarray]
    default: str
    syntax: str
    summary: str


WEAVES: dict[str, WeaveSpec] = {
    s.name: s
    for s in (
        WeaveSpec("plain", lambda: np.array([[1, 0], [0, 1]], np.uint8), "", "plain",
                  "the plain (tabby) weave, 1/1"),
        WeaveSpec("twill", _twill, "2/2", "twill[:OVER/UNDER]",
                  "a warp twill, default 2/2; e.g. twill:3/1 (denim), twill:2/1"),
        WeaveSpec("satin", _satin, "5/2", "satin[:ENDS/MOVE]",
                  "a warp-faced regular satin, default 5 ends with move 2; e.g. satin:8/3"),
        WeaveSpec("rhomb", _rhomb, "2/2/6", "rhomb[:OVER/UNDER/RUN]",
                  "a diamond twill, default a 2/2 twill pointed every 6 ends both ways, 10x10"),
    )
}


def parse_pattern(pattern: str) -> tuple[WeaveSpec, tuple[int, ...], str]:
    text = str(pattern).strip().lower()
    name, _, params = text.partition(":")
    if name not in WEAVES:
        choices = "; ".join(f"{s.syntax}: {s.summary}" for s in WEAVES.values())
        raise InputError(f"unknown weave {pattern!r}; choose one of: {choices}")
    spec = WEAVES[name]
    params = params or spec.default
    if bool(params) != bool(spec.default):
        raise InputError(f"weave {pattern!r}: {name} takes no parameters; syntax {spec.syntax}")
    if not params:
        return spec, (), name
    parts = params.split("/")
    if len(parts) != len(spec.default.split("/")) or not all(p.isdigit() for p in parts):
        raise InputError(f"weave {pattern!r}: expected {spec.syntax} with whole numbers")
    numbers = tuple(int(p) for p in parts)
    if min(numbers) < 1:
        raise InputError(f"weave {pattern!r}: every number must be at least 1")
    return spec, numbers, f"{name}:{params}"


def weave_matrix(pattern: str) -> np.ndarray:
    """The interlacing matrix ``(R, C)`` uint8 of a weave (1 = warp over weft).

    ``pattern`` is a name of :data:`WEAVES` with optional parameters: ``plain``, ``twill``
    (2/2), ``twill:3/1``, ``satin`` (5/2), ``satin:8/3``, ``rhomb`` (2/2/6).  Raises
    :class:`InputError` listing the choices for an unknown name or a weave that does not hold
    together (a row or column without an interlacing).
    """
    spec, numbers, canonical = parse_pattern(pattern)
    if numbers and (sum(numbers[:2]) if spec.name != "satin" else numbers[0]) > MAX_REPEAT:
        raise InputError(f"weave {canonical!r}: at most {MAX_REPEAT} ends in a repeat")
    if spec.name == "rhomb" and numbers[2] > MAX_REPEAT // 2:
        raise InputError(f"weave {canonical!r}: the run may be at most {MAX_REPEAT // 2} ends")
    m = spec.build(*numbers)
    if not (m.any(axis=0).all() and (~m.astype(bool)).any(axis=0).all()
            and m.any(axis=1).all() and (~m.astype(bool)).any(axis=1).all()):
        raise InputError(f"weave {canonical!r} has a yarn that never interlaces")
    return m


def float_lengths(matrix) -> tuple[np.ndarray, np.ndarray]:
    """Cyclic float lengths ``(warp, weft)`` per cell, each ``(R, C)`` int.

    ``warp[i, j]`` is the length of the run of 1s down column ``j`` that contains ``(i, j)``
    (0 where the weft is on top); ``weft[i, j]`` the run of 0s along row ``i`` (0 where the warp
    is on top).  Runs wrap around the repeat, as they do in the cloth.
    """
    m = np.asarray(matrix).astype(bool)

    def runs(a: np.ndarray) -> np.ndarray:  # run length along axis 0, cyclic
        n = a.shape[0]
        total = a.astype(int)
        for sign in (1, -1):
            alive = a.copy()
            for k in range(1, n):
                alive &= np.roll(a, sign * k, axis=0)
                total += alive
        return np.where(a.all(axis=0), n, np.minimum(total, n)) * a

    return runs(m), runs(~m.T).T
