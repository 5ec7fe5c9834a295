"""Colour changes in the preview: frames in linear light, and a new colour without a new frame.

The exact colour mode renders into a floating-point framebuffer: the shader writes linear,
unclamped light, the multisample resolve averages light (as a camera's pixel and the physical
renderer's film do), and the frame is clipped and sRGB-encoded on the CPU, exactly
(:func:`encode_srgb8`).  Every sample of a material depends on that material's own base colour
and on nothing else that a colour change moves (no interreflection between objects but the
ground's bounce), channel by channel: through the diffuse, coat and sheen terms linearly, and
through the ambient term's multiple-bounce occlusion (Jimenez et al. 2016,
``max(ao, p(ao)·a + q(ao))``) as a product of two such factors, one of them with a kink.  So a
pixel's light is a smooth function of each channel of the material's albedo ``a`` except for
those kinks: at base colours of 0.03 to 0.1 where the occlusion is 0.3 to 0.9, which for the
dark texels of a woven α map (a tenth of the mean) are albedos up to 0.5.  The preview renders
the material at the albedos of :data:`LAYER_ALBEDOS` once per view (its "layers") and takes a
new colour's light as the quadratic through the three nodes of its piece ([0, 0.1], [0.1, 0.3],
[0.3, 1]; :func:`layer_weights`): the current frame plus the weighted layers on the pixels the
material reaches, clipped and encoded; a few milliseconds at 720p instead of a GPU frame.
Where nothing is occluded the light is all but linear in the albedo (the occlusion factor's
slope there is 5·10⁻⁴); with the living room's traced occlusion a change measured within 1 code
value of a new frame at 96×64, 320×180 and 1280×720 on seven dyes (tests/test_preview_update.py,
which allows 2; ``benchmarks/bench_preview.py``), where the nodes 0, ½ and 1 alone give 7.

What needs a new frame (:attr:`PreviewUpdates.recolour_fell_back`): the other colour modes
(8-bit frames from pyrender's own pipeline); a material with a base-colour texture in the exact
mode (each texel is mapped through the dye's spectrum, :func:`~showroom.render.preview.colour.
texel_lut`: the texture is re-mapped and re-uploaded in place, then one frame); the ground,
whose colour is the ambient light from below for every other surface; a new sheen with the dye
(:meth:`PreviewUpdates.recolour`'s ``sheen``); and no frame yet.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import replace
from typing import Any, Callable

import numpy as np

from ...colour.encoding import srgb_encode
from ...errors import InputError, ShowroomError
from .colour import GAMMA22_TO_SRGB, albedo_rgb
from .env import PreviewUnavailable, first_line, import_pyrender
from .shader import DEFAULT_UNIFORMS, gl_calls_replaced, showroom_classes, unpack_rows_tightly
from .state import PreviewState

__all__ = ["encode_srgb8", "encode_pixels", "PreviewContext", "PreviewUpdates", "LAYER_ALBEDOS",
           "layer_weights", "upload_levels"]

_KEEP = object()  # recolour(): the material keeps its sheen

# Head-on diffuse factor of pyrender's BRDF: (1 − F0)·(1 − 0.04) with F0 = 0.04 (mesh.frag).
_PYRENDER_DIFFUSE = 0.96 * 0.96
# The albedos of a material's layer frames: three quadratic pieces, [0, 0.1], [0.1, 0.3] and
# [0.3, 1], denser where the occlusion factor's kinks lie (module docstring).
LAYER_ALBEDOS = (0.0, 0.05, 0.1, 0.2, 0.3, 0.65, 1.0)

# --- exact sRGB encoding -------------------------------------------------------------------------

_BINS = 4096  # linear [0, 1] in bins of 1/4096: at most one code boundary in each


def _reference_codes(linear) -> np.ndarray:
    """``rint(255 · encode(clip(x, 0, 1)))``: IEC 61966-2-1 eq. 2 on float64, the definition
    :func:`encode_srgb8` reproduces."""
    x = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.rint(srgb_encode(x) * 255.0).astype(np.uint8)


@functools.lru_cache(maxsize=1)
def _encode_tables() -> tuple[np.ndarray, np.ndarray]:
    """``(code at each bin's start, the bin's code boundary or +inf)``.  The boundaries are the
    smallest float64 values whose code is one more (bisection on :func:`_reference_codes`);
    the smallest gap between two is 1/(255·12.92) ≈ 3.0e-4 (the linear segment), wider than
    a bin, so a bin holds at most one."""
    codes = np.arange(1, 256)
    lo, hi = np.zeros(255), np.ones(255)  # code(lo) < k + 1 <= code(hi), k = 0 … 254
    for _ in range(80):  # halves the interval: down to one ulp of the smallest boundary
        mid = 0.5 * (lo + hi)
        up = _reference_codes(mid) >= codes
        hi, lo = np.where(up, mid, hi), np.where(up, lo, mid)
    boundaries = hi
    if not (np.array_equal(_reference_codes(hi), codes)
            and np.array_equal(_reference_codes(np.nextafter(hi, 0.0)), codes - 1)):
        raise AssertionError("sRGB code boundaries not found")  # pragma: no cover
    start = _reference_codes(np.arange(_BINS + 1) / _BINS)
    cut = np.full(_BINS + 1, np.inf)
    bins = np.floor(boundaries * _BINS).astype(np.intp)
    if len(np.unique(bins)) != len(bins):  # pragma: no cover - a property of the sRGB curve
        raise AssertionError("two sRGB code boundaries in one bin")
    cut[bins] = boundaries
    return start, cut


def encode_srgb8(linear) -> np.ndarray:
    """Linear sRGB → 8-bit sRGB code values, clipped to [0, 1]: equal to
    ``rint(255 · srgb_encode(clip(x, 0, 1)))`` in float64 for every input (a bin table and
    one comparison, no power function: about ten times faster).  NaN becomes 0."""
    start, cut = _encode_tables()
    x = np.asarray(linear, dtype=np.float64)
    x = np.where(x > 0.0, np.minimum(x, 1.0), 0.0)
    i = (x * _BINS).astype(np.intp)  # exact: the scale is a power of two
    out = start[i]
    out += x >= cut[i]
    return out


_KERNELS: dict[str, object] = {}


def _kernels() -> dict:
    """The fused per-pixel loops (numba, compiled once and cached on disk)."""
    if _KERNELS:
        return _KERNELS
    import numba as nb

    @nb.njit(cache=True, nogil=True)
    def add_layers(flat, idx, values, dw):
        # flat[idx] += Σ_k dw[k] · values[k]: a colour change's light on its pixels.
        for j in range(idx.size):
            p = idx[j]
            for c in range(3):
                s = 0.0
                for k in range(values.shape[0]):
                    s += dw[k, c] * values[k, j, c]
                flat[p, c] += s

    @nb.njit(cache=True, nogil=True)
    def encode(flat, idx, m, out, start, cut, bins):
        # out[idx] = encode_srgb8(m · flat[idx]) (every pixel where idx is empty and all is
        # asked for: see encode_pixels), each code encode_srgb8's exactly.
        n = idx.size if idx.size > 0 or flat.shape[0] == 0 else flat.shape[0]
        for j in range(n):
            p = idx[j] if idx.size > 0 else j
            r, g, b = flat[p, 0], flat[p, 1], flat[p, 2]
            for c in range(3):
                x = m[c, 0] * r + m[c, 1] * g + m[c, 2] * b
                if not x > 0.0:  # NaN too
                    x = 0.0
                elif x > 1.0:
                    x = 1.0
                i = int(x * bins)
                out[p, c] = start[i] + (1 if x >= cut[i] else 0)

    # Compiled now (or loaded from the disk cache) for the arrays they will see, writable and
    # read-only frames, so that no colour change waits for the compiler.
    flat, idx, out = np.zeros((1, 3)), np.zeros(1, np.int64), np.zeros((1, 3), np.uint8)
    add_layers(flat, idx, np.zeros((1, 1, 3), np.float32), np.zeros((1, 3)))
    start, cut = _encode_tables()
    frozen = flat.view()
    frozen.flags.writeable = False
    for f in (flat, frozen):
        encode(f, idx, np.eye(3), out, start, cut, float(_BINS))
    _KERNELS.update(add_layers=add_layers, encode=encode)
    return _KERNELS


def encode_pixels(flat: np.ndarray, idx, matrix, out: np.ndarray) -> None:
    """``out[idx] = encode_srgb8(flat[idx] @ matrix.T)`` in one pass over the pixels ``idx``
    (None: all; ``flat``: ``(N, 3)`` float64 linear light; ``out``: ``(N, 3)`` uint8, written
    in place; ``matrix``: 3×3, e.g. a display adaptation times the exposure headroom).  Each
    code is :func:`encode_srgb8`'s of ``m[c,0]·r + m[c,1]·g + m[c,2]·b``."""
    if idx is not None and len(idx) == 0:
        return
    start, cut = _encode_tables()
    idx = _NO_INDEX if idx is None else np.asarray(idx, dtype=np.int64)
    _kernels()["encode"](flat, idx, np.ascontiguousarray(matrix, dtype=np.float64), out, start,
                         cut, float(_BINS))


