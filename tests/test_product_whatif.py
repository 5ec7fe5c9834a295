"""The illuminant what-if beside each relight route of a product run (docs/whatif.md).

One tiny real run of the generated cushion (16×12 px, 2 spp, D65 and A): the relight route
carries the what-if of the region's mean colour, and its figures are those of
``showroom.predict_colour`` called here on the region means recounted from the EXR files the run
wrote, carried between the scene's white and the what-if's with colour-science.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from showroom.app.cli import main


@pytest.fixture(scope="module")
def run(llvm, asset_cache, tmp_path_factory):
    import io
    from contextlib import redirect_stdout

    out = tmp_path_factory.mktemp("whatif") / "cushion"
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["product", "cushion", "-o", str(out), "-c", "navy=lab:25,2,-25",
                     "--illuminant", "D65,A", "--size", "16x12", "--spp", "2"]) == 0
    return out, json.loads((out / "results.json").read_text()), buf.getvalue()


def _astm_white_xy(colour, name: str) -> np.ndarray:
    """The perfect white's chromaticity as colour-science integrates it (ASTM E308, 2°, 5 nm)."""
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    ones = colour.sd_ones(colour.SpectralShape(380, 780, 5))
    xyz = colour.sd_to_XYZ(ones, cmfs, colour.SDS_ILLUMINANTS[name], method="ASTM E308",
                           shape=colour.SpectralShape(380, 780, 5))
    return np.asarray(colour.XYZ_to_xy(xyz))


def test_the_relight_route_carries_the_whatif_of_the_region_mean(run, asset_cache):
    import colour

    import showroom
    from showroom.io.images import read_image, read_mask
    from showroom.io.spectrum_syntax import scene_under
    from showroom.pipeline.load import cache_root, load_product
    from showroom.validate.scene_white import scene_light

    out, res, printed = run
    relight = [r for r in res["crossval"] if r["route"] == "relight"]
    assert [(r["colourway"], r["illuminant"]) for r in relight] == [("navy", "A")]
    w = relight[0]["whatif"]
    assert set(w) >= {"predicted_Lab", "radius_dE00", "physical_Lab", "dE00_to_physical",
                      "inside_radius", "shading"}
    assert isinstance(w["inside_radius"], bool) and w["radius_dE00"] > 0

    # the region means from the files the run wrote
    mask = read_mask(out / res["frame"]["measured_mask"])
    m65 = np.asarray(read_image(out / "navy_D65.exr").rgb, np.float64)[mask].mean(axis=0)
    mA = np.asarray(read_image(out / "navy_A.exr").rgb, np.float64)[mask].mean(axis=0)
    scene = load_product("cushion", cache_root(), aspect=16 / 12).scene
    l65, lA = (scene_light(scene_under(scene, ill)) for ill in ("D65", "A"))
    # the fabric's luminance factor: the colourway's Lab (D65, 10°) in sRGB's D65 2° by CAT02
    w10 = colour.CCS_ILLUMINANTS["CIE 1964 10 Degree Standard Observer"]["D65"]
    w2 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    albedo = colour.chromatic_adaptation(colour.Lab_to_XYZ(np.array([25.0, 2, -25]), w10),
                                         colour.xy_to_XYZ(w10), colour.xy_to_XYZ(w2),
                                         method="Von Kries", transform="CAT02")
    shading = m65[1] / (l65.white_Y * albedo[1])
    assert w["shading"] == pytest.approx(shading, rel=2e-3)
    lab65 = colour.XYZ_to_Lab(m65 / shading / l65.white_Y, l65.white_xy)
    x1 = colour.Lab_to_XYZ(lab65, _astm_white_xy(colour, "D65"))
    p = showroom.predict_colour(x1, "D65", "A", "2")
    assert np.allclose(w["predicted_Lab"], p.lab, atol=0.02)
    assert w["radius_dE00"] == pytest.approx(float(p.radius), abs=0.02)
    labA = colour.XYZ_to_Lab(mA / shading / lA.white_Y, lA.white_xy)
    assert np.allclose(w["physical_Lab"], labA, atol=0.02)
    d = float(colour.delta_E(p.lab, labA, method="CIE 2000"))
    assert w["dE00_to_physical"] == pytest.approx(d, abs=0.02)
    assert w["inside_radius"] == (d <= float(p.radius))

    page = (out / "index.html").read_text(encoding="utf-8")
    assert f"under A: likely within ±{w['radius_dE00']:.1f} ΔE00" in page
    assert f"(measured: {w['dE00_to_physical']:.1f})" in page
    assert (f"what-if: under A likely within ±{w['radius_dE00']:.1f} dE00 of the means "
            f"(measured: {w['dE00_to_physical']:.1f})") in printed
