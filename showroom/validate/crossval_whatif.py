"""The illuminant what-if: A and FL11 predicted from the D65 render, against their own renders.

For each cup colour the D65 render (the device image of :mod:`.crossval_cups`) is carried to each
target illuminant by:

* ``3x3`` — the chapter's ``T_L`` (6.12), least squares on the 24 ColorChecker patches;
* ``root-polynomial`` — Finlayson, Mackiewicz & Hurlbert 2015, degree 2, same training;
* ``cat`` — a CAT02 von Kries adaptation between the two whites (not fitted);
* ``spectral`` — the reflectance is known from the scene file, so the pixels are separated with
  that body colour, ``V = α·V_B(D65) + β·V_S(D65) + r`` (NNLS, :func:`showroom.shading.separate`),
  and re-lit exactly: ``α·V_B(T) + β·V_S(T)``, ``V_B`` the reflectance's device response under each
  light (:func:`~showroom.synthesis.spectral.reilluminate_reflectance`), ``V_S`` the light's own
  (the coat's Fresnel reflection is neutral); what the model leaves, ``r`` (Monte-Carlo noise, the
  cup's interreflections), is carried by the 3×3 ``T_L``.  ``spectral-model`` drops ``r``.
  The separation takes the reflectance's own ``V_B`` rather than the one fitted from ``R_B``: the
  fitted chromaticity of the yellow cup has a blue part of 0.002 against the true 0.007 (the
  whole-cup ``R_B`` lies on the interreflecting inner wall, see :mod:`.crossval_cups`), and
  re-lighting it channel by channel, ``α·V_B ⊙ V_B(T)/V_B(D65)``, multiplied that error: 6.1 ΔE00
  for yellow D65 → A (measured at 96², 1024 spp), against 0.1 with the known ``V_B``.

The ColorChecker training set holds the cups' own four reflectances, so the fitted transforms are
tested in sample here (their best case).  ΔE00 is taken relative to the target light's white,
reference = the target render, over the cup (``cup``) and over its body pixels (``body``: the outer
wall where the interface term is under 5 % of the luminance).
"""

from __future__ import annotations

import numpy as np

from ..colour.difference import delta_E
from ..colour.spaces import linear_srgb_to_XYZ
from ..errors import InputError
from ..io.spectrum_syntax import scene_under
from ..shading import Y_LINEAR_SRGB, separate
from ..synthesis.illuminant import transform_for
from ..synthesis.metamerism import mismatch_extent
from ..synthesis.spectral import device_responses
from .scene_white import bin_pixels, device_Lab, scene_light, to_device

__all__ = ["WHATIF_METHODS", "BODY_HIGHLIGHT_SHARE", "FRAME_SPP_SHARE", "whatif_experiment"]

WHATIF_METHODS = {
    "none": "the D65 image as it is (how much the light changes the picture)",
    "3x3": "T_L by least squares on the 24 ColorChecker patches, equation (6.12)",
    "root-polynomial": "root-polynomial degree 2 (Finlayson et al. 2015), ColorChecker",
    "cat": "CAT02 von Kries adaptation between the illuminants' whites",
    "whatif": "3x3 fitted to the reflectance prior's predictions of the image's own colours "
              "(docs/whatif.md)",
    "spectral": "known reflectance: α·V_B(T) + β·V_S(T) exactly, the model residual by T_L",
    "spectral-model": "known reflectance: α·V_B(T) + β·V_S(T), residual dropped",
}
TRAINING = "colorchecker"
# A body pixel: the interface reflection β·V_S carries less than this share of its luminance.
BODY_HIGHLIGHT_SHARE = 0.05


def _response(sd, light, scene) -> np.ndarray:
    """Device response (linear sRGB, white Y = 1) of reflectance ``sd`` under the scene's mix of
    lights, each weighted by its share of the white (:func:`~.scene_white.scene_light`)."""
    total = sum(light.shares.values())
    out = np.zeros(3)
    for lt in scene.lights:
        w = light.shares[lt.name] / total
        if w > 0:
            out += w * device_responses(sd, lt.spectrum.to_sd(), "srgb")
    return out


def _spectral(image, region, sd, scene_src, light_src, scene_tgt, light_tgt, t_L):

    vb_src = _response(sd, light_src, scene_src)
    vb_tgt = _response(sd, light_tgt, scene_tgt)
    px = image[region]
    alpha, beta = separate(px, vb_src, light_src.V_S)
    model_src = alpha[:, None] * vb_src + beta[:, None] * light_src.V_S
    model_tgt = alpha[:, None] * vb_tgt + beta[:, None] * light_tgt.V_S
    residual = px - model_src
    full = t_L.apply(image)  # outside the cup the spectral route has no reflectance: T_L there
    model_only = full.copy()
    full[region] = model_tgt + t_L.apply(residual)
    model_only[region] = model_tgt
    y_body = alpha * float(vb_src @ Y_LINEAR_SRGB)
    y_spec = beta * float(light_src.V_S @ Y_LINEAR_SRGB)
    share = np.zeros(region.shape)
    share[region] = y_spec / np.maximum(y_body + y_spec, 1e-12)
    return full, model_only, share, {"V_B_D65": vb_src.tolist(), "V_B_target": vb_tgt.tolist(),
                                     "residual_rms": np.sqrt((residual ** 2).mean(0)).tolist()}


