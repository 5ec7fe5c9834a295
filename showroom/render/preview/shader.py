"""The preview's exact colour mode: pyrender 0.1.45's ``mesh.frag`` patched at run time
(:data:`SHADER_PATCHES`, the Charlie sheen and environment-BRDF helpers in ``SHEEN_GLSL``) and the
renderer classes that use the patched copy and upload showroom's per-material uniforms."""

from __future__ import annotations

import atexit
import contextlib
import functools
import shutil
import tempfile
import threading
from typing import Any
from pathlib import Path

import numpy as np

from .env import PreviewUnavailable, destroy_egl_context, import_pyrender

FRAMEBUFFER_LOCK = threading.RLock()  # re-entered: a segmentation frame sets up a framebuffer


@contextlib.contextmanager
def gl_calls_replaced(module: str = "renderer", **stand_ins):
    """pyrender's renderer (or another of its modules: ``module``, e.g. ``"texture"``) with
    some of its GL calls replaced while the block runs, in the calling thread: each keyword
    names a function of ``pyrender.<module>`` and gives its stand-in, called with the original
    first.  The module's attribute is the process's, so another thread calling it meanwhile
    (another preview uploading a texture) gets the original: the stand-in answers the caller's
    thread only.  Under :data:`FRAMEBUFFER_LOCK`, so that two renderers never swap one at once;
    the originals are put back however the block ends."""
    import importlib

    target = importlib.import_module(f"pyrender.{module}")
    caller = threading.get_ident()

    def scoped(stand_in, original):
        def call(*args, **kwargs):
            if threading.get_ident() == caller:
                return stand_in(original, *args, **kwargs)
            return original(*args, **kwargs)
        return call

    with FRAMEBUFFER_LOCK:
        originals = {name: getattr(target, name) for name in stand_ins}
        for name, stand_in in stand_ins.items():
            setattr(target, name, scoped(stand_in, originals[name]))
        try:
            yield
        finally:
            for name, original in originals.items():
                setattr(target, name, original)

