"""The 3-D view under another light: base colours adapted to it (pipeline/texture.adapted_linear,
glb_under) and ``model.glb?illuminant=NAME``.  The numbers come from colour-science on its own:
its Jakob & Hanika 2019 spectral upsampling (the model Mitsuba uses for RGB textures), its CIE
illuminant A and CAT02 (CIE 159:2004)."""

from __future__ import annotations

import json
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest

from conftest import shared_file


def _jakob(rgb):
    import colour

    cs = colour.RGB_COLOURSPACES["sRGB"]
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    xyz = colour.RGB_to_XYZ(rgb, cs, apply_cctf_decoding=False)
    return colour.XYZ_to_sd(xyz, method="Jakob 2019", cmfs=cmfs,
                            illuminant=colour.SDS_ILLUMINANTS["D65"])


def _colour_science_adapted(rgb, illuminant: str = "A", factor=None) -> np.ndarray:
    """A texel's colour under ``illuminant`` as seen adapted to it, in linear sRGB: upsampled by
    colour-science's own Jakob 2019 (times the factor's spectrum, upsampled the same way: the
    physical render's dye × texel), integrated at 1 nm with the CIE 1931 2° observer, CAT02 to
    D65."""
    import colour

    cs = colour.RGB_COLOURSPACES["sRGB"]
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    sd = _jakob(rgb)
    if factor is not None:
        f = _jakob(factor).copy().align(sd.shape)
        sd = sd.copy() * f
    ill = colour.SDS_ILLUMINANTS[illuminant]
    under = colour.sd_to_XYZ(sd, cmfs, ill, method="Integration") / 100
    white = colour.sd_to_XYZ(colour.sd_ones(), cmfs, ill, method="Integration") / 100
    d65_white = colour.xy_to_XYZ(cs.whitepoint)
    adapted = colour.chromatic_adaptation(under, white, d65_white, method="Von Kries",
                                          transform="CAT02")
    return colour.XYZ_to_RGB(adapted, cs, apply_cctf_encoding=False)


@pytest.fixture(scope="module")
def spectral():
    from showroom.render.preview.colour import texel_lut
    from showroom.io.spectrum_syntax import illuminant_spectrum

    if texel_lut(None, illuminant_spectrum("D65")) is None:
        pytest.skip("Mitsuba (its srgb_model upsampling) is not installed")
    return illuminant_spectrum


def test_a_texel_under_A_as_colour_science_upsamples_and_adapts_it(spectral):
    from showroom.pipeline.texture import adapted_linear

    texels = np.array([[0.5, 0.5, 0.5], [0.40, 0.12, 0.06], [0.06, 0.25, 0.10],
                       [0.08, 0.10, 0.35]])
    got = adapted_linear(texels, spectral("A"))
    for t, g in zip(texels, got):
        want = _colour_science_adapted(t)
        assert np.allclose(g, want, atol=0.012), (t, g, want)
    assert np.allclose(got[0], 0.5, atol=2e-3)  # a grey stays grey once adapted
    # a red texel is redder under A than under D65, even to the adapted eye (lamp's red)
    assert got[1][0] > texels[1][0] + 0.01


def _tiny_glb(texel_rgb8, factor) -> bytes:
    """A one-triangle GLB whose one material has a 2×2 base-colour texture of ``texel_rgb8``
    and ``factor``, and a second material with only a factor."""
    from showroom.io.gltf.container import Glb, encode_png

    glb = Glb({"asset": {"version": "2.0"}})
    pos = glb.add_accessor(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), "VEC3",
                           34962, min_max=True)
    uv = glb.add_accessor(np.array([[0, 0], [1, 0], [0, 1]], np.float32), "VEC2", 34962)
    png, _ = encode_png(np.broadcast_to(np.asarray(texel_rgb8, float) / 255, (2, 2, 3)))
    tex = glb.add_texture(glb.add_image(png, "image/png"))
    glb.doc["materials"] = [
        {"name": "textured", "pbrMetallicRoughness": {"baseColorTexture": {"index": tex},
                                                      "baseColorFactor": [*factor, 1.0]}},
        {"name": "plain", "pbrMetallicRoughness": {"baseColorFactor": [0.3, 0.1, 0.05, 1.0]},
         "extensions": {"KHR_materials_sheen": {"sheenColorFactor": [0.3, 0.1, 0.05],
                                                "sheenRoughnessFactor": 0.5}}}]
    glb.doc["meshes"] = [{"primitives": [{"attributes": {"POSITION": pos, "TEXCOORD_0": uv},
                                          "material": m}]} for m in (0, 1)]
    glb.doc["nodes"] = [{"mesh": 0}, {"mesh": 1}]
    glb.doc["scenes"] = [{"nodes": [0, 1]}]
    glb.doc["scene"] = 0
    return glb.to_bytes()


