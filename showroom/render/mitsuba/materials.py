"""Materials → Mitsuba 3 BSDF dictionaries (plain data): owns the translation of a
:class:`~showroom.model.Material` (reflectance texture, BSDF, normal map, sheen layer), the
decoding of its texture maps and the per-process memo of translated materials, for
:func:`~showroom.render.mitsuba.scene.translate_scene`.  The model of the materials and the BSDFs
they become are described in :mod:`showroom.render.mitsuba.scene`.

Texture maps are decoded once per file (by path, size and modification time) and a translated
material is kept per process (:func:`cached_material_dict`), so that a grid of renders, which
changes one part's material, finds the others as the same objects; :func:`forget_materials`
drops both (a benchmark's cold start).
"""

from __future__ import annotations

import functools
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from ...colour.encoding import srgb_decode
from ...errors import InputError
from ...io.images import read_texture_pixels
from ...kernels.code_tables import lookup_channels
from ...lru import TEXTURE_BYTES, LruCache
from .dye import dye_texture_dict
from .gltf import GLTF_PLUGIN
from .sheen import SHEEN_PLUGIN, sheen_spectrum
from .spectra import spectrum_dict

__all__ = ["PRODUCT_PLUGIN", "ALPHA_CLAMPS", "TextureReader", "cached_material_dict",
           "forget_materials", "remember_texture", "decoded_codes", "material_dict", "reflectance_dict", "uv_to_mitsuba"]

log = logging.getLogger("showroom.render")

PRODUCT_PLUGIN = "showroom_product"
# Below this GGX α a coat is smooth: Mitsuba's ``plastic`` (exact) instead of ``roughplastic``.
_SMOOTH_ALPHA = 1e-4
# F: (u, v) → (u, 1 − v), bottom-left ↔ top-left texture coordinates (its own inverse).
_FLIP_V = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])


def uv_to_mitsuba(uv_transform) -> np.ndarray:
    """``(3, 3)`` ``to_uv`` for Mitsuba from the model's 2×3 texture placement ``M``
    (bottom-left coordinates): ``F·M·F``, since Mitsuba's coordinates (and the PLY files written
    here) start at the image's top-left."""
    m = np.eye(3)
    m[:2] = np.asarray(uv_transform, dtype=np.float64).reshape(2, 3)
    return _FLIP_V @ m @ _FLIP_V



# --- materials ---------------------------------------------------------------------------------

# Translated materials of this process: (material, options, its texture files' stamps) → (dict,
# notes, maps read).  A grid of renders changes one part's material; the others (and their
# decoded maps) are the same objects cell after cell, which a MitsubaSession compares in no time.
# The dicts are shared: read them, never modify them.  Twice TEXTURE_BYTES (showroom.lru): the
# maps a colourway leaves unchanged are shared by its dicts and counted in each (a shoe's: 128 MiB).
_MATERIALS = LruCache(32, 2 * TEXTURE_BYTES)


def cached_material_dict(material, textures: "TextureReader", notes: list[str],
                         alpha_clamp: str, sheen: bool) -> dict:
    """:func:`material_dict`, kept per process by the material, its options and its texture
    files' stamps (the dict is shared: read it, never modify it)."""
    try:
        stamps = tuple(sorted((role, _file_stamp(t.path))
                              for role, t in material.textures().items()))
        key = (material, alpha_clamp, bool(sheen), stamps)
        hash(key)
    except TypeError:  # an unhashable material: translated every time
        return material_dict(material, textures, notes, alpha_clamp, sheen)
    hit = _MATERIALS.get(key)
    if hit is None:
        own_notes: list[str] = []
        before = textures.count
        d = material_dict(material, textures, own_notes, alpha_clamp, sheen)
        hit = _MATERIALS.put(key, (d, tuple(own_notes), textures.count - before))
    else:
        textures.count += hit[2]
    notes.extend(hit[1])
    return hit[0]