SHEEN_GLSL = """
// 1: linear, unclamped light out, for a float framebuffer (preview/update.py); 0: sRGB.
uniform int showroom_linear_output;
#ifdef TEXCOORD_0_LOC
vec2 showroom_uv(mat4 m) { return (m * vec4(uv_0, 0.0, 1.0)).xy; }
#endif
float showroom_sheen_L(float x, float t) {
    float a = mix(21.5473, 25.3245, t);
    float b = mix(3.82987, 3.32435, t);
    float c = mix(0.19823, 0.16801, t);
    float d = mix(-1.97760, -1.27393, t);
    float e = mix(-4.32054, -4.85967, t);
    return a / (1.0 + b * pow(x, c)) + d * x + e;
}
float showroom_sheen_lambda(float mu, float alpha) {
    float t = (1.0 - alpha) * (1.0 - alpha);
    return mu < 0.5 ? exp(showroom_sheen_L(mu, t))
                    : exp(2.0 * showroom_sheen_L(0.5, t) - showroom_sheen_L(1.0 - mu, t));
}
float showroom_sheen_brdf(float nh, float nv, float nl) {
    float r = max(material.sheen_roughness, 0.07);
    float alpha = r * r;
    float sin2 = max(1.0 - nh * nh, 0.0);
    float D = (2.0 + 1.0 / alpha) * pow(sin2, 0.5 / alpha) / (2.0 * PI);
    float G = 1.0 / (1.0 + showroom_sheen_lambda(nv, alpha) + showroom_sheen_lambda(nl, alpha));
    return D * G / (4.0 * nv * nl);
}
// The GGX environment BRDF's scale and bias for F0 (Karis 2014, "Physically Based Shading on
// Mobile", after Lazarov 2013): the ambient light a coat or a metal reflects.
vec2 showroom_env_brdf(float roughness, float nv) {
    vec4 r = roughness * vec4(-1.0, -0.0275, -0.572, 0.022) + vec4(1.0, 0.0425, 1.04, -0.04);
    float a004 = min(r.x * r.x, exp2(-9.28 * nv)) * r.x + r.y;
    return vec2(-1.04, 1.04) * a004 + r.zw;
}
// Occlusion with the light that bounces inside the occluded region (Jimenez et al. 2016,
// "Practical real-time strategies for accurate indirect occlusion", multi-bounce fit): a light
// surface's crevices are less dark than its occlusion alone says.
vec3 showroom_multibounce(float ao, vec3 albedo) {
    vec3 a = 2.0404 * albedo - 0.3324;
    vec3 b = -4.7951 * albedo + 0.6417;
    vec3 c = 2.7552 * albedo + 0.6903;
    return max(vec3(ao), ((ao * a + b) * ao + c) * ao);
}
// The light the fit above adds through the albedo, over the light the visibility ao lets in:
// its gain ((a·ao + b)·ao + c) less the gain at albedo 0 (which the ideal series makes 1; the
// fit's -0.33·ao² + 0.64·ao - 0.31 there is its error), so linear in the albedo and >= 0 on
// [0, 1].
vec3 showroom_bounce_share(float ao, vec3 albedo) {
    return albedo * ((2.0404 * ao - 4.7951) * ao + 2.7552);
}
#ifdef COLOR_0_LOC
// The traced visibility (preview/visibility.py: r the key light's, g the sky's, b the ground's
// view factor, a the lit ground's) as the fractions it is: interpolated at a point outside its
// triangle (a pixel whose centre a sliver triangle misses; multisampling shades it once, at the
// centre or, for a centroid input, at a covered sample, which a near-degenerate triangle's
// barycentrics still put far out) the vertex colour is extrapolated far outside [0, 1], and the
// occlusion fit's cubic of a negative occlusion lit a dark albedo tens of times over (GLSL 3.30
// §4.3.9).
vec4 showroom_vis() { return clamp(color_multiplier, 0.0, 1.0); }
#endif
// The perceptual roughness a specular lobe takes on a mip-filtered normal map: the texels'
// normals averaged over the pixel's footprint give a normal of length r < 1 (kept so for the
// diffuse, which is linear in it), their spread a von Mises-Fisher lobe of concentration
// κ = (3r − r³)/(1 − r²) (Banerjee et al. 2005), slope variance 1/κ per axis, added to the GGX
// lobe's α²/2 (Toksvig 2005; Han et al. 2007, "Frequency domain normal map filtering"): α'² =
// α² + 2/κ.  r = 1 (no normal map, or texels alike) leaves the roughness as it is.
float showroom_filtered_roughness(float roughness, float len_n) {
    float r = clamp(len_n, 1e-3, 1.0);
    float a = roughness * roughness;
    float a2 = r < 0.9999 ? a * a + 2.0 * (1.0 - r * r) / (3.0 * r - r * r * r) : a * a;
    return sqrt(sqrt(min(a2, 1.0)));
}
float showroom_sheen_E(float mu) {
    float x = clamp(mu, 0.0, 1.0) * 31.0;
    int i = min(int(x), 30);
    return mix(material.sheen_E[i], material.sheen_E[i + 1], x - float(i));
}
// The base's albedo scaling under uniform light: the cosine-weighted mean over incidence of
// min(1 - max(C)E(mu_o), 1 - max(C)E(mu_i)), tabulated per material (sheen_S).
float showroom_sheen_S(float mu) {
    float x = clamp(mu, 0.0, 1.0) * 31.0;
    int i = min(int(x), 30);
    return mix(material.sheen_S[i], material.sheen_S[i + 1], x - float(i));
}
float showroom_sheen_scaling(float nv, float nl) {
    return min(1.0 - material.sheen_weight * showroom_sheen_E(nv),
               1.0 - material.sheen_weight * showroom_sheen_E(nl));
}
"""

