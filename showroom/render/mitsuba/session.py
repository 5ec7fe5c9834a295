"""One loaded Mitsuba scene re-dressed for every cell of a colourway × illuminant grid.

Loading a scene (``mi.load_dict``: meshes, BVH, every bitmap spectrally upsampled) and the first
``mi.render`` of it (Dr.Jit tracing and compiling the kernel) cost seconds that a grid of renders
of one product pays once per cell if each cell reloads.  :class:`MitsubaSession` keeps the loaded
scene and, for the next cell, compares that cell's scene dictionary (plain data from
:func:`~showroom.render.mitsuba.scene.translate_scene`) with the loaded one:

* a changed spectrum (``regular``/``irregular`` values of an emitter or a reflectance, a
  ``showroom_dye``'s values) is written into the loaded plugin through ``mi.traverse(scene)`` and
  ``params.update()``;
* a changed bitmap (a colourway's texture) is written as the *upsampled* data Mitsuba itself
  makes of it: a spectral variant stores a non-raw bitmap as Jakob & Hanika (2019) sigmoid
  coefficients, not RGB, so the new pixels go through a bitmap plugin of their own and its
  ``data`` is what the loaded texture receives (writing RGB into ``data`` would be read as
  coefficients: a wrong colour with no error).  Where the new bitmap differs from the loaded one
  in part of its texels (a colourway changes its region), only those texels' distinct colours
  are upsampled and scattered into a copy of the loaded data (the upsampling is texel by texel:
  the same coefficients).  The coefficients are kept per texture content, so a colourway is
  upsampled once whatever the number of lights;
* a changed camera or film (the film's wavelength importance channel follows the lights, and
  ``specfilm`` builds its sampling distribution when it is loaded) is a separately loaded sensor,
  passed to ``mi.render(scene, sensor=...)``, and kept per camera;
* anything else (another mesh, another BSDF type, a scalar parameter, a texture of another size)
  loads the scene afresh.

The kernel is the same for every cell (the parameters are arrays, not constants in the code), so
Dr.Jit compiles it once.  Every cell renders as an independent load of its own dictionary would,
with the same seed: ``tests/test_mitsuba_session.py`` checks the pixels equal.
"""

from __future__ import annotations

import hashlib
import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...kernels.distinct import distinct_rows
from ...lru import LruCache
from .render import load_dict_fresh
from .scene import load_mitsuba_scene

__all__ = ["MitsubaSession", "Prepared", "jit_timer"]

log = logging.getLogger("showroom.render")

_SPECTRA = ("regular", "irregular", "showroom_dye")
# Upsampled bitmap data of this process, by (variant, content): a colourway's texture is upsampled
# once for all its lights and for later sessions (a server's next job); 4 of the shoe's 2048²
# textures are 200 MB.
_UPSAMPLED = LruCache(4)


class _Structural(Exception):
    """The two scene dicts differ in more than parameters the loaded scene can take."""


@dataclass
class Prepared:
    """A scene ready to render: the loaded scene, the sensor for this cell, how it was made
    (``"loaded"`` or ``"updated"``), the parameters written and the seconds spent on spectral
    upsampling of changed bitmaps."""

    scene: object
    sensor: object
    how: str
    updated: list[str] = field(default_factory=list)
    upsample_s: float = 0.0


class jit_timer:
    """Seconds Dr.Jit spent compiling kernels (code generation and the LLVM/CUDA back-end, for
    kernels not found in its cache) inside the ``with`` block: ``compile_s``, ``kernels``
    launched and ``compiled``."""

    def __enter__(self):
        import drjit as dr

        self._dr = dr
        self._flag = dr.flag(dr.JitFlag.KernelHistory)
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        dr.kernel_history()  # drops what came before
        self.compile_s, self.kernels, self.compiled = 0.0, 0, 0
        return self

    def __exit__(self, *exc):
        dr = self._dr
        for k in dr.kernel_history():
            if k.get("type") != dr.KernelType.JIT:
                continue
            self.kernels += 1
            if not k.get("cache_hit", False):
                self.compiled += 1
                self.compile_s += (k.get("codegen_time", 0.0) + k.get("backend_time", 0.0)) / 1e3
        dr.set_flag(dr.JitFlag.KernelHistory, self._flag)
        return False


