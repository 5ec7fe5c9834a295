"""Cloth sheen as glTF's KHR_materials_sheen defines it: the "Charlie" microfacet sheen BRDF of
Estevez & Kulla (2017, "Production Friendly Microfacet Sheen BRDF") layered over a base BSDF with
the extension's albedo scaling, as a Mitsuba 3 Python BSDF, and the same model in NumPy (for
tables, tests and the preview).

The model (KHR_materials_sheen, "BRDF" and "Albedo-scaling technique"; α = r², r the perceptual
``sheenRoughness``, clamped to ≥ 0.07 as the glTF Sample Viewer does, since the distribution
degenerates at 0):

    D(θh) = (2 + 1/α) · sin(θh)^(1/α) / (2π)                        (Estevez & Kulla eq. 2)
    Λ(μ)  = exp(L(μ)) for μ < ½,  exp(2 L(½) − L(1 − μ)) otherwise    (their eq. 3)
    L(x)  = a / (1 + b·x^c) + d·x + e, (a…e) interpolated between the r = 0 and r = 1 fits
            of their Table 1 by (1 − α)²
    V     = 1 / ((1 + Λ(μo) + Λ(μi)) · 4 μo μi)                     (their §3, Smith-style)
    f     = C_sheen(λ) · D · V
    layer = f + base · min(1 − max(C)·E(μo), 1 − max(C)·E(μi))

``E(μ)`` is the sheen's directional albedo ∫ D V cosθi dωi for a white sheen, integrated here
numerically (:func:`albedo_table`, a 32 × 32 table over μ and r, bilinear between nodes); ``max(C)``
the largest channel of the glTF sheen colour (a scalar, so the base is darkened without a hue of
its own, as the extension says).  In Mitsuba the sheen colour ``C_sheen(λ)`` is a spectrum: the
RGB ``sheenColorFactor`` recovered to a smooth reflectance like every other glTF colour
(:func:`sheen_spectrum`, which the preview takes too).

Plugin ``showroom_sheen`` parameters: ``base`` (a nested BSDF), ``sheen_colour`` (a spectral
texture), ``sheen_weight`` (a float or a one-channel texture: ``max(C)`` per texel),
``sheen_roughness`` (a float or a one-channel texture: r).  Sampling picks the sheen lobe (cosine
hemisphere) or the base's own sampling by the lobes' albedo estimates and weighs by the mixture's
pdf, so the estimator is unbiased for any choice.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ...colour.cie import OBSERVER_2
from ...colour.spaces import linear_srgb_to_XYZ
from ...io.spectrum_syntax import recover_reflectance
from ...model.spectrum import Spectrum
from .register import put_params, register_plugin

__all__ = [
    "SHEEN_PLUGIN",
    "MIN_SHEEN_ROUGHNESS",
    "LAMBDA_FIT",
    "charlie_D",
    "sheen_lambda",
    "charlie_V",
    "sheen_brdf",
    "directional_albedo",
    "albedo_table",
    "albedo_lookup",
    "albedo_scaling",
    "register_sheen_plugin",
    "sheen_spectrum",
]

SHEEN_PLUGIN = "showroom_sheen"
# The glTF Sample Viewer's (and Enterprise PBR 2021x's) lower bound on the sheen roughness.
MIN_SHEEN_ROUGHNESS = 0.07
# Estevez & Kulla 2017, Table 1: the fit of L(x) at r = 0 and r = 1 (a, b, c, d, e).
LAMBDA_FIT = {
    0.0: (25.3245, 3.32435, 0.16801, -1.27393, -4.85967),
    1.0: (21.5473, 3.82987, 0.19823, -1.97760, -4.32054),
}
TABLE_SIZE = 32  # nodes along μ and along r


def _alpha(roughness):
    r = np.maximum(np.asarray(roughness, dtype=np.float64), MIN_SHEEN_ROUGHNESS)
    return r * r


def charlie_D(cos_h, alpha):
    """The Charlie distribution of normals (Estevez & Kulla eq. 2), α = r²."""
    cos_h = np.clip(np.asarray(cos_h, dtype=np.float64), -1.0, 1.0)
    alpha = np.asarray(alpha, dtype=np.float64)
    sin2 = np.maximum(1.0 - cos_h * cos_h, 0.0)
    return (2.0 + 1.0 / alpha) * sin2 ** (0.5 / alpha) / (2.0 * math.pi)


def _L(x, alpha):
    t = (1.0 - np.asarray(alpha, dtype=np.float64)) ** 2
    p0, p1 = (np.asarray(LAMBDA_FIT[k]) for k in (0.0, 1.0))
    a, b, c, d, e = (p1[i] + (p0[i] - p1[i]) * t for i in range(5))
    return a / (1.0 + b * np.abs(x) ** c) + d * x + e


def sheen_lambda(cos_theta, alpha):
    """Λ(μ) of Estevez & Kulla eq. 3 (their curve fit, symmetric about μ = ½ in the log)."""
    mu = np.abs(np.asarray(cos_theta, dtype=np.float64))
    return np.where(mu < 0.5, np.exp(_L(mu, alpha)),
                    np.exp(2.0 * _L(0.5, alpha) - _L(1.0 - mu, alpha)))


def charlie_V(cos_o, cos_i, alpha):
    """The visibility term G / (4 μo μi) with G = 1 / (1 + Λ(μo) + Λ(μi))."""
    cos_o = np.asarray(cos_o, dtype=np.float64)
    cos_i = np.asarray(cos_i, dtype=np.float64)
    g = 1.0 / (1.0 + sheen_lambda(cos_o, alpha) + sheen_lambda(cos_i, alpha))
    return g / np.maximum(4.0 * cos_o * cos_i, 1e-12)


def sheen_brdf(wo, wi, roughness):
    """The white sheen BRDF ``D·V`` (no cosine) for unit vectors in the local frame (z the
    normal), ``(..., 3)`` each; 0 below the horizon."""
    wo = np.asarray(wo, dtype=np.float64)
    wi = np.asarray(wi, dtype=np.float64)
    alpha = _alpha(roughness)
    h = wo + wi
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-300)
    co, ci = wo[..., 2], wi[..., 2]
    f = charlie_D(h[..., 2], alpha) * charlie_V(co, ci, alpha)
    return np.where((co > 0) & (ci > 0), f, 0.0)


def directional_albedo(cos_o, roughness, n: int = 96) -> np.ndarray:
    """E(μo) = ∫ D·V·cosθi dωi of the white sheen, by the midpoint rule on an ``n × 2n`` grid
    of (θi, φi) (φ over half the circle, doubled: the lobe is symmetric about the plane of
    incidence).  Vectorised over ``cos_o``; ``roughness`` a scalar r."""
    mu = np.atleast_1d(np.clip(np.asarray(cos_o, dtype=np.float64), 1e-4, 1.0))
    t = (np.arange(n) + 0.5) * (0.5 * math.pi / n)
    p = (np.arange(2 * n) + 0.5) * (math.pi / (2 * n))
    st, ct = np.sin(t)[:, None], np.cos(t)[:, None]
    wi = np.stack(np.broadcast_arrays(st * np.cos(p), st * np.sin(p), ct), -1)  # (n, 2n, 3)
    weight = 2.0 * (0.5 * math.pi / n) * (math.pi / (2 * n))
    # every μo at once: (μo, θi, φi); each μo's grid summed as one contiguous row, as np.sum
    # sums one grid (the same pairwise order: the same numbers as a loop over μo)
    wo = np.stack([np.sqrt(np.maximum(1.0 - mu * mu, 0.0)), np.zeros_like(mu), mu], -1)
    f = sheen_brdf(np.broadcast_to(wo[:, None, None, :], (len(mu),) + wi.shape), wi, roughness)
    out = (f * wi[..., 2] * st).reshape(len(mu), -1).sum(axis=1) * weight
    return out.reshape(np.shape(cos_o)) if np.ndim(cos_o) else out[0]


@functools.lru_cache(maxsize=1)
def albedo_table(size: int = TABLE_SIZE) -> np.ndarray:
    """``(size, size)`` E over r (rows, 0…1) × μ (columns, 0…1), read-only."""
    mu = np.linspace(0.0, 1.0, size)
    rows = [directional_albedo(mu, r, n=64) for r in np.linspace(0.0, 1.0, size)]
    table = np.clip(np.array(rows), 0.0, 1.0)
    table.setflags(write=False)
    return table


def albedo_lookup(cos_theta, roughness) -> np.ndarray:
    """E(μ, r) from :func:`albedo_table`, bilinear between its nodes (as the BSDF reads it)."""
    table = albedo_table()
    n = table.shape[0]
    x = np.clip(np.asarray(cos_theta, dtype=np.float64), 0.0, 1.0) * (n - 1)
    y = np.clip(np.asarray(roughness, dtype=np.float64), 0.0, 1.0) * (n - 1)
    x0 = np.minimum(np.floor(x).astype(int), n - 2)
    y0 = np.minimum(np.floor(y).astype(int), n - 2)
    fx, fy = x - x0, y - y0
    v0 = table[y0, x0] * (1 - fx) + table[y0, x0 + 1] * fx
    v1 = table[y0 + 1, x0] * (1 - fx) + table[y0 + 1, x0 + 1] * fx
    return v0 * (1 - fy) + v1 * fy


def albedo_scaling(cos_o, cos_i, weight, roughness) -> np.ndarray:
    """The base layer's factor ``min(1 − w·E(μo), 1 − w·E(μi))`` (KHR_materials_sheen)."""
    w = np.asarray(weight, dtype=np.float64)
    return np.minimum(1.0 - w * albedo_lookup(cos_o, roughness),
                      1.0 - w * albedo_lookup(cos_i, roughness))


