"""The page's 3-D view shades with glTF 2.0 Appendix B's BRDF, the physical render's
(render/mitsuba/gltf.py), not three.js's own energy-compensated one: flat quads of a rough metal,
a smoother metal, a half-metal and a rough white dielectric, head-on under a uniform white
environment, in the page's own viewer (index.html, app.js; common.js's shadeAsGltf), each
reflect what the Appendix B BRDF integrated here over the hemisphere says (numbers from the
formula, not from the page).  Under a uniform environment three.js's image-based light is exact
(the filtered environment is the same radiance at every roughness), so what is left is the BRDF.
Skipped where Chromium or the viewer is missing (the session's one Chromium and showroom
server, tests/conftest.py)."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from conftest import CHROMIUM

if not CHROMIUM.is_file():
    pytest.skip("no system Chromium at /usr/bin/chromium (scripts/setup.sh installs it)",
                allow_module_level=True)

L_ENV = 0.5  # the environment's radiance (linear sRGB, every direction)
# (base colour, metallic, perceptual roughness) of each quad, left to right
QUADS = [((0.8, 0.5, 0.3), 1.0, 1.0), ((0.8, 0.5, 0.3), 1.0, 0.5),
         ((0.9, 0.9, 0.9), 0.0, 0.8), ((0.48, 0.31, 0.30), 0.55, 0.75)]
XS = (-1.5, -0.5, 0.5, 1.5)  # the quads' centres (x, metres), 0.9 m squares facing +z
DISTANCE = 4.5  # the camera's, on the z axis (metres)
# relative, per channel: 8-bit output, three.js's 16 × 16 DFG table (three.js's own shading
# is 80 % over on the rough metal, 10 % over on it with the table clamped at roughness 0.97)
TOLERANCE = 0.02


def _appendix_b_response(c, m: float, r: float, mu_o: float = 1.0,
                         n: int = 600) -> np.ndarray:
    """Radiance reflected towards a view at cosθ ``mu_o`` by glTF 2.0 Appendix B's BRDF under a
    uniform radiance L_ENV: L·∫ f cosθ dω, f = (1 − m)·[(1 − F_d)·C/π + F_d·D·V] + m·F_m·D·V,
    Schlick's F of v·h (F0 0.04 for the dielectric, C for the metal), GGX D with α = r², the
    height-correlated Smith V; midpoint quadrature in (cosθ, φ) of the light."""
    c = np.asarray(c, dtype=np.float64)
    a2 = (r * r) ** 2
    mu = (np.arange(n) + 0.5) / n
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * math.pi
    M, P = np.meshgrid(mu, phi, indexing="ij")
    s = np.sqrt(1 - M * M)
    light = np.stack([s * np.cos(P), s * np.sin(P), M], axis=-1)
    view = np.array([math.sqrt(max(1 - mu_o * mu_o, 0.0)), 0.0, mu_o])
    h = light + view
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    nh, vh = h[..., 2], h @ view
    D = a2 / (math.pi * (nh * nh * (a2 - 1) + 1) ** 2)
    V = 0.5 / (M * math.sqrt(mu_o ** 2 * (1 - a2) + a2) + mu_o * np.sqrt(M * M * (1 - a2) + a2))
    sch = (1 - vh) ** 5
    f_d = 0.04 + 0.96 * sch
    dw = (1.0 / n) * (2 * math.pi / (2 * n))  # dω = dμ dφ
    out = []
    for ck in c:
        f_m = ck + (1 - ck) * sch
        f = (1 - m) * ((1 - f_d) * ck / math.pi + f_d * D * V) + m * f_m * D * V
        out.append(float((f * M).sum() * dw))
    return L_ENV * np.array(out)


def test_the_quadrature_is_right():
    # at α = 1, D = 1/π and head-on V = ½/(1 + μi): a white metal's albedo is
    # ∫₀¹ μ/(1 + μ) dμ = 1 − ln 2; a nearly smooth one keeps about all the light
    assert np.allclose(_appendix_b_response((1, 1, 1), 1.0, 1.0) / L_ENV, 1 - math.log(2),
                       atol=1e-4)
    assert np.allclose(_appendix_b_response((1, 1, 1), 1.0, 0.2, n=1500) / L_ENV, 1.0,
                       atol=0.01)


def _quads_glb() -> bytes:
    from showroom.io.gltf.container import Glb

    glb = Glb({"asset": {"version": "2.0"}})
    materials, meshes, nodes = [], [], []
    for i, ((colour, metal, rough), x) in enumerate(zip(QUADS, XS)):
        h = 0.45
        pos = np.array([[x - h, -h, 0], [x + h, -h, 0], [x + h, h, 0],
                        [x - h, -h, 0], [x + h, h, 0], [x - h, h, 0]], np.float32)
        normal = np.tile(np.array([0, 0, 1], np.float32), (6, 1))
        p = glb.add_accessor(pos, "VEC3", 34962, min_max=True)
        nrm = glb.add_accessor(normal, "VEC3", 34962)
        materials.append({"name": f"quad{i}", "pbrMetallicRoughness": {
            "baseColorFactor": [*colour, 1.0], "metallicFactor": metal,
            "roughnessFactor": rough}})
        meshes.append({"primitives": [{"attributes": {"POSITION": p, "NORMAL": nrm},
                                       "material": i}]})
        nodes.append({"mesh": i})
    glb.doc.update({"materials": materials, "meshes": meshes, "nodes": nodes,
                    "scenes": [{"nodes": list(range(len(nodes)))}], "scene": 0})
    return glb.to_bytes()


def _uniform_hdr() -> bytes:
    from showroom.io.rgbe import rgbe_bytes

    return rgbe_bytes(np.full((32, 64, 3), L_ENV))


AIM = """async () => {
  const mv = document.getElementById("viewer");
  mv.style.width = "400px"; mv.style.height = "200px";
  mv.setAttribute("shadow-intensity", "0");
  mv.setAttribute("environment-image", "/test-uniform.hdr");
  mv.cameraOrbit = "0deg 90deg 4.5m";  // DISTANCE
  mv.cameraTarget = "0m 0m 0m";
  mv.fieldOfView = "30deg";
  mv.jumpCameraToGoal();
  await new Promise((r) => setTimeout(r, 4000));
  await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
  return {shading: window.showroomShading.viewer, toneMapping: mv.toneMapping,
          exposure: mv.exposure, fov: mv.getFieldOfView(),
          orbit: mv.getCameraOrbit().toString()};
}"""


@pytest.mark.slow
def test_the_3d_view_reflects_what_gltf_appendix_b_says(showroom_server, browser):
    from PIL import Image

    from showroom.colour.encoding import srgb_decode

    page = browser.new_page(viewport={"width": 900, "height": 700})
    try:
        if not page.evaluate("!!document.createElement('canvas').getContext('webgl2')"):
            pytest.skip("no WebGL 2 in this Chromium")
        glb, hdr = _quads_glb(), _uniform_hdr()
        page.route("**/model.glb*", lambda route: route.fulfill(
            status=200, body=glb, headers={"content-type": "model/gltf-binary",
                                           "X-Showroom-Variants": json.dumps([])}))
        page.route("**/test-uniform.hdr", lambda route: route.fulfill(
            status=200, body=hdr, headers={"content-type": "image/vnd.radiance"}))
        page.goto(f"{showroom_server}/#product=gltf-materialsvariantsshoe&colour=original")
        page.wait_for_selector("body[data-ready=true]", timeout=120_000)
        page.wait_for_function("window.showroomViewer.ready", timeout=300_000)
        state = page.evaluate(AIM)
        png = page.locator("#viewer").screenshot()
    finally:
        page.close()
    # every quad shaded by the patch, none by the studio's traced light (the quads' model has no
    # traced visibility: the environment lights them, as the formula integrates it)
    assert state["shading"] == {"materials": len(QUADS), "shaded": len(QUADS), "traced": 0}, state
    assert state["toneMapping"] == "linear" and float(state["exposure"]) == 1.0, state
    assert abs(state["fov"] - 30) < 0.01, state
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), np.float64)[:200, :400] / 255
    # a quad's centre (vertical field of view 30°, DISTANCE away, aspect 2)
    px_per_m = 200 / (DISTANCE * math.tan(math.radians(15)) * 2)
    seen = []
    for (colour, metal, rough), x in zip(QUADS, XS):
        cx = int(round(200 + x * px_per_m))
        got = srgb_decode(rgb[95:106, cx - 5:cx + 6].reshape(-1, 3)).mean(axis=0)
        mu_o = DISTANCE / math.hypot(x, DISTANCE)  # the quad's centre seen from the camera
        want = _appendix_b_response(colour, metal, rough, mu_o)
        seen.append((colour, metal, rough, got.round(4), want.round(4)))
    for colour, metal, rough, got, want in seen:
        assert np.allclose(got, want, rtol=TOLERANCE, atol=0.002), seen
