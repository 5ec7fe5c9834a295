"""2-D fabric mapping against renders, the β = 0 sanity check: an α·R swatch in dye X and in dye Y.

A swatch of the swatch board (``showroom/scenes/swatch-board.toml``: the weave's α map times the dye's
reflectance, a diffuse fabric with its normal map) is rendered alone, head-on and close, in its own
dye X and with the dye of another colourway Y (:meth:`Scene.with_dye`: the same α map, so the two
renders are pixel-aligned).  Every 2-D mapping method
(:data:`showroom.texture.mapping.MAPPING_METHODS`) maps the X render to Y's mean colour, in each method's own space (the encoded mean for the
chapter's (6.3), (6.4), the linear mean for the linear-light methods, as the self-reproduction
protocol resolves ``mean``), and is compared with Y's render pixel by pixel (ΔE00 and ΔE*ab of the
sRGB values, D65, 2°).  The Monte-Carlo noise floor: Y against a second render of it at another
seed, by default the stand-in its own two half-sample renders give
(:func:`~showroom.validate.crossval.second_render_from_halves`), with ``--full`` rendered.

A matte fabric under one light's spectrum is the dichromatic model with β = 0, so the ``linear``
method ``U = α·S`` is exact here up to noise and the renderer's clamp of α·R ≤ 1; the chapter's
encoded-space formulas are not.  The case is circular (the swatch *is* the linear model) and is kept
as a sanity check of the pipeline; :mod:`.crossval_yarn` is the test of the methods, on yarn-level
renders where light meets the dye more than once.
"""

from __future__ import annotations

import math

import numpy as np

from ..colour.encoding import srgb_decode, srgb_encode
from ..errors import InputError
from ..texture.mapping import DEFAULT_METHOD, MAPPING_METHODS, map_pixels
from .compare import compare_images, compare_with_map
from .scene_white import noise_method, scene_light, to_device

__all__ = ["FRAME_SHARE", "CAMERA_DISTANCE", "LABEL", "swatch_scene", "fabric_experiment"]

LABEL = ("β = 0 sanity check: the swatch is α(uv)·R(λ) on a diffuse surface, so U = α·S "
         "(linear) is exact by construction")

# The camera frames this share of the swatch's width (a few yarns per 10 px at 128 px), from
# this distance straight above its centre.
FRAME_SHARE = 0.4
CAMERA_DISTANCE = 0.3


def swatch_scene(board, weave: str, colourway: str):
    """The swatch ``WEAVE-COLOURWAY`` of the board alone, seen head-on and close; returns the
    scene, the material name, the swatch's centre and normal."""
    name = f"{weave}-{colourway}"
    if name not in board.materials:
        choices = sorted(m for m in board.materials if m != "board")
        raise InputError(f"2-D: no swatch {name!r}; the board has {', '.join(choices)}")
    obj = board.object(name)
    m = obj.matrix()
    centre = m[:3, 3]
    normal = m[:3, :3] @ np.array([0.0, 0.0, 1.0])  # the patch faces +Z (assets.meshes.patch)
    normal /= np.linalg.norm(normal)
    width = float(obj.mesh.kwargs().get("size", 0.1)) * float(np.linalg.norm(m[:3, 0]))
    fov = math.degrees(2 * math.atan(0.5 * FRAME_SHARE * width / CAMERA_DISTANCE))
    up = (0.0, 1.0, 0.0) if abs(normal[1]) < 0.9 else (0.0, 0.0, 1.0)
    scene = board.only(name).with_camera(
        position=tuple(centre + CAMERA_DISTANCE * normal), target=tuple(centre), up=up, fov=fov,
        fov_axis="x")
    return scene, name, centre, normal


def fabric_experiment(board, settings, renderer):
    """Returns ``(summary, images)``."""
    weave, src = settings.fabric_weave, settings.fabric_source
    scene, material, centre, normal = swatch_scene(board, weave, src)
    light = scene_light(scene, point=centre, normal=normal)
    n = int(settings.fabric_size)
    opts = {"spp": settings.fabric_spp, "size": (n, n)}

    def encoded(xyz):
        lin = to_device(xyz, light)
        clipped = int(np.count_nonzero(((lin < 0) | (lin > 1)).any(axis=-1)))
        return srgb_encode(np.clip(lin, 0.0, 1.0)), clipped

    x_enc, x_clip = encoded(renderer.picture(scene, f"fabric {src}", **opts).xyz)
    out = {"label": LABEL, "weave": weave, "source": src, "size": [n, n],
           "spp": settings.fabric_spp,
           "default_method": DEFAULT_METHOD, "methods": list(MAPPING_METHODS),
           "frame": f"{FRAME_SHARE:.0%} of the swatch's width, head-on",
           "light": light.to_dict(), "source_clipped_pixels": x_clip,
           "noise_method": noise_method(settings, "ΔE00 and ΔE*ab"), "targets": {}}
    images = {"source": x_enc, "targets": {}}
    flat = x_enc.reshape(-1, 3)
    for tgt in settings.fabric_targets:
        other = f"{weave}-{tgt}"
        if other not in board.materials:
            raise InputError(f"2-D: no swatch {other!r} on the board")
        scene_y = scene.with_dye(material, board.materials[other].dye)
        pic = renderer.picture(scene_y, f"fabric {tgt}", noise=True, **opts)
        y_enc, y_clip = encoded(pic.xyz)
        y_noise, _ = encoded(pic.noise)
        t_enc = y_enc.reshape(-1, 3).mean(axis=0)
        t_lin = srgb_decode(y_enc).reshape(-1, 3).mean(axis=0)
        floor = compare_images(y_enc, y_noise)
        entry = {"dye": board.materials[other].dye.source, "clipped_pixels": y_clip,
                 "noise_floor": {"dE00": floor["dE00"]["mean"], "dE76": floor["dE76"]["mean"]},
                 "methods": {}}
        maps, mapped_images = {}, {}
        for name in MAPPING_METHODS:
            mapped = map_pixels(flat, name, t_enc, t_lin).reshape(x_enc.shape)
            bad = int(np.count_nonzero(((mapped < 0) | (mapped > 1)).any(axis=-1)))
            mapped = np.clip(mapped, 0.0, 1.0)
            stats, dE = compare_with_map(y_enc, mapped)
            entry["methods"][name] = {"dE00": stats["dE00"]["mean"], "dE76": stats["dE76"]["mean"],
                                      "dE00_p95": stats["dE00"]["p95"], "clipped_pixels": bad}
            maps[name] = dE
            mapped_images[name] = mapped
        best = min(entry["methods"], key=lambda k: entry["methods"][k]["dE00"])
        entry["best_method"] = best
        out["targets"][tgt] = entry
        images["targets"][tgt] = {"truth": y_enc, "mapped": mapped_images, "maps": maps}
    return out, images
