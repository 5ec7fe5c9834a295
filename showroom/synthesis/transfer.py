"""Colour transfer between 3-D objects by the dichromatic model (chapter §6.5.4).

The source image ``I1`` is separated region by region into ``α1``, ``β1`` with its body colour
``V_B1`` (chromaticity, (6.11)) and the illuminant colour ``V_S`` (:func:`separate_image`); the
synthesis gives it a target body colour:

    I1' = α1·V_B2' + β1·V_S'                                              (§6.5.4, from (6.10))

**Magnitude through V_BR.**  ``V_B`` is known only as a chromaticity, so ``α`` carries the scale
of each image.  The chapter anchors it on ``V_BR``, the brightest body pixel of ``R_B``: its body
term is ``α_R·V_B``.  The target body colour is scaled so that the source's ``V_BR`` pixel receives
the target's ``V_BR`` body term, ``V_B2' = (α_R2·V_B2)/α_R1``: where the source is lit as its
brightest body pixel, the result shows the target object as lit at its brightest body pixel, and
the source's shading carries the rest.  Transferring an object to its own body colour therefore
returns the model of the source, ``α1·V_B1 + β1·V_S``.

Target body colours come from another image's separation (:func:`body_from_separation`, the
chapter's protocol, with a diagonal correction where its ``V_S`` differs) or from a colour
(:func:`body_from_colour`: the colour is what ``V_BR`` shows, in linear sRGB relative to a white of
``Y = 1``, carried to the scene light by a von Kries diagonal in device RGB).

Two synthesis methods (:data:`SYNTHESIS_METHODS`): ``dichromatic``, the chapter's equation, and
``residual``, which also keeps what the model does not explain of each pixel (``I1 − α1·V_B1 −
β1·V_S``: reflections of coloured surroundings, noise, fine texture).

This module is the numpy reference and owns the types (:class:`Separation`), the region masks
and targets and the synthesis methods; :mod:`showroom.synthesis.transfer_fast` is the same
separation and synthesis by fused numba kernels (tests/test_transfer.py checks it against this
path), built on these.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, validate_choice
from ..shading import Y_LINEAR_SRGB, separate
from .body_colour import (
    DEFAULT_FRACTION,
    MIN_BODY_ANGLE,
    BodyColour,
    estimate_body_colour,
)
from .illuminant_colour import DARK_LEVEL, IlluminantColour

__all__ = [
    "SYNTHESIS_METHODS",
    "DEFAULT_SYNTHESIS",
    "RegionSeparation",
    "Separation",
    "separate_image",
    "body_from_separation",
    "body_from_colour",
    "white_relative",
    "synthesise_transfer",
    "validate_synthesis",
    "region_masks",
    "region_targets",
]

SYNTHESIS_METHODS = {
    "dichromatic": "the chapter's I1' = α1·V_B2' + β1·V_S' (§6.5.4)",
    "residual": "the same plus the source's model residual I1 − α1·V_B1 − β1·V_S (keeps "
                "reflections of coloured surroundings and texture the model does not explain)",
}
DEFAULT_SYNTHESIS = "dichromatic"


def validate_synthesis(method: str) -> str:
    """The synthesis method's name, or an :class:`InputError` listing :data:`SYNTHESIS_METHODS`."""
    return validate_choice(method, SYNTHESIS_METHODS, "synthesis method")


@dataclass(frozen=True)
class RegionSeparation:
    """One region: its mask ``(H, W)``, body colour and ``α``, ``β`` of its pixels ``(n,)``."""

    mask: np.ndarray
    body: BodyColour
    alpha: np.ndarray
    beta: np.ndarray

    def to_dict(self) -> dict:
        d = self.body.to_dict()
        d.update(pixels=int(self.mask.sum()),
                 alpha_max=float(self.alpha.max(initial=0.0)),
                 beta_max=float(self.beta.max(initial=0.0)),
                 beta_nonzero_fraction=float((self.beta > 0).mean()) if self.beta.size else 0.0)
        return d