def _fingerprint(value, h) -> None:
    """Feed a plain-data scene (sub)dict into hash ``h`` (arrays by shape, type and bytes)."""
    if isinstance(value, dict):
        h.update(b"{")
        for k in sorted(value):
            h.update(str(k).encode())
            _fingerprint(value[k], h)
        h.update(b"}")
    elif isinstance(value, (list, tuple)):
        h.update(b"[")
        for v in value:
            _fingerprint(v, h)
        h.update(b"]")
    elif isinstance(value, np.ndarray):
        h.update(f"{value.dtype}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).reshape(-1).view(np.uint8))  # no copy of a 50-MB map
    else:
        h.update(repr(value).encode())


def _digest(value) -> str:
    # SHA-256 (FIPS 180-4): a 2048² float texture in 0.06 s here, where BLAKE2b took 0.11 s
    # (the processor's SHA extensions); the keys live in this process only
    h = hashlib.sha256()
    _fingerprint(value, h)
    return h.hexdigest()


def _diff(old, new, path: tuple, out: list) -> None:
    """Append ``(path, new value, new parent dict)`` for every leaf that differs; raise
    :class:`_Structural` where the shapes of the two dicts differ."""
    if old is new:
        return
    if isinstance(old, dict) and isinstance(new, dict):
        if old.keys() != new.keys() or old.get("type") != new.get("type"):
            raise _Structural(".".join(path) or "scene")
        for k in new:
            a, b = old[k], new[k]
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) \
                        or a.shape != b.shape or a.dtype != b.dtype:
                    raise _Structural(".".join(path + (k,)))
                if a is not b and not np.array_equal(a, b):
                    out.append((path + (k,), b, new))
            elif isinstance(a, dict) or isinstance(b, dict):
                _diff(a, b, path + (k,), out)
            elif type(a) is not type(b) or a != b:
                out.append((path + (k,), b, new))
        return
    raise _Structural(".".join(path) or "scene")


# Where Mitsuba's traversal names a nested plugin otherwise than the scene dict does:
# (plugin type, dict key) → the name in ``mi.traverse`` (src/bsdfs/normalmap.cpp, twosided.cpp).
_TRAVERSE_NAMES = {
    ("normalmap", "bsdf"): "nested_bsdf",
    ("bumpmap", "bsdf"): "nested_bsdf",
    ("mask", "bsdf"): "nested_bsdf",
    ("twosided", "bsdf"): "brdf_0",
}


def _param_key(root: dict, path: tuple) -> str:
    """The ``mi.traverse`` key of the dict entry at ``path``."""
    names: list[str] = []
    node = root
    for k in path:
        kind = node.get("type") if isinstance(node, dict) else None
        names.append(_TRAVERSE_NAMES.get((kind or "", k), k))
        node = node[k] if isinstance(node, dict) else None
    return ".".join(names)


def _values(text: str) -> np.ndarray:
    return np.array([float(s) for s in str(text).replace(",", " ").split()], dtype=np.float64)


