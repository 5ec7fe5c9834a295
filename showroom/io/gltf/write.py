"""A scene model written as a glTF document: materials, meshes, nodes and the camera.

:func:`glb_from_scene` turns a :class:`~showroom.model.Scene` into a :class:`Glb`
(module docstring of :mod:`showroom.io.gltf.export` says what each part becomes);
:func:`texture_transform_from_uv` writes a model texture placement as KHR_texture_transform.
"""

from __future__ import annotations

import math

import numpy as np

from ...colour.cie import OBSERVER_2
from ...colour.encoding import srgb_decode, srgb_encode
from ...colour.spaces import XYZ_to_linear_srgb
from ...colour.spectra import spectrum_XYZ
from ...errors import InputError
from ...version import __version__
from ..meshes import load_mesh, mesh_has_uv
from .container import (
    ARRAY_BUFFER,
    ELEMENT_ARRAY_BUFFER,
    SHEEN_EXT,
    SUFFIX_MIME,
    TRANSFORM_EXT,
    Glb,
    decode_file,
    encode_png,
)

__all__ = ["texture_transform_from_uv", "glb_from_scene"]

# The glTF dielectric's IOR (glTF 2.0 Appendix B: F0 = 0.04); others need KHR_materials_ior.
_GLTF_IOR = 1.5


# --- texture placement ---------------------------------------------------------------------------

_FLIP = np.array([[1.0, 0, 0], [0, -1, 1], [0, 0, 1]])  # (u, v) → (u, 1 − v)


def texture_transform_from_uv(uv_transform) -> dict | None:
    """KHR_texture_transform ``{offset, rotation, scale}`` of a model texture placement (2×3,
    bottom-left origin: :class:`~showroom.model.Texture`), i.e. ``F·M·F`` written as
    ``T·R·S`` with the extension's R = [[cos, sin], [−sin, cos]]; None for the identity.  A
    sheared placement has no such form: :class:`InputError`."""
    m = np.eye(3)
    m[:2] = np.asarray(uv_transform, dtype=np.float64).reshape(2, 3)
    g = _FLIP @ m @ _FLIP
    sx = math.hypot(g[0, 0], g[1, 0])
    rot = math.atan2(-g[1, 0], g[0, 0])
    c, s = math.cos(rot), math.sin(rot)
    sy = g[0, 1] * s + g[1, 1] * c
    rebuilt = np.array([[c * sx, s * sy], [-s * sx, c * sy]])
    if not np.allclose(rebuilt, g[:2, :2], atol=1e-9 * max(1.0, abs(sx), abs(sy))):
        raise InputError(f"texture placement {list(uv_transform)} is sheared; "
                         "KHR_texture_transform holds offset, rotation and scale only")
    if np.allclose(g, np.eye(3), atol=1e-12):
        return None
    # + 0.0 turns a −0.0 into 0.0 (tidier files)
    return {"offset": [float(g[0, 2]) + 0.0, float(g[1, 2]) + 0.0], "rotation": rot + 0.0,
            "scale": [sx, sy + 0.0]}


def _texture_info(index: int, uv_transform, **extra) -> dict:
    info = {"index": index, **extra}
    tt = texture_transform_from_uv(uv_transform)
    if tt is not None:
        info["extensions"] = {TRANSFORM_EXT: tt}
    return info


# --- a scene into glTF ---------------------------------------------------------------------------


def _dye_linear(dye, notes: list[str], what: str) -> np.ndarray:
    """The dye's colour as linear sRGB under D65 (CIE 1931 2°, as sRGB is defined), clipped."""
    if np.ptp(dye.values) == 0:  # a neutral: exact (the inverse of the import in showroom.io.gltf.to_model)
        rgb = np.full(3, float(dye.values[0]))
    else:
        rgb = XYZ_to_linear_srgb(spectrum_XYZ(dye, "D65", OBSERVER_2))
    if np.any(rgb < -1e-6) or np.any(rgb > 1 + 1e-6):
        notes.append(f"{what}: dye colour {np.round(rgb, 4).tolist()} lies outside the sRGB "
                     "gamut; clipped")
    return np.clip(rgb, 0.0, 1.0)