# (what pyrender 0.1.45's shaders/mesh.frag says, what the exact mode says instead).
SHADER_PATCHES = (
    # Base-colour textures arrive in linear light (mip-maps then average light): no sRGB decode.
    # (pyrender resolves #ifdef itself from its own defines, so a #define here would be ignored.)
    # Each texture has its own placement (KHR_texture_transform): a uniform per role (a mat4:
    # pyrender 0.1.45 uploads a 3×3 matrix with glUniformMatrix4fv, which fails).
    ("    base_color = base_color * srgb_to_linear(texture(material.base_color_texture, uv_0));\n",
     "    base_color = base_color * texture(material.base_color_texture,"
     " showroom_uv(material.uv_base));\n"),
    # A per-material coat reflectance: 0 for fabrics and diffuse surfaces.
    # and the sheen layer's colour, weight max(C), roughness r and albedo E(μ) at r (32 nodes
    # over μ), the texture placements and the occlusion map's coordinate set and strength.
    ("struct Material {\n    vec3 emissive_factor;\n",
     "struct Material {\n    vec3 emissive_factor;\n    float coat_f0;\n"
     "    vec3 sheen_colour;\n    float sheen_weight;\n    float sheen_roughness;\n"
     "    float sheen_E[32];\n    float sheen_S[32];\n"
     "    mat4 uv_base;\n    mat4 uv_normal;\n    mat4 uv_mr;\n"
     "    mat4 uv_occlusion;\n    int occlusion_set;\n    float occlusion_strength;\n"
     "    vec3 ground_light;\n    vec3 ground_key;\n    vec3 sky_up;\n"),
    # Helpers: a texture's placement, and the Charlie sheen (Estevez & Kulla 2017, as
    # KHR_materials_sheen; showroom.render.mitsuba.sheen has the same model for Mitsuba).
    ("const float min_roughness = 0.04;\n",
     "const float min_roughness = 0.04;\n" + SHEEN_GLSL),
    ("    vec3 dialectric_spec = vec3(min_roughness);\n"
     "    vec3 c_diff = mix(vec3(0.0), base_color.rgb * (1 - min_roughness), 1.0 - metallic);\n",
     "    vec3 dialectric_spec = vec3(material.coat_f0);\n"
     "    vec3 c_diff = mix(vec3(0.0), base_color.rgb, 1.0 - metallic);\n"),
    # No Fresnel at all without a coat (Schlick with F0 = 0 still reflects at grazing angles).
    ("        vec3 F = specular_reflection(info);\n",
     "        vec3 F = any(greaterThan(info.f0, vec3(0.0))) ? specular_reflection(info)"
     " : vec3(0.0);\n"),
    # The diffuse base is weighted by the dielectric's Fresnel alone, (1 − m)·(1 − F_d)·C/π
    # (glTF 2.0 Appendix B; render/mitsuba/gltf.py), not by 1 − F of the F0 mixed towards the
    # base colour by the metallic: that took F_m·(1 − m)·C/π off twice, most in the base's
    # strongest channel (the shoe's part-metallic knit 9 % too dark and less chromatic).
    ("        vec3 diffuse_contrib = (1.0 - F) * c_diff / PI;\n",
     "        float f_d = material.coat_f0 > 0.0 ? material.coat_f0 + (1.0 - material.coat_f0)"
     " * pow(clamp(1.0 - vh, 0.0, 1.0), 5.0) : 0.0;\n"
     "        vec3 diffuse_contrib = (1.0 - f_d) * c_diff / PI;\n"),
    # A normal map's texels are averaged by mip-mapping; diffuse shading is linear in the
    # normal (n·l), so the averaged, shortened normal shades a minified bumpy weave as the mean
    # of its texels' shading: not renormalised (the darkening a path tracer shows; renormalised,
    # a distant weave would shade as if flat).  Interpolated vertex normals are normalised.
    ("    n = normalize(tbn_n * ((2.0 * n - 1.0) * vec3(1.0, 1.0, 1.0)));\n",
     "    n = tbn_n * (2.0 * n - 1.0);\n"),
    # The normal map's own placement, for the lookup and the tangent frame it defines.
    ("    vec3 tex_dx = dFdx(vec3(uv_0, 0.0));\n    vec3 tex_dy = dFdy(vec3(uv_0, 0.0));\n",
     "    vec2 uv_n = showroom_uv(material.uv_normal);\n"
     "    vec3 tex_dx = dFdx(vec3(uv_n, 0.0));\n    vec3 tex_dy = dFdy(vec3(uv_n, 0.0));\n"),
    ("    vec3 n = texture(material.normal_texture, uv_0).rgb;\n",
     "    vec3 n = texture(material.normal_texture, uv_n).rgb;\n"),
    # glTF 2.0 §3.9.2: roughness in the green channel, metallic in the blue (pyrender reads
    # red and green).
    ("    vec2 mr = texture(material.metallic_roughness_texture, uv_0).rg;\n"
     "    roughness = roughness * mr.r;\n    metallic = metallic * mr.g;\n",
     "    vec2 mr = texture(material.metallic_roughness_texture, showroom_uv(material.uv_mr)).gb;\n"
     "    roughness = roughness * mr.x;\n    metallic = metallic * mr.y;\n"),
    # The sheen layer over the base for each light (KHR_materials_sheen albedo scaling).
    ("        vec3 color = nl * radiance * (diffuse_contrib + spec_contrib);\n",
     "        vec3 color = nl * radiance * (diffuse_contrib + spec_contrib);\n"
     "        if (material.sheen_weight > 0.0 && dot(n, l) > 0.0) {\n"
     "            color = color * showroom_sheen_scaling(nv, nl)"
     " + nl * radiance * material.sheen_colour * showroom_sheen_brdf(nh, nv, nl);\n"
     "        }\n"),
    # glTF's occlusion map darkens indirect light only (glTF 2.0 §3.9.3), here the ambient term,
    # which carries the sheen's and the base's response to uniform light (the IBL form of the
    # albedo scaling: 1 − max(C)·E(μo)).  The ambient is a sky above a ground (a hemisphere
    # light): the constant light from above, the ground's reflected light from below, blended
    # by the normal's view factors (1 ± n·up)/2; a coat or a metal reflects it as well, from
    # the mirror direction, by the environment BRDF of its F0 and roughness.
    ("#ifdef HAS_OCCLUSION_TEX\n    float ao = texture(material.occlusion_texture, uv_0).r;\n"
     "    color.xyz *= ao;\n#endif\n", ""),
    ("    color.xyz += base_color.xyz * ambient_light;\n",
     "    float ao = 1.0;\n#ifdef HAS_OCCLUSION_TEX\n#ifdef TEXCOORD_1_LOC\n"
     "    vec2 uv_ao = (material.uv_occlusion * vec4(material.occlusion_set == 1 ? uv_1 : uv_0,"
     " 0.0, 1.0)).xy;\n#else\n    vec2 uv_ao = showroom_uv(material.uv_occlusion);\n#endif\n"
     "    ao = 1.0 + material.occlusion_strength"
     " * (texture(material.occlusion_texture, uv_ao).r - 1.0);\n#endif\n"
     "    vec3 amb = mix(material.ground_light, ambient_light,"
     " clamp(0.5 + 0.5 * dot(normalize(n), material.sky_up), 0.0, 1.0));\n"
     # Traced visibility (preview/visibility.py: g the sky's, b the ground's view factor, a the
     # lit ground's): the ambient is what the vertex sees of each, the ground's light from the
     # area lights (ground_key) by the lit ground (the product's own shadow on it), its
     # occlusion the traced one alone: the physical render uses no occlusion map either
     # (render/mitsuba/scene.py), and the map taken over it (the darker of the two) counted
     # the product's own occlusion twice (the velvet sofa's ambient 0.95 of the physical
     # render's, a dark dye's 0.91; without the map 0.98 / 0.96).
     "#ifdef COLOR_0_LOC\n"
     "    vec4 vis = showroom_vis();\n"
     "    float vis_amb = vis.g + vis.b;\n"
     "    if (vis_amb > 0.001) amb = (vis.g * ambient_light + vis.b * (material.ground_light"
     " - material.ground_key) + vis.a * material.ground_key) / vis_amb;\n"
     "    ao = vis_amb;\n#endif\n"
     "    vec3 ambient_term = base_color.xyz * amb;\n"
     "    if (any(greaterThan(f0, vec3(0.0)))) {\n"
     "        vec3 v_a = normalize(cam_pos - frag_position);\n"
     "        vec3 n_a = normalize(n);\n"
     "        vec3 r_a = reflect(-v_a, n_a);\n"
     "        vec3 amb_r = mix(material.ground_light, ambient_light,"
     " clamp(0.5 + 0.5 * dot(r_a, material.sky_up), 0.0, 1.0));\n"
     "        vec2 ab = showroom_env_brdf(showroom_filtered_roughness(roughness, length(n)),"
     " clamp(dot(n_a, v_a), 0.0, 1.0));\n"
     "        vec3 f_env = f0 * ab.x + ab.y;\n"
     "        float fd_env = material.coat_f0 > 0.0 ? material.coat_f0 * ab.x + ab.y : 0.0;\n"
     "        ambient_term = c_diff * (1.0 - fd_env) * amb + f_env * amb_r;\n"
     "    }\n"
     "    if (material.sheen_weight > 0.0) {\n"
     "        float mu_o = clamp(abs(dot(n, normalize(cam_pos - frag_position))), 0.001, 1.0);\n"
     "        float e = showroom_sheen_E(mu_o);\n"
     "        ambient_term = ambient_term * showroom_sheen_S(mu_o)"
     " + material.sheen_colour * e * amb;\n    }\n"
     "    vec3 ao_rgb = showroom_multibounce(clamp(ao, 0.0, 1.0), base_color.rgb);\n"
     "    color.xyz += ao_rgb * ambient_term;\n"),
    ("    return frag_normal;\n", "    return normalize(frag_normal);\n"),
    # The traced visibility is read where a sample of the primitive lies (centroid; its twin in
    # :data:`VERTEX_PATCHES`): with multisampling, a pixel whose centre is outside a sliver
    # triangle (a UV seam's) was given the vertex colour extrapolated to that centre, far
    # outside [0, 1] (GLSL 3.30 §4.3.9), and the occlusion fit's cubic of a negative ao blew up
    # for a dark albedo (at the navy shoe's eyelet seam, a 3 × 3-pixel spot up to 24 times white).
    ("in vec4 color_multiplier;\n", "centroid in vec4 color_multiplier;\n"),
    # Two-sided sheets (curtains) lit on the side the camera sees.
    ("    vec3 n = normalize(get_normal());\n",
     "    vec3 n = get_normal();\n    if (!gl_FrontFacing) n = -n;\n"),
    # The area light's traced visibility at the vertex (preview/visibility.py, r): its soft
    # shadow; the vertex colour multiplies nothing else.  Then the key's light that reaches the
    # vertex after one or more bounces off the product's own surfaces, the share of the
    # hemisphere they fill (1 − g − b, traced) taken as lit like the vertex itself and as
    # diffuse as its base: E·ρo/(1 − ρo) in the ideal series, o that share, taken as the
    # multi-bounce occlusion fit the ambient term uses (Jimenez et al. 2016), its albedo's part
    # (showroom_bounce_share, ao = 1 − o), linear in the albedo: so the light stays a quadratic
    # of the albedo and a colour change in image space stays exact (update.py; the ideal
    # series' pole near ρo = 1 put it 216 codes off a new frame), reflected as the
    # ambient is (a velvet's base scaled by sheen_S, its sheen by E(μo)).  The velvet sofa's
    # seat and back light each other: in the physical render that is +13 % of the fabric's
    # key light (max_depth 2 against 8, the floor black), which the preview lacked.
    ("#ifdef SPOT_LIGHT_SHADOWS\n        float nl = clamp(dot(n,l), 0.0, 1.0);\n",
     "#ifdef COLOR_0_LOC\n        vec4 vis_k = showroom_vis();\n        res = res * vis_k.r;\n"
     "        float occ_b = clamp(1.0 - vis_k.g - vis_k.b, 0.0, 1.0);\n"
     "        vec3 bounce_b = showroom_bounce_share(1.0 - occ_b, c_diff);\n"
     "        vec3 e_b = radiance * clamp(dot(n, l), 0.0, 1.0) * vis_k.r * bounce_b;\n"
     "        vec3 bounced = c_diff / PI * e_b;\n"
     "        if (material.sheen_weight > 0.0) {\n"
     "            float mu_b = clamp(abs(dot(n, v)), 0.001, 1.0);\n"
     "            bounced = bounced * showroom_sheen_S(mu_b)"
     " + material.sheen_colour * showroom_sheen_E(mu_b) / PI * e_b;\n"
     "        }\n"
     "        res += bounced;\n#endif\n"
     "#ifdef SPOT_LIGHT_SHADOWS\n        float nl = clamp(dot(n,l), 0.0, 1.0);\n"),
    ("#ifdef COLOR_0_LOC\n    color *= color_multiplier;\n#endif\n", ""),
    # Spot lights stand in for area lights: a Lambertian emitter's intensity I₀·cosθ, not
    # pyrender's smooth cone (its inner and outer angles are then unused).
    ("        float attenuation = clamp(cd * las + lao, 0.0, 1.0);\n"
     "        attenuation = attenuation * attenuation * spot_lights[i].intensity;\n",
     "        float attenuation = cd * spot_lights[i].intensity;\n"),
    # The specular lobe of a normal-mapped surface: its mean normal's direction and the
    # roughness its texels' spread adds (showroom_filtered_roughness); the diffuse keeps the
    # averaged, shortened normal (linear in it).  With the shortened normal in the GGX lobe a
    # normal map's highlights changed with the picture's mip level (the clear-coated wicker's key
    # light 15 % brighter than the physical render's at 240 × 180, equal at 96 × 72).
    ("        vec3 spec_contrib = F * G * D / (4.0 * nl * nv + 0.001);\n",
     "        float len_n = length(n);\n"
     "        vec3 n_s = n / max(len_n, 1e-4);\n"
     "        PBRInfo info_s = PBRInfo(clamp(dot(n_s, l), 0.001, 1.0),"
     " clamp(abs(dot(n_s, v)), 0.001, 1.0), clamp(dot(n_s, h), 0.0, 1.0), lh, vh,"
     " showroom_filtered_roughness(roughness, len_n), metalness, f0, c_diff);\n"
     # pyrender's F·G·D / (4·nl·nv) times nl is F·D·V·nl: here n_s's nl over n's, which the
     # line after multiplies in
     "        vec3 spec_contrib = F * geometric_occlusion(info_s) * microfacet_distribution(info_s)"
     " / (4.0 * info_s.nl * info_s.nv + 0.001) * info_s.nl / nl;\n"),
    # Smith's masking-shadowing for GGX, height-correlated (glTF 2.0 Appendix B; the Mitsuba
    # glTF BSDF's), instead of the Schlick-GGX approximation with k = (r + 1)²/8: returns
    # 4·nl·nv·V so that pyrender's F·G·D / (4·nl·nv) is F·D·V.
    ("    float r = info.roughness + 1.0;\n    float k = r * r  / 8.0;\n"
     "    float g1 = info.nv / (info.nv * (1.0 - k) + k);\n"
     "    float g2 = info.nl / (info.nl * (1.0 - k) + k);\n",
     "    float a2 = info.roughness * info.roughness;\n    a2 = a2 * a2;\n"
     "    float g1 = 2.0 * info.nv * info.nl;\n"
     "    float g2 = 1.0 / (info.nl * sqrt(info.nv * info.nv * (1.0 - a2) + a2)"
     " + info.nv * sqrt(info.nl * info.nl * (1.0 - a2) + a2));\n"),
    # Shadow acne: pyrender's depth bias is too small for a spot cone as wide as an area
    # light's (a shadow camera of 171°: coarse texels at grazing angles); five times it is clean
    # (benchmarks/bench_preview.py's living room).
    ("    float bias = max(0.001 * (1.0 - nl), 0.0001) / proj_coords.w;\n",
     "    float bias = max(0.005 * (1.0 - nl), 0.001) / proj_coords.w;\n"),
    # pyrender multiplies the emissive factor in twice.
    ("    color.xyz += emissive * material.emissive_factor;\n", "    color.xyz += emissive;\n"),
    # IEC 61966-2-1 eq. 2 instead of a plain 1/2.2 power; or linear light, unclamped, into
    # a float framebuffer (encoded on the CPU: preview/update.py).
    ("    frag_color = clamp(vec4(pow(color.xyz, vec3(1.0/2.2)), color.a * base_color.a), "
     "0.0, 1.0);\n",
     "    vec3 lin = clamp(color.xyz, 0.0, 1.0);\n"
     "    vec3 enc = mix(12.92 * lin, 1.055 * pow(lin, vec3(1.0 / 2.4)) - 0.055,"
     " step(vec3(0.0031308), lin));\n"
     "    frag_color = vec4(showroom_linear_output == 1 ? max(color.xyz, 0.0) : enc,"
     " clamp(color.a * base_color.a, 0.0, 1.0));\n"),
)