# --- the Mitsuba plugin --------------------------------------------------------------------------



@functools.lru_cache(maxsize=256)
def sheen_spectrum(rgb: tuple[float, float, float]):
    """The sheen colour (linear Rec. 709) as a reflectance-like spectrum: constant where the
    channels are equal, else recovered as glTF base colours are (Jakob & Hanika 2019, D65)."""
    c = np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0)
    if np.ptp(c) < 1e-9:
        return Spectrum.constant(float(c[0]), name="sheen")
    return recover_reflectance(linear_srgb_to_XYZ(c), "D65", OBSERVER_2, name="sheen",
                               source=f"sheen colour {[round(float(v), 4) for v in c]}",
                               warn=False)


def _bilinear(mi, dr, table, n: int, mu, r, active):
    """The ``n × n`` albedo table (:func:`albedo_table`, flattened, rows by r) at ``(μ, r)``,
    bilinear between nodes, per lane (the JIT variants' :func:`albedo_lookup`)."""
    x = dr.clip(mu, 0.0, 1.0) * (n - 1)
    y = r * (n - 1)
    x0 = dr.minimum(mi.UInt32(x), n - 2)
    y0 = dr.minimum(mi.UInt32(y), n - 2)
    fx, fy = x - mi.Float(x0), y - mi.Float(y0)
    i = y0 * n + x0
    g = lambda k: dr.gather(mi.Float, table, k, active)  # noqa: E731
    v0 = dr.lerp(g(i), g(i + 1), fx)
    v1 = dr.lerp(g(i + n), g(i + n + 1), fx)
    return dr.lerp(v0, v1, fy)