def _mismatch(info, source, target) -> dict:
    """The metamer mismatch region of the dye's colour known only by its D65 coordinates
    (:func:`showroom.synthesis.metamerism.mismatch_extent`, 2°: the device's observer), with each
    route's prediction of that flat colour judged inside or outside it."""
    vb = np.asarray(info["V_B_D65"])
    flat = {"none": vb, "spectral": np.asarray(info["V_B_target"])}
    for method in ("3x3", "root-polynomial", "cat"):
        flat[method] = transform_for(source, target, "srgb", method, training=TRAINING).apply(
            vb[None])[0]
    return mismatch_extent(linear_srgb_to_XYZ(vb), source, target, observer=2,
                           predicted={k: linear_srgb_to_XYZ(v) for k, v in flat.items()})


# The samples per pixel of the frame around the cups' window, against the window's own: the
# colours the ``whatif`` route fits to are the whole frame's (the cup and the table), as without
# the window; a quarter of the samples moves a cluster's 90th-percentile level by well under 1 %.
FRAME_SPP_SHARE = 0.25


def _whole_frame(src, scene_src, colourway, settings, renderer, light_src, cache):
    """The image the ``whatif`` route fits its colours to: ``src`` where only the cups' film
    window was rendered (``cache["window"]``) set into the whole frame rendered at
    :data:`FRAME_SPP_SHARE` of the samples; ``src`` itself where the frame was whole."""
    window = cache.get("window")
    if window is None:
        return src
    b = settings.binning
    spp = max(int(settings.spp * FRAME_SPP_SHARE), 1)
    pic = renderer.picture(scene_src, f"what-if {colourway} frame", colourway=colourway, spp=spp,
                           size=settings.size)
    frame = bin_pixels(to_device(pic.xyz, light_src), b)
    x, y = window[0] // b, window[1] // b
    frame[y:y + src.shape[0], x:x + src.shape[1]] = src
    return frame


def whatif_experiment(scene, settings, renderer, cache):
    """Returns ``(summary, images)``; ``cache`` from :func:`.crossval_cups.cups_experiment`."""
    source = "D65"
    masks = cache["masks"]
    cup, outer = masks["whole"], masks["outer"]
    scene_src = scene_under(scene, source)
    light_src = scene_light(scene_src)
    own_d65 = all(l.illuminant == source for l in scene.lights)
    out = {"source": source, "targets": list(settings.whatif_illuminants),
           "methods": WHATIF_METHODS, "training": TRAINING,
           "training_note": "The ColorChecker holds the cups' own reflectances: the fitted "
                            "transforms are tested in sample",
           "metric": "mean ΔE00 against the target render, CIELAB relative to its light's white",
           "body_highlight_share": BODY_HIGHLIGHT_SHARE, "colourways": {}}
    images = {}
    b = settings.binning
    # the cups' film window and way of sampling: the target shares the source's noise
    opts = {"spp": settings.spp, "size": settings.size, "crop": cache.get("window")}
    for c in settings.whatif_colourways:
        if c not in scene.colourways:
            raise InputError(f"what-if: unknown colourway {c!r}; the scene has "
                             f"{', '.join(scene.colourways)}")
        material = scene.with_colourway(c).material_of("cup")
        sd = material.dye.to_sd()
        if own_d65 and c in cache["images"]:
            src = cache["images"][c]
        else:
            pic = renderer.picture(scene_src, f"what-if {c} {source}", colourway=c, **opts)
            src = bin_pixels(to_device(pic.xyz, light_src), b)
        frame = _whole_frame(src, scene_src, c, settings, renderer, light_src, cache)
        entry, imgs = {}, {"source": src}
        for tgt in settings.whatif_illuminants:
            scene_tgt = scene_under(scene, tgt)
            light_tgt = scene_light(scene_tgt)
            pic = renderer.picture(scene_tgt, f"what-if {c} {tgt}", colourway=c, **opts)
            truth = bin_pixels(to_device(pic.xyz, light_tgt), b)
            preds = {"none": src}
            for method in ("3x3", "root-polynomial", "cat", "whatif"):
                t = transform_for(source, tgt, "srgb", method, training=TRAINING, image=frame)
                preds[method] = t.apply(src)
            t_L = transform_for(source, tgt, "srgb", "3x3", training=TRAINING)
            preds["spectral"], preds["spectral-model"], share, info = _spectral(
                src, cup, sd, scene_src, light_src, scene_tgt, light_tgt, t_L)
            body = outer & (share < BODY_HIGHLIGHT_SHARE)
            if not body.any():
                body = outer
            lab_truth = device_Lab(truth, light_tgt)
            res = {"body_pixels": int(body.sum()), "cup_pixels": int(cup.sum()), **info,
                   "methods": {}}
            res["metamer_mismatch"] = _mismatch(info, source, tgt)
            maps = {}
            for name, pred in preds.items():
                dE = delta_E(lab_truth, device_Lab(pred, light_tgt), "CIE 2000")
                res["methods"][name] = {"cup": float(dE[cup].mean()),
                                        "body": float(dE[body].mean()),
                                        "cup_p95": float(np.percentile(dE[cup], 95))}
                maps[name] = dE
            entry[tgt] = res
            imgs[tgt] = {"truth": truth, "predictions": preds, "maps": maps, "cup": cup,
                         "body": body, "light": light_tgt}
        out["colourways"][c] = entry
        images[c] = imgs
    images["light_source"] = light_src
    return out, images