# (what pyrender 0.1.45's shaders/mesh.vert says, what the exact mode says instead): the
# interpolation qualifier of the traced visibility, which must match the fragment shader's
# (GLSL 3.30 §4.3.4, §4.3.9).
VERTEX_PATCHES = (
    ("out vec4 color_multiplier;\n", "centroid out vec4 color_multiplier;\n"),
)


def patch_shader(text: str, patches=SHADER_PATCHES) -> str:
    """``text`` (pyrender 0.1.45's mesh.frag, or with :data:`VERTEX_PATCHES` its mesh.vert)
    with every one of ``patches`` applied (each ``old`` must occur exactly once)."""
    for old, new in patches:
        if text.count(old) != 1:
            raise PreviewUnavailable(
                "pyrender's shaders are not the ones the exact colour mode patches (pyrender "
                f"0.1.45); use --colour gamma (missing: {old.strip()[:50]!r})"
            )
        text = text.replace(old, new)
    return text


@functools.lru_cache(maxsize=1)
def shader_dir() -> str:
    """A per-process copy of pyrender's shaders with mesh.frag and mesh.vert patched (removed
    at exit)."""
    import pyrender

    src = Path(pyrender.__file__).resolve().parent / "shaders"
    dst = Path(tempfile.mkdtemp(prefix="showroom-shaders-"))
    atexit.register(shutil.rmtree, dst, True)
    for f in src.iterdir():
        if f.is_file():
            shutil.copyfile(f, dst / f.name)
    (dst / "mesh.frag").write_text(patch_shader((src / "mesh.frag").read_text()))
    (dst / "mesh.vert").write_text(patch_shader((src / "mesh.vert").read_text(),
                                                VERTEX_PATCHES))
    return str(dst)


