"""Reading a glTF 2.0 / GLB file into what it holds: texture references, materials (glTF 2.0's
defaults), node primitives and the whole asset, as frozen records.

pygltflib reads the document (through :func:`showroom.io.gltf.container.read_gltf`, which checks
the container first); the accessors are decoded here.  The conventions (texture coordinates
flipped to a bottom-left origin, the defaults of glTF 2.0) are those of :mod:`showroom.io.gltf`;
the step from these records into the scene model is :mod:`showroom.io.gltf.to_model`.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, cast

import numpy as np

from ...errors import InputError
from .container import buffer_data, read_gltf, resolve_uri, uri_bytes

__all__ = ["GLTF_IOR", "GltfTexture", "GltfMaterial", "GltfPart", "GltfAsset", "load_gltf",
           "gltf_variants"]

# The glTF dielectric's index of refraction (glTF 2.0 Appendix B: F0 = 0.04).
GLTF_IOR = 1.5


@dataclass(frozen=True)
class GltfTexture:
    """A texture reference: ``image`` index, ``texcoord`` set, and the KHR_texture_transform
    as given (glTF's top-left-origin coordinates, rotation in radians)."""

    image: int
    texcoord: int = 0
    offset: tuple[float, float] = (0.0, 0.0)
    rotation: float = 0.0
    scale: tuple[float, float] = (1.0, 1.0)

    def gltf_matrix(self) -> np.ndarray:
        """``T·R·S`` of KHR_texture_transform, exactly as its README writes the matrices
        (rotation = [[cos, sin, 0], [−sin, cos, 0], [0, 0, 1]])."""
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        t = np.array([[1, 0, self.offset[0]], [0, 1, self.offset[1]], [0, 0, 1]], float)
        r = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]], float)
        sc = np.diag([self.scale[0], self.scale[1], 1.0])
        return t @ r @ sc

    def model_uv_transform(self) -> tuple[float, ...]:
        """The same map in the model's bottom-left-origin coordinates, ``F·M·F`` with
        F: (u, v) → (u, 1 − v); as the 2×3 row-major tuple of
        :class:`~showroom.model.Texture`."""
        f = np.array([[1, 0, 0], [0, -1, 1], [0, 0, 1]], float)
        m = f @ self.gltf_matrix() @ f
        return tuple(float(x) for x in m[:2].ravel())


@dataclass(frozen=True)
class GltfMaterial:
    """A glTF material's values (defaults as glTF 2.0 defines them)."""

    index: int
    name: str
    base_colour_factor: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_colour_texture: GltfTexture | None = None
    metallic: float = 1.0
    roughness: float = 1.0
    metallic_roughness_texture: GltfTexture | None = None
    normal_texture: GltfTexture | None = None
    normal_scale: float = 1.0
    occlusion_texture: GltfTexture | None = None
    occlusion_strength: float = 1.0
    sheen_colour: tuple[float, float, float] | None = None
    sheen_roughness: float = 0.0
    sheen_colour_texture: GltfTexture | None = None
    sheen_roughness_texture: GltfTexture | None = None
    ior: float = GLTF_IOR
    double_sided: bool = False

    @property
    def has_sheen(self) -> bool:
        return self.sheen_colour is not None


@dataclass(frozen=True, eq=False)
class GltfPart:
    """One primitive of one node: its geometry (world space of the file), default material and
    KHR_materials_variants mapping (variant name → material index)."""

    name: str
    node: int
    mesh: int
    primitive: int
    material: int | None
    variant_materials: Mapping[str, int]
    matrix: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None
    uv: np.ndarray | None
    uv1: np.ndarray | None = None

    @property
    def has_uv(self) -> bool:
        return self.uv is not None

    def trimesh(self):
        """A new ``trimesh.Trimesh`` (UVs in ``visual.uv`` where the primitive has TEXCOORD_0,
        TEXCOORD_1 in ``metadata["uv1"]``, both bottom-left origin)."""
        import trimesh

        visual = trimesh.visual.TextureVisuals(uv=self.uv.copy()) if self.uv is not None else None
        kwargs = {"vertex_normals": self.normals.copy()} if self.normals is not None else {}
        mesh = trimesh.Trimesh(self.vertices.copy(), self.faces.copy(), visual=visual,
                               process=False, **kwargs)
        mesh.metadata["name"] = self.name
        if self.uv1 is not None:
            mesh.metadata["uv1"] = self.uv1.copy()
        return mesh