def _doc_and_texture(data: bytes) -> tuple[dict, np.ndarray]:
    from showroom.io.gltf.container import glb_from_file
    from showroom.io.images import read_image

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "x.glb"
        f.write_bytes(data)
        glb = glb_from_file(f)
        m = glb.doc["materials"][0]["pbrMetallicRoughness"]
        image = glb.doc["textures"][m["baseColorTexture"]["index"]]["source"]
        (Path(d) / "t.png").write_bytes(glb.image_bytes(image)[1])
        return glb.doc, np.asarray(read_image(Path(d) / "t.png").rgb, np.float64)


def test_glb_under_A_bakes_the_factor_into_an_adapted_texture(spectral):
    from showroom.pipeline.texture import glb_under

    import colour

    src = _tiny_glb((200, 120, 90), (0.8, 0.5, 0.5))
    doc, tex = _doc_and_texture(glb_under(src, spectral("A")))
    pbr = doc["materials"][0]["pbrMetallicRoughness"]
    assert pbr["baseColorFactor"] == [1.0, 1.0, 1.0, 1.0]
    lin = colour.models.eotf_sRGB(np.array([200, 120, 90]) / 255)
    want = np.clip(_colour_science_adapted(lin, factor=np.array([0.8, 0.5, 0.5])), 0, 1)
    got = colour.models.eotf_sRGB(tex[0, 0] / 255)  # compared in linear light, as above
    assert np.allclose(got, want, atol=0.012), (got, want)
    plain = doc["materials"][1]
    want_f = _colour_science_adapted(np.array([0.3, 0.1, 0.05]))
    assert np.allclose(plain["pbrMetallicRoughness"]["baseColorFactor"][:3], want_f, atol=0.012)
    assert np.allclose(plain["extensions"]["KHR_materials_sheen"]["sheenColorFactor"], want_f,
                       atol=0.012)
    # the source's own texture is untouched: D65 needs no adaptation
    _, own = _doc_and_texture(src)
    assert np.allclose(own[0, 0], [200, 120, 90], atol=0.5)


def _glb_json(data: bytes) -> dict:
    n = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20:20 + n])


@pytest.mark.slow
def test_model_glb_under_a_light_switches_the_sofas_colours(spectral, tmp_path):
    """The sofa's fabric is a factor only (no texture): under A its factors are adapted."""
    from fastapi.testclient import TestClient

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    sofa = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    app = create_app(tmp_path / "server", ServerOptions(scenes_dir=None,
                                                        gltf_dirs=(sofa.parent,)))
    with TestClient(app) as client:
        pid = next(p["id"] for p in client.get("/api/products").json()["products"]
                   if "sofa" in p["id"])
        d65 = client.get(f"/api/products/{pid}/model.glb")
        a = client.get(f"/api/products/{pid}/model.glb", params={"illuminant": "A"})
        assert d65.status_code == 200 and a.status_code == 200, a.text
        assert a.headers["X-Showroom-Illuminant"] == "A"
        assert json.loads(a.headers["X-Showroom-Variants"]) == \
            json.loads(d65.headers["X-Showroom-Variants"])
        bad = client.get(f"/api/products/{pid}/model.glb", params={"illuminant": "nope"})
        assert bad.status_code == 422 and "illuminant" in bad.text
    m0 = {m["name"]: m for m in _glb_json(d65.content)["materials"]}
    m1 = {m["name"]: m for m in _glb_json(a.content)["materials"]}
    pink = "GlamVelvetSofa_fabric_palepink"
    f0 = m0[pink]["pbrMetallicRoughness"]["baseColorFactor"]
    f1 = m1[pink]["pbrMetallicRoughness"]["baseColorFactor"]
    assert np.allclose(f1[:3], _colour_science_adapted(np.array(f0[:3])), atol=0.012)
