"""The scene model: frozen, renderer-neutral values that every back-end translates.

Units and conventions (one format for Mitsuba and pyrender alike, STYLE: Mitsuba's nested dicts):

* lengths in metres; wavelengths in nanometres, increasing, inside 360–830 nm (the CIE observers'
  tabulated range, CIE 15:2004 §7.1, and Mitsuba's spectral range); angles in degrees;
* right-handed coordinates, +Y up (as glTF and OpenGL), a scene's camera usually on +Z;
* texture coordinates with the origin at the image's *bottom-left* (OBJ, OpenGL, trimesh; glTF's
  top-left texture coordinates are flipped on import, as trimesh does);
* a surface's spectral reflectance at a point is
  ``R(λ, uv) = dye(λ) × α(uv) × upsample(base_colour(uv))``, each factor present only where the
  material has it: ``dye`` the reflectance spectrum, ``α`` the weave's body coefficient of the
  dichromatic model (6.10), ``V = α·V_B + β·V_S``, read from a grey map times its ``factor``, and
  ``base_colour`` an sRGB-encoded RGB texture (a recoloured photograph, a glTF base-colour map) that
  a spectral renderer must upsample to a smooth spectrum (it cannot show metamerism:
  docs/architecture.md §Rendering); a renderer should clamp ``R`` to ≤ 1;
* a light's spectral radiance (area, constant) or irradiance (directional) is
  ``intensity × spectrum(λ)`` with ``spectrum`` normalised to a luminance-weighted mean of 1,
  ``∫S ȳ dλ / ∫ȳ dλ = 1`` (CIE 1931 2° ȳ), so lights of the same intensity under different
  illuminants are equally bright, and a white diffuser under a constant (ambient) light of
  intensity ``I`` has luminance ``Y = I`` on the film's scale.

Every class validates itself on construction and raises :class:`showroom.errors.InputError` with
a message that :mod:`showroom.io.scene_toml` locates in the scene file.  Arrays are copied and made
read-only; vectors are tuples of floats.  Values only: no constructor, method or property reads a
file (the loaders are in :mod:`showroom.io`, which builds these values).

One concept a module: :mod:`~showroom.model.spectrum` (sampled spectra),
:mod:`~showroom.model.materials` (textures, sheen, materials), :mod:`~showroom.model.geometry`
(transforms, mesh sources, objects), :mod:`~showroom.model.lights` (lights, camera, render
settings), :mod:`~showroom.model.scene` (the scene and its colourways), and the value checks they
share, :mod:`~showroom.model.checks`.  This package exports their public names.
"""

from .checks import FrozenDict
from .geometry import GeneratedMesh, MeshFile, MeshSpec, Object, Transform
from .lights import LIGHT_KINDS, Camera, Light, Render
from .materials import (
    BRDF_MODELS,
    MATERIAL_KINDS,
    PLASTIC_IOR,
    TEXTURE_ENCODINGS,
    Material,
    Sheen,
    Texture,
    uv_affine,
)
from .scene import Colourway, Scene
from .spectrum import VISIBLE_NM, Spectrum

__all__ = [
    "VISIBLE_NM",
    "MATERIAL_KINDS",
    "BRDF_MODELS",
    "LIGHT_KINDS",
    "PLASTIC_IOR",
    "TEXTURE_ENCODINGS",
    "FrozenDict",
    "Spectrum",
    "Texture",
    "uv_affine",
    "Sheen",
    "Material",
    "Transform",
    "GeneratedMesh",
    "MeshFile",
    "MeshSpec",
    "Object",
    "Light",
    "Camera",
    "Render",
    "Colourway",
    "Scene",
]