_NO_INDEX = np.zeros(0, dtype=np.int64)


# --- the renderer: a float framebuffer, linear light out --------------------------------------------


def _resolved_float_frame(fb_ms, fb, w: int, h: int) -> np.ndarray:
    """The multisampled float framebuffer ``fb_ms`` resolved into ``fb`` and read back as
    ``(h, w, 3)`` float32, top row first (the resolve averages light, not code values)."""
    from OpenGL.GL import (GL_COLOR_BUFFER_BIT, GL_DRAW_FRAMEBUFFER, GL_FLOAT, GL_NEAREST,
                           GL_READ_FRAMEBUFFER, GL_RGB, glBindFramebuffer, glBlitFramebuffer,
                           glReadPixels)

    glBindFramebuffer(GL_READ_FRAMEBUFFER, fb_ms)
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fb)
    glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST)
    glBindFramebuffer(GL_READ_FRAMEBUFFER, fb)
    data = glReadPixels(0, 0, w, h, GL_RGB, GL_FLOAT)
    return np.frombuffer(data, dtype=np.float32).reshape(h, w, 3)[::-1]


def _replace_texels(texture, data: np.ndarray) -> None:
    """Write ``data`` (``(H, W, 3)`` uint8, top row first) over an uploaded texture and rebuild its
    mip-maps (the texture's own :attr:`levels` where it has them: :func:`upload_levels`); the
    texture's context must be current."""
    from OpenGL.GL import GL_RGB, GL_UNSIGNED_BYTE, glBindTexture, glGenerateMipmap, glTexSubImage2D

    glBindTexture(texture.tex_type, texture._texid)
    flipped = np.ascontiguousarray(np.flip(data, axis=0))  # OpenGL's rows start at the bottom
    glTexSubImage2D(texture.tex_type, 0, 0, 0, data.shape[1], data.shape[0],
                    GL_RGB, GL_UNSIGNED_BYTE, flipped)
    if getattr(texture, "levels", None):
        upload_levels(texture)
    else:
        glGenerateMipmap(texture.tex_type)
    glBindTexture(texture.tex_type, 0)