def forget_materials(files: bool = True) -> None:
    """Drop the kept translations and normal maps (and, with ``files``, the decoded texture
    files): the next translation starts cold."""
    _MATERIALS.clear()
    _unit_normals.cache_clear()
    if files:
        _DECODED.clear()
        _WRITTEN.clear()
        _DERIVED.clear()


def _file_stamp(path) -> tuple:
    try:
        st = Path(path).stat()
    except OSError:
        raise InputError("texture file is missing", path) from None
    return str(path), st.st_mtime_ns, st.st_size


class TextureReader:
    """Texture maps decoded for Mitsuba, each file read once per translation (and cached across
    translations by path, size and modification time)."""

    def __init__(self):
        self.count = 0

    def pixels(self, tex) -> np.ndarray:
        """``(H, W, C)`` float32 of ``tex`` decoded by its encoding (sRGB → linear); read-only,
        shared with every translation of the file."""
        p = Path(tex.path)
        try:
            st = p.stat()
        except OSError:
            raise InputError("texture file is missing", p) from None
        self.count += 1
        return _read_pixels(str(p), st.st_mtime_ns, st.st_size, tex.encoding)

    def derived(self, tex, what: tuple, make) -> np.ndarray:
        """``make(pixels)`` of ``tex``'s :meth:`pixels` (a map a material makes of a texture
        file: a roughness or metallic channel times its factor, a sheen weight), kept per
        file content and ``what`` (the kind and its factors): a colourway's new material finds
        the maps of the files it did not change as the same read-only arrays, which a
        :class:`~showroom.render.mitsuba.session.MitsubaSession` then takes as unchanged at
        once."""
        px = self.pixels(tex)
        key = (_file_stamp(tex.path), tex.encoding, what)
        got = _DERIVED.get(key)
        if got is not None:
            return got
        got = np.ascontiguousarray(make(px), dtype=np.float32)
        got.setflags(write=False)
        return _DERIVED.put(key, got)


# Decoded texture files of this process, by (path, modification time, size, encoding); these
# caches hold at most TEXTURE_BYTES each (showroom.lru): a run's colourway files are new keys.
_DECODED = LruCache(64, TEXTURE_BYTES)
# The integer codes of files this process has just written (remember_texture), by (path,
# modification time, size): their pixels are decoded from memory, not read back.
_WRITTEN = LruCache(8, TEXTURE_BYTES)
# The maps materials make of texture files (TextureReader.derived), by file content and kind.
_DERIVED = LruCache(12, TEXTURE_BYTES)


def remember_texture(path, codes: np.ndarray) -> None:
    """Record that the file at ``path``, as it is now, holds the integer ``codes`` ``(H, W, C)``
    (uint8 or uint16, as stored: a colourway's texture the product flow has just encoded), so
    that its decoding for Mitsuba comes from them (:func:`decoded_codes`) instead of reading
    and decompressing the file again: the same float32 values.  Codes with an alpha channel
    are not kept (OpenImageIO's reader associates the colour with the alpha: the file is read
    as before)."""
    a = np.asarray(codes)
    if a.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"remember_texture takes uint8 or uint16 codes, not {a.dtype}")
    a = a[..., None] if a.ndim == 2 else a
    if a.shape[-1] not in (1, 3):
        return
    p = Path(path).resolve()
    st = p.stat()
    _WRITTEN.put((str(p), st.st_mtime_ns, st.st_size), a)


@functools.lru_cache(maxsize=4)
def _code_tables(dtype: str) -> tuple[np.ndarray, np.ndarray]:
    """``(as float, sRGB-decoded)`` of every value of the integer type ``dtype``, float32: the
    float OpenImageIO converts each code to when a file is read as float
    (:func:`~showroom.io.images.read_texture_pixels`), and that value decoded as
    :func:`_read_pixels` decodes it (IEC 61966-2-1 eq. 1), so that indexing a texture's codes
    gives the numbers reading its file gives."""
    import OpenImageIO as oiio

    n = 256 if dtype == "uint8" else 65536
    codes = np.arange(n, dtype=np.dtype(dtype)).reshape(1, n, 1)
    buf = oiio.ImageBuf(oiio.ImageSpec(n, 1, 1, dtype))
    buf.set_pixels(oiio.ROI(0, n, 0, 1, 0, 1, 0, 1), codes)
    as_float = np.asarray(buf.get_pixels("float"), dtype=np.float32).reshape(n)
    decoded = srgb_decode(np.clip(as_float, 0.0, 1.0)).astype(np.float32)
    return as_float, decoded