@dataclass(frozen=True)
class Separation:
    """The dichromatic separation of an image: ``V_S`` and one :class:`RegionSeparation` per
    region."""

    shape: tuple[int, int]
    illuminant: IlluminantColour
    regions: list[RegionSeparation] = field(default_factory=list)

    @property
    def V_S(self) -> np.ndarray:
        return self.illuminant.rgb

    def _map(self, name: str) -> np.ndarray:
        out = np.zeros(self.shape)
        for r in self.regions:
            out[r.mask] = getattr(r, name)
        return out

    def alpha_map(self) -> np.ndarray:
        """``α`` as ``(H, W)``, 0 outside the regions."""
        return self._map("alpha")

    def beta_map(self) -> np.ndarray:
        """``β`` as ``(H, W)``, 0 outside the regions."""
        return self._map("beta")

    def region_map(self) -> np.ndarray:
        """``(H, W)`` integers: 0 outside, ``j + 1`` in region ``j``."""
        out = np.zeros(self.shape, dtype=np.int32)
        for j, r in enumerate(self.regions):
            out[r.mask] = j + 1
        return out

    def model(self, linear) -> np.ndarray:
        """The model ``α·V_B + β·V_S`` in the regions, ``linear`` elsewhere."""
        out = np.array(linear, dtype=np.float64, copy=True)
        for r in self.regions:
            out[r.mask] = r.alpha[:, None] * r.body.V_B + r.beta[:, None] * self.V_S
        return out

    def to_dict(self) -> dict:
        return {"illuminant": self.illuminant.to_dict(),
                "regions": [r.to_dict() for r in self.regions]}


def region_masks(masks, shape) -> list[np.ndarray]:
    """The regions as a list of boolean masks ``(H, W)``: ``None`` is the whole image, one mask
    one region; each must match ``shape``, select pixels and overlap no other."""
    if masks is None:
        return [np.ones(shape, dtype=bool)]
    if isinstance(masks, np.ndarray) and masks.ndim == 2:
        masks = [masks]
    out = []
    for j, m in enumerate(masks):
        m = np.asarray(m, dtype=bool)
        if m.shape != tuple(shape):
            raise InputError(f"region mask {j + 1} is {m.shape[1]}x{m.shape[0]} but the image is "
                             f"{shape[1]}x{shape[0]}")
        if not m.any():
            raise InputError(f"region mask {j + 1} selects no pixels")
        out.append(m)
    union = np.zeros(shape, dtype=int)
    for m in out:
        union += m
    if np.any(union > 1):
        raise InputError("region masks overlap; each pixel may belong to one region only")
    return out