def upload_levels(texture) -> None:
    """Write ``texture.levels`` (uint8 ``(H/2^k, W/2^k, 3)``, k = 1 … down to 1 × 1, top row
    first) as the bound texture's mip levels 1, 2, … in place of the ones the GPU made: the
    GPU's (Mesa's) mip-maps of an 8-bit texture round each 2 × 2 mean half up, level after
    level, so a dark colour's mean creeps up by about an eighth of a code per level (a region at
    code 5.5 sampled at level 3 showed as 6, 9 % too light); the given levels are block means of
    the unrounded texels, rounded once with a dither (:func:`~showroom.render.preview.
    materials.mip_levels`).  The texture's context must be current; it is left unbound."""
    from OpenGL.GL import GL_RGB, GL_UNSIGNED_BYTE, glBindTexture, glTexImage2D

    glBindTexture(texture.tex_type, texture._texid)
    for k, level in enumerate(texture.levels, start=1):
        flipped = np.ascontiguousarray(np.flip(level, axis=0))
        glTexImage2D(texture.tex_type, k, GL_RGB, level.shape[1], level.shape[0], 0, GL_RGB,
                     GL_UNSIGNED_BYTE, flipped)
    glBindTexture(texture.tex_type, 0)


@functools.lru_cache(maxsize=1)
def _linear_classes():
    """The exact mode's off-screen renderer with a float (RGBA32F) framebuffer and the shader's
    linear output (``showroom_linear_output``); frames come back as float32 linear light."""
    import pyrender
    from OpenGL.GL import GL_RGBA, GL_RGBA32F
    from pyrender.constants import RenderFlags

    shader_renderer, offscreen = showroom_classes()

    def as_float(fmt):
        return GL_RGBA32F if fmt == GL_RGBA else fmt

    class LinearRenderer(shader_renderer):
        # The clear colour in linear light is the pyrender scene's ``showroom_linear_bg`` (its
        # ``bg_color`` is encoded): a renderer that draws several previews' scenes keeps none.

        def _configure_main_framebuffer(self):
            with gl_calls_replaced(
                    glRenderbufferStorage=lambda single, target, fmt, w, h: single(
                        target, as_float(fmt), w, h),
                    glRenderbufferStorageMultisample=lambda multi, target, n, fmt, w, h: multi(
                        target, n, as_float(fmt), w, h)):
                super()._configure_main_framebuffer()

        def render(self, scene, flags, seg_node_map=None):
            linear_bg = getattr(scene, "showroom_linear_bg", None)
            if flags & RenderFlags.SEG or linear_bg is None:
                return super().render(scene, flags, seg_node_map)
            encoded = scene.bg_color
            scene.bg_color = linear_bg
            try:
                return super().render(scene, flags, seg_node_map)
            finally:
                scene.bg_color = encoded

        def _bind_and_draw_primitive(self, primitive, pose, program, flags):
            if not flags & self.plain_passes:
                program.set_uniform("showroom_linear_output", 1)
            super()._bind_and_draw_primitive(primitive, pose, program, flags)

        def _read_main_framebuffer(self, scene, flags):
            if flags & RenderFlags.DEPTH_ONLY:
                return super()._read_main_framebuffer(scene, flags)
            frame = _resolved_float_frame(self._main_fb_ms, self._main_fb, *self._main_fb_dims)
            if flags & RenderFlags.SEG:  # pyrender's segmentation colours are on 0–255
                frame = frame * np.float32(255.0)
            return frame, None

    class LinearOffscreenRenderer(offscreen):
        def _create(self):
            pyrender.OffscreenRenderer._create(self)  # the context, current
            unpack_rows_tightly()
            self._renderer = LinearRenderer(self.viewport_width, self.viewport_height,
                                            self.point_size)
            self._renderer.samples = self._samples

        def upload_texture(self, texture, data: np.ndarray) -> None:
            """Replace an uploaded texture's texels in place (same size and channels) and
            rebuild its mip-maps; one not yet uploaded takes ``data`` when first drawn."""
            texture.source = data
            if texture._texid is None:
                return
            self._platform.make_current()
            try:
                _replace_texels(texture, data)
            finally:
                self._platform.make_uncurrent()

    return LinearRenderer, LinearOffscreenRenderer


