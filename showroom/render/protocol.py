"""What a render back-end is: the :class:`Renderer` protocol every back-end implements, the options
they all take (:class:`RenderOptions`, applied to a scene by :func:`apply_options`) and the result
they all give (:class:`RenderResult`).

A back-end is a callable ``fn(scene, options, **backend_options) -> RenderResult`` taking a
:class:`~showroom.model.Scene` and a :class:`RenderOptions`; back-end specific options follow
as keywords.  The two here: :func:`showroom.render.mitsuba.backend.render_mitsuba` (spectral,
physical) and :func:`showroom.render.preview.backend.render_pyrender` (real-time preview);
:mod:`showroom.render.backends` is their registry (docs/architecture.md §Rendering).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Mapping, Protocol

import numpy as np

from ..errors import InputError
from ..io.spectrum_syntax import scene_under

if TYPE_CHECKING:
    from ..model.scene import Scene

__all__ = ["Renderer", "RenderOptions", "RenderResult", "apply_options", "overhead_keys"]

# Time spent around the renderer itself: the project's own overhead (goal ≤ 10 % of a render:
# docs/architecture.md §Rendering).
_OVERHEAD = ("build", "load", "convert")
# Added by callers: writing the outputs, reading the scene file.
_CALLER_OVERHEAD = ("write", "scene")


@dataclass(frozen=True, eq=False)
class RenderResult:
    """A rendered image and how it was made.

    ``xyz`` ``(H, W, 3)`` float32 CIE XYZ on the reflectance-factor scale (a white diffuser under
    an irradiance of luminance weight 1 has Y = 1; :mod:`showroom.render.mitsuba.render`);
    ``colorimetric`` False where a back-end cannot promise that (a preview's display-gamma
    pixels turned back into XYZ).  ``timings`` in seconds: ``setup`` (importing the renderer,
    choosing its variant), ``build`` (scene → the renderer's description: meshes, texture maps
    decoded), ``load`` (the renderer's loading: textures uploaded, acceleration structure),
    ``render`` (the renderer's own work, JIT compilation included), ``convert`` (the image back
    into an array, checks), ``total``; a caller that writes files adds ``write``, one that read
    the scene file ``scene`` (:meth:`with_timing`).
    ``fallback`` says why a slower variant was taken (empty when none); ``notes`` what a user
    should know (upsampled bitmaps, clamped α maps).
    """

    xyz: np.ndarray
    backend: str
    variant: str | None
    spp: int
    width: int
    height: int
    seed: int
    timings: Mapping[str, float]
    illuminant: str | None = None
    colourway: str | None = None
    scene: str = ""
    fallback: str = ""
    notes: tuple[str, ...] = ()
    colorimetric: bool = True
    observer: str = "CIE 1931 2 Degree Standard Observer"
    extra: Mapping[str, object] = field(default_factory=dict)

    @property
    def overhead_s(self) -> float:
        """Seconds of the project's own work around the renderer (build, load, convert and,
        where a caller recorded them, write and scene: reading the scene file)."""
        return float(sum(self.timings.get(k, 0.0) for k in overhead_keys(self.timings)))

    @property
    def overhead_share(self) -> float:
        """:attr:`overhead_s` over the wall time (setup excluded: paid once per process)."""
        wall = sum(self.timings.get(k, 0.0) for k in overhead_keys(self.timings)) \
            + self.timings.get("render", 0.0)
        return self.overhead_s / wall if wall > 0 else math.nan

    def with_timing(self, key: str, seconds: float) -> "RenderResult":
        """A copy with one more timing (e.g. ``write`` by the caller); ``total`` grows by it."""
        t = dict(self.timings)
        t[key] = t.get(key, 0.0) + float(seconds)
        t["total"] = t.get("total", 0.0) + float(seconds)
        return replace(self, timings=t)

    def to_dict(self) -> dict:
        """Everything but the pixels, for JSON reports."""
        return {
            "backend": self.backend,
            "variant": self.variant,
            "scene": self.scene,
            "colourway": self.colourway,
            "illuminant": self.illuminant,
            "width": self.width,
            "height": self.height,
            "spp": self.spp,
            "seed": self.seed,
            "observer": self.observer,
            "colorimetric": self.colorimetric,
            "fallback": self.fallback or None,
            "notes": list(self.notes),
            "timings_s": {k: round(float(v), 4) for k, v in self.timings.items()},
            "overhead_share": round(self.overhead_share, 4),
            **({"extra": dict(self.extra)} if self.extra else {}),
        }


def overhead_keys(timings: Mapping[str, float]) -> list[str]:
    return [k for k in (*_OVERHEAD, *_CALLER_OVERHEAD) if k in timings]


@dataclass(frozen=True)
class RenderOptions:
    """The options every back-end takes; each ``None`` keeps the scene's own setting.

    ``illuminant`` a CIE name or SPD file replacing every light's spectrum; ``spp`` samples per
    pixel; ``size = (width, height)``; ``variant`` the back-end's own (a Mitsuba variant, a
    preview colour mode is a back-end option instead); ``seed``; ``progress`` a progress bar
    where the back-end has one; ``colourway`` one of the scene's colourways.
    """

    illuminant: Any = None
    spp: int | None = None
    size: tuple[int, int] | None = None
    variant: str | None = None
    seed: int | None = None
    progress: bool = True
    colourway: str | None = None


class Renderer(Protocol):
    """A render back-end (the module docstring): a scene and the common options in, a
    :class:`RenderResult` out.  The signature states only the part every back-end shares (the
    two positional arguments); each back-end declares its own keyword options, which
    :func:`~showroom.render.backends.render_scene` passes through and the back-end checks (a
    ``**backend_options: Any`` here would require every back-end to accept any keyword)."""

    def __call__(self, scene: "Scene", options: RenderOptions, /) -> RenderResult: ...


def apply_options(scene: "Scene", options: RenderOptions) -> "Scene":
    """The scene with the common options applied (a colourway first, then the illuminant, so that
    ``--illuminant`` wins over a colourway's lights); ``variant`` and ``progress`` are the
    back-end's to use."""
    illuminant, spp, size, seed, colourway = (options.illuminant, options.spp, options.size,
                                              options.seed, options.colourway)
    if colourway is not None:
        scene = scene.with_colourway(colourway)
    if illuminant is not None:
        scene = scene_under(scene, illuminant)
    settings = {}
    if spp is not None:
        settings["spp"] = _whole(spp, "spp", 1)
    if size is not None:
        try:
            w, h = size
        except (TypeError, ValueError):
            raise InputError(f"size must be (width, height), not {size!r}") from None
        settings["width"], settings["height"] = _whole(w, "width", 1), _whole(h, "height", 1)
    if seed is not None:
        settings["seed"] = _whole(seed, "seed", 0)
    return scene.with_render(**settings) if settings else scene


def _whole(value, what: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise InputError(f"{what} must be a whole number >= {lo}, not {value!r}")
    return int(value)
