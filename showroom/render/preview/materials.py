"""Scene materials as pyrender materials for the preview: textures read in linear light, the
exact mode's texel mapping (what the spectral renderer shows under the reference light), data maps,
per-material uniforms (texture placements, occlusion, sheen) and meshes.  :class:`PreviewMaterials`
is a part of :class:`~showroom.render.preview.scene.Preview`."""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from ...colour.encoding import srgb_decode, srgb_encode
from ...errors import InputError
from ...io.images import read_texture_pixels
from ...io.meshes import load_mesh, mesh_has_uv
from ...kernels.reduce import block_means, box_downsample
from ...kernels.texels import dither_codes, halve, matrix_map
from ...lru import TEXTURE_BYTES, LruCache
from ..mitsuba.sheen import albedo_lookup, sheen_spectrum
from .colour import albedo_rgb, apply_texel_lut, texel_lut
from .footprint import mip_level, texel_density
from .env import import_pyrender
from .shader import DEFAULT_UNIFORMS, gl_calls_replaced, uv4
from .state import MaterialState, PreviewState
from .update import upload_levels


# The pixels of textures read in this process, as the file holds them (8- or 16-bit integers, or
# floats), by (path, size, modification time): a texture that several materials, lights and
# previews use is read and decompressed once.  16 of the shoe's 2048² RGB maps are 200 MB.
_PIXELS_KEPT = 16
_PIXELS = LruCache(_PIXELS_KEPT, TEXTURE_BYTES)


@functools.lru_cache(maxsize=4)
def _to_float(fmt: str) -> np.ndarray:
    """OpenImageIO's own conversion of every value of the integer type ``fmt`` to float (what
    reading the file as float gives), float64: a table, so an integer texture is converted
    exactly as before by indexing."""
    import OpenImageIO as oiio

    n = 256 if fmt == "uint8" else 65536
    codes = np.arange(n, dtype=np.uint8 if n == 256 else np.uint16).reshape(1, n, 1)
    buf = oiio.ImageBuf(oiio.ImageSpec(n, 1, 1, fmt))
    buf.set_pixels(oiio.ROI(0, n, 0, 1, 0, 1, 0, 1), codes)
    return np.asarray(buf.get_pixels("float"), dtype=np.float64).reshape(n)


def _pixels(path: Path) -> np.ndarray:
    """The texture's first three channels ``(H, W, C)`` as stored (uint8, uint16 or float32),
    read once per file content (:data:`_PIXELS`); read-only."""
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    kept = _PIXELS.get(key)
    if kept is not None:
        return kept
    v = read_texture_pixels(path, 3, stored=True)
    v.flags.writeable = False
    return _PIXELS.put(key, v)


def remember_pixels(path: Path, codes: np.ndarray) -> None:
    """Record that the texture file at ``path``, as it is now, holds the integer ``codes``
    ``(H, W, 3)`` (or one channel) as stored, so that :func:`_pixels` takes them instead of
    reading and decompressing the file again (a colourway texture the product flow has just
    encoded).  Codes with alpha are not kept (the reader associates the colour with it)."""
    a = np.asarray(codes)
    if a.dtype not in (np.uint8, np.uint16) or a.ndim != 3 or a.shape[-1] not in (1, 3):
        return
    path = Path(path)
    st = path.stat()
    v = a.view()
    v.flags.writeable = False
    _PIXELS.put((str(path.resolve()), st.st_size, st.st_mtime_ns), v)


@functools.lru_cache(maxsize=4)
def _decode_table(fmt: str) -> np.ndarray:
    """The sRGB decoding (IEC 61966-2-1) of every value of ``fmt`` as float, float64."""
    return srgb_decode(_to_float(fmt))


# The 8-bit maps made of a texture file that no light or dye changes (normal, metallic-roughness
# and occlusion maps), by file content, kind and factor: every preview of a product shares them.
_MAPS = LruCache(_PIXELS_KEPT, TEXTURE_BYTES)