class PreviewContext:
    """One off-screen OpenGL context for previews drawn one after another: its renderer, with
    the shader programs it has compiled (llvmpipe compiles every program on a new context's
    first frame, which then costs about four later frames), and the maps that no light or dye
    changes (normal, metallic-roughness and occlusion maps: :meth:`map_texture`), uploaded once.

    A :class:`~showroom.render.preview.scene.Preview` makes its own unless it is given one
    (``Preview(..., context=...)``: of the same colour mode, size and multisampling); it closes
    only its own.  Whoever makes a shared one closes it (:meth:`close`, or ``with``).  Its
    previews take :attr:`lock` as theirs, so that one of them draws at a time."""

    def __init__(self, width: int, height: int, colour: str = "exact", samples: int = 4):
        self.width, self.height, self.colour = int(width), int(height), colour
        self.samples = int(samples) if colour == "exact" else 4  # pyrender's own: always 4
        self.lock = threading.RLock()  # the context is current in one thread at a time
        self.contexts_made = 0  # OpenGL contexts made (one, however many previews draw here)
        self._offscreen: Any = None
        self._maps: dict = {}
        # the texel density of each textured part's texture placement (footprint.py), by the
        # part's objects, the camera and the placement: the same under every light
        self.footprints: dict = {}

    def fits(self, width: int, height: int, colour: str, samples: int) -> bool:
        """Whether a preview of these settings can draw in this context."""
        return (int(width), int(height), colour) == (self.width, self.height, self.colour) \
            and (colour != "exact" or int(samples) == self.samples)

    @property
    def renderer(self):
        """The off-screen renderer, made on first use (None until then: :meth:`ensure`)."""
        return self._offscreen

    def ensure(self):
        """The off-screen renderer, its OpenGL context made now where there is none."""
        with self.lock:
            if self._offscreen is None:
                try:
                    if self.colour == "exact":
                        offscreen = _linear_classes()[1](self.width, self.height, self.samples)
                    else:
                        offscreen = showroom_classes()[1](self.width, self.height, 4,
                                                          patched=False)
                except ShowroomError:
                    raise
                except Exception as exc:  # noqa: BLE001 - EGL/GL failures come as many types
                    raise PreviewUnavailable(
                        f"no off-screen OpenGL context ({type(exc).__name__}: "
                        f"{first_line(exc)}); install Mesa's EGL (scripts/setup.sh) or set "
                        "PYOPENGL_PLATFORM") from None
                self._offscreen = offscreen
                self.contexts_made += 1
            return self._offscreen

    def map_texture(self, key, source: Callable[[], np.ndarray]):
        """The pyrender texture of an 8-bit RGB map that no light or dye changes, by ``key``
        (the map's file content, kind and level), made of ``source()`` once in this context:
        every preview drawn here, and every material of theirs, shares it, uploaded once."""
        with self.lock:
            tex = self._maps.get(key)
            if tex is None:
                tex = import_pyrender().Texture(source=source(), source_channels="RGB")
                self._maps[key] = tex
            return tex

    def close(self) -> None:
        """Delete the context and everything in it."""
        with self.lock:
            self._maps.clear()
            self.footprints.clear()
            if self._offscreen is not None:
                try:
                    self._offscreen.delete()
                finally:
                    self._offscreen = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --- the Preview's side ------------------------------------------------------------------------------