@dataclass(frozen=True, eq=False)
class GltfAsset:
    """What :func:`load_gltf` reads: ``variants`` (KHR_materials_variants names, in file
    order), ``materials``, ``parts`` (one per node primitive) and the images' bytes."""

    path: Path
    variants: tuple[str, ...]
    materials: tuple[GltfMaterial, ...]
    parts: tuple[GltfPart, ...]
    images: tuple[tuple[str, bytes | Path], ...] = field(repr=False)
    digest: str = ""

    def meshes(self) -> list:
        return [p.trimesh() for p in self.parts]

    def part(self, node: int, primitive: int) -> GltfPart:
        for p in self.parts:
            if p.node == node and p.primitive == primitive:
                return p
        raise InputError(f"has no node {node} with a primitive {primitive}", self.path)



log = logging.getLogger("showroom")

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
              5126: np.float32}
_N_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# Primitive modes (glTF 2.0 §3.7.2.1): 4 triangles, 5 a strip, 6 a fan.
_TRIANGLES, _STRIP, _FAN = 4, 5, 6


def _accessor(gltf, index: int, buffers: list[bytes], path: Path) -> np.ndarray:
    """Accessor ``index`` as an ``(count, n)`` float64 or integer array (glTF 2.0 §3.6.2)."""
    acc = gltf.accessors[index]
    if acc.sparse is not None:
        raise InputError(f"accessor {index}: sparse accessors are not supported", path)
    dtype = np.dtype(_COMPONENT[acc.componentType]).newbyteorder("<")
    n = _N_COMPONENTS[acc.type]
    if acc.bufferView is None:
        return np.zeros((acc.count, n), dtype)
    view = gltf.bufferViews[acc.bufferView]
    data = buffers[view.buffer]
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    item = dtype.itemsize * n
    stride = view.byteStride or item
    end = start + stride * (acc.count - 1) + item
    if end > len(data):
        raise InputError(f"accessor {index} reads past the end of its buffer", path)
    if stride == item:
        arr = np.frombuffer(data, dtype, count=acc.count * n, offset=start).reshape(acc.count, n)
    else:
        raw = np.frombuffer(data, np.uint8, count=end - start, offset=start)
        rows = np.lib.stride_tricks.as_strided(raw, shape=(acc.count, item), strides=(stride, 1))
        arr = np.ascontiguousarray(rows).view(dtype).reshape(acc.count, n)
    if acc.normalized:  # glTF 2.0 §3.11: normalised integers to [0, 1] or [−1, 1]
        info = np.iinfo(arr.dtype)  # the accessor's integer type
        arr = arr.astype(np.float64) / info.max
        if info.min < 0:
            arr = np.maximum(arr, -1.0)
        return arr
    return arr.astype(np.float64) if dtype.kind == "f" else arr.astype(np.int64)


def _quaternion_matrix(q) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _node_matrix(node) -> np.ndarray:
    """A node's local matrix: ``matrix`` (column-major) or T·R·S (glTF 2.0 §3.5.3)."""
    if node.matrix is not None:
        return np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T
    m = np.eye(4)
    r = _quaternion_matrix(node.rotation) if node.rotation is not None else np.eye(3)
    s = np.asarray(node.scale if node.scale is not None else (1, 1, 1), dtype=np.float64)
    m[:3, :3] = r * s[None, :]
    if node.translation is not None:
        m[:3, 3] = node.translation
    return m


def _scene_nodes(gltf, path: Path) -> list[tuple[int, np.ndarray]]:
    """(node index, world matrix) of every node of the default scene, depth first."""
    if gltf.scenes:
        roots = list(gltf.scenes[gltf.scene if gltf.scene is not None else 0].nodes or [])
    else:
        children = {c for n in gltf.nodes for c in (n.children or [])}
        roots = [i for i in range(len(gltf.nodes)) if i not in children]
    out, stack = [], [(i, np.eye(4), 0) for i in reversed(roots)]
    while stack:
        i, parent, depth = stack.pop()
        if depth > 256:
            raise InputError("node hierarchy too deep (a cycle?)", path)
        world = parent @ _node_matrix(gltf.nodes[i])
        out.append((i, world))
        for c in reversed(gltf.nodes[i].children or []):
            stack.append((c, world, depth + 1))
    return out


