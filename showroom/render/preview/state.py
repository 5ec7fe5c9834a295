"""What the parts of a preview share.

:class:`~showroom.render.preview.scene.Preview` is built from three parts, each a class of its
own module: :class:`~showroom.render.preview.update.PreviewUpdates` (frames and colour changes),
:class:`~showroom.render.preview.materials.PreviewMaterials` (materials and meshes) and
:class:`~showroom.render.preview.lights.PreviewLights` (lights and camera).  :class:`PreviewState`
declares, once, the attributes ``Preview`` sets when it is built and the methods each part
gives the others, so that a reader of one part (and the type checker) knows what it may use;
:class:`MaterialState` is one scene material as the parts hold it.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from ...model.lights import Light
from ...model.scene import Scene

__all__ = ["MaterialState", "PreviewState"]


class MaterialState:
    """One scene material in pyrender: the pyrender material shared by its primitives, the
    scale moved out of its texture, and how its colour was made."""

    def __init__(self, name, material, pr_material, texture_scale, uv_matrix):
        self.name = name
        self.material = material
        self.pr_material = pr_material
        self.texture_scale = texture_scale
        self.uv_matrix = uv_matrix
        self.albedo = np.ones(3)
        self.clipped = False


class PreviewState:
    """The attributes and methods the parts of a preview share (module docstring): declared
    here, set by :class:`~showroom.render.preview.scene.Preview` when it is built and defined
    by its parts; the base of each part, so it adds nothing at run time but these names."""

    # the settings, as Preview.__init__ sets them
    scene: Scene
    width: int
    height: int
    colour: str
    shadows: bool
    normal_maps: bool
    visibility: bool
    texture_levels: bool
    samples: int
    exposure: float
    observer: int
    notes: list[str]
    reference: Light  # the scene's reference light (its white)
    traced: dict | None  # the per-vertex visibility (visibility.py)
    recolour_fell_back: bool
    last_changed: np.ndarray | None
    # the built pyrender scene and the frames
    _pr: Any  # the pyrender module
    _pscene: Any
    _context: Any  # the PreviewContext drawn in (update.py)
    _own_context: bool
    _lock: threading.RLock
    _scale: float
    _ambient: np.ndarray
    _white: np.ndarray
    _adapt: np.ndarray | None  # linear sRGB → the adapted observer's (exact mode; colour.py)
    _unadapt: np.ndarray  # its inverse (the identity in the 8-bit modes)
    _materials: dict[str, MaterialState]
    _nodes: dict[str, Any]
    _texture_means: dict[str, np.ndarray]
    _spots: list
    _layers: dict
    _last: np.ndarray | None
    _linear: np.ndarray | None

    def _flags(self) -> int:
        raise NotImplementedError  # defined by Preview

    def _material_state(self, name: str) -> MaterialState:
        raise NotImplementedError  # defined by PreviewMaterials

    def _base_texture(self, m):
        raise NotImplementedError  # defined by PreviewMaterials

    def _sheen_uniforms(self, m) -> dict:
        raise NotImplementedError  # defined by PreviewMaterials

    def _ground_light(self) -> None:
        raise NotImplementedError  # defined by PreviewLights

    def _find_ground(self):
        raise NotImplementedError  # defined by PreviewLights

    def _set_colour(self, state, dye, albedo=None) -> None:
        raise NotImplementedError  # defined by PreviewUpdates

    def _ground_material(self) -> str | None:
        raise NotImplementedError  # defined by PreviewUpdates
