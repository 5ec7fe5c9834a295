"""Procedural woven fabrics: weave matrices, height/normal/α/β maps and dyed swatches.

A weave is a binary interlacing matrix ``M[i, j]`` (row ``i`` a weft pick, column ``j`` a warp
end, ``1`` = warp over weft), repeated over the cloth.  From it :func:`weave_maps` builds the
surface of a cloth of round yarns: each yarn has a cylindrical (elliptical) cross-section and
undulates over and under the crossing yarns by a cosine profile between crossing centres; the
visible surface is the higher of the two yarn systems, and where neither covers the cell (the
interstices) the backing shows.  Seeded irregularity (yarn width, lateral wander and brightness
along each yarn), fibre streaks along the twist and the twist's helical ridges make it look like a
fabric scan.

Every map is periodic: the image holds a whole number of weave repeats and all noise is made by
FFT filtering (periodic by construction), so a map tiles seamlessly as a texture in a 3-D scene.

Scales (what each map means):

* ``height`` — ``(H, W)`` in [0, 1], 0 the interstice floor, 1 the highest yarn crest.
* ``normal`` — ``(H, W, 3)`` unit tangent-space normals from the height by central differences
  (periodic), in the OpenGL/glTF convention (+X right, +Y up the image, +Z out of the cloth);
  ``normal_strength`` is the relief of the full height range in pixels.
* ``alpha`` — ``(H, W)``, the body coefficient α of the dichromatic model, equation (6.10)
  ``V = α·V_B + β·V_S``: it multiplies the dye's *linear* colour.  Scaled to mean 1 (docs/architecture.md §Shading:
  ``α = Y/mean(Y)`` for a matte scan), so a swatch's mean linear colour is the dye's colour, as a
  large-aperture spectrophotometer would read it; its maximum stays below :data:`ALPHA_PNG_SCALE`.
* ``beta`` — ``(H, W)`` in [0, 1], a sheen coefficient β (yarn crests, stronger on long floats).

All functions are pure numpy and vectorised; the random numbers come from
``numpy.random.Generator(PCG64(seed))`` so the same seed gives the same maps on every platform.

The weave matrices are in :mod:`~showroom.assets.weave_patterns`, the maps in
:mod:`~showroom.assets.weave_surface`; this module holds the swatches and the asset files and
re-exports every name.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..colour.encoding import srgb_encode
from ..errors import InputError
from ..io.images import write_image
from ..io.jsonio import write_json
from ..io.targets import parse_target
from ..shading import LOG_FLOOR, Y_LINEAR_SRGB, relative_luminance, synthesise
from ..version import __version__
from .weave_patterns import WEAVES, parse_pattern
from .weave_surface import ALPHA_PNG_SCALE, WeaveMaps, weave_maps

__all__ = ["render_swatch", "COLOURWAYS", "generate_assets"]

# Textile colourways as CIELAB targets, D65 and the CIE 1964 10° observer (the textile default).
COLOURWAYS = {
    "indigo": "lab:32,4,-32",
    "madder": "lab:40,52,30",
    "ochre": "lab:66,10,55",
    "sage": "lab:58,-16,12",
}


# --- swatches ----------------------------------------------------------------------------------


def render_swatch(
    maps: WeaveMaps,
    dye_linear_rgb,
    *,
    interreflection: float = 0.25,
    sheen: float = 0.0,
    illuminant_linear_rgb=(1.0, 1.0, 1.0),
    weft_dye_linear_rgb=None,
) -> np.ndarray:
    """A dyed swatch ``(H, W, 3)``, sRGB-encoded float in [0, 1].

    The body term is equation (6.10) with ``V_B`` the dye (linear sRGB, ``(3,)``):
    ``α·V_B`` (:func:`showroom.shading.synthesise`).  With ``interreflection = κ > 0`` a pixel's
    colour is ``V_n = g·D_n^m`` (the model of :mod:`showroom.shading`'s interreflection
    functions), ``m = 1 + κ·(1 − α)`` where ``α < 1``: light leaving a crevice has met the dye
    more than once (``m`` is the mean number of dye interactions), so it is more saturated; ``g``
    keeps the luminance at ``α·Y(D)``, so only the chromaticity changes, and the result is scaled
    per channel so that its mean stays ``mean(α)·D`` (the dye is the cloth's measured colour, as
    in :func:`showroom.texture.mapping.map_interreflection`).  ``sheen`` scales ``β·V_S`` (0: a
    matte scan under diffuse light, docs/architecture.md §Shading).  ``weft_dye_linear_rgb`` dyes the weft
    differently (yarn-dyed cloth).  The result is clipped to [0, 1] before encoding.
    """
    def checked(value) -> np.ndarray:
        d = np.asarray(value, dtype=np.float64)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.any(d < 0):
            raise InputError("a dye must be three non-negative linear sRGB values")
        return d

    alpha = maps.alpha.reshape(-1)
    if weft_dye_linear_rgb is None:
        parts = [(checked(dye_linear_rgb), slice(None))]
    else:
        weft = maps.layer.reshape(-1) == 2
        parts = [(checked(dye_linear_rgb), ~weft), (checked(weft_dye_linear_rgb), weft)]
    out: np.ndarray = np.empty((alpha.size, 3))
    for d, sel in parts:
        a = alpha[sel]
        if interreflection > 0 and relative_luminance(d) > 0 and a.size:
            # V_n = g·D_n^m (as interreflection_synthesise), written out to take D^m only once.
            m = 1.0 + interreflection * np.clip(1.0 - a, 0.0, 1.0)
            powered = np.exp(m[:, None] * np.log(np.maximum(d, LOG_FLOOR)))
            g = a * (relative_luminance(d) / (powered @ Y_LINEAR_SRGB))  # luminance α·Y(D)
            # The dye is the cloth's measured (mean) colour: keep the mean, move the chromaticity.
            powered *= (a.mean() * d) / ((g @ powered) / a.size)
            powered *= g[:, None]
            out[sel] = powered
        else:
            out[sel] = synthesise(a, d)  # (6.10) with β = 0
    out = out.reshape(maps.alpha.shape + (3,))
    if sheen:
        out = out + synthesise(sheen * maps.beta, np.asarray(illuminant_linear_rgb, float))
    return srgb_encode(np.clip(out, 0.0, 1.0, out=out))


# --- files -------------------------------------------------------------------------------------


def pattern_stem(pattern: str) -> str:
    """File-name stem: the weave's name, with its parameters where they are not the default."""
    spec, numbers, canonical = parse_pattern(pattern)
    if canonical.partition(":")[2] == spec.default:
        return spec.name
    return canonical.replace(":", "-").replace("/", "-")