def decoded_codes(codes: np.ndarray, encoding: str) -> np.ndarray:
    """``(H, W, C)`` float32 of integer texture ``codes`` as :func:`_read_pixels` decodes the
    file that holds them: the colour channels (the first three) sRGB-decoded where ``encoding``
    is ``"srgb"``, the others as float."""
    as_float, decoded = _code_tables(np.asarray(codes).dtype.name)
    n = codes.shape[-1]
    # one pass over the codes, a table per channel (kernels.code_tables): the values of
    # decoded.take / as_float.take, without numpy's 64-bit index array of the texture's size
    tables = np.stack([decoded if encoding == "srgb" and c < 3 else as_float for c in range(n)])
    return lookup_channels(codes, tables)


def _read_pixels(path: str, mtime_ns: int, size: int, encoding: str) -> np.ndarray:
    key = (path, mtime_ns, size, encoding)
    data = _DECODED.get(key)
    if data is not None:
        return data
    codes = _WRITTEN.get((str(Path(path).resolve()), mtime_ns, size))
    if codes is not None:
        data = decoded_codes(codes, encoding)
    else:
        data = read_texture_pixels(path)
        if encoding == "srgb":
            colour = srgb_decode(np.clip(data[..., :3], 0.0, 1.0)).astype(np.float32)
            data = np.concatenate([colour, data[..., 3:]], axis=-1) if data.shape[-1] > 3 \
                else colour
    data.setflags(write=False)
    return _DECODED.put(key, data)


def _bitmap(pixels: np.ndarray, tex, *, raw: bool) -> dict:
    return {
        "type": "bitmap",
        "bitmap": np.ascontiguousarray(pixels, dtype=np.float32),
        "raw": bool(raw),
        "filter_type": "bilinear",
        "wrap_mode": "repeat",
        "to_uv": uv_to_mitsuba(tex.uv_transform),
    }


def _grey(pixels: np.ndarray) -> np.ndarray:
    return pixels[..., :1]


ALPHA_CLAMPS = ("wavelength", "alpha")


def _alpha_map(material, textures: TextureReader, notes: list[str], clamp: str):
    """α × factor, and whether α·R(λ) can exceed 1 somewhere (then it must be clamped)."""
    a = _grey(textures.pixels(material.alpha)) * np.float32(material.alpha.factor)
    r_max = float(material.dye.values.max())
    if r_max <= 0:
        return a, False
    limit = np.float32(1.0 / r_max)
    over = int(np.count_nonzero(a > limit))
    if not over:
        return a, False
    share = 100.0 * over / a.size
    if clamp == "alpha":
        notes.append(f"material {material.name!r}: alpha map clamped to {float(limit):.3g} on "
                     f"{share:.2f} % of its texels so that alpha*R <= 1")
        return np.minimum(a, limit), False
    notes.append(f"material {material.name!r}: alpha*R(lambda) clamped to 1 wavelength by "
                 f"wavelength on {share:.2f} % of its texels (its dye reaches R = {r_max:.3g})")
    return a, True


def _is_constant_one(spectrum) -> bool:
    return bool(np.all(np.abs(spectrum.values - 1.0) < 1e-9))