def _lambda_dr(dr, mu, alpha):
    """Λ(μ) of Estevez & Kulla 2017 (eq. 3, Table 1 interpolated by (1 − α)²) on Dr.Jit arrays:
    :func:`sheen_lambda`."""
    t = dr.square(1.0 - alpha)
    p0, p1 = LAMBDA_FIT[0.0], LAMBDA_FIT[1.0]
    a, b, c, d, e = (p1[k] + (p0[k] - p1[k]) * t for k in range(5))

    def L(x):
        return a / (1.0 + b * dr.power(x, c)) + d * x + e

    return dr.select(mu < 0.5, dr.exp(L(mu)), dr.exp(2.0 * L(0.5) - L(1.0 - mu)))


def _white_sheen_cos(mi, dr, wi, wo, r):
    """A white sheen's D·V·cosθi (no colour) for perceptual roughness ``r`` on Dr.Jit arrays:
    :func:`sheen_brdf` times cosθi."""
    alpha = dr.square(dr.maximum(r, MIN_SHEEN_ROUGHNESS))
    co = mi.Frame3f.cos_theta(wi)
    ci = mi.Frame3f.cos_theta(wo)
    h = dr.normalize(wi + wo)
    sin2 = dr.maximum(1.0 - dr.square(mi.Frame3f.cos_theta(h)), 0.0)
    D = (2.0 + 1.0 / alpha) * dr.power(sin2, 0.5 / alpha) * (0.5 / dr.pi)
    mu_o, mu_i = dr.clip(co, 1e-4, 1.0), dr.clip(ci, 1e-4, 1.0)
    G = 1.0 / (1.0 + _lambda_dr(dr, mu_o, alpha) + _lambda_dr(dr, mu_i, alpha))
    return D * G / (4.0 * mu_o)  # × cosθi / (4 μo μi)


def _texture_or_none(props, name: str, default: float):
    """The plugin parameter ``name`` as a texture where it is given, else ``None`` (the code
    then uses its default without evaluating a texture)."""
    return props.get_texture(name, default) if name in props else None

def _layer_flags(mi, base) -> tuple[int, list[int]]:
    """The layer's BSDF flags and its components' (the sheen lobe first, then the base's)."""
    flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.SpatiallyVarying
    components = [int(flags)] + [base.flags(i) for i in range(base.component_count())]
    return int(flags) | int(base.flags()), components


