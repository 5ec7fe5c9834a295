"""``showroom product`` takes the region the user means and checks it (docs/regions.md):
``--region N`` (a candidate of ``showroom regions``), readable part names, and the report's
intent checks — texels changed outside the region, its share of the atlas, and the colour the
region shows in the physical render against the target — each recounted here from the files
the run wrote (textures, masks, EXR renders) with colour-science, not the project's colour code.

The truth for the shoe is built from the data: the texels where its three colourways' own
textures differ (the knit a real colourway dyes), and the texels white in all three (the sole).
"""

from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

from conftest import shared_file
from showroom.app.cli import main
from showroom.errors import InputError


def _run(args) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = main(args)
    return rc, out.getvalue(), err.getvalue()


def _shoe_truth(folder):
    """(knit, white): texels where any two colourways differ by more than 20 codes in some
    channel, and texels that are light and neutral in all three (the sole)."""
    from PIL import Image

    tex = [np.asarray(Image.open(folder / f"diffuse{n}.jpg").convert("RGB"), np.int16)
           for n in ("Beach", "Midnight", "Street")]
    knit = np.zeros(tex[0].shape[:2], bool)
    for i in range(3):
        for j in range(i + 1, 3):
            knit |= (np.abs(tex[i] - tex[j]) > 20).any(axis=-1)
    white = np.all([(t.min(axis=-1) > 200) & (np.ptp(t, axis=-1) < 12) for t in tex], axis=0)
    return knit, white & ~knit


def _lab(srgb_codes):
    import colour

    enc = np.asarray(srgb_codes, np.float64)
    return colour.XYZ_to_Lab(colour.sRGB_to_XYZ(enc))


def _changed_outside(original, recoloured, region):
    import colour

    out = ~region
    de = colour.delta_E(_lab(original[out]), _lab(recoloured[out]), method="CIE 2000")
    return int(np.count_nonzero(de > 0.5)), out.sum()


def _target_lab_2deg(lab):
    """A ``lab:`` target (D65, CIE 1964 10°) as CIELAB D65 for the 2° observer (Von Kries)."""
    import colour

    w10 = colour.CCS_ILLUMINANTS["CIE 1964 10 Degree Standard Observer"]["D65"]
    w2 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    xyz10 = colour.Lab_to_XYZ(np.array(lab, float), w10)
    return colour.XYZ_to_Lab(colour.chromatic_adaptation(
        xyz10, colour.xy_to_XYZ(w10), colour.xy_to_XYZ(w2), method="Von Kries",
        transform="Bradford"), w2)


# --- --region N and readable names (no render) ------------------------------------------------


def test_region_number_takes_the_candidate_showroom_regions_prints(asset_cache):
    shoe = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    from showroom.pipeline.load import load_product
    from showroom.pipeline.options import ProductOptions

    setup = load_product(shoe, asset_cache, ProductOptions(variant="beach", region=2), aspect=1.0)
    knit, white = _shoe_truth(shoe.parent)
    iou = (setup.region & knit).sum() / (setup.region | knit).sum()
    assert iou >= 0.85, iou
    assert (setup.region & white).sum() / white.sum() <= 0.01  # the sole is not taken
    assert setup.region_source.startswith("region 2 (Shoe · diffuseBeach.jpg")
    assert "--region 2" in setup.region_source
    assert setup.label == "Shoe · diffuseBeach.jpg"
    # the readable name picks the part too
    again = load_product(shoe, asset_cache, ProductOptions(variant="beach",
                                                    part="Shoe · diffuseBeach.jpg"))
    assert again.part == setup.part


def test_parts_are_listed_by_readable_names(asset_cache, tmp_path):
    shoe = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    rc, _, err = _run(["product", str(shoe), "-o", str(tmp_path / "o"), "--part", "nope",
                       "-c", "navy=lab:25,2,-25"])
    assert rc == 2 and "Shoe · diffuseMidnight.jpg" in err and len(err.strip().splitlines()) == 1


def test_region_number_is_refused_where_it_cannot_apply(asset_cache, tmp_path):
    rc, _, err = _run(["product", "cushion", "-o", str(tmp_path / "o"), "--region", "1",
                       "-c", "navy=lab:25,2,-25"])
    assert rc == 2 and "--region 1" in err and len(err.strip().splitlines()) == 1
    from showroom.pipeline.options import ProductOptions

    with pytest.raises(InputError, match="--region 0"):
        ProductOptions(colourways=["a=lab:50,0,0"], region=0)
    shoe = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    rc, _, err = _run(["product", str(shoe), "-o", str(tmp_path / "o"), "--region", "99",
                       "-c", "navy=lab:25,2,-25"])
    assert rc == 2 and "no region 99" in err


def test_web_page_names_parts_readably():
    chair = shared_file("sheen-chair", "SheenChair.glb")
    from showroom.app.server.catalogue import scene_parts
    from showroom.pipeline.load import load_render_source

    scene, _ = load_render_source(chair)
    labels = [p.label for p in scene_parts(scene)]
    assert labels == ["fabric · Mystere Mango Velvet · image2.png"]