def _set_material_uniforms(program, m) -> None:
    """The patched shader's per-material uniforms: the coat's F0 and the material's own
    (placements, occlusion, sheen; :data:`DEFAULT_UNIFORMS` where it has none)."""
    program.set_uniform("material.coat_f0", float(getattr(m, "showroom_coat_f0", 0.0)))
    uniforms = getattr(m, "showroom_uniforms", None) or DEFAULT_UNIFORMS
    for name, value in uniforms.items():
        if name in ("sheen_E", "sheen_S"):  # arrays: one uniform per element
            for k, v in enumerate(value):
                program.set_uniform(f"material.{name}[{k}]", float(v))
        else:
            program.set_uniform(f"material.{name}", value)


@functools.lru_cache(maxsize=1)
def showroom_classes():
    """pyrender's ``Renderer`` and ``OffscreenRenderer`` using the patched shader and setting the
    per-material coat uniform (classes made on first use: pyrender is imported lazily)."""
    pyrender = import_pyrender()
    import pyrender.renderer as renderer_module
    from pyrender.constants import RenderFlags
    from pyrender.renderer import Renderer
    from pyrender.shader_program import ShaderProgramCache

    class ShowroomRenderer(Renderer):
        samples = 4  # MSAA samples of the main framebuffer (pyrender: always 4)
        # The passes drawn without the showroom's material uniforms.
        plain_passes = RenderFlags.DEPTH_ONLY | RenderFlags.SEG | RenderFlags.FLAT

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._program_cache = ShaderProgramCache(shader_dir=shader_dir())

        def _configure_main_framebuffer(self):
            # pyrender hard-codes 4 samples in this call; substitute ours while it runs (the
            # module-level lock keeps two renderers from swapping the function at once).
            samples = int(self.samples)
            with gl_calls_replaced(glRenderbufferStorageMultisample=(
                    lambda original, target, _n, fmt, w, h: original(target, samples, fmt, w, h))):
                super()._configure_main_framebuffer()

        def render(self, scene, flags, seg_node_map=None):
            if not flags & RenderFlags.SEG:
                return super().render(scene, flags, seg_node_map)
            # pyrender turns multisampling off for segmentation; kept on, a segmentation
            # render gives each pixel's coverage, as anti-aliased as the colour frame.
            with gl_calls_replaced(glDisable=lambda original, cap: (
                    None if cap == renderer_module.GL_MULTISAMPLE else original(cap))):
                return super().render(scene, flags, seg_node_map)

        def _bind_and_draw_primitive(self, primitive, pose, program, flags):
            if not flags & self.plain_passes:
                _set_material_uniforms(program, primitive.material)
            super()._bind_and_draw_primitive(primitive, pose, program, flags)

    class PreviewOffscreenRenderer(pyrender.OffscreenRenderer):
        """pyrender's off-screen renderer with the patched renderer (``patched``) and an EGL
        clean-up that leaves the other renderers of the process alive."""

        def __init__(self, width, height, samples=4, patched=True):
            self._samples, self._patched = samples, patched
            super().__init__(width, height)

        def _create(self):
            super()._create()  # makes the context current and a stock Renderer (no GL objects yet)
            unpack_rows_tightly()
            if self._patched:
                self._renderer = ShowroomRenderer(self.viewport_width, self.viewport_height,
                                                  self.point_size)
                self._renderer.samples = self._samples

        def delete(self):
            # pyrender's OffscreenRenderer.delete but for its closing gc.collect(): a full
            # collection of the process's heap (0.16 s here, the GIL held throughout, once per
            # preview closed), where the context and its objects are gone already
            platform = self._platform
            if platform is None:
                return
            if hasattr(platform, "_egl_context"):
                platform.delete_context = functools.partial(destroy_egl_context, platform)
            platform.make_current()
            self._renderer.delete()
            platform.delete_context()
            self._renderer = self._platform = None

    return ShowroomRenderer, PreviewOffscreenRenderer