def _map_key(kind: str, tex, level: int) -> tuple:
    """What a map of ``kind`` made of ``tex`` at mip ``level`` depends on: the file's content
    (its path, size and modification time), ``kind``, the texture's factor and the level."""
    path = Path(tex.path)
    st = path.stat()
    return (kind, str(path.resolve()), st.st_size, st.st_mtime_ns, float(tex.factor), level)


def _map_of(kind: str, tex, make, level: int = 0) -> np.ndarray:
    """``make(tex)`` (an 8-bit map) at mip ``level`` (its 2^L × 2^L blocks' mean code values,
    as the GPU's own mip-maps of it average them: :mod:`~showroom.render.preview.footprint`),
    made once per texture file content, ``kind``, factor and level; read-only."""
    key = _map_key(kind, tex, level)
    kept = _MAPS.get(key)
    if kept is not None:
        return kept
    data = make(tex) if level == 0 else np.rint(
        box_downsample(_map_of(kind, tex, make), 1 << level)).astype(np.uint8)
    data.flags.writeable = False
    return _MAPS.put(key, data)


def read_texture(tex) -> np.ndarray:
    """A texture's values ``(H, W, C)`` float64 in linear light (grey maps have C = 1): the
    file's values as float (OpenImageIO's conversion), sRGB-decoded where the texture is
    encoded.  An integer file goes through a table of its every value (the same numbers, in a
    tenth of the time), and its pixels are read once per process (:func:`_pixels`)."""
    path = Path(tex.path)
    v = _pixels(path)
    if v.dtype.kind == "f":
        v = np.asarray(v, dtype=np.float64)
        return srgb_decode(v) if tex.encoding == "srgb" else v
    return _code_table(v.dtype, tex.encoding)[v]


def _code_table(dtype: np.dtype, encoding: str) -> np.ndarray:
    """The linear value of every code of an integer texture of ``dtype`` (uint8 or uint16)
    and ``encoding``: what :func:`read_texture` gives a texel of that code."""
    fmt = "uint8" if dtype == np.uint8 else "uint16"
    return _decode_table(fmt) if encoding == "srgb" else _to_float(fmt)


_TEXEL_SAMPLE = 1 << 14  # texels a large texture's table mapping is fitted on


def _fit_rows(n: int) -> np.ndarray:
    """The texels (flat indices of ``n``) a large texture's table mapping is fitted on."""
    return np.random.default_rng(0).choice(n, _TEXEL_SAMPLE, replace=False)


# A texture's linear values at a mip level, with the full texture's fitting sample
# (:func:`map_texels`), by file content, encoding and level: the level every preview of a
# product at one size takes (a 2048² map at level 2: 6 MB, not 100 MB).
_LEVELS = LruCache(_PIXELS_KEPT, TEXTURE_BYTES)


def texture_at_level(tex, level: int) -> tuple[np.ndarray, np.ndarray | None]:
    """``(values, fit)``: :func:`read_texture` of ``tex`` at mip ``level`` (its 2^L × 2^L
    blocks' means in linear light, :func:`~showroom.kernels.reduce.box_downsample`),
    and, for a level above 0, the full texture's texels :func:`map_texels` fits a table on
    (so that the mapped level is the level of the mapped texture); read-only, kept per file
    content.  Level 0 is the texture itself, with no fitting sample."""
    if level <= 0:
        return read_texture(tex), None
    path = Path(tex.path)
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, tex.encoding, level)
    kept = _LEVELS.get(key)
    if kept is not None:
        return kept
    codes = _pixels(path)
    if codes.dtype.kind == "f":
        full = read_texture(tex)
        flat = full.reshape(-1, full.shape[-1])
        fit = flat[_fit_rows(len(flat))] if len(flat) > 4 * _TEXEL_SAMPLE else None
        out = box_downsample(full, 1 << level)
    else:  # read_texture's table of every code, its block means made from the codes in one
        # pass (no full-size float64 texture: 100 MB for a 2048² map, most of the time)
        table = _code_table(codes.dtype, tex.encoding)
        flat_codes = codes.reshape(-1, codes.shape[-1])
        fit = table[flat_codes[_fit_rows(len(flat_codes))]] \
            if len(flat_codes) > 4 * _TEXEL_SAMPLE else None
        out = block_means(codes, 1 << level, table)
    for a in (out, fit):
        if a is not None:
            a.flags.writeable = False
    return _LEVELS.put(key, (out, fit))


