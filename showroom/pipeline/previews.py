"""The previews of a product run's grid, drawn in a thread of their own while the physical
renders sample (Mitsuba releases the GIL while it samples; docs/architecture.md §Layers).

One OpenGL context (:class:`~showroom.render.preview.update.PreviewContext`) draws them all: its
shader programs are compiled once (llvmpipe compiles each on a new context's first frame) and
the maps no light changes (normal, metallic-roughness, occlusion) are uploaded once.  One
:class:`~showroom.render.preview.scene.Preview` per illuminant is built in it: its meshes,
lights and the other materials are made once per light (their colours are the light's), and
each further colourway only dresses the part in that colourway's material
(:meth:`Preview.dress`: its texture read once per process, mapped under the light and uploaded
in place of the last).  The
per-vertex visibility (traced with Mitsuba's ray tracer: :meth:`Preview.trace`) is traced once,
in the caller's thread before the worker starts, so that the worker never runs Mitsuba beside
the physical renders, and given to every preview (the geometry and the lights' positions are the
same in every cell); the previews themselves (materials, textures, the OpenGL context) are built
and used in the worker alone.  Each frame is the ``"pyrender"`` back-end's (:func:`~showroom.render.preview.backend.
frame_xyz`: the same exposure, decoding and filter), written as ``STEM_preview.png``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..lru import LruCache
from ..render.preview import Preview, PreviewContext
from ..render.preview.backend import frame_xyz, headroom_exposure
from .background import Background

__all__ = ["PreviewWork"]


# The traced visibility of this process's last few products (:func:`traced_visibility`).
_TRACED = LruCache(4)


def _geometry_key(scene: Any) -> tuple:
    """What a preview's traced visibility depends on: every object's mesh (a file's by its
    size and modification time too), placement and name (the ground is found by its geometry),
    and the area lights' placement; not the materials or the lights' spectra."""
    objects = []
    for o in scene.objects:
        path = getattr(o.mesh, "path", None)
        st = Path(path).stat() if path is not None else None
        objects.append((o.name, o.mesh, None if st is None else (st.st_size, st.st_mtime_ns),
                        np.asarray(o.matrix(), np.float64).tobytes()))
    lights = tuple((np.asarray(light.to_world(), np.float64).tobytes(),
                    np.asarray(light.normal, np.float64).tobytes())
                   for light in scene.lights if light.kind == "area")
    return tuple(objects), lights


def traced_visibility(scene: Any) -> dict:
    """:meth:`Preview.trace` of ``scene``, once per geometry (:func:`_geometry_key`) in this
    process: the next run on the same product (a server's next job, another colourway) finds
    the per-vertex visibility its previews were built with."""
    key = _geometry_key(scene)
    traced = _TRACED.get(key)
    return traced if traced is not None else _TRACED.put(key, Preview.trace(scene))


class PreviewWork:
    """The previews of ``scenes`` (``(colourway, illuminant) → scene``, every colourway under
    every illuminant) dressing ``objects``; each frame written by ``write(path, xyz, light)``
    into ``folder`` as ``stems[(cw, ill)] + "_preview.png"`` (``light``: the white's chromaticity of
    ``lights[ill]``, a scene light).  :meth:`result` waits for them:
    ``(colourway, illuminant) → XYZ`` float64.  ``seconds``: the worker's own time;
    ``build_s``: the visibility's tracing, in the caller's thread."""

    def __init__(self, scenes: Mapping[tuple[str, str], Any], objects: list[str],
                 folder: Path, stems: Mapping[tuple[str, str], str],
                 write: Callable[[Path, np.ndarray, Any], None], lights: Mapping[str, Any]):
        self._cws = list(dict.fromkeys(cw for cw, _ in scenes))
        self._ills = list(dict.fromkeys(ill for _, ill in scenes))
        self._scenes, self._objects = scenes, list(objects)
        self._folder, self._stems, self._write, self._lights = folder, stems, write, lights
        t0 = time.perf_counter()
        self._traced = traced_visibility(self._scenes[(self._cws[0], self._ills[0])])
        self.build_s = time.perf_counter() - t0
        self._work = Background(self._draw, name="preview")

    @property
    def seconds(self) -> float:
        """The worker's own time (0 until it has finished)."""
        return self._work.seconds

    def _draw(self) -> dict[tuple[str, str], np.ndarray]:
        out: dict[tuple[str, str], np.ndarray] = {}
        first = self._scenes[(self._cws[0], self._ills[0])].render
        with PreviewContext(first.width, first.height) as context:
            for ill in self._ills:
                scene = self._scenes[(self._cws[0], ill)]
                p = Preview(scene, exposure=headroom_exposure(scene), traced=self._traced,
                            context=context)
                for k, cw in enumerate(self._cws):
                    if k:
                        p.dress(self._scenes[(cw, ill)], self._objects)
                    xyz = np.asarray(frame_xyz(p), np.float64)
                    self._write(self._folder / f"{self._stems[(cw, ill)]}_preview.png", xyz,
                                self._lights[ill].white_xy)
                    out[(cw, ill)] = xyz
        return out

    def result(self) -> dict[tuple[str, str], np.ndarray]:
        """Every preview, once drawn (an error in the worker is raised here)."""
        return self._work.result()

    def cancel(self) -> None:
        """Wait for the worker to stop (after a failure elsewhere), its errors dropped."""
        self._work.cancel()