def unpack_rows_tightly() -> None:
    """Texel rows uploaded to the current context are packed (GL_UNPACK_ALIGNMENT 1).

    pyrender uploads RGB textures as tightly packed bytes but leaves OpenGL's default row
    alignment of 4 bytes (OpenGL 4.6 §8.4.4.1): a texture whose width·3 is not a multiple of 4
    (any odd width) was read with each row shifted, shearing the image and rotating its channels.
    """
    from OpenGL.GL import GL_UNPACK_ALIGNMENT, glPixelStorei

    glPixelStorei(GL_UNPACK_ALIGNMENT, 1)


DEFAULT_UNIFORMS: dict[str, Any] = {
    "sheen_colour": np.zeros(3, np.float32), "sheen_weight": 0.0, "sheen_roughness": 0.5,
    "uv_base": np.eye(4, dtype=np.float32), "uv_normal": np.eye(4, dtype=np.float32),
    "uv_mr": np.eye(4, dtype=np.float32), "uv_occlusion": np.eye(4, dtype=np.float32),
    "occlusion_set": 0, "occlusion_strength": 1.0,
    "ground_light": np.zeros(3, np.float32), "ground_key": np.zeros(3, np.float32),
    "sky_up": np.array([0.0, 1.0, 0.0], np.float32),
}


def uv4(m3) -> np.ndarray:
    """A 3×3 homogeneous texture placement as the 4×4 the shader takes (u, v, 0, 1)."""
    m = np.eye(4, dtype=np.float32)
    m3 = np.asarray(m3, dtype=np.float64)
    m[:2, :2], m[:2, 3] = m3[:2, :2], m3[:2, 2]
    return m