def map_texels(lut, texels: np.ndarray, fit: np.ndarray | None = None,
               factor=1.0) -> np.ndarray:
    """:func:`apply_texel_lut` on a texture's ``texels × factor`` (``(H, W, 3)``; ``factor`` a
    number or three); on a large one (a 2048² map: 1.5 s here) by the 3×3 matrix that best
    maps a random sample of its texels to the table's values (least squares; the table is
    smooth over one texture's colours), in one pass (:func:`~showroom.kernels.texels.
    matrix_map`).  ``fit``: the sample to fit on (times ``factor`` too) where ``texels`` is a
    mip level of a large texture (:func:`texture_at_level`): the matrix is the full texture's,
    and a matrix commutes with the level's block means."""
    f = np.broadcast_to(np.asarray(factor, np.float64), (3,))
    flat = np.asarray(texels, dtype=np.float64).reshape(-1, 3)
    if fit is None and len(flat) <= 4 * _TEXEL_SAMPLE:
        return apply_texel_lut(lut, flat.reshape(np.shape(texels)) * f).astype(np.float64)
    sample = flat[_fit_rows(len(flat))] if fit is None else np.asarray(fit, np.float64)
    sample = np.broadcast_to(sample, (len(sample), 3)) * f
    m, *_ = np.linalg.lstsq(sample, apply_texel_lut(lut, sample), rcond=None)
    return matrix_map(flat, f, m).reshape(np.shape(texels))


# The dither of each texture shape and mip level (:func:`_dithered`): its seed is fixed, so each
# is drawn once per process (a 1024² level's 3 M numbers: 25 MB, 20 ms to draw).
_NOISE = LruCache(32, 128 * 2**20)


def _dither_noise(shape: tuple, seed: int) -> np.ndarray:
    """Uniform noise on [−½, ½) of ``shape``, seed ``seed`` (numpy's PCG64); read-only, kept
    per shape and seed (:data:`_NOISE`)."""
    key = (tuple(shape), seed)
    kept = _NOISE.get(key)
    if kept is not None:
        return kept
    noise = np.random.default_rng(seed).random(shape) - 0.5
    noise.flags.writeable = False
    return _NOISE.put(key, noise)


def _dithered(codes: np.ndarray, seed: int) -> np.ndarray:
    """Float code values (0–255) → uint8, rounded after a uniform dither of one code (fixed
    seed): unbiased, so that a smooth dark level keeps its mean (rounded alone, every texel of
    a colour at code 12.4 would lose 0.4 of a code, 3 %; Roberts 1962)."""
    return dither_codes(codes, _dither_noise(codes.shape, seed))


def mip_levels(codes: np.ndarray) -> tuple[np.ndarray, ...]:
    """The mip levels 1, 2, … (down to 1 × 1) of a texture given as float code values
    ``(H, W, 3)`` (0–255, unrounded), each the 2 × 2 block means of the unrounded level above,
    rounded once with :func:`_dithered`: what :func:`~showroom.render.preview.update.
    upload_levels` gives the GPU in place of its own half-up rounded ones.  Empty where a side
    does not halve exactly down to 1 (the GPU's own levels then)."""
    h, w = codes.shape[:2]
    if h < 2 and w < 2 or any(n & (n - 1) for n in (h, w)):  # not powers of two
        return ()
    out: list[np.ndarray] = []
    level = np.asarray(codes, np.float64)
    while max(level.shape[:2]) > 1:
        level = halve(level)
        out.append(_dithered(level, len(out) + 1))
    return tuple(out)