class _SceneImages:
    """Scene texture files embedded once each, by (path, how)."""

    def __init__(self, glb: Glb):
        self.glb = glb
        self.cache: dict[tuple, int] = {}
        self.sampler: int | None = None

    def _sampler(self) -> int:  # linear filtering, mip-mapped, repeat (glTF 2.0 §3.8.4)
        if self.sampler is None:
            self.glb._list("samplers").append({"magFilter": 9729, "minFilter": 9987,
                                               "wrapS": 10497, "wrapT": 10497})
            self.sampler = len(self.glb.doc["samplers"]) - 1
        return self.sampler

    def texture(self, key, make) -> int:
        if key not in self.cache:
            data, mime, name = make()
            image = self.glb.add_image(data, mime, name)
            self.cache[key] = self.glb.add_texture(image, self._sampler(), name)
        return self.cache[key]


def _read_values(tex) -> np.ndarray:
    """A texture file's values decoded to linear (sRGB decoded where its encoding says so)."""
    if not tex.path.is_file():
        raise InputError("texture file is missing", tex.path)
    colour, _ = decode_file(tex.path, str(tex.path))
    return srgb_decode(colour) if tex.encoding == "srgb" else colour


def _scene_base_colour(material, images: _SceneImages, notes: list[str]):
    """``(baseColorFactor RGB, textureInfo or None)`` for the model's ``dye × α × base``."""
    dye = _dye_linear(material.dye, notes, f"material {material.name!r}")
    alpha, base = material.alpha, material.base_colour
    if alpha is None and base is None:
        return dye, None
    if (alpha is None and base.encoding == "srgb" and base.factor == 1.0
            and base.path.suffix.lower() in SUFFIX_MIME):  # the file as it is
        idx = images.texture(("file", base.path), lambda: (
            base.path.read_bytes(), SUFFIX_MIME[base.path.suffix.lower()], base.path.stem))
        return dye, _texture_info(idx, base.uv_transform)
    if alpha is not None and base is not None and alpha.uv_transform != base.uv_transform:
        raise InputError(f"material {material.name!r}: its α map and base-colour texture are "
                         "placed differently; glTF has one base-colour texture")
    a = _read_values(alpha)[..., 0] * alpha.factor if alpha is not None else None
    b = _read_values(base) * base.factor if base is not None else None
    if a is not None and b is not None and a.shape != b.shape[:2]:
        raise InputError(f"material {material.name!r}: its α map and base-colour texture "
                         "differ in size; glTF has one base-colour texture")
    values = b if a is None else (a[..., None] * (b if b is not None else np.ones(3)))
    assert values is not None  # α or base is given (above)
    # glTF factors lie in 0-1: the texture carries values / s, the factor dye × s (s ≥ 1 where
    # the dye allows) so that factor × texture = dye × α × base without loss below s.
    s = max(min(float(values.max()), 1.0 / max(float(dye.max()), 1e-6)), 1e-6)
    place = (alpha or base).uv_transform

    def make():
        clipped = int(np.count_nonzero((values > s).any(axis=-1)))
        data, _ = encode_png(srgb_encode(np.clip(values / s, 0.0, 1.0)))
        if clipped:
            notes.append(f"material {material.name!r}: {clipped} texture pixel(s) above "
                         f"{s:.3g} clipped")
        return data, "image/png", f"{material.name} base colour"

    idx = images.texture(("base", material.name), make)
    return np.clip(dye * s, 0.0, 1.0), _texture_info(idx, place)


def _scene_material(material, images: _SceneImages, notes: list[str]) -> dict:
    factor, info = _scene_base_colour(material, images, notes)
    pbr: dict[str, object] = {"baseColorFactor": [*(float(v) for v in factor), 1.0],
                              "metallicFactor": float(material.metallic)}
    ext: dict[str, object] = {}
    if material.kind == "plastic":
        pbr["roughnessFactor"] = math.sqrt(material.roughness)  # GGX α = r² (Appendix B)
        if abs(material.ior - _GLTF_IOR) > 1e-9:
            ext["KHR_materials_ior"] = {"ior": float(material.ior)}
    else:  # fabric and diffuse: Mitsuba's principled with specular 0, or Lambertian
        sheen = material.kind == "fabric" and material.sheen is not None
        pbr["roughnessFactor"] = math.sqrt(material.roughness) if sheen else 1.0
        ext["KHR_materials_specular"] = {"specularFactor": 0.0}
    if info is not None:
        pbr["baseColorTexture"] = info
    out: dict[str, object] = {"name": material.name, "pbrMetallicRoughness": pbr}
    if material.normal is not None:
        n = material.normal
        if n.path.suffix.lower() not in SUFFIX_MIME:
            raise InputError("a normal map must be PNG or JPEG for glTF", n.path)
        idx = images.texture(("file", n.path), lambda: (
            n.path.read_bytes(), SUFFIX_MIME[n.path.suffix.lower()], n.path.stem))
        out["normalTexture"] = _texture_info(idx, n.uv_transform, scale=float(n.factor))
    if material.sheen is not None:
        sh = material.sheen
        entry: dict[str, object] = {"sheenColorFactor": [float(v) for v in sh.colour],
                                    "sheenRoughnessFactor": float(sh.roughness)}
        if sh.texture is not None:
            t = sh.texture

            def make(t=t):  # sheenColorTexture is sRGB-encoded (KHR_materials_sheen README)
                v = np.clip(_read_values(t) * t.factor, 0.0, 1.0)
                return encode_png(srgb_encode(v))[0], "image/png", f"{t.path.stem} sheen"

            entry["sheenColorTexture"] = _texture_info(
                images.texture(("sheen", t.path, t.factor), make), t.uv_transform)
        ext[SHEEN_EXT] = entry
    if ext:
        out["extensions"] = ext
    if material.two_sided:
        out["doubleSided"] = True
    return out


