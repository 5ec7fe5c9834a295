"""A physical render in passes: a first picture at once, refined by independent passes.

Each pass (:class:`Passes`) renders the same loaded scene (:class:`~showroom.render.mitsuba.session.MitsubaSession`)
at the same samples per pixel with a seed of its own, so the mean of ``N`` passes is an
``N × spp`` render.  The samples per pass never change within a run: a change of ``spp`` makes
Dr.Jit trace and compile the kernel again (about 2.5 s on this project's 2-core machine for a
glTF product), a change of seed does not (a 16 spp pass of a 96 × 72 picture takes about 0.3 s
once compiled).

The passes are kept as two interleaved halves (odd and even passes): the noise of the mean is
estimated from the two halves' difference (``validate/pass_floor.py``), with nothing but the
passes themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..protocol import RenderOptions
from .backend import render_mitsuba

if TYPE_CHECKING:
    from ...model.spectrum import Spectrum

__all__ = ["PASS_SAMPLES", "pass_spp", "PassAccumulator", "Passes"]

# About this many samples a pass (width × height × spp): a 96 × 72 picture at 12 spp, a first
# picture in a few tenths of a second once the kernel is compiled.
PASS_SAMPLES = 80_000


def pass_spp(width: int, height: int, samples: int = PASS_SAMPLES) -> int:
    """The samples per pixel of one pass at ``width × height``: about ``samples`` a pass,
    1-16 spp."""
    return int(np.clip(round(samples / max(int(width) * int(height), 1)), 1, 16))


@dataclass
class PassAccumulator:
    """Independent passes of one picture, kept as two interleaved halves (module docstring).
    ``add`` takes a pass's CIE XYZ ``(H, W, 3)`` and its samples per pixel."""
    passes: int = 0
    spp: int = 0
    _sums: tuple[np.ndarray, np.ndarray] | None = None
    _spp_half: tuple[int, int] = (0, 0)

    def add(self, xyz, spp: int) -> None:
        x = np.asarray(xyz, dtype=np.float64) * int(spp)
        i = self.passes % 2
        if self._sums is None:
            self._sums = (np.zeros_like(x), np.zeros_like(x))
        self._sums[i][...] += x
        halves = list(self._spp_half)
        halves[i] += int(spp)
        self._spp_half = (halves[0], halves[1])
        self.passes += 1
        self.spp += int(spp)

    def mean(self) -> np.ndarray:
        """The mean of every pass so far (float32 XYZ): an ``spp``-sample render."""
        if self._sums is None:
            raise ValueError("no pass yet!")
        return ((self._sums[0] + self._sums[1]) / self.spp).astype(np.float32)

    def halves(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The means of the odd and of the even passes, or None before two passes or while
        the halves hold different numbers of samples (an odd number of passes)."""
        a, b = self._spp_half
        if self._sums is None or b == 0 or a != b:
            return None
        return self._sums[0] / a, self._sums[1] / b


@dataclass(frozen=True)
class Passes:
    """How a picture's passes are rendered: each ``spp`` samples per pixel with seed ``seed + k``
    from one loaded ``session`` (:class:`~showroom.render.mitsuba.session.MitsubaSession`), at
    ``size`` (default the scene's), under ``illuminant`` (a spectrum; default the scene's
    lights), meshes cached in ``mesh_cache``."""
    spp: int
    seed: int
    session: object
    size: tuple[int, int] | None = None
    illuminant: str | Spectrum | None = None
    mesh_cache: object = None

    def of(self, scene):
        """Passes of ``scene`` without end: yields ``(k, RenderResult)``; the caller stops when
        its picture is good enough.  A failed pass closes the session (whatever the loaded
        scene holds then, the next render loads afresh)."""
        options = RenderOptions(illuminant=self.illuminant, spp=int(self.spp), size=self.size,
                                progress=False)
        k = 0
        while True:
            try:
                result = render_mitsuba(scene, replace(options, seed=int(self.seed) + k),
                                        mesh_cache=self.mesh_cache, session=self.session)
            except BaseException:
                self.session.close()
                raise
            yield k, result
            k += 1
