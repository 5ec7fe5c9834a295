"""Real-time preview of a scene with pyrender (OpenGL rasterisation; headless through EGL).

A preview is for looking, not for measuring: an RGB rasteriser with point-like lights, no
interreflection and no spectra cannot show metamerism, soft shadows or light bouncing between
fabrics, so a preview says so (:data:`~showroom.render.preview_colour.PREVIEW_NOTE`) with its
error against the physical renderer measured on a diffuse scene (:data:`~showroom.render.
preview_colour.MEASURED_ERROR`, :func:`~showroom.render.preview_colour.measure_preview_error`).

Translation of a :class:`~showroom.model.Scene` (one pyrender scene, built once):

* meshes from ``Object.mesh.load()`` (trimesh) with their normals and texture coordinates (a
  glTF part's TEXCOORD_1 too); in the exact mode every texture has its own placement
  (``uv_transform``, KHR_texture_transform) as a shader uniform, in the others the base
  texture's placement is baked into the coordinates;
* materials as pyrender ``MetallicRoughnessMaterial``: base colour the dye's RGB albedo under the
  scene's reference light (:func:`showroom.render.preview_colour.albedo_rgb`), times a base-colour
  texture holding ``α(uv) × base_colour(uv)`` in linear light, normalised by its maximum (8-bit
  textures hold 0–1; the α maps reach 2), that maximum moved into the base colour; in the exact
  mode each base-colour texel is first mapped to what the spectral renderer shows under the
  reference light, Mitsuba's smooth upsampled spectrum of the texel times the dye
  (:func:`~showroom.render.preview_colour.texel_lut`); normal maps with their strength baked in;
  plastics keep a dielectric coat (Schlick F0 from ``ior``, perceptual roughness √α, GGX with
  height-correlated Smith masking, glTF 2.0 Appendix B); a glTF metallicRoughnessTexture (green
  roughness, blue metallic) and occlusionTexture (on the ambient term only, with the
  multi-bounce correction of Jimenez et al. 2016 for the surface's albedo); sheen
  (KHR_materials_sheen) as the Charlie BRDF with the extension's albedo scaling, the same model
  as :mod:`showroom.render.mitsuba.sheen`;
* area lights as spot lights along the rectangle's normal (2 × 2 over it where it is the scene's
  only area light, else one at its centre), their intensity matched to the rectangle's
  irradiance at its target (the exact formula for a Lambertian rectangle) and falling off as a
  Lambertian emitter's, I₀·cosθ (the exact mode's shader; with pyrender's own cone, an inner angle
  of cos⁻¹ ¾ keeps the emitter's total flux); each rectangle is also drawn as an emissive quad;
  directional lights as they are; constant lights as pyrender's ambient term and the background;
  in the exact mode the ambient is a sky over the ground where the scene has one (the flat,
  upward-facing object under everything: a studio floor): the constant light from above, the
  ground's reflection of all the lights from below (one bounce of interreflection), by the view
  factors (1 ± n·up)/2, reflected by coats and metals through the environment BRDF; every light's
  colour the linear sRGB of its illuminant's white;
* in the exact mode each vertex's visibility is traced once, at build
  (:mod:`~showroom.render.preview_visibility`, Mitsuba's ray tracer): the area light's visible
  fraction (its soft shadow) and the sky's and the ground's view factors (ambient occlusion), as
  the vertex colour the shader reads; a velvet's base under that ambient is scaled by the
  KHR_materials_sheen factor averaged over the incident light, not its view-side value alone;
* the camera from ``Camera.pose()`` (OpenGL camera-to-world) and its vertical field of view.

Pixel values are on the scale of ``showroom render`` (:func:`~showroom.render.mitsuba.render.
render_xyz`'s reflectance-factor scale, π × radiance), times ``exposure``: a white diffuser under
a directional light of intensity E shows E, under a constant light of intensity L shows π·L, and
an area light seen directly π·L; so a preview and a render of one scene are equally bright.

Colour handling (:data:`COLOUR_MODES`).  pyrender's shader decodes base-colour textures as sRGB,
adds a white 4 % specular (Schlick F0 = 0.04) and scales the diffuse by 0.96 on every material,
squares emissive factors, lights a two-sided sheet's back as if it were the front, and writes
``c^(1/2.2)``, a pure power that is not the sRGB curve.  The default ``"exact"`` mode renders
with a copy of pyrender's shader patched at run time (:data:`SHADER_PATCHES`): IEC 61966-2-1 sRGB
encoding on output, Lambertian diffuse for fabrics, the coat only on plastics, linear textures
(so that mip-mapping averages light, not code values: averaging the encoded weave maps would
darken a distant fabric by about 18 %), emissive as given, both sides of a sheet lit, Lambertian
spot fall-off and a shadow bias without acne.
``"gamma"`` keeps pyrender's shader and only re-encodes its output (2.2 → sRGB) and divides base
colours by its head-on diffuse factor 0.96²; ``"raw"`` is pyrender untouched, for comparison.

pyrender 0.1.45 is unmaintained: it uses ``np.infty`` (removed in NumPy 2; hit by ``Mesh.bounds``)
and picks its OpenGL platform from ``PYOPENGL_PLATFORM`` when OpenGL is first imported, so
:func:`configure_environment` sets ``np.infty = np.inf`` and ``PYOPENGL_PLATFORM=egl`` (unless
set) before pyrender and OpenGL are imported.  Nothing here imports them at module import.

The parts: :mod:`~showroom.render.preview_env` (OpenGL/EGL set-up and availability),
:mod:`~showroom.render.preview_shader` (the patched shader and the renderer classes),
:mod:`~showroom.render.preview_materials` (textures, materials, meshes),
:mod:`~showroom.render.preview_lights` (lights, ground bounce, camera),
:mod:`~showroom.render.preview_scene` (the :class:`Preview` itself); this module keeps the
public names and the command-line entry points (one frame, the PNG, the viewer, the
``"pyrender"`` render back-end).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..errors import InputError, ShowroomError
from .preview_colour import PREVIEW_NOTE, illuminant_rgb, preview_metadata, reference_light
from .preview_env import (  # noqa: F401 - re-exported: the preview's public names live here
    PreviewUnavailable,
    _first_line,
    configure_environment,
    have_display,
    import_pyrender,
    preview_available,
)
from .preview_materials import _map_texels, _read_texture  # noqa: F401 - re-exported
from .preview_scene import COLOUR_MODES, DEFAULT_COLOUR_MODE, Preview  # noqa: F401
from .preview_shader import (  # noqa: F401 - re-exported
    _SHEEN_GLSL,
    SHADER_PATCHES,
    _patch_shader,
    _shader_dir,
    _showroom_classes,
)

__all__ = [
    "COLOUR_MODES",
    "DEFAULT_COLOUR_MODE",
    "SHADER_PATCHES",
    "PreviewUnavailable",
    "configure_environment",
    "import_pyrender",
    "have_display",
    "preview_available",
    "Preview",
    "render_preview",
    "write_preview_png",
    "open_viewer",
    "render_pyrender",
]

log = logging.getLogger("showroom.render")


def render_preview(scene, width: int | None = None, height: int | None = None,
                   **kwargs) -> tuple[np.ndarray, dict]:
    """One frame of ``scene``: ``(uint8 sRGB image, Preview.info())`` (see :class:`Preview`)."""
    with Preview(scene, width, height, **kwargs) as p:
        image = p.render()
        return image, p.info()


def write_preview_png(path, image: np.ndarray, info: dict) -> Path:
    """Write a preview frame as an 8-bit PNG atomically, with :func:`preview_metadata`."""
    from ..io.images import write_planes

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InputError("a preview is written as PNG; give -o NAME.png", path)
    img = np.ascontiguousarray(image, dtype=np.uint8)
    if img.ndim != 3 or img.shape[-1] != 3:
        raise ValueError("image must be (H, W, 3) uint8!")
    write_planes(path, img, ("R", "G", "B"), "uint8", preview_metadata(info))
    return path


def open_viewer(scene, width: int | None = None, height: int | None = None, **kwargs):
    """pyrender's interactive viewer on ``scene`` (needs a display; the exact colour mode's
    shader is used by swapping pyrender.viewer's Renderer for the patched one).  Blocks until
    the window is closed."""
    if not have_display():
        raise PreviewUnavailable("no display for an interactive window (DISPLAY is not set); "
                                 "render a PNG instead")
    pr = import_pyrender(interactive=True)
    preview = Preview(scene, width, height, **kwargs)
    if preview.colour == "gamma":
        log.warning("the viewer shows pyrender's 2.2-gamma output (the gamma mode re-encodes "
                    "only saved frames)")
    import pyrender.viewer as viewer_module

    stock = viewer_module.Renderer
    if preview.colour == "exact":
        viewer_module.Renderer = _showroom_classes()[0]
    try:
        pr.Viewer(preview._pscene, viewport_size=(preview.width, preview.height),
                  use_raymond_lighting=False, use_direct_lighting=False,
                  shadows=preview.shadows, window_title=f"showroom preview: {scene.name}")
    except ShowroomError:
        raise
    except Exception as exc:  # noqa: BLE001 - pyglet/GLX failures come as many types
        raise PreviewUnavailable(f"cannot open a window ({type(exc).__name__}: "
                                 f"{_first_line(exc)})") from None
    finally:
        viewer_module.Renderer = stock
    return preview


# --- the render back-end registry -----------------------------------------------------------------


def render_pyrender(scene, *, illuminant=None, spp=None, size=None, variant=None, seed=None,
                    progress: bool = True, colourway=None, colour: str = DEFAULT_COLOUR_MODE,
                    rfilter: str = "gaussian", **options):
    """The ``"pyrender"`` back-end of :mod:`showroom.render.backends`: one preview frame as a
    :class:`~showroom.render.protocol.RenderResult` with ``colorimetric=False``; its XYZ is the
    8-bit sRGB frame decoded (IEC 61966-2-1) on the render's scale (the frame rendered with an
    exposure of 1 / the largest channel of the reference light's white, unless ``exposure`` is
    given, so that a warm light's whites do not clip, and scaled back), filtered by
    ``rfilter``: ``"gaussian"`` (default) Mitsuba's default pixel filter, ``"box"`` the 4×
    multisampled frame as it is.  ``spp``, ``variant`` and
    ``seed`` mean nothing to a rasteriser and are ignored; ``colour`` and the other keywords of
    :class:`Preview` pass through."""
    import time

    from ..colour.spaces import linear_srgb_to_XYZ
    from .protocol import RenderResult, apply_options
    from .preview_colour import srgb8_to_linear

    t0 = time.perf_counter()
    scene = apply_options(scene, illuminant=illuminant, size=size, colourway=colourway)
    import_pyrender()
    t1 = time.perf_counter()
    if "exposure" not in options and scene.lights:
        # Headroom: an 8-bit frame clips at 1, and the white of a warm light (A) reaches linear
        # red ≈ 1.8 unadapted; the frame is rendered darker by that much and scaled back.
        ref = reference_light(scene)
        options["exposure"] = 1.0 / max(1.0, float(np.max(illuminant_rgb(ref.spectrum))))
    exposure = float(options.get("exposure", 1.0))
    with Preview(scene, colour=colour, **options) as p:
        t2 = time.perf_counter()
        image = p.render()
        t3 = time.perf_counter()
        info = p.info()
    linear = srgb8_to_linear(image) / exposure
    if rfilter == "gaussian":
        # Mitsuba's default reconstruction filter (a Gaussian of σ = 0.5 px), as the physical
        # render's pixels have it: silhouettes and texture edges then compare like for like.
        from scipy.ndimage import gaussian_filter

        linear = np.stack([gaussian_filter(linear[..., c], 0.5, mode="nearest", truncate=4.0)
                           for c in range(3)], -1)
    elif rfilter != "box":
        raise InputError(f"reconstruction filter {rfilter!r}; choose gaussian or box")
    xyz = linear_srgb_to_XYZ(linear).astype(np.float32)
    t4 = time.perf_counter()
    timings = {"setup": t1 - t0, "build": t2 - t1, "render": t3 - t2, "convert": t4 - t3,
               "total": t4 - t0}
    return RenderResult(
        xyz=xyz, backend="pyrender", variant=colour, spp=1, width=p.width, height=p.height,
        seed=0, timings=timings, illuminant=None if illuminant is None else str(illuminant),
        colourway=scene.colourway, scene=scene.name, notes=(PREVIEW_NOTE, *info["notes"]),
        colorimetric=False, extra={"preview": info},
    )


def _register_backend() -> None:
    try:
        from .backends import register_backend
    except ImportError:  # pragma: no cover - the registry is part of the package
        return
    register_backend("pyrender", render_pyrender)


_register_backend()
