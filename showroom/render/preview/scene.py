"""The :class:`Preview`: a scene in pyrender, built once (materials from
:mod:`~showroom.render.preview.materials`, lights from :mod:`~showroom.render.preview.lights`,
the shader from :mod:`~showroom.render.preview.shader`), rendered and recoloured many times."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...colour.encoding import srgb_encode
from ...errors import InputError
from .colour import (
    GAMMA,
    MEASURED_ERROR,
    MEASURED_PRODUCT_ERROR,
    PREVIEW_NOTE,
    PREVIEW_OBSERVER,
    error_text,
    adaptation,
    illuminant_rgb,
    reference_light,
)
from .env import import_pyrender
from .lights import PreviewLights
from .materials import PreviewMaterials
from .shader import shader_dir
from .state import MaterialState
from .update import PreviewContext, PreviewUpdates

COLOUR_MODES = {
    "exact": "showroom's patched shader: sRGB output (IEC 61966-2-1), Lambertian fabrics, "
             "a dielectric coat on plastics only, linear textures",
    "gamma": "pyrender's shader; its 2.2-gamma output re-encoded to sRGB and base colours "
             "divided by its head-on diffuse factor 0.96^2 (its 4 % specular stays)",
    "raw": "pyrender as it is (2.2-gamma output, its own BRDF): uncorrected, for comparison",
}
DEFAULT_COLOUR_MODE = "exact"


@dataclass(frozen=True)
class PreviewSettings:
    """How a :class:`Preview` renders (its parameters below), checked on construction."""

    colour: str = DEFAULT_COLOUR_MODE
    shadows: bool = False
    normal_maps: bool = True
    samples: int = 4
    exposure: float = 1.0
    observer: Any = PREVIEW_OBSERVER
    visibility: bool = True
    texture_levels: bool = True

    def __post_init__(self):
        if self.colour not in COLOUR_MODES:
            raise InputError(f"unknown preview colour mode {self.colour!r}; choose one of: "
                             f"{', '.join(COLOUR_MODES)}")
        if not (math.isfinite(self.exposure) and self.exposure > 0):
            raise InputError(f"exposure must be a positive number, not {self.exposure!r}")
        if self.samples not in (0, 2, 4, 8):
            raise InputError(f"multisampling takes 0, 2, 4 or 8 samples, not {self.samples!r}")


class Preview(PreviewUpdates, PreviewMaterials, PreviewLights):
    """A scene in pyrender, kept for repeated frames: build once, :meth:`render` many times,
    change a dye with :meth:`recolour` (in image space where it can be,
    :mod:`~showroom.render.preview.update`) or :meth:`set_dye` (a uniform, no rebuild),
    :meth:`close` when done.

    Parameters
    ----------
    scene : Scene
        The scene (a colourway or illuminant already applied with ``Scene.with_*``).
    width, height : int, optional
        Frame size; default the scene's render size.
    settings : PreviewSettings, optional
        The settings below as one value; keywords given beside it replace its fields.
    colour : str
        A name of :data:`COLOUR_MODES` (default ``"exact"``).
    shadows : bool
        Shadow maps for spot and directional lights (hard shadows; the spot cone is then capped
        at 80° by pyrender's shadow camera).  Off by default: they cost two to five times the
        frame time here, though they bring the living room's objects closer to a physical
        render (benchmarks/bench_preview.py).
    normal_maps : bool
        Use the materials' normal maps.
    samples : int
        Multisample anti-aliasing, 0 (off), 2, 4 (pyrender's fixed choice) or 8; the colour
        modes other than ``exact`` always take 4.
    exposure : float
        Multiplies every light.
    observer : 2 or 10
        Observer for spectra → XYZ (sRGB is defined for 2°).
    visibility : bool
        Exact mode: trace each vertex's visibility of the area light, the sky and the ground
        once, at build (:mod:`~showroom.render.preview.visibility`: soft shadows and ambient
        occlusion at vertex resolution).
    texture_levels : bool
        Give the GPU each large texture at the mip level the picture samples it at, not
        whole (:mod:`~showroom.render.preview.footprint`: the same pixels within the levels'
        8-bit rounding, a fraction of the texels to map and upload); off: every texture whole.
    traced : dict, optional
        The per-vertex visibility another preview of the same geometry and light positions
        traced (its :attr:`traced`): taken as it is instead of tracing again (a product's
        colourways and illuminants share it).
    context : PreviewContext, optional
        The OpenGL context to draw in, shared with other previews of the same colour mode,
        size and multisampling drawn one after another (a product's previews under each of its
        lights): its compiled shader programs and uploaded maps are reused
        (:class:`~showroom.render.preview.update.PreviewContext`); left open by
        :meth:`close`.  Default: a context of the preview's own, closed with it.

    Thread-safe: one lock serialises frames and changes (an OpenGL context is current in one
    thread at a time); previews that share a context share its lock.
    """

    def __init__(self, scene, width: int | None = None, height: int | None = None,
                 settings: PreviewSettings | None = None, *, traced: dict | None = None,
                 context: PreviewContext | None = None, **changes: Any):
        try:
            s = replace(settings or PreviewSettings(), **changes)
        except TypeError as exc:  # an unknown keyword: a programming error
            raise TypeError(f"Preview: {exc}") from None
        colour, observer = s.colour, s.observer
        self.settings = s
        self.scene = scene
        self.width = int(width or scene.render.width)
        self.height = int(height or scene.render.height)
        if self.width < 1 or self.height < 1:
            raise InputError(f"preview size must be positive, not {self.width}x{self.height}")
        self.colour = colour
        self.shadows = bool(s.shadows)
        self.normal_maps = bool(s.normal_maps)
        self.visibility = bool(s.visibility) and colour == "exact"
        self.texture_levels = bool(s.texture_levels)
        self.samples = int(s.samples)
        self.exposure = float(s.exposure)
        # pyrender shades n·l·I·albedo/π: lights × π put pixels on render_xyz's scale.
        self._scale = math.pi * self.exposure
        self.observer = observer
        self.notes: list[str] = []
        if context is None:
            context = PreviewContext(self.width, self.height, colour, self.samples)
            self._own_context = True
        elif not context.fits(self.width, self.height, colour, self.samples):
            raise ValueError(f"a preview {self.width}x{self.height}, colour {colour!r}, "
                             f"{self.samples} samples cannot draw in a context "
                             f"{context.width}x{context.height}, colour {context.colour!r}, "
                             f"{context.samples} samples")
        else:
            self._own_context = False
        self._context = context
        self._lock = context.lock
        self._last: np.ndarray | None = None  # the latest frame, for recolour()
        self._linear: np.ndarray | None = None  # the same in linear light (exact mode)
        self._layers: dict = {}  # per material: its pixels' colour layers (update.py)
        self.recolour_fell_back = False  # whether the last recolour() rendered a frame instead
        self.last_changed = None  # the pixels the last recolour() changed (None: all)
        self._pr = import_pyrender()
        if colour == "exact":
            shader_dir()  # the shader patched now: a mismatch fails before any work
        ref = reference_light(scene)
        if ref is None:
            raise InputError("the scene has no lights")
        self.reference = ref
        # The exact mode lights and colours in the space of the observer adapted to the
        # reference light (colour.adaptation) and maps the linear frame back to the render's
        # unadapted scale: what lies outside the gamut is clipped only there, at display
        # encoding.  The 8-bit modes stay unadapted (their frames cannot be mapped back).
        self._adapt = adaptation(ref.spectrum, observer) if colour == "exact" else None
        self._unadapt = np.linalg.inv(self._adapt) if self._adapt is not None else np.eye(3)
        self._white = illuminant_rgb(ref.spectrum, observer, self._adapt)
        self._materials: dict[str, MaterialState] = {}
        self._nodes: dict[str, object] = {}
        self._texture_means: dict[str, np.ndarray] = {}
        self.traced = traced  # the per-vertex visibility (visibility.py), traced at build
        self._build()

    @classmethod
    def trace(cls, scene) -> dict:
        """The per-vertex visibility a preview of ``scene`` traces when it is built (its
        :attr:`traced`, with Mitsuba's ray tracer: :mod:`~showroom.render.preview.visibility`),
        without building one: a caller that must not run Mitsuba in another thread traces here
        and builds its previews there with ``traced=``."""
        probe = cls.__new__(cls)  # _bake_visibility reads the scene and writes notes only
        probe.scene, probe.notes = scene, []
        return probe._bake_visibility()

    # -- building

    def _build(self) -> None:
        pr = self._pr
        ambient = np.zeros(3)
        for light in self.scene.lights:
            if light.kind == "constant":  # pyrender adds albedo × ambient: π·L (docstring)
                ambient += self._scale * light.intensity * illuminant_rgb(
                    light.spectrum, self.observer, self._adapt)
        # A constant light seen directly (the background) is π·L, as in the render; the clear
        # colour bypasses the shader, so it is written encoded.
        bg = np.clip(ambient, 0.0, 1.0)
        if self.colour == "exact":
            bg = srgb_encode(bg)
        else:
            bg = bg ** (1 / GAMMA)
        self._ambient = ambient
        self._pscene = pr.Scene(ambient_light=ambient, bg_color=np.append(bg, 1.0))
        # the exact mode's float framebuffer is cleared to the background in linear light
        self._pscene.showroom_linear_bg = np.append(np.clip(ambient, 0.0, 1.0), 1.0)
        if not self.visibility:
            self.traced = {}
        elif self.traced is None:
            self.traced = self._bake_visibility()
        elif self.traced:
            self.notes.append("soft shadows and ambient occlusion traced per vertex")
        traced = self.traced
        for obj in self.scene.objects:
            state = self._material_state(obj.material)
            mesh = self._mesh(obj, state, traced.get(obj.name))
            self._nodes[obj.name] = self._pscene.add(mesh, name=obj.name, pose=obj.matrix())
        self._add_lights()
        self._add_camera()
        if self.colour != "exact" and any(m.sheen for m in self.scene.used_materials().values()):
            self.notes.append(f"colour mode {self.colour!r}: sheen is not shown")

    # -- frames and changes

    def _flags(self) -> int:
        from pyrender.constants import RenderFlags

        flags = RenderFlags.NONE
        if self.shadows:
            flags |= RenderFlags.SHADOWS_SPOT | RenderFlags.SHADOWS_DIRECTIONAL
        return flags

    def object_mask(self, name: str) -> np.ndarray:
        """``(height, width)`` bool: the pixels where object ``name`` is the nearest surface
        (a segmentation render)."""
        if name not in self._nodes:
            raise InputError(f"no object {name!r}; objects: {', '.join(self._nodes)}")
        return self._coverage([self._nodes[name]]) > 0.5

    def _coverage(self, nodes) -> np.ndarray:
        """``(height, width)`` float: the fraction of each pixel the ``nodes`` cover (a
        segmentation render, anti-aliased by the multisampling)."""
        from pyrender.constants import RenderFlags

        wanted = {id(n) for n in nodes}
        # Every mesh node, the lights' emissive quads too, so that they hide what is behind them.
        seg = {n: ((255, 255, 255) if id(n) in wanted else (0, 0, 0))
               for n in self._pscene.mesh_nodes}
        with self._lock:
            renderer = self._ensure_renderer()
            colour, _ = renderer.render(self._pscene, RenderFlags.SEG, seg)
        return np.asarray(colour)[..., 0] / 255.0

    def info(self) -> dict:
        """What the preview did, for the PNG metadata and the command's report."""
        return {
            "renderer": "pyrender",
            "colour_mode": self.colour,
            "colour_mode_note": COLOUR_MODES[self.colour],
            "size": [self.width, self.height],
            "reference_illuminant": self.reference.illuminant or self.reference.spectrum.name,
            "reference_light": self.reference.name,
            "observer": self.observer,
            "exposure": self.exposure,
            "shadows": self.shadows,
            "traced_visibility": self.visibility,
            "materials_clipped_to_srgb": sorted(n for n, s in self._materials.items()
                                                if s.clipped),
            "notes": list(dict.fromkeys(self.notes)),
            "colorimetric": False,
            "note": PREVIEW_NOTE,
            "measured_error": {"scene": MEASURED_ERROR["scene"],
                               "reference": MEASURED_ERROR["reference"],
                               **MEASURED_ERROR.get(self.colour, {})},
            "measured_product_error_dE00": MEASURED_PRODUCT_ERROR,
            "error_note": error_text(self.colour),
        }

    def close(self) -> None:
        """Close the preview's own OpenGL context (a shared one stays open for its owner)."""
        if self._own_context:
            self._context.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

