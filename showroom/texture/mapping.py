"""2-D fabric colour mapping (chapter §6.3, equations 6.2–6.4) and the linear-light methods.

Every method maps the pixels of a textured region to a new mean colour while keeping the texture.
Methods live in :data:`MAPPING_METHODS`; :func:`recolour` dispatches by name.  Each method works in
one colour space, stated by ``space``:

* ``encoded`` — the chapter's space, sRGB-encoded device values (the chapter used 8-bit scanner
  RGB; values here are scaled to [0, 1], so ``ΔY`` is in the same units);
* ``linear`` — linear light, where the dichromatic model holds.

A target given as ``mean`` (the chapter's self-reproduction protocol) resolves to the region's mean
colour in the method's own space: the encoded mean for the chapter's methods, the linear mean (what
a large-aperture spectrophotometer measures) for the linear ones.

The default method was chosen by measurement (``benchmarks/bench_mapping_quality.py``; the numbers
are in the README).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..colour.targets import ColourTarget
from ..colour.encoding import srgb_decode, srgb_encode
from ..errors import InputError, validate_choice
from ..shading import (
    LOG_FLOOR,
    alpha_from_luminance,
    body_for_mean,
    interreflection_coefficients,
    interreflection_synthesise,
    luma_601,
    relative_luminance,
    solve_body_with_ridge,
    synthesise,
)
from .sigma import predict_ratio

__all__ = [
    "MappingMethod",
    "MAPPING_METHODS",
    "DEFAULT_METHOD",
    "MappingResult",
    "map_pixels",
    "recolour",
    "require_pixels",
    "require_texture",
    "resolve_target",
    "target_from_means",
    "validate_method",
]

# σ_Y below this (in [0, 1] units, ≈ 0.01 of an 8-bit code) counts as a constant image.
CONSTANT_SIGMA = 1e-5
# Ridge on m in the interreflection method: chosen on the shoe colourways (benchmarks/
# bench_mapping_quality.py); 0 lets m follow noise on near-grey sources, 0.1 already smooths away
# the real chromaticity shifts.
RIDGE = 0.02


@dataclass(frozen=True)
class MappingMethod:
    """A named mapping: ``fn(encoded, linear, target_encoded, target_linear, **params)``.

    ``encoded`` and ``linear`` are the region's pixels ``(N, 3)``; the function returns the
    mapped pixels ``(N, 3)`` sRGB-encoded in [0, 1], unclipped (values outside are counted as
    clipped by :func:`recolour`).
    """

    name: str
    space: str
    fn: Callable
    summary: str
    reference: str
    params: tuple[str, ...] = ()


def require_texture(sigma_y: float, what: str = "image") -> None:
    """Raise :class:`InputError` where the luminance's standard deviation is below
    :data:`CONSTANT_SIGMA`: a constant image has no texture to map.  The one check of the
    reference and every fused path."""
    if sigma_y < CONSTANT_SIGMA:
        raise InputError(
            f"the {what} is constant (σ_Y = 0): it has no texture to map; "
            "give a textured image or fill a flat colour instead"
        )


def require_pixels(n: int) -> None:
    """Raise :class:`InputError` where a mask selects no pixels (the fused paths' count)."""
    if n == 0:
        raise InputError("the mask selects no pixels")


def _sigma_y(y: np.ndarray, what: str = "image") -> float:
    s = float(y.std())
    require_texture(s, what)
    return s


def map_additive(encoded, linear, target_encoded, target_linear):
    """Equation (6.3): ``U_n = S_n + ΔY``, ``ΔY = Y − mean(Y)`` with Y from (6.2)."""
    y = luma_601(encoded)
    _sigma_y(y)
    return target_encoded + (y - y.mean())[:, None]


def map_scaled(encoded, linear, target_encoded, target_linear, sigma=None, relation=None):
    """Equation (6.4): ``U_n = S_n + (σ_n/σ_Y)·ΔY``.

    ``sigma`` (a number or three, in [0, 1] units) is the texture strength the user asks for;
    ``relation`` is a fitted σ-relation (:mod:`showroom.texture.sigma`) predicting ``σ_n/σ_Y`` from
    the target colour.  With neither, ``σ_n/σ_Y = S_n/mean(Y)``: the ratio the linear-light model
    implies (docs/architecture.md §Shading), applied in the chapter's space.
    """
    y = luma_601(encoded)
    ratio = scaled_gain(target_encoded, float(y.mean()), _sigma_y(y), sigma, relation)
    return target_encoded + ratio * (y - y.mean())[:, None]


def scaled_gain(target_encoded, mean_y: float, sigma_y: float, sigma=None, relation=None):
    """The ratio ``σ_n/σ_Y`` of equation (6.4), all in [0, 1] units (see :func:`map_scaled`)."""
    if sigma is not None:
        return np.broadcast_to(np.asarray(sigma, dtype=np.float64), (3,)) / sigma_y
    if relation is not None:
        return predict_ratio(relation, target_encoded)
    return np.asarray(target_encoded, dtype=np.float64) / max(mean_y, CONSTANT_SIGMA)


def map_linear(encoded, linear, target_encoded, target_linear):
    """Dichromatic body term with β = 0 in linear light: ``U = α·S``, ``α = Y/mean(Y)``."""
    _sigma_y(relative_luminance(linear))
    alpha = alpha_from_luminance(linear)
    return srgb_encode(synthesise(alpha, target_linear))


def map_interreflection(encoded, linear, target_encoded, target_linear, ridge=RIDGE, notes=None):
    """Two-parameter pixel model ``V_n = g·R_n^m`` carried to a new body colour: ``U_n = g·S'_n^m``.

    ``R`` is the region's geometric-mean colour; ``g`` and ``m`` come from the fixed 2×3 solve of
    :func:`showroom.shading.interreflection_matrix`, with a ridge pulling ``m`` towards 1 where the
    source is nearly grey; ``S'`` is solved so that the result's linear mean is exactly the target
    (:func:`showroom.shading.body_for_mean`).  Unlike (6.3)/(6.4) it lets each pixel's own
    chromaticity shift (translucent yarn, interreflection between fibres) carry over, which is what
    real colourway pairs show (docs/architecture.md §Mapping), and the mean colour is the target's, as a
    spectrophotometer would measure it.
    """
    import logging

    _sigma_y(relative_luminance(linear))
    lin = np.maximum(linear, LOG_FLOOR)
    reference = np.exp(np.log(lin).mean(axis=0))
    target = np.clip(target_linear, LOG_FLOOR, None)

    def solve(r):
        coeffs = interreflection_coefficients(lin, reference, r)
        return coeffs, body_for_mean(coeffs, target)

    said: list[str] = []
    coeffs, body = solve_body_with_ridge(solve, ridge, said)
    if notes is not None:  # the caller reports them (recolour: MappingResult.notes)
        notes.extend(said)
    else:
        for note in said:
            logging.getLogger("showroom").warning("interreflection: %s", note)
    return srgb_encode(interreflection_synthesise(coeffs, body))


MAPPING_METHODS: dict[str, MappingMethod] = {
    m.name: m
    for m in (
        MappingMethod(
            "additive", "encoded", map_additive,
            "U = S + ΔY, encoded device RGB", "Shen & Xin, eq. (6.3)",
        ),
        MappingMethod(
            "scaled", "encoded", map_scaled,
            "U = S + (σ_n/σ_Y)·ΔY, encoded device RGB", "Shen & Xin, eq. (6.4)",
            ("sigma", "relation"),
        ),
        MappingMethod(
            "linear", "linear", map_linear,
            "U = α·S, α = Y/mean(Y), linear light (dichromatic, β = 0)",
            "Shen & Xin, eq. (6.10) with β = 0; docs/architecture.md §Shading",
        ),
        MappingMethod(
            "interreflection", "linear", map_interreflection,
            "U_n = g·S_n^m per pixel, linear light", "showroom; docs/architecture.md §Shading", ("ridge",),
        ),
    )
}

# Chosen by benchmarks/bench_mapping_quality.py (README, "Which mapping method"): the best pixel-wise
# prediction on the real colourway pair it was measured on, and the only family (with "linear")
# whose mean colour is the target's; (6.3)/(6.4) miss it by up to 0.6 ΔE00 on strong textures.
DEFAULT_METHOD = "interreflection"


def validate_method(name: str | None) -> MappingMethod:
    """The registered method of that name; an :class:`InputError` lists the choices."""
    key = validate_choice(name or DEFAULT_METHOD, MAPPING_METHODS, "mapping method",
                          fold=lambda s: s.strip().lower())
    return MAPPING_METHODS[key]


def resolve_target(target: ColourTarget, encoded: np.ndarray, linear: np.ndarray):
    """``(target_encoded, target_linear)`` for a region: ``mean`` resolves to the region's own mean
    in each space; other targets are converted to sRGB (unclipped)."""
    if target.is_mean:
        return encoded.mean(axis=0), linear.mean(axis=0)
    lin = target.linear_srgb()
    return srgb_encode(lin), lin


def _check_float(a, what: str) -> np.ndarray:
    """The public functions take floats in [0, 1]: integer arrays (8-bit code values) are refused
    rather than read as floats, which would clip almost every pixel."""
    a = np.asarray(a)
    if a.dtype.kind != "f":
        raise InputError(
            f"{what} is a {a.dtype} array; pass sRGB-encoded floats in [0, 1] (divide 8-bit values "
            "by 255, 16-bit by 65535), or an image as read to showroom.texture.engine.recolour_image"
        )
    return a


def into_gamut(target: ColourTarget, t_enc, t_lin):
    """``(t_enc, t_lin, in_gamut, notes)``: a resolved target, clipped into the sRGB gamut where
    a linear component lies outside [0, 1] (by more than 1e-6), with the note that says so; the
    one place every mapping path (reference, fused integer and float kernels) clips a target."""
    t_enc, t_lin = np.asarray(t_enc), np.asarray(t_lin)
    notes = []
    in_gamut = bool(np.all(t_lin >= -1e-6) and np.all(t_lin <= 1 + 1e-6))
    if not in_gamut:
        notes.append(
            f"target {target.text} lies outside the sRGB gamut (linear {np.round(t_lin, 4).tolist()});"
            " it was clipped into the gamut"
        )
        t_lin = np.clip(t_lin, 0, 1)
        t_enc = srgb_encode(t_lin)
    return t_enc, t_lin, in_gamut, notes


def target_from_means(target: ColourTarget, mean_encoded, mean_linear):
    """``(t_enc, t_lin, in_gamut, notes)`` of ``target`` for a region whose mean colour is
    ``mean_encoded`` and ``mean_linear`` (read only for the ``mean`` target), brought into the
    gamut by :func:`into_gamut`: :func:`resolve_target` for the fused paths, which know the
    region's means, not its pixels."""
    if target.is_mean:
        t_enc, t_lin = np.asarray(mean_encoded), np.asarray(mean_linear)
    else:
        t_lin = target.linear_srgb()
        t_enc = srgb_encode(t_lin)
    return into_gamut(target, t_enc, t_lin)


def map_pixels(encoded, method="additive", target_encoded=None, target_linear=None, notes=None,
               **params):
    """Map region pixels ``(N, 3)`` (sRGB-encoded, [0, 1]) by a named method; unclipped result.

    ``notes``, a list, collects what the method has to say (the interreflection method's ridge
    fallback); without it the notes are logged."""
    m = validate_method(method)
    _check_float(encoded, "encoded")
    unknown = set(params) - set(m.params)
    if unknown:
        raise InputError(
            f"method {m.name!r} takes no {', '.join(sorted(unknown))}"
            + (f"; it takes {', '.join(m.params)}" if m.params else "")
        )
    encoded = np.asarray(encoded, dtype=np.float64)
    linear = srgb_decode(encoded)
    if target_encoded is None and target_linear is None:
        raise ValueError("a target colour is needed!")
    if target_encoded is None:
        target_encoded = srgb_encode(target_linear)
    if target_linear is None:
        target_linear = srgb_decode(target_encoded)
    if notes is not None and m.fn is map_interreflection:
        params = {**params, "notes": notes}
    return m.fn(encoded, linear, np.asarray(target_encoded), np.asarray(target_linear), **params)


@dataclass
class MappingResult:
    """What :func:`recolour` did: the new colour channels and a JSON-ready report."""

    rgb: np.ndarray
    method: str
    clipped_pixels: int
    region_pixels: int
    target_encoded: np.ndarray
    target_in_gamut: bool
    notes: list[str] = field(default_factory=list)

    def report(self) -> dict:
        return {
            "method": self.method,
            "region_pixels": self.region_pixels,
            "clipped_pixels": self.clipped_pixels,
            "clipped_fraction": self.clipped_pixels / max(self.region_pixels, 1),
            "target_srgb": [round(float(v), 6) for v in self.target_encoded],
            "target_in_srgb_gamut": self.target_in_gamut,
            "notes": self.notes,
        }


def recolour(
    encoded: np.ndarray,
    target: ColourTarget,
    method: str | None = None,
    mask: np.ndarray | None = None,
    **params,
) -> MappingResult:
    """Recolour an sRGB-encoded float image ``(H, W, 3)`` in [0, 1] (the region ``mask``, or all).

    Pixels outside the mask are returned unchanged; the result is clipped to [0, 1] and the
    clipped pixels counted.  The input array is not modified.
    """
    m = validate_method(method)
    encoded = np.asarray(_check_float(encoded, "encoded"), dtype=np.float64)
    if encoded.ndim != 3 or encoded.shape[-1] != 3:
        raise ValueError("encoded must be (H, W, 3)!")
    if mask is not None and mask.shape != encoded.shape[:2]:
        raise InputError(
            f"mask is {mask.shape[1]}x{mask.shape[0]} but the image is "
            f"{encoded.shape[1]}x{encoded.shape[0]}"
        )
    region = encoded[mask] if mask is not None else encoded.reshape(-1, 3)
    linear = srgb_decode(region)
    t_enc, t_lin, in_gamut, notes = into_gamut(target, *resolve_target(target, region, linear))
    mapped = map_pixels(region, m.name, t_enc, t_lin, notes=notes, **params)
    bad = (mapped < 0) | (mapped > 1)
    clipped = int(np.count_nonzero(bad.any(axis=-1)))
    mapped = np.clip(mapped, 0, 1)
    out = encoded.copy()
    if mask is not None:
        out[mask] = mapped
    else:
        out = mapped.reshape(encoded.shape)
    return MappingResult(out, m.name, clipped, region.shape[0], t_enc, in_gamut, notes)
