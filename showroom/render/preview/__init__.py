"""Real-time preview of a scene with pyrender (OpenGL rasterisation; headless through EGL).

A preview is for looking, not for measuring: an RGB rasteriser with point-like lights, no
interreflection and no spectra cannot show metamerism, soft shadows or light bouncing between
fabrics, so a preview says so (:data:`~.colour.PREVIEW_NOTE`) with its
error against the physical renderer measured on a diffuse scene (:data:`~.colour.MEASURED_ERROR`,
:func:`~.accuracy.measure_preview_error`).

Translation of a :class:`~showroom.model.Scene` (one pyrender scene, built once):

* meshes from ``Object.mesh.load()`` (trimesh) with their normals and texture coordinates (a
  glTF part's TEXCOORD_1 too); in the exact mode every texture has its own placement
  (``uv_transform``, KHR_texture_transform) as a shader uniform, in the others the base
  texture's placement is baked into the coordinates;
* materials as pyrender ``MetallicRoughnessMaterial``: base colour the dye's RGB albedo under the
  scene's reference light (:func:`showroom.render.preview.colour.albedo_rgb`), times a base-colour
  texture holding ``α(uv) × base_colour(uv)`` in linear light, normalised by its maximum (8-bit
  textures hold 0–1; the α maps reach 2), that maximum moved into the base colour; in the exact
  mode each base-colour texel is first mapped to what the spectral renderer shows under the
  reference light, Mitsuba's smooth upsampled spectrum of the texel times the dye
  (:func:`~showroom.render.preview.colour.texel_lut`); normal maps with their strength baked in;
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
  (:mod:`~showroom.render.preview.visibility`, Mitsuba's ray tracer): the area light's visible
  fraction (its soft shadow), the sky's and the ground's view factors (ambient occlusion) and the
  lit ground (the ground it sees weighted by the key's light there: the product's own shadow on
  the floor), as the vertex colour the shader reads;
* a normal map's texels averaged by mip-mapping shade the diffuse base by their mean, shortened
  normal (linear in it) and the specular lobe by that normal's direction, its roughness widened
  by the texels' spread (Toksvig 2005: the von Mises-Fisher fit of the mean's length); a velvet's base under that ambient is scaled by the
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

One concept a module: :mod:`.env` (OpenGL/EGL set-up and availability), :mod:`.colour` (spectra →
linear sRGB, output encodings, the stated error), :mod:`.shader` (the patched shader and the
renderer classes), :mod:`.materials` (textures, materials, meshes), :mod:`.lights` (lights, ground
bounce, camera), :mod:`.visibility` (per-vertex visibility traced by Mitsuba), :mod:`.update`
(recolouring a built preview), :mod:`.scene` (the :class:`Preview` itself), :mod:`.render` (one
frame, the PNG, the viewer), :mod:`.accuracy` (the preview measured against the physical
renderer) and :mod:`.backend` (the ``"pyrender"`` render back-end).  This package exports the
public names of the preview.
"""

from .backend import render_pyrender
from .env import (PreviewUnavailable, configure_environment, have_display, import_pyrender,
                  preview_available)
from .render import open_viewer, render_preview, write_preview_png
from .scene import COLOUR_MODES, DEFAULT_COLOUR_MODE, Preview, PreviewSettings
from .shader import SHADER_PATCHES
from .update import PreviewContext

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
    "PreviewSettings",
    "PreviewContext",
    "render_preview",
    "write_preview_png",
    "open_viewer",
    "render_pyrender",
]