# --- the report checks intent (tiny real runs) --------------------------------------------------


@pytest.mark.slow
def test_cushion_report_checks_intent(llvm, asset_cache, tmp_path):
    """A tiny physical run of the generated cushion, its automatic region: the texels changed
    outside the region, the region's share, and the colour the region shows under D65 against
    the target, all recounted from the written files."""
    from PIL import Image
    import colour
    from showroom.io.images import read_image

    out = tmp_path / "cushion"
    rc, printed, err = _run(["product", "cushion", "-o", str(out), "-c", "navy=lab:25,2,-25",
                             "--regions", "auto", "--illuminant", "D65,A", "--size", "24x18",
                             "--spp", "2"])
    assert rc == 0, err
    assert "region: largest of" in err  # the choice and its reason, one line of the log
    res = json.loads((out / "results.json").read_text())
    check = res["colourways"]["navy"]["intent"]
    region = np.asarray(Image.open(out / check["texture_region"]).convert("L")) > 127
    original = np.asarray(Image.open(res["product"]["texture"]).convert("RGB")) / 255.0
    new = np.asarray(Image.open(out / "textures" / "navy.png").convert("RGB"), np.float64)
    new = new / (65535.0 if new.max() > 255 else 255.0)
    changed, n_out = _changed_outside(original, new, region)
    rcheck = check["region"]
    assert rcheck["changed_outside"] == changed == 0
    assert rcheck["share_of_atlas"] == pytest.approx(region.mean(), abs=1e-5)
    assert 0.05 < region.mean() < 1.0

    mask = np.asarray(Image.open(out / "measured_mask.png").convert("L")) > 127
    assert mask.sum() == res["frame"]["region_pixels"] > 0
    for ill in ("D65", "A"):
        v = check["visible"][ill]
        xyz = np.asarray(read_image(out / f"navy_{ill}.exr").xyz(), np.float64)[mask].mean(0)
        lab = colour.XYZ_to_Lab(xyz / v["white_Y"], v["white_xy"])
        np.testing.assert_allclose(v["render_Lab"], lab, atol=0.01)
        assert v["observer"] == "CIE 1931 2°"
    cie_d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    d65 = check["visible"]["D65"]
    np.testing.assert_allclose(d65["white_xy"], cie_d65, atol=0.003)  # the stage's white is D65
    want = _target_lab_2deg([25, 2, -25])
    np.testing.assert_allclose(d65["target_Lab"], want, atol=0.3)
    assert d65["dE00_vs_target"] == pytest.approx(
        float(colour.delta_E(d65["render_Lab"], want, method="CIE 2000")), abs=0.3)
    assert "dE00_vs_target" not in check["visible"]["A"]  # no target colour under A
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "texels changed outside it: 0" in page and "seen under D65" in page
    assert f"{d65['dE00_vs_target']:.1f} ΔE00" in page
    assert "navy" in printed


@pytest.mark.slow
def test_shoe_auto_region_leaves_the_sole_white(asset_cache, tmp_path):
    """The shoe, ``--regions auto`` recoloured navy (previews only): the sole's texels are
    unchanged and at most 1 % of the texels outside the knit change."""
    shoe = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    from PIL import Image

    out = tmp_path / "shoe"
    rc, printed, err = _run(["product", str(shoe), "-o", str(out), "--variant", "beach",
                             "--regions", "auto", "-c", "navy=lab:25,2,-25", "--illuminant",
                             "D65", "--size", "48x36", "--preview-only"])
    assert rc == 0, err
    assert "region: auto: region 2 (Shoe · diffuseBeach.jpg" in err
    res = json.loads((out / "results.json").read_text())
    assert res["product"]["part"] == "Shoe · diffuseBeach.jpg"
    assert "part Shoe · diffuseBeach.jpg" in printed
    knit, white = _shoe_truth(shoe.parent)
    original = np.asarray(Image.open(shoe.parent / "diffuseBeach.jpg").convert("RGB")) / 255.0
    new = np.asarray(Image.open(out / "textures" / "navy.png").convert("RGB")) / 255.0
    check = res["colourways"]["navy"]["intent"]
    region = np.asarray(Image.open(out / check["texture_region"]).convert("L")) > 127
    changed, _ = _changed_outside(original, new, region)
    assert check["region"]["changed_outside"] == changed
    assert check["region"]["share_of_atlas"] == pytest.approx(region.mean(), abs=1e-5)
    sole_moved, _ = _changed_outside(original, new, ~white)  # texels of the sole that moved
    assert sole_moved <= 0.001 * white.sum()
    other, n_other = _changed_outside(original, new, knit)
    assert other / n_other <= 0.01
    assert check["visible"] == {} and "no physical render" in check["visible_note"]