class MitsubaSession:
    """Render many scene dicts of one structure with one load (module docstring).

    ``prepare(scene_dict, variant)`` returns a :class:`Prepared`; render it with
    :func:`~showroom.render.mitsuba.render.render_xyz` (``sensor=prepared.sensor``).  ``stats``
    counts loads, updates, parameters written and bitmaps upsampled.  A session holds one loaded
    scene; it is not thread-safe.
    """

    def __init__(self):
        self._scene = None
        self._variant = None
        self._rest: dict | None = None
        self._params = None
        self._sensors = LruCache(8)
        self.stats = {"loads": 0, "updates": 0, "parameters": 0, "upsampled": 0,
                      "upsample_reused": 0, "texels_upsampled": 0, "reload_reasons": []}

    # -- the public step --------------------------------------------------------------------

    def prepare(self, scene_dict: dict, variant: str) -> Prepared:
        """The loaded scene and sensor for ``scene_dict`` (a :func:`translate_scene` dict)."""
        camera = scene_dict.get("camera")
        rest = {k: v for k, v in scene_dict.items() if k != "camera"}
        if self._scene is not None and variant == self._variant and camera is not None:
            try:
                changes: list = []
                _diff(self._rest, rest, (), changes)
                writes = self._writes(rest, changes)
            except _Structural as exc:
                self.stats["reload_reasons"].append(str(exc))
                log.debug("scene reloaded: %s differs", exc)
            else:
                try:
                    return self._update(rest, camera, writes)
                except (RuntimeError, ValueError) as exc:  # a plugin refused the new values
                    self.stats["reload_reasons"].append(f"update failed: {exc}")
                    log.debug("scene reloaded: the update failed (%s)", exc)
        return self._load(scene_dict, rest, camera, variant)

    def close(self) -> None:
        """Drop the loaded scene and everything kept for it."""
        self._scene = self._rest = self._params = None
        self._sensors.clear()

    # -- loading and updating -----------------------------------------------------------------

    def _load(self, scene_dict, rest, camera, variant) -> Prepared:
        self.close()
        scene = load_mitsuba_scene(scene_dict, variant)
        self._scene, self._variant, self._rest = scene, variant, rest
        sensor = scene.sensors()[0]
        if camera is not None:
            self._sensors.put(_digest(camera), sensor)
        self.stats["loads"] += 1
        return Prepared(scene, sensor, "loaded")

    def _writes(self, root: dict, changes) -> list[tuple[str, str, object, Any]]:
        """``(parameter key, kind, new value, its dict)`` for each change, or raise
        :class:`_Structural` for one the loaded scene cannot take."""
        params = self._traversed()
        writes: list[tuple[str, str, object, Any]] = []
        for path, value, parent in changes:
            leaf = path[-1]
            if leaf == "values" and parent.get("type") in _SPECTRA:
                key = _param_key(root, path)
                new = _values(value)
                if key not in params or _width(params[key]) != new.size:
                    raise _Structural(key)
                writes.append((key, "values", new, parent))
            elif leaf == "bitmap" and parent.get("type") == "bitmap":
                key = _param_key(root, path[:-1]) + ".data"
                if key not in params:
                    raise _Structural(key)
                writes.append((key, "bitmap", value, (parent, _at(self._rest, path[:-1]))))
            else:
                raise _Structural(".".join(path))
        return writes

    def _update(self, rest, camera, writes) -> Prepared:
        import mitsuba as mi

        params = self._traversed()
        t_up = 0.0
        for key, kind, value, parent in writes:
            if kind == "values":
                params[key] = mi.Float(value)
            else:
                t = time.perf_counter()
                params[key] = self._upsampled_data(parent[0], parent[1], params[key])
                t_up += time.perf_counter() - t
        if writes:
            params.update()
        self._rest = rest
        self.stats["updates"] += 1
        self.stats["parameters"] += len(writes)
        return Prepared(self._scene, self._sensor(camera), "updated",
                        [w[0] for w in writes], t_up)

    def _traversed(self):
        if self._params is None:
            import mitsuba as mi

            self._params = mi.traverse(self._scene)
        return self._params

    def _sensor(self, camera: dict):
        """The sensor (camera, film, sampler) of ``camera``, loaded once and kept."""
        key = _digest(camera)
        sensor = self._sensors.get(key)
        if sensor is None:
            import mitsuba as mi

            sensor = self._sensors.put(key, load_dict_fresh(camera, mi))
        return sensor

    def _upsampled_data(self, bitmap_dict: dict, loaded: dict | None = None, data=None):
        """The ``data`` tensor Mitsuba makes of a bitmap dict (spectral upsampling of a non-raw
        one), computed once per content.  ``loaded`` (the bitmap dict the scene holds now) and
        ``data`` (its tensor): where the new bitmap differs from it in a few texels only (a
        colourway changes its region), only those are upsampled and written into a copy of
        ``data`` (:func:`_changed_texels`)."""
        plain = {k: v for k, v in bitmap_dict.items() if k != "to_uv"}
        key = (self._variant, _digest(plain))
        got = _UPSAMPLED.get(key)
        if got is not None:
            self.stats["upsample_reused"] += 1
            return got
        import mitsuba as mi

        changed = _changed_texels(loaded, plain) if data is not None else None
        got = None if changed is None else _patched(data, plain, changed, mi)
        if got is None:
            got = mi.traverse(load_dict_fresh(plain, mi))["data"]
        else:
            self.stats["texels_upsampled"] += int(changed.sum())  # type: ignore[union-attr]
        self.stats["upsampled"] += 1
        return _UPSAMPLED.put(key, got)


