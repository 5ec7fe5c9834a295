"""Surfaces of the scene model: textures and their placement, cloth sheen, materials.

Part of the scene model: its units and conventions are in :mod:`showroom.model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from .checks import finite, set_fields, vector
from .spectrum import Spectrum

__all__ = ["MATERIAL_KINDS", "BRDF_MODELS", "TEXTURE_ENCODINGS", "PLASTIC_IOR", "uv_affine",
           "Texture", "Sheen", "Material"]

MATERIAL_KINDS = ("fabric", "plastic", "diffuse")
# How a renderer reads a material's coat and metal: "layered" (a physically layered dielectric
# coat, Mitsuba's roughplastic: the project's own materials) or "gltf" (glTF 2.0 Appendix B's
# Fresnel mix of diffuse and GGX specular, what a glTF file's materials mean).
BRDF_MODELS = ("layered", "gltf")
TEXTURE_ENCODINGS = ("srgb", "linear")
# Poly(methyl methacrylate), the clear coat of a plastic cup: n_D ≈ 1.49 (refractiveindex.info,
# Sultanova et al. 2009).
PLASTIC_IOR = 1.49


def uv_affine(scale=(1.0, 1.0), offset=(0.0, 0.0), rotation: float = 0.0) -> tuple[float, ...]:
    """The 2×3 affine map (row-major) ``uv' = T·R·S·uv``: scale, then rotate counter-clockwise
    by ``rotation`` degrees about the origin, then offset (the order of glTF's
    KHR_texture_transform, in this model's bottom-left-origin texture coordinates)."""
    sx, sy = vector(np.broadcast_to(np.asarray(scale, dtype=float), (2,)), 2, "uv scale")
    ox, oy = vector(offset, 2, "uv offset")
    t = math.radians(finite(rotation, "uv rotation"))
    c, s = math.cos(t), math.sin(t)
    # + 0.0 turns the −0.0 of a zero rotation into 0.0 (tidier files)
    return tuple(v + 0.0 for v in (c * sx, -s * sy, ox, s * sx, c * sy, oy))


@dataclass(frozen=True)
class Texture:
    """An image mapped onto a mesh through its texture coordinates.

    ``path`` the image file; ``encoding`` how its values are decoded, ``"srgb"`` (a colour
    picture: base colour) or ``"linear"`` (data: α, normal, sheen maps); ``factor`` multiplies the
    decoded values: for an α map its scale (the weave generator's 16-bit α PNG holds α/2, so
    factor 2), for a normal map its strength (glTF ``normalTexture.scale``: the tangent-space
    x and y are multiplied by it), for an occlusion map its strength (glTF
    ``occlusionTexture.strength``: 1 + strength·(ao − 1)); ``uv_transform`` the 2×3 affine map
    (row-major) applied to the mesh's texture coordinates before the lookup (repeats, offsets:
    :func:`uv_affine`); ``texcoord`` which set of texture coordinates (0, or 1: a glTF part's
    TEXCOORD_1, used by occlusion maps).  Grey maps are read from their first channel.
    """

    path: Path
    encoding: str = "linear"
    factor: float = 1.0
    uv_transform: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    texcoord: int = 0

    def __post_init__(self):
        if self.texcoord not in (0, 1):
            raise InputError(f"texture coordinate set {self.texcoord!r}; 0 or 1 (glTF "
                             "TEXCOORD_0, TEXCOORD_1)")
        if self.encoding not in TEXTURE_ENCODINGS:
            raise InputError(f"texture encoding {self.encoding!r}; choose one of: "
                             f"{', '.join(TEXTURE_ENCODINGS)}")
        m = vector(self.uv_transform, 6, "uv_transform")
        if abs(m[0] * m[4] - m[1] * m[3]) < 1e-12:
            raise InputError("uv_transform is singular (a zero scale)")
        set_fields(self, path=Path(self.path), factor=finite(self.factor, "texture factor", 0.0),
                   uv_transform=m)

    def uv_matrix(self) -> np.ndarray:
        """``(3, 3)`` homogeneous form of :attr:`uv_transform`."""
        m = np.eye(3)
        m[:2] = np.asarray(self.uv_transform).reshape(2, 3)
        return m

    @property
    def uv_scale(self) -> tuple[float, float]:
        """Repeats along u and v (the column norms of the linear part)."""
        m = np.asarray(self.uv_transform).reshape(2, 3)
        return float(np.hypot(m[0, 0], m[1, 0])), float(np.hypot(m[0, 1], m[1, 1]))


@dataclass(frozen=True)
class Sheen:
    """Cloth sheen (glTF KHR_materials_sheen; Mitsuba's ``principled`` sheen): ``colour`` linear
    Rec. 709 RGB in 0–1 (``sheenColorFactor``), ``roughness`` 0–1 (``sheenRoughnessFactor``,
    perceptual: the Charlie distribution's α is its square), ``texture`` a grey or RGB map
    multiplying the colour (the weave's β map, glTF ``sheenColorTexture``),
    ``roughness_texture`` a map whose alpha channel (glTF ``sheenRoughnessTexture``; the first
    channel of a grey map) multiplies the roughness."""

    colour: tuple[float, float, float] = (0.0, 0.0, 0.0)
    roughness: float = 0.5
    texture: Texture | None = None
    roughness_texture: Texture | None = None

    def __post_init__(self):
        c = vector(self.colour, 3, "sheen colour")
        if any(not 0 <= x <= 1 for x in c):
            raise InputError(f"sheen colour must lie in 0-1, not {list(c)}")
        set_fields(self, colour=c, roughness=finite(self.roughness, "sheen roughness", 0.0, 1.0))

    @property
    def strength(self) -> float:
        """The largest channel of the colour (a scalar sheen weight)."""
        return max(self.colour)

    @property
    def tint(self) -> tuple[float, float, float]:
        """The colour divided by its strength (white where the colour is black)."""
        s = self.strength
        r, g, b = self.colour
        return (r / s, g / s, b / s) if s > 0 else (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Material:
    """A surface.

    ``kind``: ``"fabric"`` (a diffuse body of dye and weave, optional sheen), ``"plastic"`` (a
    spectral diffuse body under a smooth or rough dielectric coat of index ``ior``: the
    dichromatic model's interface reflection, Mitsuba's ``roughplastic``) or ``"diffuse"``
    (Lambertian: walls, floors, test patches).  ``dye`` the reflectance spectrum (how it was given
    in ``dye.source``, ``dye.estimated`` where it was recovered from a colour); ``base_colour``,
    ``alpha``, ``normal`` optional textures (see the module docstring for how they combine);
    ``roughness`` the GGX α of the coat or specular lobe (glTF: perceptual roughness squared);
    ``metallic`` carried from glTF (0 for every material this project makes); ``two_sided`` for
    sheets seen from both sides (curtains, drapes); ``metallic_roughness`` a glTF
    metallicRoughnessTexture (linear: green multiplies the perceptual roughness √roughness,
    blue the metallic); ``occlusion`` a glTF occlusionTexture (red channel; ``factor`` its
    strength), ambient occlusion baked for renderers that do not trace it (a path tracer
    computes occlusion itself and does not use it); ``brdf`` the coat model
    (:data:`BRDF_MODELS`: ``"gltf"`` for materials imported from glTF).
    """

    name: str
    kind: str
    dye: Spectrum
    base_colour: Texture | None = None
    alpha: Texture | None = None
    normal: Texture | None = None
    sheen: Sheen | None = None
    ior: float = PLASTIC_IOR
    roughness: float = 0.1
    metallic: float = 0.0
    two_sided: bool = False
    metallic_roughness: Texture | None = None
    occlusion: Texture | None = None
    brdf: str = "layered"

    def __post_init__(self):
        if self.brdf not in BRDF_MODELS:
            raise InputError(f"unknown brdf model {self.brdf!r}; choose one of: "
                             f"{', '.join(BRDF_MODELS)}")
        if self.kind not in MATERIAL_KINDS:
            raise InputError(f"unknown material kind {self.kind!r}; choose one of: "
                             f"{', '.join(MATERIAL_KINDS)}")
        if not isinstance(self.dye, Spectrum):
            raise InputError("a material's dye must be a Spectrum")
        if float(self.dye.values.max()) > 1.0 + 1e-9:
            raise InputError(
                f"dye {self.dye.name!r} exceeds reflectance 1 (max {self.dye.values.max():g}); "
                "give reflectance as a fraction, or divide percent by 100"
            )
        for key in ("base_colour", "alpha", "normal", "metallic_roughness", "occlusion"):
            t = getattr(self, key)
            if t is not None and not isinstance(t, Texture):
                raise InputError(f"{key} must be a Texture")
        set_fields(self, ior=finite(self.ior, "ior", 1.0, 4.0, open_lo=True),
                   roughness=finite(self.roughness, "roughness", 0.0, 1.0),
                   metallic=finite(self.metallic, "metallic", 0.0, 1.0),
                   two_sided=bool(self.two_sided))

    def textures(self) -> dict[str, Texture]:
        """The textures this material uses, by role."""
        out = {k: getattr(self, k) for k in ("base_colour", "alpha", "normal",
                                             "metallic_roughness", "occlusion")}
        if self.sheen is not None:
            out["sheen"] = self.sheen.texture
            out["sheen_roughness"] = self.sheen.roughness_texture
        return {k: v for k, v in out.items() if v is not None}

    @property
    def textured(self) -> bool:
        """Whether it needs texture coordinates on its meshes."""
        return bool(self.textures())

    def with_dye(self, dye: Spectrum) -> "Material":
        return replace(self, dye=dye)
