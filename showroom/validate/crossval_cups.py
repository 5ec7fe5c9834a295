"""Cups (the chapter's Table 6.3): dichromatic colour transfer against physical renders.

One cup geometry (``showroom/scenes/cups.toml``) rendered in four ColorChecker colours as plastic (a
spectral diffuse body under a dielectric coat: (6.10)'s body and interface reflections), same seed,
pixel-aligned.  For every source ``s`` and target ``t``: the source's ``α``, ``β`` (§6.5.3), the
target's body colour from the target render's own separation (the chapter's protocol:
``α_R2·V_B2`` through ``V_BR``, :func:`~showroom.synthesis.transfer.body_from_separation`), the
synthesis ``I' = α_s·V_B2' + β_s·V_S`` (§6.5.4) and its mean ΔE94 (graphic-arts weights, the
chapter's; reference = the rendered target) over the cup's pixels.  ``V_S`` is known from the
scene's lights; renders are HDR, so nothing clips (``clip_level = ∞``).

The Monte-Carlo noise floor: the same ΔE94 between each target's render and a second render of
it at another seed.  By default the second render is not made: every render's samples are taken
in two halves with their own seeds, and the picture plus the scaled difference of its halves
stands in for it (:func:`~showroom.validate.crossval.second_render_from_halves`); ``--full``
renders it.  (The matrix compares renders of the same seeds, whose noise is partly shared by the
source and the target, so the floor bounds the noise part of an entry from above.)  Only the film
window around the cup is rendered (:func:`cup_window`): the pixels compared are the whole
frame's, at the same samples per pixel.

Regions of the cup, from the render's geometry (:func:`cup_regions`):

* ``outer`` — the outer wall (surface normal facing away from the cup's axis): the headline;
* ``whole`` — every pixel of the cup as one region (the chapter's single-colour protocol);
* ``segmented`` — the outer and the inner wall as two regions (§6.5 step 7: segment first).

Why three: the inner wall is lit by the cup's own reflected light as well as the lamps, so its
body colour is the dye's spectrum times itself (R², more saturated) and the dichromatic model's one
``V_B`` per region does not hold there; ``R_B``, the pixels farthest from ``V_S``, are exactly those
inner-wall pixels, so a whole-cup ``V_B`` is the interreflected colour, wrong for the outer wall.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..colour.difference import delta_E
from ..errors import InputError
from ..synthesis.body_colour import DEFAULT_FRACTION, select_body_pixels, usable_pixels
from ..synthesis.illuminant_colour import DARK_LEVEL
from ..synthesis.transfer import body_from_separation, separate_image, synthesise_transfer
from .scene_white import (FILTER_RADIUS_PX, bin_mask, bin_pixels, device_Lab, noise_method,
                          scene_light, to_device)

__all__ = ["CUP_OBJECT", "REGION_VARIANTS", "HEADLINE_REGION", "cup_regions", "cup_window",
           "transfer_matrix",
           "cups_experiment", "GOAL"]

CUP_OBJECT = "cup"
REGION_VARIANTS = ("outer", "whole", "segmented")
HEADLINE_REGION = "outer"
# Acceptance (docs/architecture.md §Cross-validation): noise floor ≤ 0.3, off-diagonal mean ≤ floor + 0.5, max ≤ floor + 1.0.
GOAL = {"noise_floor": 0.3, "offdiag_mean_above_floor": 0.5, "offdiag_max_above_floor": 1.0}
# |n·radial| above this: the outer (> 0) or inner (< 0) wall; the rim's top lies between.
_WALL_COSINE = 0.5


def cup_regions(coverage: dict, scene, obj: str = CUP_OBJECT) -> dict:
    """Masks ``(H, W)`` of the cup from a coverage render (:meth:`Renderer.coverage`): ``whole``
    (every pixel fully covered), ``outer`` and ``inner`` wall, each eroded by the film filter's
    radius so that no pixel mixes in its neighbours."""
    alpha, pos, nrm = coverage["alpha"], coverage["position"], coverage["normal"]
    full = alpha > 1.0 - 1e-6
    m = scene.object(obj).matrix()
    centre = m[:3, 3]
    axis = m[:3, :3] @ np.array([0.0, 1.0, 0.0])  # the lathe axis is the mesh's +Y (assets.meshes)
    axis = axis / np.linalg.norm(axis)
    rel = pos - centre
    radial = rel - (rel @ axis)[..., None] * axis
    radial /= np.maximum(np.linalg.norm(radial, axis=-1, keepdims=True), 1e-12)
    # Orient each normal towards the camera, whichever way the mesh winds.
    to_cam = np.asarray(scene.camera.position) - pos
    n = nrm * np.sign(np.sum(nrm * to_cam, axis=-1, keepdims=True))
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    cos = np.sum(n * radial, axis=-1)
    k = np.ones((2 * FILTER_RADIUS_PX + 1,) * 2, dtype=bool)
    out = {
        "whole": ndimage.binary_erosion(full, k),
        "outer": ndimage.binary_erosion(full & (cos > _WALL_COSINE), k),
        "inner": ndimage.binary_erosion(full & (cos < -_WALL_COSINE), k),
    }
    if not out["whole"].any():
        raise InputError("the cup covers no whole pixel: render larger (--size)")
    return out


def cup_window(alpha, binning: int = 1, margin: int = FILTER_RADIUS_PX) -> tuple[int, int, int, int]:
    """The film window ``(x, y, width, height)`` that holds every pixel the cup touches
    (``alpha > 0`` of a coverage render) and ``margin`` pixels more, its corners on the
    ``binning`` grid so that binned blocks are those of the whole frame.

    A pixel of a cropped render is a pixel of the whole frame when every sample its filter reaches
    lies in the window; the masks (:func:`cup_regions`) keep only pixels ``FILTER_RADIUS_PX``
    inside the cup, so the window's border and the margin around it are never compared."""
    alpha = np.asarray(alpha)
    h, w = alpha.shape
    rows, cols = np.nonzero(alpha > 0)
    if rows.size == 0:
        raise InputError("the cup covers no pixel: check the scene's camera")
    b = max(int(binning), 1)
    x0 = max(int(cols.min()) - margin, 0) // b * b
    y0 = max(int(rows.min()) - margin, 0) // b * b
    x1 = min(-(-(int(cols.max()) + 1 + margin) // b) * b, w // b * b)
    y1 = min(-(-(int(rows.max()) + 1 + margin) // b) * b, h // b * b)
    return x0, y0, x1 - x0, y1 - y0


def _regions_for(variant: str, masks: dict) -> tuple[list[np.ndarray], np.ndarray]:
    if variant == "outer":
        return [masks["outer"]], masks["outer"]
    if variant == "whole":
        return [masks["whole"]], masks["whole"]
    regions = [m for m in (masks["outer"], masks["inner"]) if m.any()]
    return regions, masks["outer"] | masks["inner"]


def _dE94(reference, sample, light, mask) -> np.ndarray:

    return delta_E(device_Lab(reference[mask], light), device_Lab(sample[mask], light), "CIE 1994")


def transfer_matrix(images: dict, light, regions: list[np.ndarray], evaluate: np.ndarray,
                    keep=()) -> tuple[np.ndarray, dict, dict]:
    """The ΔE94 matrix (rows: source, columns: target) of every transfer between ``images``
    (name → device image), with ``regions`` separated independently; returns the matrix, the
    separations and the synthesised images of the pairs in ``keep``."""
    names = list(images)
    seps = {}
    for c in names:
        try:
            seps[c] = separate_image(images[c], light.V_S, masks=regions, clip_level=np.inf)
        except InputError as exc:
            raise InputError(f"cups: separating the {c} render failed: {exc}") from None
    matrix = np.zeros((len(names), len(names)))
    kept = {}
    for i, s in enumerate(names):
        for j, t in enumerate(names):
            targets = [body_from_separation(r, light.V_S) for r in seps[t].regions]
            synth, _ = synthesise_transfer(images[s], seps[s], targets)
            matrix[i, j] = float(_dE94(images[t], synth, light, evaluate).mean())
            if (s, t) in keep:
                kept[(s, t)] = synth
    return matrix, seps, kept


def _R_B_share(image, masks, light) -> float:
    """The share of a whole-cup ``R_B`` (§6.5.2: the 10 % of pixels farthest from ``V_S``) that
    lies on the inner wall: the diagnosis of the 'whole' variant."""
    px = image[masks["whole"]]
    sel = select_body_pixels(px, light.V_S, DEFAULT_FRACTION,
                             usable_pixels(px, np.inf, DARK_LEVEL))
    inner = masks["inner"][masks["whole"]]
    return float(inner[sel].mean()) if sel.size else 0.0


def _offdiag_on(kept: dict, images: dict, light, mask, names) -> dict:
    """Off-diagonal mean and max ΔE94 of the synthesised pairs over another ``mask``."""
    vals = [float(_dE94(images[t], kept[(s, t)], light, mask).mean())
            for s in names for t in names if s != t]
    return {"offdiag_mean": float(np.mean(vals)), "offdiag_max": float(np.max(vals)),
            "pixels": int(mask.sum())}


def _matrix_summary(matrix: np.ndarray, names, floors: np.ndarray) -> dict:
    off = matrix[~np.eye(len(names), dtype=bool)]
    worst = np.unravel_index(np.argmax(np.where(np.eye(len(names), dtype=bool), -1, matrix)),
                             matrix.shape)
    floor = float(floors.mean())
    return {
        "matrix": matrix.round(4).tolist(),
        "offdiag_mean": float(off.mean()),
        "offdiag_max": float(off.max()),
        "worst_pair": {"source": names[worst[0]], "target": names[worst[1]]},
        "diag_mean": float(np.diag(matrix).mean()),
        "noise_floor": floor,
        "noise_floor_max": float(floors.max()),
        "noise_floor_per_target": {n: float(f) for n, f in zip(names, floors)},
        "goal_met": bool(floor <= GOAL["noise_floor"]
                         and off.mean() <= floor + GOAL["offdiag_mean_above_floor"]
                         and off.max() <= floor + GOAL["offdiag_max_above_floor"]),
    }


def cups_experiment(scene, settings, renderer):
    """Render the cups, run every transfer; returns ``(summary, images, cache)`` where ``cache``
    holds the D65 device images, masks and the scene light for the what-if."""
    names = list(settings.colourways)
    missing = [c for c in names if c not in scene.colourways]
    if missing:
        raise InputError(f"cups: unknown colourway(s) {', '.join(missing)}; the scene has "
                         f"{', '.join(scene.colourways)}")
    size, b = settings.size, settings.binning
    light = scene_light(scene)
    cov = renderer.coverage(scene, CUP_OBJECT, size)
    full_masks = cup_regions(cov, scene)
    window = cup_window(cov["alpha"], b) if settings.crop else None
    if window is not None:
        x, y, w, h = window
        full_masks = {k: v[y:y + h, x:x + w] for k, v in full_masks.items()}
    masks = {k: bin_mask(v, b) for k, v in full_masks.items()}
    if not masks["outer"].any():
        raise InputError("cups: the cup's outer wall covers no whole pixel: render larger")
    images, noise = {}, {}
    opts = {"spp": settings.spp, "size": size, "crop": window}
    for c in names:
        pic = renderer.picture(scene, f"cup {c}", noise=True, colourway=c, **opts)
        images[c] = bin_pixels(to_device(pic.xyz, light), b)
        noise[c] = bin_pixels(to_device(pic.noise, light), b)

    variants, maps, kept_all = {}, {}, {}
    for variant in REGION_VARIANTS:
        regions, evaluate = _regions_for(variant, masks)
        if not evaluate.any():
            continue
        floors = np.array([_dE94(images[c], noise[c], light, evaluate).mean() for c in names])
        keep = [(s, t) for s in names for t in names]
        matrix, seps, kept = transfer_matrix(images, light, regions, evaluate, keep=keep)
        entry = _matrix_summary(matrix, names, floors)
        entry.update(regions=len(regions), pixels=int(evaluate.sum()),
                     separations={c: [r.body.to_dict() for r in seps[c].regions] for c in names})
        variants[variant] = entry
        kept_all[variant] = kept
        maps[variant] = evaluate

    # Where each variant's error lies: the whole-cup V_B judged on the outer wall alone, and the
    # segmented transfer on the inner wall alone.
    for variant, part in (("whole", "outer"), ("segmented", "inner")):
        if variant in variants and masks[part].any():
            variants[variant][f"on_{part}_wall"] = _offdiag_on(kept_all[variant], images, light,
                                                              masks[part], names)
    head = dict(variants[HEADLINE_REGION])
    summary = {
        "protocol": ("every target synthesised from every source, I' = α_s·V_B2' + β_s·V_S "
                     "(§6.5.4), target body colour from the target render's separation; mean "
                     "ΔE94 (graphic-arts weights) against the rendered target"),
        "region": HEADLINE_REGION,
        "region_note": ("headline on the cup's outer wall; 'whole' is every cup pixel as one "
                        "region, 'segmented' the outer and inner wall as two (see variants)"),
        "colourways": names,
        "rows": "source", "columns": "target",
        **{k: head[k] for k in ("matrix", "offdiag_mean", "offdiag_max", "worst_pair",
                                "diag_mean", "noise_floor", "noise_floor_max",
                                "noise_floor_per_target", "goal_met", "pixels")},
        "goal": GOAL,
        "noise_method": noise_method(settings, "ΔE94") + "; "
                        + (f"{b}x{b}-binned pixels" if b > 1 else "single pixels"),
        "binning": b,
        "size": list(size), "spp": settings.spp,
        "window": None if window is None else list(window),
        "light": light.to_dict(),
        "chapter": {"offdiag_mean": 2.29, "offdiag_max": 5.33},
        "variants": {k: {kk: vv for kk, vv in v.items() if kk != "separations"}
                     for k, v in variants.items()},
        "separations": variants[HEADLINE_REGION]["separations"],
        "inner_wall_pixels": int(masks["inner"].sum()),
    }
    summary["whole_R_B_on_inner_wall"] = {c: _R_B_share(images[c], masks, light) for c in names}
    images_out = {"renders": images, "noise": noise, "masks": masks, "light": light,
                  "synth": kept_all, "evaluate": maps}
    cache = {"images": images, "masks": masks, "light": light, "window": window}
    return summary, images_out, cache