def _mesh_arrays(mesh) -> dict[str, np.ndarray]:
    v = np.asarray(mesh.vertices, dtype=np.float32)
    n = np.asarray(mesh.vertex_normals, dtype=np.float64)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 1e-12, n / np.maximum(length, 1e-12), [0.0, 0.0, 1.0])
    out = {"POSITION": v, "NORMAL": n.astype(np.float32)}
    if mesh_has_uv(mesh):
        uv = np.asarray(mesh.visual.uv, dtype=np.float64)
        out["TEXCOORD_0"] = np.stack([uv[:, 0], 1.0 - uv[:, 1]], 1).astype(np.float32)
    faces = np.asarray(mesh.faces).reshape(-1)
    # uint16 where it fits; the largest value of a type is reserved (primitive restart, §3.7.2.1)
    out["indices"] = faces.astype(np.uint16 if len(v) < 65535 else np.uint32)
    return out


def glb_from_scene(scene, notes: list[str]) -> tuple[Glb, dict]:

    glb = Glb({"asset": {"version": "2.0",
                          "generator": f"showroom {__version__} (showroom.io.gltf.export)"}})
    images = _SceneImages(glb)
    materials: list[dict] = []
    mat_index: dict[str, int] = {}
    for name, m in scene.used_materials().items():
        mat_index[name] = len(materials)
        materials.append(_scene_material(m, images, notes))
    glb.doc["materials"] = materials
    accessors: dict = {}
    meshes: list[dict] = []
    nodes: list[dict] = []
    parts: dict = {}
    for obj in scene.objects:
        if obj.mesh not in accessors:
            arrays = _mesh_arrays(load_mesh(obj.mesh))
            attrs = {"POSITION": glb.add_accessor(arrays["POSITION"], "VEC3", ARRAY_BUFFER, True),
                     "NORMAL": glb.add_accessor(arrays["NORMAL"], "VEC3", ARRAY_BUFFER)}
            if "TEXCOORD_0" in arrays:
                attrs["TEXCOORD_0"] = glb.add_accessor(arrays["TEXCOORD_0"], "VEC2",
                                                       ARRAY_BUFFER)
            accessors[obj.mesh] = (attrs, glb.add_accessor(arrays["indices"], "SCALAR",
                                                           ELEMENT_ARRAY_BUFFER))
        attrs, indices = accessors[obj.mesh]
        parts[(len(meshes), 0)] = [obj.name]
        meshes.append({"name": obj.name, "primitives": [{
            "attributes": dict(attrs), "indices": indices, "mode": 4,
            "material": mat_index[obj.material]}]})
        node = {"name": obj.name, "mesh": len(meshes) - 1}
        if not obj.transform.is_identity:
            node["matrix"] = [float(v) for v in obj.matrix().T.ravel()]  # column-major
        nodes.append(node)
    cam, r = scene.camera, scene.render
    aspect = r.width / r.height
    glb.doc["cameras"] = [{"type": "perspective", "name": "camera", "perspective": {
        "yfov": math.radians(cam.fov_y(aspect)), "aspectRatio": aspect, "znear": 0.01}}]
    nodes.append({"name": "camera", "camera": 0,  # glTF cameras look along −Z, +Y up (§3.10)
                  "matrix": [float(v) for v in cam.pose().T.ravel()]})
    glb.doc.update(meshes=meshes, nodes=nodes, scenes=[{"name": scene.name or "scene",
                                                        "nodes": list(range(len(nodes)))}],
                   scene=0)
    if scene.lights:
        notes.append(f"{len(scene.lights)} light(s) not exported: glTF has no area lights")
    return glb, parts