def layer_weights(albedo) -> np.ndarray:
    """``(len(LAYER_ALBEDOS), 3)``: the weights of the layer frames whose sum is the light at
    ``albedo`` (per channel: Lagrange's quadratic through the three nodes of its piece)."""
    nodes = np.asarray(LAYER_ALBEDOS)
    a = np.asarray(albedo, dtype=np.float64).reshape(3)
    w = np.zeros((len(nodes), 3))
    last = len(nodes) - 3
    for c in range(3):
        # The piece: nodes j, j + 1, j + 2 with j even, the one a[c] falls in (the last beyond).
        j = min(2 * ((int(np.searchsorted(nodes, a[c], side="right")) - 1) // 2), last)
        j = max(j, 0)
        x = nodes[j:j + 3]
        for k in range(3):
            others = [m for m in range(3) if m != k]
            w[j + k, c] = np.prod([(a[c] - x[m]) / (x[k] - x[m]) for m in others])
    return w


class _Layers:
    """One material's pixels and their light in the layer frames (module docstring), for the
    view they were rendered in."""

    def __init__(self, index: np.ndarray, values: np.ndarray):
        self.index = index    # flat pixel indices the material reaches
        self.values = values  # (len(LAYER_ALBEDOS), n, 3) float32: the frames there


class PreviewUpdates(PreviewState):
    """The frames and colour changes of :class:`~showroom.render.preview.scene.Preview`
    (module docstring): :meth:`render`, :meth:`linear`, :meth:`recolour`, :meth:`set_dye`,
    :meth:`set_albedo`, :meth:`dress`."""

    # -- the renderer and frames

    def _ensure_renderer(self):
        return self._context.ensure()

    def _gpu_frame(self) -> np.ndarray:
        """A new frame from the GPU: linear float64 in the exact mode, else pyrender's 8-bit
        frame (re-encoded to sRGB in the gamma mode)."""
        renderer = self._ensure_renderer()
        colour, _ = renderer.render(self._pscene, self._flags())
        if self.colour == "exact":
            return np.asarray(colour, dtype=np.float64)
        return GAMMA22_TO_SRGB[colour] if self.colour == "gamma" else np.array(colour)

    def render(self) -> np.ndarray:
        """One frame: ``(height, width, 3)`` uint8, sRGB-encoded (IEC 61966-2-1) in the
        ``exact`` and ``gamma`` modes, pyrender's 2.2-gamma code values in ``raw``.  In the
        exact mode the linear frame is kept (:meth:`linear`)."""
        with self._lock:
            frame = self._gpu_frame()
            if self.colour == "exact":
                self._linear = frame
                self._last = np.empty(frame.shape, dtype=np.uint8)
                encode_pixels(frame.reshape(-1, 3), None, self._unadapt,
                              self._last.reshape(-1, 3))
            else:
                self._last = frame
            self.last_changed = None
            return self._last.copy()

    def linear(self) -> np.ndarray:
        """The current frame in linear light, ``(height, width, 3)`` float64, unclipped, on the
        render's scale (exact mode only; a GPU frame is rendered where there is none)."""
        out = self.linear_view()
        out.flags.writeable = True
        return out

    def linear_view(self) -> np.ndarray:
        """:meth:`linear`, read-only (a new array: the frame is kept adapted, scene.py)."""
        if self.colour != "exact":
            raise InputError(f"linear frames are the exact colour mode's, not {self.colour!r}'s")
        with self._lock:
            if self._linear is None:
                self.render()
            assert self._linear is not None  # render() keeps the exact mode's linear frame
            # Kept in the adapted observer's space (scene.py): mapped back to the render's.
            view = self._linear @ self._unadapt.T
            view.flags.writeable = False
            return view

    def clipped_materials(self) -> list[str]:
        """The materials whose dye is outside sRGB under the reference light (clipped)."""
        return sorted(n for n, s in self._materials.items() if s.clipped)

    def frame(self) -> np.ndarray:
        """The current frame as :meth:`render` gives it, rendering one only where needed."""
        with self._lock:
            if self._last is None:
                return self.render()
            return self._last.copy()

    # -- colour changes

    def material_names(self) -> list[str]:
        return list(self._materials)

    def _state(self, material: str):
        if material not in self._materials:
            raise InputError(f"no material {material!r} in the preview; used: "
                             f"{', '.join(self._materials) or '(none)'}")
        return self._materials[material]

    def set_dye(self, material: str, dye) -> np.ndarray:
        """Recolour ``material`` with a dye :class:`~showroom.model.Spectrum` (its RGB
        albedo under the reference light becomes the base colour; in the exact mode a
        base-colour texture is mapped through the new dye and re-uploaded in place).  The next
        :meth:`render` shows it.  Returns the new albedo."""
        with self._lock:
            state = self._state(material)
            self._set_colour(state, dye)
            return state.albedo.copy()

    def set_albedo(self, material: str, rgb) -> None:
        """Set ``material``'s linear sRGB albedo directly (0–1 per channel)."""
        rgb = np.asarray(rgb, dtype=np.float64).reshape(-1)
        if rgb.shape != (3,) or not np.all(np.isfinite(rgb)) or np.any(rgb < 0):
            raise InputError(f"albedo must be three non-negative numbers, not {rgb.tolist()}")
        with self._lock:
            self._apply_albedo(self._state(material), rgb)

    def recolour(self, material: str, dye, sheen=_KEEP) -> np.ndarray:
        """``material`` recoloured to ``dye`` and the new frame (as :meth:`render` gives it),
        in image space where the colour enters as the module docstring says: a few
        milliseconds instead of a GPU frame, within one code value of it.  The first change
        of a material in a view renders its three layer frames; a change that needs a new
        frame renders one (:attr:`recolour_fell_back` says which happened).
        :attr:`last_changed` holds the flat pixel indices the change touched (None: all).
        ``sheen``: the material's new :class:`~showroom.model.Sheen` (or None), where the
        dye brings one (a tinted sheen, as the web showroom's picked parts have); a changed
        sheen takes a new frame."""
        with self._lock:
            state = self._state(material)
            rgb, clipped = albedo_rgb(dye, self.reference.spectrum, self.observer, self._white,
                                      self._adapt)
            self.recolour_fell_back = True
            new_sheen = sheen is not _KEEP and sheen != state.material.sheen
            if new_sheen:
                self._set_sheen(state, sheen)
            if new_sheen or not self._image_space(state, dye):
                self._set_colour(state, dye, (rgb, clipped))
                return self.render()
            layers = self._material_layers(state)
            old = state.albedo.copy()
            self._set_factor(state, rgb, clipped)
            self.recolour_fell_back = False
            idx = layers.index
            self.last_changed = idx
            linear, last = self._linear, self._last
            assert linear is not None and last is not None  # _image_space: the frames are there
            if idx.size:
                flat = linear.reshape(-1, 3)
                dw = layer_weights(rgb) - layer_weights(old)
                _kernels()["add_layers"](flat, idx, layers.values, dw)
                encode_pixels(flat, idx, self._unadapt, last.reshape(-1, 3))
            return last.copy()

    def dress(self, scene, objects) -> None:
        """Give ``objects`` (names) the materials they have in ``scene``, a scene of the same
        geometry and lights (another colourway of the product: its texture, dye and sheen):
        each new material is built as at construction (its textures read, mapped under the
        reference light and uploaded when next drawn) and set on the objects' primitives;
        nothing else is rebuilt (meshes, traced visibility, lights, the other materials, the
        OpenGL context).  The next :meth:`render` shows it."""
        with self._lock:
            self.scene = scene
            for name in objects:
                if name not in self._nodes:
                    raise InputError(f"no object {name!r}; objects: {', '.join(self._nodes)}")
                state = self._material_state(scene.object(name).material)
                for prim in self._nodes[name].mesh.primitives:
                    prim.material = state.pr_material
            self._ground_light()  # a new material takes the ground's bounce as the others have
            self._last = None
            self._linear = None
            self.last_changed = None

    def prepare_recolour(self, material: str) -> bool:
        """Render the current frame and ``material``'s layers now (where its changes can be
        made in image space), so that its first :meth:`recolour` is as fast as the rest.
        Returns whether they can."""
        with self._lock:
            state = self._state(material)
            if self._last is None:
                self.render()
            if not self._image_space(state, state.material.dye):
                return False
            self._material_layers(state)
            _kernels()
            return True

    def _set_sheen(self, state, sheen) -> None:
        """``state``'s sheen replaced (its uniforms; its layers, which hold the old one, go)."""
        m = replace(state.material, sheen=sheen)
        state.material = m
        uniforms = state.pr_material.showroom_uniforms
        if uniforms is not None:
            for key in ("sheen_colour", "sheen_weight", "sheen_roughness"):
                uniforms[key] = DEFAULT_UNIFORMS[key]
            uniforms.pop("sheen_E", None)
            if sheen is not None and m.kind != "diffuse" and sheen.strength > 0:
                uniforms.update(self._sheen_uniforms(m))
        self._layers.pop(state.name, None)
        self._last = None
        self._linear = None

    def _image_space(self, state, dye) -> bool:
        """Whether a change of ``state``'s colour can be made in image space (module
        docstring); the frame to change must exist."""
        m = state.material
        return (self.colour == "exact" and self._linear is not None
                and not (m.base_colour is not None and self._texture_follows_dye(state))
                and state.name != self._ground_material())

    def _texture_follows_dye(self, state) -> bool:
        return getattr(state, "texture_follows_dye", None) is not False

    def _ground_material(self) -> str | None:
        """The name of the ground's material in the current scene (its colour lights
        everything from below; the exact mode's), or None."""
        found = self._find_ground() if self.colour == "exact" else None
        return found[0].material if found is not None else None

    def _material_layers(self, state) -> _Layers:
        """``state``'s layers (module docstring), rendered on first use: a frame with the
        material's albedo at each of :data:`LAYER_ALBEDOS`, its own restored after."""
        layers = self._layers.get(state.name)
        if layers is not None:
            return layers
        albedo, clipped = state.albedo.copy(), state.clipped
        frames = []
        try:
            for a in LAYER_ALBEDOS:
                self._set_factor(state, np.full(3, a), clipped)
                frames.append(self._gpu_frame())
        finally:
            self._set_factor(state, albedo, clipped)
        flat = [f.reshape(-1, 3) for f in frames]
        reached = np.zeros(len(flat[0]), dtype=bool)
        for f in flat[1:]:
            reached |= np.any(f != flat[0], axis=1)
        idx = np.flatnonzero(reached).astype(np.int64)
        layers = _Layers(idx, np.stack([f[idx] for f in flat]).astype(np.float32))
        self._layers[state.name] = layers
        return layers

    def _set_colour(self, state, dye, albedo=None) -> None:
        """``state`` dyed ``dye``: its albedo, and in the exact mode its base-colour texture
        mapped through the dye (re-uploaded in place) and, for the ground, the light it
        reflects onto everything else."""
        rgb, clipped = albedo if albedo is not None else albedo_rgb(
            dye, self.reference.spectrum, self.observer, self._white, self._adapt)
        m = state.material
        if (self.colour == "exact" and m.base_colour is not None and dye is not None
                and self._texture_follows_dye(state) and state.pr_material.baseColorTexture
                is not None and getattr(state, "texture_dye", m.dye) is not dye):
            self._remap_texture(state, dye)
        self._apply_albedo(state, rgb, clipped)

    def _remap_texture(self, state, dye) -> None:
        """Map ``state``'s base-colour texture through ``dye`` (as at build) and replace the
        uploaded texels in place; nothing else is rebuilt."""
        tex, scale, _ = self._base_texture(replace(state.material, dye=dye))
        if tex is None:
            return
        old = state.pr_material.baseColorTexture
        data = np.asarray(tex.source, dtype=np.uint8)
        if old.source is not None and np.shape(old.source) == data.shape and \
                np.array_equal(old.source, data) and scale == state.texture_scale:
            state.texture_follows_dye = False  # no Mitsuba here: the texture keeps its texels
        elif self._context.renderer is not None and np.shape(old.source) == data.shape:
            old.levels = getattr(tex, "levels", ())
            self._context.renderer.upload_texture(old, data)
        else:
            old.levels = getattr(tex, "levels", ())
            old.source = data
        state.texture_scale = scale
        state.texture_dye = dye
        self._layers.pop(state.name, None)

    def _set_factor(self, state, rgb, clipped: bool) -> None:
        """The base-colour factor for albedo ``rgb``, keeping the current frame (the caller
        makes the frame follow)."""
        state.albedo = np.asarray(rgb, dtype=np.float64)
        state.clipped = clipped
        factor = state.albedo * state.texture_scale
        if self.colour == "gamma" and state.material.kind != "plastic":
            factor = factor / _PYRENDER_DIFFUSE
        state.pr_material.baseColorFactor = np.append(factor, 1.0)

    def _apply_albedo(self, state, rgb, clipped: bool = False) -> None:
        self._last = None  # the last frame no longer shows the scene
        self._linear = None
        self._set_factor(state, rgb, clipped)
        if self.colour == "exact" and state.name == self._ground_material() and \
                getattr(self, "_camera_node", None) is not None:
            # The ground's bounce lights every other surface: their layers change with it.
            self._ground_light()
            self._layers.clear()