def separate_image(linear: ArrayLike, illuminant: IlluminantColour | np.ndarray,
                   masks: ArrayLike | Sequence[ArrayLike] | None = None,
                   fraction: float = DEFAULT_FRACTION, clip_level: float | None = None,
                   dark_level: float = DARK_LEVEL, weights: ArrayLike | None = None,
                   min_angle: float = MIN_BODY_ANGLE) -> Separation:
    """Separate an ``(H, W, 3)`` linear image: ``V_B``, ``V_BR``, ``α``, ``β`` per region.

    ``masks`` is ``None`` (the whole image), one ``(H, W)`` mask or a list of non-overlapping masks
    (one per dye of a multi-coloured object, e.g. from
    :func:`showroom.synthesis.segmentation.segment_regions`).
    """
    v = np.asarray(linear)
    if v.ndim != 3 or v.shape[-1] != 3:
        raise InputError(f"expected an (H, W, 3) linear image, not shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InputError("the image contains NaN or infinite values; clean it first")
    ill = illuminant if isinstance(illuminant, IlluminantColour) else IlluminantColour(
        np.asarray(illuminant, dtype=np.float64), "given")
    regions = []
    masks = region_masks(masks, v.shape[:2])
    for j, m in enumerate(masks):
        try:
            body = estimate_body_colour(v, ill.rgb, fraction, m, clip_level, dark_level, weights,
                                        min_angle)
            alpha, beta = separate(v[m], body.V_B, ill.rgb, weights)
        except InputError as exc:
            if len(masks) > 1:
                raise InputError(f"region {j + 1} of {len(masks)}: {exc}") from None
            raise
        regions.append(RegionSeparation(m, body, alpha, beta))
    return Separation(v.shape[:2], ill, regions)


def white_relative(illuminant: IlluminantColour | ArrayLike) -> np.ndarray:
    """``V_S/Y(V_S)``: the scene's white at unit luminance, the diagonal that carries a colour
    relative to a white of ``(1, 1, 1)`` (linear sRGB, D65) to the scene light (von Kries in
    device RGB)."""
    s = np.asarray(illuminant, dtype=np.float64)
    y = float(s @ Y_LINEAR_SRGB)
    if not y > 0:
        raise InputError("the illuminant colour V_S has no luminance")
    return s / y


def body_from_colour(linear_srgb: ArrayLike,
                     illuminant: IlluminantColour | ArrayLike) -> np.ndarray:
    """The ``V_BR`` body term ``(3,)`` for a target colour in linear sRGB (white = (1, 1, 1)):
    ``c ⊙ V_S/Y(V_S)``, the colour as the scene light shows it on the brightest body pixel."""
    c = np.asarray(linear_srgb, dtype=np.float64)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise InputError("the target body colour must be three finite linear values")
    c = np.clip(c, 0.0, None)  # out-of-gamut targets: negative light is impossible
    if not c.max() > 0:
        raise InputError("the target body colour is black: it has no chromaticity to transfer")
    return c * white_relative(illuminant)


def body_from_separation(region: RegionSeparation | BodyColour,
                         own_illuminant: IlluminantColour | ArrayLike,
                         scene_illuminant: IlluminantColour | ArrayLike | None = None
                         ) -> np.ndarray:
    """The ``V_BR`` body term ``α_R2·V_B2`` ``(3,)`` of a target region; where the target was lit
    by another ``V_S`` than the source scene, corrected by the diagonal ``V_S1/V_S2`` (each at unit
    luminance)."""
    body = region.body if isinstance(region, RegionSeparation) else region
    term = body.body_at_VBR
    if scene_illuminant is not None:
        term = term * white_relative(scene_illuminant) / white_relative(own_illuminant)
    return term


def region_targets(targets, sep: Separation) -> list[np.ndarray]:
    """One target body colour per region of ``sep``: a single one is used for every region."""
    out = [np.asarray(t, dtype=np.float64) for t in
           (targets if isinstance(targets, (list, tuple)) else [targets])]
    if len(out) == 1 and len(sep.regions) > 1:
        out = out * len(sep.regions)
    if len(out) != len(sep.regions):
        raise InputError(f"{len(out)} target body colours for {len(sep.regions)} regions")
    return out


def synthesise_transfer(linear: ArrayLike, sep: Separation,
                        targets: ArrayLike | Sequence[ArrayLike],
                        illuminant_new: ArrayLike | None = None,
                        method: str = DEFAULT_SYNTHESIS) -> tuple[np.ndarray, dict]:
    """``I1' = α1·V_B2' + β1·V_S'`` in every region of ``sep``; ``linear`` elsewhere.

    ``targets`` is one ``V_BR`` body term ``(3,)`` per region (or one for all); ``illuminant_new``
    is ``V_S'`` (default ``V_S``).  Returns the unclipped linear image (float64) and a report with
    the scaled body colours and the count of region pixels outside [0, 1] (clip them on writing).
    """
    method = validate_synthesis(method)
    v = np.asarray(linear)
    targets = region_targets(targets, sep)
    s_new = sep.V_S if illuminant_new is None else np.asarray(illuminant_new, dtype=np.float64)
    out = np.array(v, dtype=np.float64, copy=True)
    rows, outside = [], 0
    for r, t in zip(sep.regions, targets):
        if not r.body.alpha_R > 0:
            raise InputError("the brightest body pixel has α = 0: the body colour has no scale")
        vb2 = t / r.body.alpha_R  # V_B2' = (α_R2·V_B2)/α_R1
        new = r.alpha[:, None] * vb2 + r.beta[:, None] * s_new
        if method == "residual":
            new += v[r.mask] - (r.alpha[:, None] * r.body.V_B + r.beta[:, None] * sep.V_S)
        out[r.mask] = new
        bad = int(np.count_nonzero(((new < 0) | (new > 1)).any(axis=1)))
        outside += bad
        rows.append({"V_B2_scaled": [float(x) for x in vb2], "V_BR_body_target":
                     [float(x) for x in t], "out_of_range_pixels": bad})
    return out, {"method": method, "regions": rows, "out_of_range_pixels": outside,
                 "V_S_new": [float(x) for x in s_new]}