def reflectance_dict(material, textures: TextureReader, notes: list[str],
                     alpha_clamp: str = "wavelength") -> dict:
    """The spectral reflectance texture of ``material``: dye × α × upsampled base colour, at
    most 1 at every wavelength.

    ``alpha_clamp`` says how α·R(λ) ≤ 1 is kept where a bright texel of the α map meets a dye
    that reflects nearly everything somewhere (a saturated red recovered by Jakob 2019 reaches
    R ≈ 1 beyond 650 nm): ``"wavelength"`` (default) clamps the product wavelength by wavelength
    (``showroom_product`` with ``max_value`` 1: the rest of the spectrum keeps its texture),
    ``"alpha"`` clamps the α map at 1 / max R (every wavelength darkened: measured on the
    swatch board's madder, the mean colour moves 1.9 ΔE00 against 0.2 for ``"wavelength"``).
    """
    if alpha_clamp not in ALPHA_CLAMPS:
        raise InputError(f"alpha clamp {alpha_clamp!r}; choose one of: {', '.join(ALPHA_CLAMPS)}")
    dye = material.dye
    what = f"material {material.name!r} dye"
    clamp = False
    if material.alpha is not None:
        alpha, clamp = _alpha_map(material, textures, notes, alpha_clamp)
        body = dye_texture_dict(dye.wavelengths, dye.values, alpha=alpha[..., 0], what=what)
        body["alpha"]["to_uv"] = uv_to_mitsuba(material.alpha.uv_transform)
    else:
        body = spectrum_dict(dye.wavelengths, dye.values, bounded=True, what=what)
    if material.base_colour is None:
        return {"type": PRODUCT_PLUGIN, "a": body, "max_value": 1.0} if clamp else body
    px = textures.pixels(material.base_colour)
    # A grey picture (with or without alpha) is its first channel three times.
    rgb = px[..., :3] if px.shape[-1] >= 3 else np.repeat(px[..., :1], 3, axis=-1)
    if material.base_colour.encoding != "srgb":
        rgb = np.clip(rgb, 0.0, 1.0)
    # else taken as it is: an sRGB texture decodes into [0, 1] (_read_pixels: integer codes
    # through a table within it, a float file clipped before its decoding), so a clip would only
    # copy the 50 MB of a 2048² map (0.15 s beside the sampling, the same numbers)
    base = _bitmap(rgb, material.base_colour, raw=False)
    notes.append(f"material {material.name!r}: its base-colour texture is RGB, upsampled to "
                 "smooth spectra by Mitsuba (Jakob & Hanika 2019): no metamerism from it")
    if material.alpha is None and _is_constant_one(dye):
        return base
    out: dict[str, Any] = {"type": PRODUCT_PLUGIN, "a": body, "b": base}
    if clamp:
        out["max_value"] = 1.0
    return out


def _channel_map(material, tex, textures: TextureReader, what: tuple, make) -> np.ndarray:
    """``make(channel)`` of one channel of a texture as ``(H, W, 1)`` (a grey map's only
    channel for any; ``what[1]`` the channel), kept per file and ``what``
    (:meth:`TextureReader.derived`)."""
    if tex.texcoord != 0:
        log.info("material %r: %s uses TEXCOORD_1, which the Mitsuba meshes do not carry; "
                 "TEXCOORD_0 taken", material.name, Path(tex.path).name)
    k = what[1]
    return textures.derived(tex, what, lambda px: make(
        px[..., (k if px.shape[-1] > k else 0):(k if px.shape[-1] > k else 0) + 1]))


