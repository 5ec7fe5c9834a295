"""glTF 2.0's metallic-roughness BRDF (glTF 2.0 Appendix B) as a Mitsuba 3 Python BSDF.

A glTF file's materials mean this model, which renderers of the format (and the pyrender
preview's shader) implement; Mitsuba's ``roughplastic`` is a physically layered coat instead,
whose rough interface traps light (at GGX α = 1 it reflects 0.21 of a 0.5 diffuse head-on, the
glTF model about 0.49), so a glTF product rendered with it is much darker than authored.

    f = (1 − m)·[(1 − F_d)·C/π + F_d·D·V] + m·F_m·D·V
    F_d = F0 + (1 − F0)(1 − v·h)⁵ (Schlick 1994, F0 = ((η − 1)/(η + 1))², 0.04 for glTF's 1.5),
    F_m = C + (1 − C)(1 − v·h)⁵, D = GGX (Trowbridge–Reitz) with α = r²,
    V = ½ / (μi √(μo²(1 − α²) + α²) + μo √(μi²(1 − α²) + α²))  (height-correlated Smith)

with ``C`` the base colour (a spectral texture: dye × the upsampled base-colour map), ``m`` the
metallic and ``r`` the perceptual roughness (floats or one-channel textures: a
metallicRoughnessTexture's blue and green channels times the factors); r is clamped to ≥ 0.04 as
the preview's shader (pyrender) does.

Plugin ``showroom_gltf_pbr``: ``base_color``, ``metallic``, ``roughness``, ``f0``.  Sampling:
GGX visible normals (Heitz 2018) with probability 0.2 + 0.8·m, else the cosine hemisphere,
weighed by the mixture's pdf.
"""

from __future__ import annotations

from .register import put_params, register_plugin

__all__ = ["GLTF_PLUGIN", "MIN_ROUGHNESS", "register_gltf_plugin"]

GLTF_PLUGIN = "showroom_gltf_pbr"
MIN_ROUGHNESS = 0.04  # pyrender's min_roughness (shaders/mesh.frag)


def _ggx(mi, alpha):
    """Mitsuba's GGX distribution of roughness ``alpha``, visible normals sampled."""
    return mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)


def _gltf_brdf_cos(mi, dr, wi, wo, h, base, metallic, alpha, f0):
    """glTF 2.0 Appendix B's BRDF times cosθi: mix(dielectric, metal, metallic) with the GGX
    distribution D, the height-correlated Smith visibility V and Schlick's Fresnel; the
    dielectric's Fresnel from ``f0``, the metal's from the base colour."""
    co, ci = mi.Frame3f.cos_theta(wi), mi.Frame3f.cos_theta(wo)
    a2 = dr.square(alpha)
    nh = mi.Frame3f.cos_theta(h)
    D = a2 / (dr.pi * dr.square(dr.square(nh) * (a2 - 1.0) + 1.0))
    mu_o, mu_i = dr.maximum(co, 1e-6), dr.maximum(ci, 1e-6)
    V = 0.5 / (mu_i * dr.sqrt(dr.square(mu_o) * (1.0 - a2) + a2)
               + mu_o * dr.sqrt(dr.square(mu_i) * (1.0 - a2) + a2))
    schlick = dr.power(1.0 - dr.clip(dr.dot(wi, h), 0.0, 1.0), 5.0)
    f_d = f0 + (1.0 - f0) * schlick
    f_m = base + (1.0 - base) * schlick
    dielectric = (1.0 - f_d) * base * dr.inv_pi + f_d * D * V
    return ((1.0 - metallic) * dielectric + metallic * f_m * D * V) * ci


def _make_class(mi, dr):
    class GltfPbrBSDF(mi.BSDF):
        """glTF 2.0's metallic-roughness BRDF (module docstring)."""

        def __init__(self, props):
            super().__init__(props)
            self.m_base = props.get_texture("base_color", 0.5) if "base_color" in props else None
            self.m_metal = props.get_texture("metallic", 0.0) if "metallic" in props else None
            self.m_rough = props.get_texture("roughness", 1.0) if "roughness" in props else None
            self.m_f0 = float(props.get("f0", 0.04))
            flags = (mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.GlossyReflection
                     | mi.BSDFFlags.FrontSide | mi.BSDFFlags.SpatiallyVarying)
            self.m_flags = int(flags)
            self.m_components = [int(mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide),
                                 int(mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide)]

        def _params(self, si, active):
            m = mi.Float(0.0) if self.m_metal is None else self.m_metal.eval_1(si, active)
            r = mi.Float(1.0) if self.m_rough is None else self.m_rough.eval_1(si, active)
            alpha = dr.square(dr.clip(r, MIN_ROUGHNESS, 1.0))
            return dr.clip(m, 0.0, 1.0), alpha

        def _base(self, si, active):
            return mi.UnpolarizedSpectrum(0.5) if self.m_base is None else \
                self.m_base.eval(si, active)

        def _eval_pdf(self, si, wo, active):
            m, alpha = self._params(si, active)
            co = mi.Frame3f.cos_theta(si.wi)
            ci = mi.Frame3f.cos_theta(wo)
            up = active & (co > 0) & (ci > 0)
            h = dr.normalize(si.wi + wo)
            value = _gltf_brdf_cos(mi, dr, si.wi, wo, h, self._base(si, up), m, alpha, self.m_f0)
            value = dr.select(up, value, 0.0)
            p_spec = 0.2 + 0.8 * m
            pdf_spec = _ggx(mi, alpha).pdf(si.wi, h) / (4.0 * dr.maximum(dr.dot(wo, h), 1e-6))
            pdf = (1.0 - p_spec) * mi.warp.square_to_cosine_hemisphere_pdf(wo) + p_spec * pdf_spec
            return value, dr.select(up, pdf, 0.0)

        def eval(self, ctx, si, wo, active=True):
            return self._eval_pdf(si, wo, active)[0]

        def pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(si, wo, active)[1]

        def eval_pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            m, alpha = self._params(si, active)
            p_spec = 0.2 + 0.8 * m
            spec = sample1 < p_spec
            normal, _ = _ggx(mi, alpha).sample(si.wi, sample2)
            wo_spec = mi.reflect(si.wi, normal)
            wo_diff = mi.warp.square_to_cosine_hemisphere(sample2)
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = dr.select(spec, wo_spec, wo_diff)
            bs.eta = 1.0
            bs.sampled_component = dr.select(spec, mi.UInt32(1), mi.UInt32(0))
            bs.sampled_type = dr.select(spec, mi.UInt32(int(mi.BSDFFlags.GlossyReflection)),
                                        mi.UInt32(int(mi.BSDFFlags.DiffuseReflection)))
            value, pdf = self._eval_pdf(si, bs.wo, active)
            bs.pdf = pdf
            ok = active & (pdf > 0)
            return bs, dr.select(ok, value / dr.maximum(pdf, 1e-12), 0.0)

        def eval_diffuse_reflectance(self, si, active=True):
            m, _ = self._params(si, active)
            return self._base(si, active) * (1.0 - m)

        def traverse(self, callback):
            put_params(callback, mi, base_color=self.m_base)

        def to_string(self):
            return f"GltfPbrBSDF[f0={self.m_f0}]"

    return GltfPbrBSDF


def register_gltf_plugin() -> None:
    """Register ``showroom_gltf_pbr`` for Mitsuba's current variant (once per variant)."""
    register_plugin("bsdf", GLTF_PLUGIN, _make_class)