@functools.lru_cache(maxsize=1)
def _mip_texture_class():
    """pyrender's texture with its mip levels given (``levels``: :func:`mip_levels`) rather
    than made by the GPU when it is uploaded."""
    pr = import_pyrender()

    class MipTexture(pr.Texture):
        levels: tuple = ()

        def _add_to_context(self):
            if not self.levels:
                super()._add_to_context()  # level 0 and the GPU's levels
                return
            # level 0, then the given levels: the GPU's own (llvmpipe makes them on the CPU,
            # ~20 ms a 1024² texture) would be replaced at once, so none are made
            with gl_calls_replaced("texture", glGenerateMipmap=lambda original, target: None):
                super()._add_to_context()
            upload_levels(self)

    return MipTexture


@functools.lru_cache(maxsize=1)
def _primitive_class():
    """pyrender's primitive whose vertex colour is data (the traced visibility: its fourth
    channel the lit ground, visibility.py), not an opacity: pyrender draws a primitive whose
    vertex alpha is not 1 as a transparent one."""
    pr = import_pyrender()

    class DataColourPrimitive(pr.Primitive):
        def _compute_transparency(self):
            return bool(self.material.is_transparent)

    return DataColourPrimitive


def _data_map(tex) -> np.ndarray:
    """A linear data map's texels as 8-bit RGB (a grey map repeated)."""
    v = read_texture(tex)
    v = np.repeat(v[..., :1], 3, axis=-1) if v.shape[-1] < 3 else v[..., :3]
    return np.rint(np.clip(v, 0.0, 1.0) * 255.0).astype(np.uint8)


def _normal_map(tex) -> np.ndarray:
    """A tangent-space normal map as 8-bit RGB, its strength (glTF normalTexture.scale: x and y
    scaled, renormalised) baked in."""
    v = read_texture(replace(tex, encoding="linear"))
    if v.shape[-1] != 3:
        raise InputError("a normal map needs three channels", tex.path)
    n = v * 2.0 - 1.0
    if tex.factor != 1.0:
        n[..., :2] *= tex.factor
        n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    return np.rint(np.clip((n + 1.0) * 0.5, 0, 1) * 255.0).astype(np.uint8)