def _sheen_bsdf(material, base: dict, textures: TextureReader, notes: list[str]) -> dict:
    """``showroom_sheen`` (:mod:`showroom.render.mitsuba.sheen`) over ``base``: the sheen colour
    a spectrum (times an upsampled sheenColorTexture, or a grey β map), its weight max(C) per
    texel, its roughness r (times the roughness map's alpha channel)."""
    sheen = material.sheen
    spec = sheen_spectrum(tuple(float(c) for c in sheen.colour))
    colour: dict = spectrum_dict(spec.wavelengths, spec.values, bounded=True,
                                 what=f"material {material.name!r} sheen colour")
    strength = float(sheen.strength)
    weight: float | dict = strength
    if sheen.texture is not None:
        tex = sheen.texture
        f = np.float32(tex.factor)
        rgb = textures.pixels(tex).shape[-1] >= 3
        if rgb:
            colour = {"type": PRODUCT_PLUGIN, "a": colour, "b": _bitmap(textures.derived(
                tex, ("sheen colour", f), lambda px: np.clip(px[..., :3] * f, 0.0, 1.0)), tex,
                raw=False)}
        else:
            colour = {"type": PRODUCT_PLUGIN, "a": colour, "b": _bitmap(textures.derived(
                tex, ("sheen grey", f), lambda px: px[..., :1] * f), tex, raw=True)}
        weight = _bitmap(textures.derived(tex, ("sheen weight", rgb, strength, f), lambda px: (
            px[..., :3].max(axis=-1, keepdims=True) if rgb else px[..., :1])
            * np.float32(strength) * f), tex, raw=True)
    roughness = float(sheen.roughness)
    rough: float | dict = roughness
    if sheen.roughness_texture is not None:
        a = _channel_map(material, sheen.roughness_texture, textures,
                         ("sheen roughness", 3, roughness),
                         lambda c: np.clip(c * np.float32(roughness), 0.0, 1.0))
        rough = _bitmap(a, sheen.roughness_texture, raw=True)
    return {"type": SHEEN_PLUGIN, "base": base, "sheen_colour": colour, "sheen_weight": weight,
            "sheen_roughness": rough}


def _metal_rough(material, textures: TextureReader, notes: list[str]):
    """``(α of the dielectric coat (a float), α of a metal (float or bitmap), metallic (float or
    bitmap))`` from the factors and a glTF metallicRoughnessTexture (green: perceptual roughness,
    blue: metallic; glTF 2.0 §3.9.2).  Mitsuba's roughplastic takes one α, so a textured
    roughness gives the coat the map's mean α (noted)."""
    r = math.sqrt(material.roughness)  # perceptual roughness (the model holds α = r²)
    tex = material.metallic_roughness
    if tex is None:
        return material.roughness, material.roughness, material.metallic
    def coat_alpha(c: np.ndarray) -> np.ndarray:
        g = c * np.float32(r)
        return np.clip(g * g, 1e-4, 1.0).astype(np.float32)

    alpha = _channel_map(material, tex, textures, ("coat alpha", 1, r), coat_alpha)
    b = _channel_map(material, tex, textures, ("metallic", 2, material.metallic),
                     lambda c: c * np.float32(material.metallic))
    coat = float(alpha.mean())
    notes.append(f"material {material.name!r}: metallicRoughnessTexture read (roughness "
                 f"α {float(alpha.min()):.3g}-{float(alpha.max()):.3g}, the coat takes the mean "
                 f"{coat:.3g}; metallic up to {float(b.max()):.3g})")
    metallic = _bitmap(b, tex, raw=True) if float(b.max()) > 1e-3 else 0.0
    return coat, _bitmap(alpha, tex, raw=True), metallic


def _metal(refl: dict, alpha) -> dict:
    # The glTF metal BRDF: a GGX mirror tinted by the base colour (glTF 2.0 Appendix B; a
    # perfect conductor, Mitsuba's material "none", times the base colour as its reflectance).
    return {"type": "roughconductor", "distribution": "ggx", "material": "none",
            "alpha": alpha, "specular_reflectance": refl}


def _normal_map(material, textures: TextureReader) -> dict:
    tex = material.normal
    px = textures.pixels(tex)
    if px.shape[-1] < 3:
        raise InputError("a normal map needs three channels (x, y, z)", tex.path)
    _, mtime, size = _file_stamp(tex.path)
    return _bitmap(_unit_normals(str(tex.path), mtime, size, tex.encoding, float(tex.factor)),
                   tex, raw=True)


@functools.lru_cache(maxsize=8)
def _unit_normals(path: str, mtime_ns: int, size: int, encoding: str, factor: float):
    """A normal map's texels as unit vectors encoded 0–1 (read-only, kept per file)."""
    px = _read_pixels(path, mtime_ns, size, encoding)
    n = 2.0 * px[..., :3].astype(np.float32) - 1.0
    f = np.float32(factor)
    if f != 1:  # glTF normalTexture.scale: x and y scaled, then renormalised
        n[..., :2] *= f
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), np.float32(1e-8))
    out = np.ascontiguousarray(0.5 * n + 0.5, dtype=np.float32)
    out.setflags(write=False)
    return out