def _grey3(a: np.ndarray) -> np.ndarray:
    # read_image/write_image work on RGB; grey data maps are stored as three equal channels.
    return np.repeat(a[..., None], 3, axis=-1)


def _dyes(colourways: dict[str, str]) -> dict:
    """Each colourway's target and its linear sRGB dye, clipped into [0, 1]; names checked."""
    for cw in colourways:
        if not cw or not all(ch.isalnum() or ch in "-_" for ch in cw):
            raise InputError(f"colourway name {cw!r}: use letters, digits, '-' and '_'")
    dyes = {}
    for cw, text in colourways.items():
        target = parse_target(text)
        dyes[cw] = (target, np.clip(target.linear_srgb(), 0.0, 1.0))
    return dyes


def _map_notes(kappa: float) -> dict[str, str]:
    """What each file of a weave holds (the manifest's ``maps``)."""
    return {
        "height": "16-bit grey (3 equal channels): height in [0, 1], 1 = highest crest",
        "normal": "8-bit tangent-space normal, n*0.5+0.5, +X right, +Y up, +Z out (glTF)",
        "alpha": f"16-bit grey: dichromatic body coefficient alpha / {ALPHA_PNG_SCALE} "
                 "(alpha multiplies the dye's linear colour; mean(alpha) = 1)",
        "beta": "16-bit grey: sheen coefficient beta in [0, 1]",
        "swatch": f"8-bit sRGB: alpha x dye, interreflection {kappa}, mean kept, no sheen",
    }


