"""A :class:`~showroom.model.Scene` → a Mitsuba 3 scene dictionary (plain data).

:func:`scene_to_mitsuba` returns nested dicts, numbers, strings and NumPy arrays only: no Mitsuba
object, so the dict is independent of the variant, can be pickled (a Dask worker) and inspected,
and is loaded by :func:`load_mitsuba_scene` (which turns the ``to_uv`` matrices into Mitsuba
transforms and hands over to :func:`showroom.render.mitsuba.render.load_scene`, which makes the
``to_world`` transforms and a fresh ``mi.Bitmap`` per load: the pitfall of docs/architecture.md §Rendering).

Meshes.  Every mesh is written once to a cache folder as binary PLY named by a hash of its
content (``cup-3f0c….ply``) with its texture coordinates flipped to Mitsuba's top-left origin
(Mitsuba takes a PLY's ``u, v`` as they are; this package's coordinates start bottom-left), and
each object refers to its file with its own ``to_world``: identical meshes (three cushions) share
one file, a second render of the scene finds the files there, and the dict stays plain data.
(In-memory ``mi.Mesh`` objects would need their BSDFs instantiated first and tie the dict to one
variant.)  The cache: :func:`mesh_cache_dir`.

Materials (the model's ``R(λ, uv) = dye(λ) × α(uv) × upsample(base_colour(uv))``):

* the reflectance is a native spectrum (``regular``/``irregular``) when the material has no
  texture, the ``showroom_dye`` texture α(uv)·R(λ) when it has an α map (the map × its
  ``factor``), and that times the base-colour bitmap (``showroom_product``) when it has a base
  colour; α·R is kept ≤ 1 wavelength by wavelength (``showroom_product``'s ``max_value``; or,
  ``alpha_clamp="alpha"``, by clamping the α map to 1 / max R: see :func:`reflectance_dict`);
  a base-colour bitmap is sRGB-decoded here and *spectrally upsampled by Mitsuba* (Jakob &
  Hanika 2019): a smooth spectrum that cannot show metamerism (docs/architecture.md §Rendering), which
  :class:`Translation` notes;
* ``fabric`` → ``diffuse`` (Lambertian); ``plastic`` → ``roughplastic`` (GGX, ``alpha`` = the
  model's roughness, ``int_ior`` = ``ior``; smooth ``plastic`` below α = 1e-4) over the spectral
  diffuse reflectance; a glTF ``metallic`` > 0 (or a metallicRoughnessTexture's blue channel)
  blends in a metal, ``roughconductor`` of the base colour (glTF 2.0 Appendix B's
  mix(dielectric, metal, metallic), ``blendbsdf``); the texture's green channel scales the
  perceptual roughness (the metal takes the map; roughplastic takes one α, the map's mean);
* sheen (KHR_materials_sheen) → ``showroom_sheen`` over that base: the Charlie sheen of
  Estevez & Kulla 2017 with the extension's albedo scaling of the base, its colour a spectrum
  (the RGB sheen colour recovered like a base colour), :mod:`showroom.render.mitsuba.sheen`;
* a material imported from glTF (``brdf = "gltf"``) → ``showroom_gltf_pbr``, glTF 2.0 Appendix
  B's BRDF (:mod:`showroom.render.mitsuba.gltf`) with the metallicRoughnessTexture's channels
  as textures, under the sheen layer where it has one;
* an occlusion map is not used: the path tracer computes occlusion itself;
* ``diffuse`` → ``diffuse``;
* a normal map wraps the BSDF in ``normalmap`` (tangent-space, +Y up the image as glTF; its
  ``factor`` scales x and y); ``two_sided`` wraps it in ``twosided``;
* texture placements (:attr:`Texture.uv_transform`, bottom-left coordinates) become Mitsuba's
  ``to_uv`` as ``F·M·F`` with F: (u, v) → (u, 1 − v).

Lights: ``area`` → a ``rectangle`` (``Light.to_world()``) with an ``area`` emitter of radiance
``intensity × spectrum``; ``constant`` → ``constant`` of that radiance; ``directional`` →
``directional`` of that irradiance.  On :func:`~showroom.render.mitsuba.render.render_xyz`'s
reflectance-factor scale (π × the film), a white diffuser under a directional light of intensity
E has Y = E, under a constant light of intensity L has Y = π·L.  Camera: ``perspective`` with the
scene's fov and axis, ``look_at``; film: :func:`~showroom.render.mitsuba.render.xyz_film_dict`
(specfilm, CIE 1931 2° by default, wavelengths importance-sampled by the lights' spectra);
sampler ``multijitter`` (its sample count: :func:`multijitter_count`); integrator ``path`` with
the scene's ``max_depth``.  glTF objects carry the material of the variant chosen
(``Object.material``, set by ``Scene.with_gltf_variant``).

Known limits: KHR_materials_specular is not read (the sofa's coloured facing reflections).
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...assets.meshes import write_mesh
from ...errors import InputError
from ...model.spectrum import Spectrum
from .dye import register_plugins
from .gltf import register_gltf_plugin
from .materials import PRODUCT_PLUGIN, TextureReader, cached_material_dict
from .register import put_params, register_plugin
from .render import load_scene, look_at, xyz_film_dict
from .sheen import register_sheen_plugin
from .spectra import spectrum_dict
from .variants import ensure_variant, select_variant
from ...io.meshes import load_mesh

__all__ = [
    "MESH_CACHE_ENV",
    "Translation",
    "translate_scene",
    "scene_to_mitsuba",
    "load_mitsuba_scene",
    "mesh_cache_dir",
    "multijitter_count",
    "register_scene_plugins",
]

log = logging.getLogger("showroom.render")

MESH_CACHE_ENV = "SHOWROOM_MESH_CACHE"
_MESH_FORMAT = b"showroom-ply-top-left-v1"  # part of the hash: a new layout makes new files


# --- the translation ---------------------------------------------------------------------------


@dataclass
class Translation:
    """What :func:`translate_scene` makes: ``scene_dict`` (plain data for
    :func:`load_mitsuba_scene`), ``notes`` (what a user should know: upsampled bitmaps, clamped α
    maps), the mesh files used and the number of texture maps read."""

    scene_dict: dict
    notes: list[str] = field(default_factory=list)
    meshes: list[Path] = field(default_factory=list)
    textures: int = 0
    spp: int = 0
    size: tuple[int, int] = (0, 0)


def multijitter_count(spp: int) -> int:
    """The sample count Mitsuba's ``multijitter`` sampler takes for ``spp``: ``r × ⌈spp / r⌉``
    strata with ``r = ⌊√spp⌋`` (64 → 64, 32 → 35, 128 → 132), asked for directly so that the
    sampler need not round (and warn)."""
    spp = int(spp)
    if spp < 1:
        raise InputError(f"samples per pixel must be at least 1, got {spp}")
    r = math.isqrt(spp)
    return r * -(-spp // r)


def mesh_cache_dir() -> Path:
    """Where PLY files for Mitsuba go by default: ``$SHOWROOM_MESH_CACHE``, else
    ``$XDG_CACHE_HOME/showroom/meshes`` (``~/.cache/showroom/meshes``).  Not beside the scene
    file: a scene's folder may be read-only or under version control."""
    if os.environ.get(MESH_CACHE_ENV):
        return Path(os.environ[MESH_CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "showroom" / "meshes"


def translate_scene(
    scene,
    *,
    spp: int | None = None,
    size: tuple[int, int] | None = None,
    mesh_cache: str | Path | None = None,
    observer: str | int = 2,
    importance: bool = True,
    alpha_clamp: str = "wavelength",
    sheen: bool = True,
) -> Translation:
    """Translate ``scene`` (see the module docstring); ``spp`` and ``size = (width, height)``
    override the scene's render settings; ``mesh_cache`` the folder for PLY files
    (:func:`mesh_cache_dir`); ``observer`` the film's CIE observer; ``importance`` samples
    wavelengths by the lights' spectra; ``alpha_clamp`` how α·R ≤ 1 is kept
    (:func:`reflectance_dict`); ``sheen`` False renders sheen materials without their sheen
    layer."""
    settings = scene.render
    width, height = size if size is not None else (settings.width, settings.height)
    spp = multijitter_count(settings.spp if spp is None else spp)
    cache = Path(mesh_cache) if mesh_cache is not None else mesh_cache_dir()
    out = Translation({}, spp=spp, size=(int(width), int(height)))
    cam = scene.camera
    d: dict = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": int(settings.max_depth)},
        "camera": {
            "type": "perspective",
            "fov": float(cam.fov),
            "fov_axis": cam.fov_axis,
            "to_world": look_at(cam.position, cam.target, cam.up),
            "film": xyz_film_dict(int(width), int(height), observer=observer,
                                  importance=_importance(scene.lights) if importance else None),
            "sampler": {"type": "multijitter", "sample_count": spp},
        },
    }
    for i, light in enumerate(scene.lights):
        d[f"light_{i:02d}"] = light_dict(light)
    textures = TextureReader()
    ids: dict[str, str] = {}
    for k, (name, material) in enumerate(scene.used_materials().items()):
        ids[name] = f"material_{k:03d}"
        d[ids[name]] = cached_material_dict(material, textures, out.notes, alpha_clamp, sheen)
    meshes: dict = {}
    for i, obj in enumerate(scene.objects):
        if obj.mesh not in meshes:
            meshes[obj.mesh] = _mesh_file(obj, cache)
        path = meshes[obj.mesh]
        d[f"shape_{i:03d}"] = {
            "type": "ply",
            "filename": str(path),
            "to_world": obj.matrix(),
            "bsdf": {"type": "ref", "id": ids[obj.material]},
        }
    out.scene_dict = d
    out.meshes = list(dict.fromkeys(meshes.values()))
    out.textures = textures.count
    return out


def scene_to_mitsuba(scene, *, variant: str | None = None, **kwargs) -> dict:
    """The Mitsuba scene dict of ``scene`` (:func:`translate_scene`'s ``scene_dict``; keyword
    arguments as there).  ``variant``, if given, is selected (and the project's plugins
    registered for it), so that :func:`load_mitsuba_scene` can follow; the dict itself is
    plain data, the same for every variant."""
    if variant is not None:
        select_variant(variant)
        register_scene_plugins()
    return translate_scene(scene, **kwargs).scene_dict


def _to_uv_objects(value, mi):
    if isinstance(value, dict):
        return {k: (mi.ScalarTransform3f(v) if k == "to_uv" and isinstance(v, np.ndarray)
                    else _to_uv_objects(v, mi)) for k, v in value.items()}
    return value


def load_mitsuba_scene(scene_dict: dict, variant: str | None = None):
    """``mi.load_dict`` of a :func:`scene_to_mitsuba` dict in ``variant`` (default: the current
    spectral variant, else the automatic choice); bitmaps are made fresh for every load."""
    ensure_variant(variant)
    register_scene_plugins()
    import mitsuba as mi

    return load_scene(_to_uv_objects(scene_dict, mi), variant)


# --- lights ------------------------------------------------------------------------------------


def _emission(light) -> dict:
    s = light.spectrum
    return spectrum_dict(s.wavelengths, s.values, scale=light.intensity,
                         what=f"light {light.name!r}")


def light_dict(light) -> dict:
    """A Mitsuba emitter (or emitting shape) for a :class:`~showroom.model.Light`."""
    if light.kind == "area":
        return {
            "type": "rectangle",
            "to_world": light.to_world(),
            "emitter": {"type": "area", "radiance": _emission(light)},
            # The panel itself reflects nothing (it is a light, not a grey card).
            "bsdf": {"type": "diffuse", "reflectance": 0.0},
        }
    if light.kind == "constant":
        return {"type": "constant", "radiance": _emission(light)}
    if light.kind == "directional":
        return {"type": "directional", "direction": list(light.direction),
                "irradiance": _emission(light)}
    raise InputError(f"light {light.name!r}: unknown kind {light.kind!r}")


def _importance(lights):
    """The spectrum to importance-sample wavelengths by: the lights' common spectrum, or the
    intensity-weighted sum of theirs (any positive density is unbiased; specfilm keeps a 10 %
    share on the colour-matching functions)."""
    spectra = [l.spectrum for l in lights if l.intensity > 0]
    if not spectra:
        return None
    first = spectra[0]
    if all(np.array_equal(s.wavelengths, first.wavelengths)
           and np.array_equal(s.values, first.values) for s in spectra):
        return first
    grid = np.arange(360.0, 831.0, 1.0)
    total = sum(l.intensity * l.spectrum(grid) for l in lights if l.intensity > 0)
    return Spectrum(grid, total, name="lights", source="sum of the scene's lights")


# --- meshes ------------------------------------------------------------------------------------


def _mesh_arrays(mesh) -> tuple[np.ndarray, ...]:
    v = np.ascontiguousarray(mesh.vertices, dtype=np.float32)
    f = np.ascontiguousarray(mesh.faces, dtype=np.int32)
    n = np.ascontiguousarray(mesh.vertex_normals, dtype=np.float32)
    uv = getattr(mesh.visual, "uv", None)
    uv = (np.zeros((len(v), 2), np.float32) if uv is None or len(uv) != len(v)
          else np.ascontiguousarray(uv, dtype=np.float32))
    return v, f, n, uv


def _mesh_digest(arrays) -> str:
    h = hashlib.blake2b(_MESH_FORMAT, digest_size=12)
    for a in arrays:
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


_PLY_MEMO: dict = {}  # (mesh spec, file stamp) → PLY path, for repeated renders in one process


def _spec_stamp(spec):
    path = getattr(spec, "path", None)
    if path is None:
        return None
    try:
        st = Path(path).stat()
    except OSError:
        raise InputError("no such mesh file", path) from None
    return st.st_mtime_ns, st.st_size


def _mesh_file(obj, cache: Path) -> Path:
    """The PLY file (top-left texture coordinates) of an object's mesh, written when missing."""
    key = (obj.mesh, _spec_stamp(obj.mesh), str(cache))
    hit = _PLY_MEMO.get(key)
    if hit is not None and hit.is_file():
        return hit
    mesh = load_mesh(obj.mesh)
    if len(mesh.faces) == 0:
        raise InputError(f"object {obj.name!r}: its mesh has no triangles")
    arrays = _mesh_arrays(mesh)
    stem = getattr(obj.mesh, "generator", None) or Path(obj.mesh.path).stem
    stem = "".join(c if c.isalnum() or c in "-_" else "-" for c in stem)[:40]
    path = cache / f"{stem}-{_mesh_digest(arrays)}.ply"
    if not path.is_file():
        import trimesh

        v, f, n, uv = arrays
        tm = trimesh.Trimesh(v, f, vertex_normals=n, process=False,
                             visual=trimesh.visual.TextureVisuals(uv=uv))
        try:
            write_mesh(tm, path, uv_origin="top-left")
        except OSError as exc:
            raise InputError(f"cannot write the mesh cache ({exc.strerror or exc})", path) from None
    _PLY_MEMO[key] = path
    return path


# --- a product texture -------------------------------------------------------------------------



def _make_product_class(mi, dr):
    class ProductTexture(mi.Texture):
        """``min(a(uv, λ) × b(uv, λ), max_value)``; ``b`` defaults to 1 and ``max_value`` to
        none: the dye texture times an (upsampled) base-colour bitmap, and the clamp that keeps
        a reflectance ≤ 1 wavelength by wavelength."""

        def __init__(self, props):
            super().__init__(props)
            self.m_a = props.get_texture("a")
            self.m_b = props.get_texture("b") if "b" in props else None
            self.m_max = float(props["max_value"]) if "max_value" in props else None

        def _limit(self, value):
            return value if self.m_max is None else dr.minimum(value, self.m_max)

        def eval(self, si, active=True):
            v = self.m_a.eval(si, active)
            if self.m_b is not None:
                v = v * self.m_b.eval(si, active)
            return self._limit(v)

        def eval_1(self, si, active=True):
            v = self.m_a.eval_1(si, active)
            if self.m_b is not None:
                v = v * self.m_b.eval_1(si, active)
            return self._limit(v)

        def mean(self):  # an estimate (used by BSDFs to weigh their sampling strategies)
            v = self.m_a.mean() * (1.0 if self.m_b is None else self.m_b.mean())
            return self._limit(v)

        def max(self):
            v = float(dr.max(self.m_a.max()))
            if self.m_b is not None:
                v *= float(dr.max(self.m_b.max()))
            return v if self.m_max is None else min(v, self.m_max)

        def is_spatially_varying(self):
            return True

        def traverse(self, callback):
            put_params(callback, mi, a=self.m_a, b=self.m_b)

        def to_string(self):
            return f"ProductTexture[a={self.m_a}, b={self.m_b}, max={self.m_max}]"

    return ProductTexture


def register_scene_plugins() -> None:
    """Register ``showroom_product`` (and the dye and sheen plugins) for Mitsuba's current
    variant."""
    register_plugins()
    register_sheen_plugin()
    register_gltf_plugin()
    register_plugin("texture", PRODUCT_PLUGIN, _make_product_class)