def material_dict(material, textures: TextureReader | None = None,
                  notes: list[str] | None = None, alpha_clamp: str = "wavelength",
                  sheen: bool = True) -> dict:
    """The Mitsuba BSDF of a :class:`~showroom.model.Material` (module docstring;
    ``alpha_clamp``: :func:`reflectance_dict`; ``sheen`` False leaves a material's sheen
    layer out, for measuring what it costs)."""
    textures = textures if textures is not None else TextureReader()
    notes = notes if notes is not None else []
    refl = reflectance_dict(material, textures, notes, alpha_clamp)
    if material.brdf == "gltf" and material.kind != "diffuse":
        bsdf = _gltf_pbr(material, refl, textures)
        if material.sheen is not None and sheen:
            bsdf = _sheen_bsdf(material, bsdf, textures, notes)
        return _wrap(material, bsdf, textures)
    coat, metal_alpha, metallic = _metal_rough(material, textures, notes)
    if material.kind == "plastic":
        if coat < _SMOOTH_ALPHA:
            bsdf = {"type": "plastic", "diffuse_reflectance": refl, "int_ior": material.ior,
                    "ext_ior": 1.0}
        else:
            bsdf = {"type": "roughplastic", "distribution": "ggx", "alpha": coat,
                    "diffuse_reflectance": refl, "int_ior": material.ior, "ext_ior": 1.0}
    else:  # fabric, diffuse: a Lambertian body
        bsdf = {"type": "diffuse", "reflectance": refl}
    if material.kind != "diffuse" and (isinstance(metallic, dict) or metallic > 0):
        # glTF 2.0 Appendix B: mix(dielectric, metal, metallic)
        metal = _metal(refl, metal_alpha if isinstance(metal_alpha, dict)
                       else max(float(metal_alpha), _SMOOTH_ALPHA))
        if isinstance(metallic, dict) or metallic < 1.0:
            bsdf = {"type": "blendbsdf", "weight": metallic, "bsdf_0": bsdf, "bsdf_1": metal}
        else:
            bsdf = metal
    if material.sheen is not None and sheen and material.kind != "diffuse":
        bsdf = _sheen_bsdf(material, bsdf, textures, notes)
    return _wrap(material, bsdf, textures)


def _wrap(material, bsdf: dict, textures: TextureReader) -> dict:
    if material.normal is not None:
        bsdf = {"type": "normalmap", "normalmap": _normal_map(material, textures), "bsdf": bsdf}
    if material.two_sided:
        bsdf = {"type": "twosided", "bsdf": bsdf}
    return bsdf


def _gltf_pbr(material, refl: dict, textures: TextureReader) -> dict:
    """``showroom_gltf_pbr`` (:mod:`showroom.render.mitsuba.gltf`): base colour ``refl``,
    metallic and perceptual roughness from the factors times a metallicRoughnessTexture's blue
    and green channels; F0 from the IOR for plastics, 0 for fabrics (their sheen is their
    gloss)."""
    r = math.sqrt(material.roughness)
    metallic: float | dict = float(material.metallic)
    rough: float | dict = r
    tex = material.metallic_roughness
    if tex is not None:
        g = _channel_map(material, tex, textures, ("gltf roughness", 1, r),
                         lambda c: np.clip(c * np.float32(r), 0.0, 1.0))
        b = _channel_map(material, tex, textures, ("gltf metallic", 2, material.metallic),
                         lambda c: np.clip(c * np.float32(material.metallic), 0.0, 1.0))
        rough = _bitmap(g, tex, raw=True)
        metallic = _bitmap(b, tex, raw=True) if float(b.max()) > 1e-3 else 0.0
    f0 = ((material.ior - 1.0) / (material.ior + 1.0)) ** 2 if material.kind == "plastic" \
        else 0.0
    return {"type": GLTF_PLUGIN, "base_color": refl, "metallic": metallic, "roughness": rough,
            "f0": float(f0)}