def _weave_record(maps: WeaveMaps, files: dict) -> dict:
    """The manifest's entry of one weave."""
    return {
        "pattern": maps.pattern,
        "matrix": maps.matrix.tolist(),
        "repeats": list(maps.repeats),
        "yarn_pitch_px": [round(p, 6) for p in maps.pitch],
        "normal_strength_px": round(maps.normal_strength, 6),
        "alpha_mean": round(float(maps.alpha.mean()), 6),
        "alpha_max": round(float(maps.alpha.max()), 6),
        "params": maps.params,
        "files": files,
    }


def generate_assets(
    folder,
    size: int = 512,
    seed: int = 0,
    *,
    weaves=None,
    colourways: dict[str, str] | None = None,
    yarn_px: float = 12.0,
    interreflection: float = 0.25,
    progress: Callable | None = None,
) -> list[Path]:
    """Write every weave's maps and dyed swatches into ``folder``; returns the paths written.

    Per weave ``NAME``: ``NAME_height.png`` (16-bit, height in [0, 1]), ``NAME_normal.png`` (8-bit,
    ``n·0.5 + 0.5``, OpenGL/glTF convention), ``NAME_alpha.png`` (16-bit, ``α/ALPHA_PNG_SCALE``),
    ``NAME_beta.png`` (16-bit, β in [0, 1]) and ``NAME_COLOURWAY.png`` (8-bit sRGB swatches); then
    ``manifest.json``.  ``NAME`` is the weave's name, with its parameters for a non-default one
    (``twill-3-1``).  Grey maps are stored as three equal channels (the image I/O is RGB).

    ``weaves`` defaults to every weave of :data:`WEAVES`; ``colourways`` maps names to colour
    targets (default :data:`COLOURWAYS`, CIELAB D65/10°); ``interreflection`` is passed to
    :func:`render_swatch`; ``progress`` wraps the list of weaves (e.g. a progress bar).  Files are
    staged and renamed only when all are written; the same seed gives byte-identical files.
    """
    folder = Path(folder)
    kappa = float(interreflection)
    names = list(WEAVES) if weaves is None else list(weaves)
    colourways = dict(COLOURWAYS if colourways is None else colourways)
    stems = [pattern_stem(p) for p in names]  # validates every weave before anything is written
    if len(set(stems)) != len(stems):
        raise InputError(f"weaves {', '.join(names)}: the same weave is named twice")
    dyes = _dyes(colourways)
    manifest: dict[str, Any] = {
        "generator": "showroom.assets.weaves",
        "version": __version__,
        "seed": int(seed),
        "size": [int(size), int(size)],
        "yarn_px": float(yarn_px),
        "alpha_png_scale": ALPHA_PNG_SCALE,
        "maps": _map_notes(kappa),
        "colourways": {cw: t.describe() for cw, (t, _) in dyes.items()},
        "weaves": {},
        "files": [],
    }
    staged: list[tuple[Path, Path]] = []

    def stage(name: str, data: np.ndarray, depth: str, encoding: str) -> None:
        final = folder / name
        tmp = folder / f".{final.stem}.partial.png"
        staged.append((tmp, final))
        write_image(tmp, data, bit_depth=depth, encoding=encoding)

    folder.mkdir(parents=True, exist_ok=True)
    try:
        for pattern in names if progress is None else progress(names):
            maps = weave_maps(pattern, (size, size), yarn_px=yarn_px, seed=seed)
            stem = pattern_stem(pattern)
            files = {k: f"{stem}_{k}.png" for k in ("height", "normal", "alpha", "beta")}
            stage(files["height"], _grey3(maps.height), "uint16", "linear")
            stage(files["normal"], maps.normal * 0.5 + 0.5, "uint8", "linear")
            stage(files["alpha"], _grey3(maps.alpha / ALPHA_PNG_SCALE), "uint16", "linear")
            stage(files["beta"], _grey3(maps.beta), "uint16", "linear")
            swatches = {}
            for cw, (_, dye) in dyes.items():
                swatches[cw] = f"{stem}_{cw}.png"
                stage(swatches[cw], render_swatch(maps, dye, interreflection=kappa), "uint8",
                      "srgb")
            manifest["weaves"][stem] = _weave_record(maps, {**files, "swatches": swatches})
        for tmp, final in staged:
            os.replace(tmp, final)
        written = [final for _, final in staged]
        staged.clear()
        manifest["files"] = [p.name for p in written]
        write_json(folder / "manifest.json", manifest)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
    return written + [folder / "manifest.json"]