# A bitmap is upsampled texel by texel where fewer than this share of its texels changed.
_PATCH_SHARE = 0.75


def _changed_texels(loaded: dict | None, new: dict) -> np.ndarray | None:
    """The ``(H, W)`` texels where bitmap dict ``new`` differs from ``loaded`` (the same but for
    its pixels), or None where it differs otherwise or in most texels (upsampled whole)."""
    if not isinstance(loaded, dict):
        return None
    a, b = loaded.get("bitmap"), new.get("bitmap")
    if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) or a.shape != b.shape \
            or a.ndim != 3 or a.dtype != b.dtype:
        return None
    rest = [k for k in new if k not in ("bitmap", "to_uv")]
    if set(rest) != {k for k in loaded if k not in ("bitmap", "to_uv")} or any(
            isinstance(new[k], (dict, list, np.ndarray)) or new[k] != loaded[k] for k in rest):
        return None
    # texels whose bits differ in any channel (a superset of those whose values differ, -0 and
    # +0 apart; an unchanged texel's bits, and so its coefficients, are the same)
    if a.dtype.itemsize == 4:
        ne = np.ascontiguousarray(a).view(np.uint32) != np.ascontiguousarray(b).view(np.uint32)
        changed = ne[..., 0].copy()
        for c in range(1, ne.shape[-1]):
            changed |= ne[..., c]
    else:
        changed = np.any(a != b, axis=-1)
    return changed if changed.sum() <= _PATCH_SHARE * changed.size else None


def _patched(data, plain: dict, changed: np.ndarray, mi):
    """``data`` (the loaded bitmap's tensor, ``(H, W, C)``) with the texels ``changed``
    upsampled from ``plain``'s pixels: Mitsuba's spectral upsampling of a bitmap (Jakob &
    Hanika 2019 coefficients, src/textures/bitmap.cpp) is texel by texel, so a bitmap of the
    changed texels' distinct colours alone (:func:`~showroom.kernels.distinct.distinct_rows`: a
    recoloured region of 8-bit codes has a few thousand among a million texels) gives the same
    coefficients for them.  That bitmap is two rows (Mitsuba doubles a side of one texel),
    padded with copies of the last colour; the coefficients are spread back to the texels and
    scattered into a copy of ``data`` (Dr.Jit copies a scatter's target that is shared)."""
    import drjit as dr

    if tuple(data.shape[:2]) != changed.shape:  # not the layout expected: upsampled whole
        return None
    texels = np.ascontiguousarray(np.asarray(plain["bitmap"], np.float32)[changed])
    c = int(data.shape[2]) if len(data.shape) == 3 else 0
    if not len(texels):
        return data
    colours, inverse = distinct_rows(texels)  # each colour upsampled once
    n = len(colours)
    half = max(2, -(-n // 2))
    rows = np.empty((2 * half, texels.shape[-1]), np.float32)
    rows[:n], rows[n:] = colours, colours[-1]
    part = mi.traverse(load_dict_fresh({**plain, "bitmap": rows.reshape(2, half, -1)},
                                       mi))["data"]
    if tuple(part.shape) != (2, half, c):
        return None
    texel = mi.UInt32(np.flatnonzero(changed).astype(np.uint32))
    colour = mi.UInt32(inverse.astype(np.uint32))
    target = type(data.array)(data.array)
    for k in range(c):  # each texel's coefficients from its colour's, channel by channel
        dr.scatter(target, dr.gather(type(part.array), part.array, colour * c + k),
                   texel * c + k)
    return type(data)(target, tuple(data.shape))


def _at(root: dict | None, path: tuple):
    """The entry of nested dict ``root`` at ``path`` (None where there is none)."""
    node = root
    for k in path:
        if not isinstance(node, dict) or k not in node:
            return None
        node = node[k]
    return node


def forget_upsampled() -> None:
    """Drop the kept upsampled textures of every session (a benchmark's cold start)."""
    _UPSAMPLED.clear()


def _width(value) -> int:
    import drjit as dr

    return int(dr.width(value))
