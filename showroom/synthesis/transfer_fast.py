"""Colour transfer's fused path: separation and synthesis by the numba kernels of
:mod:`showroom.kernels.transfer`.

The same results as the numpy path of :mod:`showroom.synthesis.transfer` (the chapter's §6.5.4;
that module's docstring gives the model), in a few passes over the pixels and without full-size
float temporaries.  :func:`transfer_fast` does one region: three passes (angle keys; gathering
``R_B``; α, β and the synthesis) and an exact histogram selection of ``R_B`` on the keys.
:func:`separate_image_fast` and :func:`synthesise_transfer_fast` do whole separations and
transfers, region by region, for the ``separate`` and ``transfer`` commands.
tests/test_transfer.py checks them against the numpy path.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..kernels import transfer as kernels
from ..shading import separation_matrix
from .body_colour import (
    DEFAULT_FRACTION,
    MIN_BODY_ANGLE,
    BodyColour,
    BodySelection,
    body_chromaticity,
    body_colour_from,
    line_from_moments,
    refuse_no_usable,
)
from .illuminant_colour import DARK_LEVEL, IlluminantColour, linear_clip_level
from .transfer import (
    DEFAULT_SYNTHESIS,
    RegionSeparation,
    Separation,
    region_masks,
    region_targets,
    validate_synthesis,
)

__all__ = ["transfer_fast", "separate_image_fast", "synthesise_transfer_fast"]


def _angle_keys(rows, shape, mask, s, clip: float, dark: float, dtype):
    """``(key, counts)``: each pixel's cosine to ``V_S`` (2 where it is not usable) and the
    non-finite, usable, lowest and highest key, clipped and region counts of
    :func:`showroom.kernels.transfer.keys`."""
    h, w = shape
    use_mask = mask is not None
    m = np.ascontiguousarray(mask, dtype=np.bool_) if use_mask else np.zeros((1, 1), np.bool_)
    if use_mask and m.shape != (h, w):
        raise InputError(f"mask is {m.shape[1]}x{m.shape[0]} but the image is {w}x{h}")
    su = s / np.linalg.norm(s)
    ft = dtype.type
    key = np.empty(h * w, dtype=dtype)
    counts = kernels.keys(rows, m, use_mask, ft(su[0]), ft(su[1]), ft(su[2]), ft(clip), ft(dark),
                          key)
    return key, (m, use_mask), counts


def transfer_fast(linear: ArrayLike, illuminant: IlluminantColour | ArrayLike,
                  target_body: ArrayLike, illuminant_new: ArrayLike | None = None, *,
                  mask: ArrayLike | None = None, body: BodySelection = BodySelection(),
                  method: str = DEFAULT_SYNTHESIS,
                  keep_maps: bool = False) -> tuple[np.ndarray, dict]:
    """Separation and synthesis of one region of an ``(H, W, 3)`` float image in fused passes.

    The same steps as :func:`separate_image` then :func:`synthesise_transfer` with a single region,
    clipped to [0, 1] inside the region (the input elsewhere); ``body`` chooses the pixels the
    body colour is fitted to.  Returns ``(out, info)``: ``out`` in the input's float dtype,
    ``info`` with ``V_B``, ``eta``, ``V_BR``, ``alpha_R``, ``R_B`` pixels, clipped pixels and,
    with ``keep_maps``, the ``alpha`` and ``beta`` maps.
    """
    fraction, clip_level, dark_level = body.fraction, body.clip_level, body.dark_level
    weights, min_angle = body.weights, body.min_angle
    method = validate_synthesis(method)
    v = np.asarray(linear)
    if v.ndim != 3 or v.shape[-1] != 3 or v.dtype not in (np.float32, np.float64):
        raise InputError("the fast transfer needs an (H, W, 3) float32 or float64 image")
    h, w = v.shape[:2]
    rows = np.ascontiguousarray(v).reshape(h, 3 * w)
    s = np.asarray(illuminant, dtype=np.float64)
    clip = linear_clip_level("srgb") if clip_level is None else float(clip_level)
    key, (m, use_mask), counts = _angle_keys(rows, (h, w), mask, s, clip, dark_level, v.dtype)
    bad, n_usable, lo, hi, _, _ = counts
    if bad:
        raise InputError(f"the image contains NaN or infinite values in {bad} pixel(s)")
    if n_usable < 3:
        raise InputError("no body-colour pixels: every pixel of the region is clipped or too "
                         "dark; expose the object properly or choose another region")
    rb, S = kernels.body_pixels(rows, key, h, w, float(lo), float(hi), int(n_usable), fraction)
    u, _ = line_from_moments(S)
    vb, eta = body_chromaticity(u)
    su = s / np.linalg.norm(s)
    theta = float(np.degrees(np.arccos(np.clip(vb @ su / np.linalg.norm(vb), -1, 1))))
    if not theta >= min_angle:
        raise InputError(f"no body-colour pixels: the region's colours lie along V_S (fitted "
                         f"body colour {theta:.2f}° from it, < {min_angle:g}°)")
    P, WA, G = _nnls_matrices(vb, s, weights)
    alpha_R, j = kernels.brightest(rb, P, WA, G)
    alpha_R = float(alpha_R)
    if not alpha_R > 0:
        raise InputError("the brightest body pixel has α = 0: the body colour has no scale")
    vb2 = np.asarray(target_body, dtype=np.float64) / alpha_R
    s_new = s if illuminant_new is None else np.asarray(illuminant_new, dtype=np.float64)
    out = np.empty_like(rows)
    amap = np.zeros((h, w) if keep_maps else (1, 1))
    bmap = np.zeros_like(amap)
    clipped = kernels.synth(rows, m, use_mask, (P, WA, G),
                            kernels.Recolour(vb2, s_new, vb, s, method == "residual"), out,
                            (amap, bmap), keep_maps)
    info = {"V_B": vb, "eta": eta, "V_BR": rb[j].astype(np.float64),
            "alpha_R": alpha_R, "R_B_pixels": len(rb), "usable_pixels": int(n_usable),
            "clipped_pixels": int(clipped), "V_B2_scaled": vb2, "method": method}
    if keep_maps:
        info.update(alpha=amap, beta=bmap)
    return out.reshape(v.shape), info


# --- the fused path for whole separations and transfers (the separate and transfer commands) ---


def _image_rows(linear):
    v = np.asarray(linear)
    if v.ndim != 3 or v.shape[-1] != 3:
        raise InputError(f"expected an (H, W, 3) linear image, not shape {v.shape}")
    if v.dtype not in (np.float32, np.float64):
        v = v.astype(np.float64)
    return v, np.ascontiguousarray(v).reshape(v.shape[0], 3 * v.shape[1])


def _body_fast(v, rows, mask, s, fraction, clip, dark, weights, min_angle) -> BodyColour:
    """:func:`~showroom.synthesis.body_colour.estimate_body_colour` of one region (``mask`` or
    the whole image) by the fused kernels: the same ``R_B``, line, ``V_B``, ``V_BR`` and the same
    refusals."""
    if not 0 < fraction <= 1:
        raise InputError(f"the R_B fraction must lie in (0, 1], not {fraction}")
    h, w = v.shape[:2]
    key, _, counts = _angle_keys(rows, (h, w), mask, s, clip, dark, v.dtype)
    bad, n_ok, lo, hi, n_clip, n_px = counts
    if bad:
        raise InputError("the pixels contain NaN or infinite values; clean the image first")
    refuse_no_usable(int(n_ok), int(n_px), int(n_clip), dark)
    rb, S = kernels.body_pixels(rows, key, h, w, float(lo), float(hi), int(n_ok), fraction)

    def brightest(vb):
        return kernels.brightest(rb, *_nnls_matrices(vb, s, weights))

    return body_colour_from(rb, S, s, fraction, int(n_ok), weights, min_angle, brightest)


def _nnls_matrices(vbs, s, weights):
    """``P`` ``(K, 2, 3)``, ``WA`` ``(K, 3, 2)``, ``G`` ``(K, 2, 2)`` of each body colour."""
    vbs = np.atleast_2d(np.asarray(vbs, dtype=np.float64))
    wts = np.ones(3) if weights is None else np.asarray(weights, dtype=np.float64)
    P, WA, G = [], [], []
    for vb in vbs:
        P.append(separation_matrix(vb, s, weights))
        A = np.stack([vb, s], axis=1)
        WA.append(wts[:, None] * A)
        G.append(A.T @ WA[-1])
    return np.array(P), np.array(WA), np.array(G)


def _labels(masks, shape):
    """``(labels, use_labels)``: 0 outside, ``k + 1`` in region ``k`` (uint8), or no map at all
    for one region covering the image."""
    if len(masks) == 1 and masks[0].all():
        return np.zeros((1, 1), np.uint8), False
    if len(masks) > 255:
        raise InputError(f"{len(masks)} regions: at most 255 are supported")
    labels = np.zeros(shape, np.uint8)
    for j, m in enumerate(masks):
        labels[m] = j + 1
    return labels, True


def separate_image_fast(linear: ArrayLike, illuminant: IlluminantColour | np.ndarray,
                        masks: ArrayLike | Sequence[ArrayLike] | None = None,
                        fraction: float = DEFAULT_FRACTION, clip_level: float | None = None,
                        dark_level: float = DARK_LEVEL, weights: ArrayLike | None = None,
                        min_angle: float = MIN_BODY_ANGLE) -> Separation:
    """:func:`separate_image` by the fused kernels: the same :class:`Separation` (``R_B``,
    ``V_B``, ``V_BR``, ``α`` and ``β`` of every region pixel; tests/test_transfer.py checks it
    against the numpy path), in a few passes over the image and no float temporaries of its
    size but the α and β maps."""
    v, rows = _image_rows(linear)
    # One sum finds any NaN or infinity (inf − inf is NaN); an overflow of huge finite values
    # takes the exact test.
    if not np.isfinite(v.sum(dtype=np.float64)) and not np.all(np.isfinite(v)):
        raise InputError("the image contains NaN or infinite values; clean it first")
    ill = illuminant if isinstance(illuminant, IlluminantColour) else IlluminantColour(
        np.asarray(illuminant, dtype=np.float64), "given")
    s = np.asarray(ill.rgb, dtype=np.float64)
    clip = linear_clip_level("srgb") if clip_level is None else float(clip_level)
    mask_list = region_masks(masks, v.shape[:2])
    bodies = []
    for j, m in enumerate(mask_list):
        try:
            bodies.append(_body_fast(v, rows, None if masks is None else m, s, fraction,
                                     clip, dark_level, weights, min_angle))
        except InputError as exc:
            if len(mask_list) > 1:
                raise InputError(f"region {j + 1} of {len(mask_list)}: {exc}") from None
            raise
    labels, use = _labels(mask_list, v.shape[:2])
    P, WA, G = _nnls_matrices([b.V_B for b in bodies], s, weights)
    amap = np.empty(v.shape[:2])
    bmap = np.empty(v.shape[:2])
    kernels.ab_regions(rows, labels, use, P, WA, G, amap, bmap)
    # One region over the whole image: the maps in raster order are its pixels already.
    regions = [RegionSeparation(m, b, amap.ravel(), bmap.ravel()) if not use else
               RegionSeparation(m, b, amap[m], bmap[m]) for m, b in zip(mask_list, bodies)]
    return Separation(v.shape[:2], ill, regions)


def synthesise_transfer_fast(linear: ArrayLike, sep: Separation,
                             targets: ArrayLike | Sequence[ArrayLike],
                             illuminant_new: ArrayLike | None = None,
                             method: str = DEFAULT_SYNTHESIS,
                             weights: ArrayLike | None = None) -> tuple[np.ndarray, dict]:
    """:func:`synthesise_transfer` by one fused pass: ``α``, ``β`` of each region pixel again by
    the exact NNLS (not read from ``sep``) and the synthesis, unclipped, float64, ``linear``
    elsewhere; the same report.  ``weights`` must be the separation's."""
    method = validate_synthesis(method)
    v, rows = _image_rows(linear)
    if v.shape[:2] != tuple(sep.shape):
        raise InputError(f"the image is {v.shape[1]}x{v.shape[0]} but the separation "
                         f"{sep.shape[1]}x{sep.shape[0]}")
    targets = region_targets(targets, sep)
    s = np.asarray(sep.V_S, dtype=np.float64)
    s_new = s if illuminant_new is None else np.asarray(illuminant_new, dtype=np.float64)
    vb2 = []
    for r, t in zip(sep.regions, targets):
        if not r.body.alpha_R > 0:
            raise InputError("the brightest body pixel has α = 0: the body colour has no scale")
        vb2.append(t / r.body.alpha_R)  # V_B2' = (α_R2·V_B2)/α_R1
    vb1 = np.array([r.body.V_B for r in sep.regions])
    P, WA, G = _nnls_matrices(vb1, s, weights)
    labels, use = _labels([r.mask for r in sep.regions], v.shape[:2])
    out = np.empty(rows.shape)
    bad = kernels.synth_regions(rows, labels, use, (P, WA, G),
                                kernels.Recolour(np.array(vb2), s_new, vb1, s,
                                                 method == "residual"), out)
    report_rows = [{"V_B2_scaled": [float(x) for x in b2], "V_BR_body_target":
                    [float(x) for x in t], "out_of_range_pixels": int(n)}
                   for b2, t, n in zip(vb2, targets, bad)]
    return out.reshape(v.shape), {"method": method, "regions": report_rows,
                                  "out_of_range_pixels": int(bad.sum()),
                                  "V_S_new": [float(x) for x in s_new]}