def _triangles(mode: int, indices: np.ndarray) -> np.ndarray | None:
    idx = indices.reshape(-1)
    if mode == _TRIANGLES:
        return idx[: len(idx) // 3 * 3].reshape(-1, 3)
    if mode == _STRIP and len(idx) >= 3:
        k = np.arange(len(idx) - 2)
        tri = np.stack([idx[k], idx[k + 1], idx[k + 2]], 1)
        tri[1::2] = tri[1::2][:, [1, 0, 2]]  # every other triangle reversed (glTF 2.0 §3.7.2.1)
        return tri
    if mode == _FAN and len(idx) >= 3:
        k = np.arange(1, len(idx) - 1)
        return np.stack([np.full_like(k, idx[0]), idx[k], idx[k + 1]], 1)
    return None


def _texture_ref(gltf, info) -> GltfTexture | None:
    if info is None or info.index is None:
        return None
    tex = gltf.textures[info.index]
    if tex.source is None:
        return None
    ext = (info.extensions or {}).get("KHR_texture_transform", {}) if hasattr(
        info, "extensions") else {}
    texcoord = ext.get("texCoord", info.texCoord or 0)
    return GltfTexture(
        image=int(tex.source),
        texcoord=int(texcoord or 0),
        offset=cast(tuple[float, float], tuple(float(v) for v in ext.get("offset", (0.0, 0.0)))),
        rotation=float(ext.get("rotation", 0.0)),
        scale=cast(tuple[float, float], tuple(float(v) for v in ext.get("scale", (1.0, 1.0)))),
    )


class _Info:  # a TextureInfo-like view of an extension's texture dict
    def __init__(self, d):
        self.index = d.get("index")
        self.texCoord = d.get("texCoord", 0)
        self.extensions = d.get("extensions", {})


def _material(gltf, i: int) -> GltfMaterial:
    m = gltf.materials[i]
    pbr = m.pbrMetallicRoughness
    ext = m.extensions or {}
    sheen = ext.get("KHR_materials_sheen")
    kwargs: dict[str, Any] = {}
    if pbr is not None:
        if pbr.baseColorFactor is not None:
            kwargs["base_colour_factor"] = tuple(float(v) for v in pbr.baseColorFactor)
        kwargs["base_colour_texture"] = _texture_ref(gltf, pbr.baseColorTexture)
        if pbr.metallicFactor is not None:
            kwargs["metallic"] = float(pbr.metallicFactor)
        if pbr.roughnessFactor is not None:
            kwargs["roughness"] = float(pbr.roughnessFactor)
        kwargs["metallic_roughness_texture"] = _texture_ref(gltf, pbr.metallicRoughnessTexture)
    if m.normalTexture is not None:
        kwargs["normal_texture"] = _texture_ref(gltf, m.normalTexture)
        if m.normalTexture.scale is not None:
            kwargs["normal_scale"] = float(m.normalTexture.scale)
    if m.occlusionTexture is not None:
        kwargs["occlusion_texture"] = _texture_ref(gltf, m.occlusionTexture)
        if m.occlusionTexture.strength is not None:
            kwargs["occlusion_strength"] = float(m.occlusionTexture.strength)
    if sheen is not None:  # KHR_materials_sheen defaults: colour 0, roughness 0
        kwargs["sheen_colour"] = tuple(float(v) for v in sheen.get("sheenColorFactor", (0, 0, 0)))
        kwargs["sheen_roughness"] = float(sheen.get("sheenRoughnessFactor", 0.0))
        if "sheenColorTexture" in sheen:
            kwargs["sheen_colour_texture"] = _texture_ref(gltf, _Info(sheen["sheenColorTexture"]))
        if "sheenRoughnessTexture" in sheen:
            kwargs["sheen_roughness_texture"] = _texture_ref(
                gltf, _Info(sheen["sheenRoughnessTexture"]))
    if "KHR_materials_ior" in ext:
        kwargs["ior"] = float(ext["KHR_materials_ior"].get("ior", GLTF_IOR))
    return GltfMaterial(index=i, name=m.name or f"material{i}",
                        double_sided=bool(m.doubleSided), **kwargs)


def _images(gltf, buffers, path: Path) -> tuple[tuple[str, bytes | Path], ...]:
    out = []
    for i, im in enumerate(gltf.images or []):
        mime = im.mimeType or ""
        if im.bufferView is not None:
            view = gltf.bufferViews[im.bufferView]
            start = view.byteOffset or 0
            out.append((mime or "image/png",
                        buffers[view.buffer][start : start + view.byteLength]))
        elif im.uri and im.uri.startswith("data:"):
            out.append((mime or im.uri[5:].split(";")[0], uri_bytes(path, im.uri, f"image {i}")))
        elif im.uri:
            out.append((mime, resolve_uri(path, im.uri, f"image {i}")))
        else:
            out.append((mime, b""))
    return tuple(out)


@functools.lru_cache(maxsize=16)
def _load_cached(path_str: str, mtime_ns: int, size: int) -> GltfAsset:
    path = Path(path_str)
    gltf = read_gltf(path).gltf
    try:
        return _asset(gltf, path, hashlib.sha256(path.read_bytes()).hexdigest()[:16])
    except InputError:
        raise
    except (IndexError, KeyError, TypeError, ValueError) as exc:
        # pygltflib checks no index and few values: a node, mesh, accessor, material or texture
        # index past its list, an unknown component or accessor type, a count that is not a
        # number; one line naming the file, not a traceback.
        raise InputError(f"malformed glTF: {type(exc).__name__}: {exc}", path) from None


def _asset(gltf, path: Path, digest: str) -> GltfAsset:
    buffers = buffer_data(gltf, path)
    ext = (gltf.extensions or {}).get("KHR_materials_variants", {})
    variants = tuple(v.get("name", f"variant{k}") for k, v in enumerate(ext.get("variants", [])))
    materials = tuple(_material(gltf, i) for i in range(len(gltf.materials or [])))
    parts, used = [], set()
    for node_index, world in _scene_nodes(gltf, path):
        node = gltf.nodes[node_index]
        if node.mesh is None:
            continue
        mesh = gltf.meshes[node.mesh]
        base = node.name or mesh.name or f"node{node_index}"
        for j, prim in enumerate(mesh.primitives):
            attrs = prim.attributes
            if attrs.POSITION is None:
                continue
            pos = _accessor(gltf, attrs.POSITION, buffers, path)
            if prim.indices is not None:
                idx = _accessor(gltf, prim.indices, buffers, path)
            else:
                idx = np.arange(len(pos))
            mode = _TRIANGLES if prim.mode is None else int(prim.mode)
            faces = _triangles(mode, idx)
            if faces is None or len(faces) == 0:
                log.info("%s: node %d primitive %d: mode %d is not triangles; skipped",
                         path.name, node_index, j, mode)
                continue
            if faces.max() >= len(pos) or faces.min() < 0:
                raise InputError(f"node {node_index} primitive {j}: index out of range", path)
            lin = world[:3, :3]
            det = float(np.linalg.det(lin))
            if not abs(det) > 1e-30:  # a zero scale (valid glTF, e.g. a hidden part) draws nothing
                log.info("%s: node %d primitive %d: its transform has zero scale; skipped",
                         path.name, node_index, j)
                continue
            verts = pos @ lin.T + world[:3, 3]
            normals = None
            if attrs.NORMAL is not None:
                nrm = _accessor(gltf, attrs.NORMAL, buffers, path) @ np.linalg.inv(lin)
                normals = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
            faces = np.ascontiguousarray(faces, dtype=np.int64)
            if det < 0:  # a mirroring node turns the winding over
                faces = np.ascontiguousarray(faces[:, ::-1])
            uv = None
            if attrs.TEXCOORD_0 is not None:
                t = _accessor(gltf, attrs.TEXCOORD_0, buffers, path).astype(np.float64)
                uv = np.stack([t[:, 0], 1.0 - t[:, 1]], 1)  # bottom-left origin
            uv1 = None
            if attrs.TEXCOORD_1 is not None:
                t = _accessor(gltf, attrs.TEXCOORD_1, buffers, path).astype(np.float64)
                uv1 = np.stack([t[:, 0], 1.0 - t[:, 1]], 1)
            mapping = {}
            pext = (prim.extensions or {}).get("KHR_materials_variants", {})
            for entry in pext.get("mappings", []):
                for v in entry.get("variants", []):
                    if not 0 <= v < len(variants):
                        raise InputError(f"variant index {v} out of range", path)
                    mapping[variants[v]] = int(entry["material"])
            for a in (verts, faces, normals, uv, uv1):
                if a is not None:
                    a.setflags(write=False)  # shared through the cache: never modified
            name = base if len(mesh.primitives) == 1 else f"{base}.{j}"
            k, unique = 1, name
            while unique in used:
                k += 1
                unique = f"{name}#{k}"
            used.add(unique)
            parts.append(GltfPart(
                name=unique, node=node_index, mesh=int(node.mesh), primitive=j,
                material=None if prim.material is None else int(prim.material),
                variant_materials=dict(mapping), matrix=world, vertices=verts,
                faces=faces, normals=normals, uv=uv, uv1=uv1,
            ))
    if not parts:
        raise InputError("has no triangle meshes in its scene", path)
    return GltfAsset(path=path, variants=variants, materials=materials, parts=tuple(parts),
                     images=_images(gltf, buffers, path), digest=digest)


def load_gltf(path: str | Path) -> GltfAsset:
    """Read a glTF/GLB file: parts (meshes with UVs), materials (base colour factor and
    texture, metallic/roughness factors and texture, normal map, occlusion map, sheen
    colour/roughness factors and textures), variant names and each part's variant → material
    mapping.  Cached by path and modification time."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such glTF/GLB file", path)
    st = path.stat()
    return _load_cached(str(path.resolve()), st.st_mtime_ns, st.st_size)


def gltf_variants(path: str | Path) -> tuple[str, ...]:
    """The KHR_materials_variants names of a file, in file order."""
    return load_gltf(path).variants