def _sample_layer(mi, dr, bsdf, ctx, si, sample1, sample2, active):
    """One sample of the layer: the sheen lobe (cosine hemisphere) with the probability of its
    albedo estimate, else the base's own sampling, weighed by the mixture's pdf (unbiased for
    any choice of probability)."""
    r, w = bsdf._params(si, active)
    p = bsdf._sample_prob(si, r, w, active)
    pick_sheen = active & (sample1 < p)
    s1 = dr.select(pick_sheen, sample1, (sample1 - p) / dr.maximum(1.0 - p, 1e-6))
    bs, _ = bsdf.m_base.sample(ctx, si, s1, sample2, active & ~pick_sheen)
    wo_sheen = mi.warp.square_to_cosine_hemisphere(sample2)
    bs.wo = dr.select(pick_sheen, wo_sheen, bs.wo)
    bs.sampled_type = dr.select(pick_sheen, mi.UInt32(int(mi.BSDFFlags.DiffuseReflection)),
                                bs.sampled_type)
    bs.sampled_component = dr.select(pick_sheen, mi.UInt32(0), bs.sampled_component + 1)
    bs.eta = dr.select(pick_sheen, 1.0, bs.eta)
    value, pdf = bsdf._eval_pdf(ctx, si, bs.wo, active)
    bs.pdf = pdf
    ok = active & (pdf > 0) & (mi.Frame3f.cos_theta(si.wi) > 0)
    weight = dr.select(ok, value / dr.maximum(pdf, 1e-12), 0.0)
    return bs, weight


def _make_sheen_class(mi, dr):
    # the albedo table (a second or two of quadrature) is made when a sheen BSDF is, not when
    # the plugin is registered: a scene without sheen (every render registers the plugin)
    # never pays for it
    n = TABLE_SIZE

    class SheenBSDF(mi.BSDF):
        """Charlie sheen over a base BSDF (module docstring)."""

        def __init__(self, props):
            super().__init__(props)
            self.m_base = props["base"]
            self.m_colour = _texture_or_none(props, "sheen_colour", 1.0)
            self.m_weight = _texture_or_none(props, "sheen_weight", 1.0)
            self.m_rough = _texture_or_none(props, "sheen_roughness", 0.5)
            self.m_jit = bool(dr.is_jit_v(mi.Float))
            flat = np.ascontiguousarray(albedo_table(), dtype=np.float32).ravel()
            self.m_table = mi.Float(flat) if self.m_jit else flat.astype(np.float64)
            self.m_flags, self.m_components = _layer_flags(mi, self.m_base)

        # -- pieces

        def _params(self, si, active):
            r = mi.Float(0.5) if self.m_rough is None else self.m_rough.eval_1(si, active)
            r = dr.clip(r, 0.0, 1.0)
            w = mi.Float(1.0) if self.m_weight is None else self.m_weight.eval_1(si, active)
            return r, w

        def _albedo(self, mu, r, active):
            if not self.m_jit:  # scalar variants: one ray at a time
                return mi.Float(float(albedo_lookup(float(mu), float(r))))
            return _bilinear(mi, dr, self.m_table, n, mu, r, active)

        def _colour(self, si, active):
            return mi.UnpolarizedSpectrum(1.0) if self.m_colour is None else \
                self.m_colour.eval(si, active)

        def _sample_prob(self, si, r, w, active):
            e = w * self._albedo(mi.Frame3f.cos_theta(si.wi), r, active)
            return dr.select(w > 0, dr.clip(e / (e + 0.5 * (1.0 - e) + 1e-6), 0.1, 0.9), 0.0)

        def _eval_pdf(self, ctx, si, wo, active):
            r, w = self._params(si, active)
            co = mi.Frame3f.cos_theta(si.wi)
            ci = mi.Frame3f.cos_theta(wo)
            up = active & (co > 0) & (ci > 0)
            base_value, base_pdf = self.m_base.eval_pdf(ctx, si, wo, active)
            scale = dr.minimum(1.0 - w * self._albedo(co, r, up), 1.0 - w * self._albedo(ci, r, up))
            sheen = self._colour(si, up) * _white_sheen_cos(mi, dr, si.wi, wo, r)
            value = dr.select(up, sheen + base_value * scale, base_value)
            p = self._sample_prob(si, r, w, active)
            pdf = (1.0 - p) * base_pdf + p * dr.select(up, mi.warp.square_to_cosine_hemisphere_pdf(wo), 0.0)
            return value, pdf

        # -- the BSDF interface

        def eval(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)[0]

        def pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)[1]

        def eval_pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            return _sample_layer(mi, dr, self, ctx, si, sample1, sample2, active)

        def eval_diffuse_reflectance(self, si, active=True):
            return self.m_base.eval_diffuse_reflectance(si, active)

        def traverse(self, callback):
            put_params(callback, mi, base=self.m_base, sheen_colour=self.m_colour)

        def to_string(self):
            return f"SheenBSDF[base={self.m_base}]"

    return SheenBSDF


def register_sheen_plugin() -> None:
    """Register ``showroom_sheen`` for Mitsuba's current variant (a no-op when done already)."""
    register_plugin("bsdf", SHEEN_PLUGIN, _make_sheen_class)