def _resample(image: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    if image.shape[:2] == shape:
        return image
    from scipy.ndimage import zoom

    f = (shape[0] / image.shape[0], shape[1] / image.shape[1], 1)
    return zoom(image, f, order=1, grid_mode=True, mode="grid-wrap")



def ambient_scaling(mu_o, weight: float, roughness: float, n: int = 257) -> np.ndarray:
    """The base layer's albedo scaling under uniform light, for view cosines ``mu_o``:
    2∫ min(1 − w·E(μo), 1 − w·E(μi)) μi dμi (KHR_materials_sheen's scaling of the base,
    integrated over a uniform hemisphere of incident light, cosine-weighted), with E the sheen's
    directional albedo at ``roughness``.  Less than the view-side factor 1 − w·E(μo) alone,
    which lets a velvet's base reflect up to ~20 % too much ambient light."""
    mu_i = np.linspace(0.0, 1.0, n)
    e_i = albedo_lookup(mu_i, np.full(n, roughness))
    e_o = albedo_lookup(np.asarray(mu_o, np.float64), np.full(np.shape(mu_o), roughness))
    scale = np.minimum(1.0 - weight * e_o[:, None], 1.0 - weight * e_i[None, :])
    return 2.0 * np.trapezoid(scale * mu_i[None, :], mu_i, axis=1)


class PreviewMaterials(PreviewState):
    """The material half of :class:`~showroom.render.preview.scene.Preview` (its building)."""

    def _material_state(self, name: str) -> MaterialState:
        if name in self._materials:
            return self._materials[name]
        pr = self._pr
        m = self.scene.materials[name]
        tex, scale, uv = self._base_texture(m)
        normal = self._normal_texture(m) if self.normal_maps else None
        exact = self.colour == "exact"
        mr = self._data_texture(m.metallic_roughness, m) if exact else None
        occlusion = self._data_texture(m.occlusion, m) if exact else None
        if m.kind == "plastic":
            f0 = ((m.ior - 1.0) / (m.ior + 1.0)) ** 2  # Schlick (1994), normal incidence
            roughness = math.sqrt(max(m.roughness, 1e-4))  # GGX α → glTF perceptual roughness
        elif m.metallic > 0 or mr is not None:  # a glTF fabric with a metal base
            f0, roughness = 0.0, math.sqrt(max(m.roughness, 1e-4))
        else:
            f0, roughness = 0.0, 1.0
        prm = pr.MetallicRoughnessMaterial(
            name=name, baseColorFactor=np.ones(4), baseColorTexture=tex, normalTexture=normal,
            metallicFactor=float(m.metallic), roughnessFactor=roughness,
            metallicRoughnessTexture=mr, occlusionTexture=occlusion,
            doubleSided=bool(m.two_sided), alphaMode="OPAQUE",
        )
        prm.showroom_coat_f0 = f0  # read by the exact mode's renderer (coat_f0 uniform)
        prm.showroom_uniforms = self._uniforms(m, uv) if exact else None
        if self.colour != "exact" and m.kind != "plastic":
            self.notes.append(f"colour mode {self.colour!r}: pyrender's 4 % white specular is "
                              "added to fabrics and diffuse surfaces")
        state = MaterialState(name, m, prm, scale, uv)
        self._materials[name] = state
        self._set_colour(state, m.dye)
        return state

    def _base_texture(self, m):
        """``(pyrender texture or None, scale, uv matrix)`` for α × base colour."""
        pr = self._pr
        layers = []
        # one map alone may be given at the picture's mip level (footprint.py); the product of
        # two is made of the full maps (a product of block means is not the block mean of it)
        alone = m.alpha is None or m.base_colour is None
        levelled = False
        if m.alpha is not None:  # grey: its first channel
            level = self._texture_level(m, m.alpha) if alone else 0
            a, _ = texture_at_level(m.alpha, level)
            levelled |= level > 0
            layers.append(("alpha", m.alpha, a[..., :1] * m.alpha.factor))
        if m.base_colour is not None:
            level = self._texture_level(m, m.base_colour) if alone else 0
            v, fit = texture_at_level(m.base_colour, level)
            levelled |= level > 0
            v = np.broadcast_to(v, v.shape[:2] + (3,))
            lut = texel_lut(m.dye, self.reference.spectrum, self.observer, self._white,
                            self._adapt) if self.colour == "exact" else None
            if lut is not None:
                # Each texel as the spectral renderer upsamples it, times the dye, under the
                # reference light (texel_lut): not the texel's D65 RGB times the light's RGB.
                v = map_texels(lut, v, fit, m.base_colour.factor)  # a new array
            else:
                v = v * m.base_colour.factor
            layers.append(("base_colour", m.base_colour, v))
        if not layers:
            uv = m.normal.uv_matrix() if m.normal is not None else np.eye(3)
            return None, 1.0, uv
        if len(layers) == 2 and layers[0][1].uv_transform != layers[1][1].uv_transform:
            self.notes.append(f"material {m.name!r}: α map placed differently from the base "
                              "colour; the preview shows the base colour only")
            layers = layers[1:]
        uv = layers[0][1].uv_matrix()
        if m.normal is not None and m.normal.uv_transform != layers[0][1].uv_transform and \
                self.colour != "exact":
            self.notes.append(f"material {m.name!r}: the normal map takes the base texture's "
                              "placement (pyrender has one set of texture coordinates)")
        shape = max((l[2].shape[:2] for l in layers), key=lambda s: s[0] * s[1])
        linear = None
        for _, _, values in layers:
            values = _resample(values, shape)
            if linear is None and len(layers) == 1 and values.shape == shape + (3,) and \
                    values.dtype == np.float64 and values.flags.c_contiguous:
                linear = values  # the layer's own new array (above): taken, not copied
                continue
            v = np.broadcast_to(values, shape + (3,))
            linear = np.array(v, np.float64) if linear is None else linear * v
        scale = float(linear.max())
        if not scale > 0:
            scale = 1.0
        if m.name == self._ground_material():  # its mean colour lights the rest from below
            self._texture_means[m.name] = linear.reshape(-1, 3).mean(axis=0)
        v = np.divide(linear, scale, out=linear)  # in place: the same numbers, no copies
        if self.colour != "exact":  # pyrender's shader decodes base-colour textures as sRGB
            v = srgb_encode(v)
        np.clip(v, 0.0, 1.0, out=v)
        v *= 255.0
        if self.colour != "exact":  # pyrender's own pipeline, its own mip-maps
            data = np.rint(v, out=v).astype(np.uint8)
            return pr.Texture(source=data, source_channels="RGB"), scale, uv
        levels = mip_levels(v)
        # A mip level's block means are smooth: rounded alone, a dark colour's codes would all
        # round one way (a full texture's own texel noise dithers its rounding): dithered.
        data = _dithered(v, 0) if levelled else np.rint(v, out=v).astype(np.uint8)
        tex = _mip_texture_class()(source=data, source_channels="RGB")
        tex.levels = levels
        return tex, scale, uv

    def _data_texture(self, tex, m):
        """A linear data map (metallic-roughness, occlusion) of material ``m`` as an 8-bit
        pyrender texture, at the picture's mip level."""
        return None if tex is None else self._map_texture("data", tex, _data_map, m)

    def _map_texture(self, kind: str, tex, make, m):
        """The pyrender texture of ``make(tex)`` (:func:`_map_of`) at the picture's mip level,
        shared by every material and preview drawn in this preview's OpenGL context
        (:meth:`~showroom.render.preview.update.PreviewContext.map_texture`): uploaded once."""
        level = self._texture_level(m, tex)
        return self._context.map_texture(_map_key(kind, tex, level),
                                         lambda: _map_of(kind, tex, make, level))

    def _texture_level(self, m, tex) -> int:
        """The mip level material ``m``'s texture ``tex`` is given to the GPU at: the finest
        the picture samples on the objects that wear ``m`` (:mod:`~showroom.render.preview.
        footprint`; 0: all of it), or 0 where the preview's ``texture_levels`` setting is off or
        the texture is small (a small map's table mapping is exact per texel:
        :func:`map_texels`)."""
        if not self.texture_levels:
            return 0
        shape = _pixels(Path(tex.path)).shape[:2]
        if shape[0] * shape[1] <= 4 * _TEXEL_SAMPLE:
            return 0
        objects = [o for o in self.scene.objects if o.material == m.name]
        # what the density depends on (the frame's size is the context's): kept in the
        # context, so that the previews of a product's other lights find it
        key = (tuple((o.name, o.mesh, np.asarray(o.matrix(), np.float64).tobytes())
                     for o in objects), self.scene.camera,
               tuple(np.asarray(tex.uv_transform, np.float64).tolist()), tex.texcoord)
        footprints = self._context.footprints
        if key not in footprints:
            footprints[key] = texel_density(objects, self.scene.camera, self.width, self.height,
                                            tex.uv_matrix(), tex.texcoord)
        return mip_level(footprints[key], shape)

    def _uniforms(self, m, uv_base) -> dict:
        """The exact mode's per-material uniforms: texture placements, occlusion, sheen."""
        def place(tex):
            return uv4(tex.uv_matrix() if tex is not None else np.eye(3))

        out = dict(DEFAULT_UNIFORMS)
        out["ground_light"] = np.asarray(self._ambient, np.float32)  # until a ground is found
        out.update(uv_base=uv4(uv_base), uv_normal=place(m.normal),
                   uv_mr=place(m.metallic_roughness), uv_occlusion=place(m.occlusion))
        if m.occlusion is not None:
            out["occlusion_set"] = int(m.occlusion.texcoord)
            out["occlusion_strength"] = float(m.occlusion.factor)
        if m.sheen is not None and m.kind != "diffuse" and m.sheen.strength > 0:
            out.update(self._sheen_uniforms(m))
        return out

    def _sheen_uniforms(self, m) -> dict:
        """Sheen colour as the preview's RGB of the spectrum Mitsuba renders (relative to the
        reference light), its weight max(C), roughness, and E(μ) at that roughness; a sheen
        map enters by its mean, a roughness map by its mean alpha channel (one value per
        material here)."""
        sheen = m.sheen
        colour, _ = albedo_rgb(sheen_spectrum(tuple(float(c) for c in sheen.colour)),
                               self.reference.spectrum, self.observer, self._white,
                               self._adapt)
        weight = float(sheen.strength)
        rough = float(sheen.roughness)
        if sheen.texture is not None:
            v = read_texture(sheen.texture) * sheen.texture.factor
            mean = v[..., :3].reshape(-1, v.shape[-1] if v.shape[-1] < 3 else 3).mean(axis=0)
            colour = colour * (mean if mean.size == 3 else float(mean[0]))
            weight *= float(v[..., :3].max(axis=-1).mean()) if v.shape[-1] >= 3 else \
                float(mean[0])
            self.notes.append(f"material {m.name!r}: its sheen map enters the preview by its "
                              "mean")
        if sheen.roughness_texture is not None:
            v = read_texture(sheen.roughness_texture)
            rough *= float(v[..., min(3, v.shape[-1] - 1)].mean())
            self.notes.append(f"material {m.name!r}: its sheen roughness map enters the preview "
                              "by its mean")
        mu = np.linspace(0.0, 1.0, 32)
        r = min(max(rough, 0.0), 1.0)
        return {"sheen_colour": np.asarray(colour, np.float32), "sheen_weight": weight,
                "sheen_roughness": rough,
                "sheen_E": albedo_lookup(mu, np.full(mu.shape, r)),
                "sheen_S": ambient_scaling(mu, weight, r)}

    def _normal_texture(self, m):
        return None if m.normal is None else self._map_texture("normal", m.normal, _normal_map, m)

    def _mesh(self, obj, state: MaterialState, colour0=None):
        pr = self._pr
        tm = load_mesh(obj.mesh)
        kwargs = {}
        if mesh_has_uv(tm):
            uv = np.asarray(tm.visual.uv, dtype=np.float64)
            if self.colour == "exact":  # each texture placed by its own uniform
                kwargs["texcoord_0"] = uv.astype(np.float32)
                uv1 = tm.metadata.get("uv1")
                if uv1 is not None and len(uv1) == len(uv):
                    kwargs["texcoord_1"] = np.asarray(uv1, dtype=np.float32)
            else:
                m = state.uv_matrix
                kwargs["texcoord_0"] = (uv @ m[:2, :2].T + m[:2, 2]).astype(np.float32)
        elif state.pr_material.baseColorTexture is not None or \
                state.pr_material.normalTexture is not None:
            raise InputError(f"object {obj.name!r}: textured material {state.name!r} on a mesh "
                             "without texture coordinates")
        if colour0 is not None and len(colour0) == len(tm.vertices):
            kwargs["color_0"] = np.asarray(colour0, dtype=np.float32)  # traced visibility
        prim = _primitive_class()(
            positions=np.asarray(tm.vertices, dtype=np.float32),
            normals=np.asarray(tm.vertex_normals, dtype=np.float32),
            indices=np.asarray(tm.faces, dtype=np.uint32),
            material=state.pr_material, **kwargs,
        )
        return pr.Mesh([prim], name=obj.name)
