"""Render a Mitsuba 3 scene dictionary to CIE XYZ, and write EXR (linear XYZ) and sRGB PNG: owns
the XYZ film, the reflectance-factor scale, loading a dict with fresh bitmaps and the render passes.

Film and observer.  The default film is ``specfilm`` with three channels, colour-science's 1 nm
CIE 1931 2° (or CIE 1964 10°) colour-matching functions divided by ``∫ȳ dλ``, so a unit spectrum
has Y = 1: either observer, and the wavelengths can be importance-sampled by the scene's
illuminant (:func:`xyz_film_dict`).  ``hdrfilm`` with ``pixel_format="xyz"`` is the alternative:
it integrates Mitsuba's own CIE 1931 2° tables (5 nm, linearly interpolated, normalised by
``∫ȳ dλ``: include/mitsuba/core/spectrum.h), accumulating Rec. 709 RGB and converting back; only
the 2° observer, and about twice specfilm's systematic error under FL11.

Scale.  :func:`render_xyz` returns ``XYZ_SCALE·(film XYZ)`` with ``XYZ_SCALE = π``: the
reflectance-factor scale, on which a perfect white Lambertian patch under an irradiance whose
luminance weight ``∫E ȳ dλ / ∫ȳ dλ`` is 1 comes out at Y = 1 (its radiance is E/π), the scale of
:func:`showroom.colour.spectral.reflectance_to_XYZ` (white Y = 1).  colour-science's illuminants are
relative; :func:`showroom.render.mitsuba.spectra.illuminant_dict` fixes their luminance weight to
``intensity``, so: a directional light of ``irradiance=illuminant_dict(name, E)`` gives a white
patch facing it Y = E; a constant environment of ``radiance=illuminant_dict(name, E/π)`` gives every
white patch Y = E (:func:`constant_environment_dict`); an emitter seen directly, of radiance Y = L,
renders at π·L.

Sampling.  Use a stratified sampler (``multijitter``): spectral noise comes mostly from the
wavelength dimension, which it stratifies within each pixel (measured on the patch check: about
10× less ΔE00 than ``independent`` at the same spp).  A fixed seed gives the same image; long renders
run in passes (each its own seed derived from ``seed``), summed with their sample counts as
weights, with a tqdm bar on stderr.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from pathlib import Path

import numpy as np

from ...colour.cie import OBSERVER_2, observer_name
from ...colour.encoding import srgb_encode
from ...colour.science import colour_science
from ...colour.spaces import XYZ_to_linear_srgb
from ...errors import InputError
from ...io.images import write_image, write_planes
from .spectra import (
    MITSUBA_RANGE,
    emitter_samples,
    extend_to_range,
    illuminant_dict,
    spectrum_dict,
    trapezoid,
)
from .variants import ensure_variant

__all__ = [
    "XYZ_SCALE",
    "FILMS",
    "xyz_film_dict",
    "constant_environment_dict",
    "look_at",
    "load_scene",
    "load_dict_fresh",
    "render_xyz",
    "half_counts",
    "xyz_to_outputs",
]

log = logging.getLogger("showroom.render")

# Reflectance-factor scale: white Lambertian under unit irradiance → Y = 1 (radiance E/π).
XYZ_SCALE = math.pi
FILMS = ("hdrfilm", "specfilm")
_PASS_SAMPLES = 1 << 23  # samples per render pass (pixels × spp): a few seconds on LLVM here


def _mi():
    import mitsuba as mi

    return mi


def _cmfs(observer):
    colour = colour_science()
    return colour.MSDS_CMFS[observer_name(observer)]


def xyz_film_dict(
    width: int,
    height: int,
    *,
    film: str = "specfilm",
    observer: str | int = 2,
    rfilter: str = "gaussian",
    importance=None,
) -> dict:
    """A film that records CIE XYZ (see the module docstring).

    ``film="specfilm"`` (default) integrates colour-science's 1 nm colour-matching functions of
    either observer, normalised so that a unit spectrum has Y = 1; ``importance`` (an illuminant
    name or SPD, for a scene lit by that one kind of light) adds a channel that steers the
    wavelength samples towards the light's power (FL11's lines: about 3× less spectral noise).
    ``film="hdrfilm"`` uses Mitsuba's own 5 nm CIE 1931 2° tables (2° only; its systematic error
    under FL11 is twice specfilm's, see :func:`~showroom.render.mitsuba.patches.patch_check`).
    ``rfilter`` is a Mitsuba reconstruction filter (``box`` for colorimetric patches, ``gaussian`` for pictures).
    """
    if int(width) < 1 or int(height) < 1:
        raise InputError(f"image size must be positive, got {width}x{height}")
    obs = observer_name(observer)
    base = {"width": int(width), "height": int(height), "rfilter": {"type": rfilter}}
    if film == "hdrfilm":
        if obs != OBSERVER_2:
            raise InputError(
                "hdrfilm's XYZ is the CIE 1931 2° observer; use film='specfilm' for the 10° one"
            )
        if importance is not None:
            raise InputError("wavelength importance sampling needs film='specfilm'")
        return {"type": "hdrfilm", "pixel_format": "xyz", "component_format": "float32", **base}
    if film == "specfilm":
        cmfs = _cmfs(obs)
        w, v = cmfs.wavelengths, cmfs.values
        lo, hi = MITSUBA_RANGE
        keep = (w >= lo) & (w <= hi)
        w, v = w[keep], np.clip(v[keep], 0.0, None)
        norm = float(trapezoid(v[:, 1], w))
        # Channels are named so that Mitsuba's alphabetical order is X, Y, Z.
        channels = {
            name: spectrum_dict(w, v[:, k], what=f"{obs} {name}", scale=1.0 / norm)
            for k, name in enumerate("XYZ")
        }
        if importance is not None:
            channels["zimportance"] = _importance_channel(w, v.sum(axis=1) / norm, importance)
        return {"type": "specfilm", "component_format": "float32", **base, **channels}
    raise InputError(f"unknown film {film!r}; choose one of: {', '.join(FILMS)}")


# Share of the wavelength samples drawn from illuminant × CMF rather than from the CMFs alone.
_IMPORTANCE_SHARE = 0.9


def _importance_channel(w, cmf_sum, illuminant) -> dict:
    """An extra specfilm channel ∝ S(λ)·(x̄+ȳ+z̄): specfilm samples wavelengths in proportion to
    the sum of its channels, so this one steers the samples to where the light is (a spiky FL11
    line gets its share), with the CMF channels as a defensive 10 % mixture."""
    sw, sv = extend_to_range(*emitter_samples(illuminant))
    grid = np.union1d(w, sw)
    c = np.interp(grid, w, cmf_sum)
    prod = np.interp(grid, sw, sv) * c
    ratio = _IMPORTANCE_SHARE / (1 - _IMPORTANCE_SHARE)
    prod *= ratio * trapezoid(c, grid) / trapezoid(prod, grid)
    return spectrum_dict(grid, prod, what="importance channel")


def constant_environment_dict(illuminant="D65", irradiance: float = 1.0, observer=2) -> dict:
    """A constant environment emitter whose irradiance on any surface has luminance weight
    ``irradiance`` (uniform radiance L from every direction gives E = π·L)."""
    return {
        "type": "constant",
        "radiance": illuminant_dict(illuminant, irradiance / math.pi, observer),
    }


def look_at(origin, target, up) -> np.ndarray:
    """A camera-to-world matrix ``(4, 4)`` looking from ``origin`` at ``target`` (Mitsuba's
    ``Transform4f.look_at`` convention: +z forward, +y up, +x left)."""
    o, t, u = (np.asarray(a, dtype=np.float64) for a in (origin, target, up))
    d = t - o
    d /= np.linalg.norm(d)
    left = np.cross(u, d)
    if np.linalg.norm(left) < 1e-12:
        raise InputError("camera 'up' is parallel to the viewing direction")
    left /= np.linalg.norm(left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = left, np.cross(d, left), d, o
    return m


def _fresh(value, key=None):
    """A deep copy of a scene dict ready for ``mi.load_dict``: every bitmap a new ``mi.Bitmap``
    (a spectral variant rewrites a ``mi.Bitmap`` passed in a dict in place: docs/architecture.md §Rendering), ``to_world``
    matrices given as ``(4, 4)`` arrays made Mitsuba transforms of the current variant."""
    mi = _mi()
    if key == "to_world" and isinstance(value, np.ndarray):
        return mi.ScalarTransform4f(np.asarray(value, dtype=np.float64))
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if key == "bitmap" and isinstance(item, np.ndarray):
                arr = np.ascontiguousarray(item, dtype=np.float32)
                # nanobind takes writable arrays only (a kept, read-only map is copied)
                out[key] = mi.Bitmap(arr if arr.flags.writeable else arr.copy())
            elif isinstance(item, mi.Bitmap):
                out[key] = mi.Bitmap(item)
            elif key == "to_world":
                out[key] = _fresh(item, key)
            else:
                out[key] = _fresh(item)
        return out
    if isinstance(value, (list, tuple)):
        return type(value)(_fresh(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.copy()
    return value  # numbers, strings and Mitsuba objects (transforms, loaded plugins) as they are


def load_dict_fresh(plain: dict, mi=None):
    """``mi.load_dict`` of a plain-data dict (a scene, or one plugin: a sensor, a bitmap) with
    its bitmaps and transforms made fresh (:func:`_fresh`), in the current variant."""
    mi = mi or _mi()
    return mi.load_dict(_fresh(plain))


def load_scene(scene_dict: dict, variant: str | None = None):
    """Load a scene dict in ``variant`` (default: the current spectral variant, else the automatic
    choice of :func:`~showroom.render.mitsuba.variants.select_variant`); bitmaps are made fresh for
    this load."""
    ensure_variant(variant)
    mi = _mi()
    try:
        return mi.load_dict(_fresh(scene_dict))
    except RuntimeError as exc:
        msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else repr(exc)
        raise InputError(f"Mitsuba could not load the scene: {msg}") from None


def _pass_seed(seed: int, k: int) -> int:
    # Distinct, reproducible 32-bit seeds for the passes of one render.
    return int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, k]).generate_state(1)[0])


def _film_kind(sensor) -> str:
    text = str(sensor.film())
    if text.startswith("SpecFilm"):
        return "specfilm"
    if "pixel_format = xyz" in text.lower():
        return "hdrfilm"
    raise ValueError("render_xyz needs an XYZ film: use xyz_film_dict() in the scene's sensor")


def render_xyz(
    scene,
    spp: int,
    seed: int = 0,
    progress: bool = True,
    *,
    scale: float = XYZ_SCALE,
    variant: str | None = None,
    pass_samples: int = _PASS_SAMPLES,
    sensor=None,
    halves: list | None = None,
) -> np.ndarray:
    """Render ``scene`` (a dict, or a scene from :func:`load_scene`) → ``(H, W, 3)`` float32 XYZ
    on the reflectance-factor scale (module docstring).

    ``spp`` samples per pixel, split into passes of about ``pass_samples`` samples each when the
    image is large; ``progress`` shows a tqdm bar on stderr for more than one pass; ``sensor`` a
    sensor loaded apart from the scene (:class:`~showroom.render.mitsuba.session.MitsubaSession`:
    one scene, a film per light), else the scene's first.

    ``halves``: a list that receives the picture's two halves, ``(xyz, samples)`` each: the
    samples are taken in two groups of passes with their own seeds (:func:`half_counts`), the
    picture is their sample-weighted mean, and the halves' difference is the render's own
    Monte-Carlo noise (:func:`showroom.validate.crossval_product.noise_floor_of_halves`) at no
    cost beyond the picture's samples.
    """
    spp = int(spp)
    if spp < 1:
        raise InputError(f"samples per pixel must be at least 1, got {spp}")
    if isinstance(scene, dict):
        scene = load_scene(scene, variant)
    mi = _mi()
    sensor = scene.sensors()[0] if sensor is None else sensor
    kind = _film_kind(sensor)
    w, h = (int(x) for x in sensor.film().crop_size())
    per_pass = max(1, min(spp, int(pass_samples) // max(1, w * h)))
    # Near-equal passes (at most two sizes, so the JIT compiles at most two kernels).
    n_pass = -(-spp // per_pass)
    if halves is not None:
        if spp < 2:
            raise InputError("a render in two halves needs at least 2 samples per pixel")
        groups = half_counts(spp, per_pass)
        counts = [*groups[0], *groups[1]]
    else:
        counts = [spp // n_pass + (1 if k < spp % n_pass else 0) for k in range(n_pass)]
    half_at = len(groups[0]) if halves is not None else None
    half = np.zeros((h, w, 3), dtype=np.float64)
    half_done = 0
    bar = None
    if progress and len(counts) > 1:
        from tqdm import tqdm

        bar = tqdm(total=spp, desc="render", unit="spp", file=sys.stderr, leave=False)
    total = np.zeros((h, w, 3), dtype=np.float64)
    done = 0
    t0 = time.perf_counter()
    try:
        for k, n in enumerate(counts):
            if k == half_at:  # the first group of passes done: the first half
                half, half_done = total.copy(), done
            n = _sampler_count(sensor, n)
            img = mi.render(scene, sensor=sensor, spp=n,
                            seed=_pass_seed(seed, k) if len(counts) > 1 else seed)
            total += np.asarray(img, dtype=np.float64)[..., :3] * n
            done += n
            if bar is not None:
                bar.update(n)
    finally:
        if bar is not None:
            bar.close()
    log.info("rendered %dx%d at %d spp (%s) in %.2f s", w, h, done, kind,
             time.perf_counter() - t0)
    if halves is not None:
        rest = done - half_done
        halves[:] = [((half * (float(scale) / half_done)).astype(np.float32), half_done),
                     (((total - half) * (float(scale) / rest)).astype(np.float32), rest)]
    return (total * (float(scale) / done)).astype(np.float32)


def _exact(n: int) -> bool:
    """Whether the multijitter sampler takes ``n`` samples as asked (``n`` = r × c strata,
    r = ⌊√n⌋: :func:`~showroom.render.mitsuba.scene.multijitter_count`)."""
    return n % math.isqrt(n) == 0


def half_counts(spp: int, per_pass: int | None = None) -> tuple[list[int], list[int]]:
    """The passes of a render in two halves (:func:`render_xyz`'s ``halves``): two groups of
    sample counts that add up to ``spp``, as near equal as lets the multijitter sampler take
    each count as asked (16 → 8 + 8, 64 → 16 + 48, 36 → 16 + 20), each group split into passes
    of at most ``per_pass`` samples."""
    spp = int(spp)
    first = spp // 2
    for a in range(spp // 2, max(spp // 4, 1) - 1, -1):
        if _exact(a) and _exact(spp - a):
            first = a
            break
    per = max(1, int(per_pass or spp))

    def split(n: int) -> list[int]:
        k = -(-n // per)
        return [n // k + (1 if i < n % k else 0) for i in range(k)]

    return split(first), split(spp - first)


def _sampler_count(sensor, n: int) -> int:
    """The sample count the sensor's sampler really takes for ``n`` (stratified samplers round
    to a product of strata: multijitter 128 → 132), so that passes are weighted right."""
    sampler = sensor.sampler()
    if sampler.sample_count() != n:
        sampler.set_sample_count(n)
    return int(sampler.sample_count())


def xyz_to_outputs(
    xyz,
    exr_path: str | Path | None = None,
    png_path: str | Path | None = None,
    *,
    illuminant_xy=None,
    exposure: float = 1.0,
    bit_depth: str = "uint8",
) -> dict:
    """Write an XYZ image: EXR (linear XYZ, float32, channels X, Y, Z) and/or a display PNG.

    The PNG is ``exposure``·XYZ → linear sRGB (IEC 61966-2-1; CAT02-adapted to D65 from
    ``illuminant_xy`` when given, i.e. shown as an observer adapted to the scene light sees it;
    unadapted otherwise) → sRGB encoding, clipped to 0–1, deflated for speed
    (:data:`~showroom.io.images.QUICK_PNG`).  Both files are written atomically.
    Returns ``{"exr": path, "png": path, "png_clipped": pixels clipped}``.
    """
    xyz = np.asarray(xyz)
    if xyz.ndim != 3 or xyz.shape[-1] != 3:
        raise ValueError("xyz must be (H, W, 3)!")
    if not np.all(np.isfinite(xyz)):
        raise InputError("the rendered XYZ image contains NaN or infinite values")
    out: dict = {"exr": None, "png": None, "png_clipped": 0}
    if exr_path is not None:
        _write_xyz_exr(exr_path, xyz)
        out["exr"] = str(exr_path)
    if png_path is not None:
        rgb = XYZ_to_linear_srgb(xyz.astype(np.float64) * float(exposure), illuminant_xy)
        enc = srgb_encode(np.clip(rgb, 0.0, 1.0))
        tol = 1e-4  # the tabulated XYZ→sRGB matrix inverts the forward one only to ~5e-5
        clipped = int(np.count_nonzero(((rgb < -tol) | (rgb > 1 + tol)).any(axis=-1)))
        write_image(png_path, enc, bit_depth=bit_depth, encoding="srgb", quick=True)
        out["png"], out["png_clipped"] = str(png_path), clipped
    return out


def _write_xyz_exr(path, xyz: np.ndarray) -> None:
    # write_image labels its colour channels R, G, B as linear Rec. 709, which XYZ is not: the
    # channels are named X, Y, Z and the OpenEXR chromaticities of the XYZ "primaries" are set
    # (OpenEXR technical introduction, "CIE XYZ colour").  Stored uncompressed: a render's
    # float32 noise does not deflate (ZIP kept 98 % of a 192² render's bytes at 3x the time of
    # writing them as they are, 9.8 against 3.0 ms).
    write_planes(path, xyz.astype(np.float32), ("X", "Y", "Z"), "float", {
        "Compression": "none",
        "chromaticities": ("float[8]", (1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1 / 3, 1 / 3)),
        "showroom:encoding": "xyz",
        "oiio:ColorSpace": "CIE-XYZ",
    })
