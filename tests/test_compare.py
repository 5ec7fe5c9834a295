"""Colour comparison: ΔE statistics, formulas against colour-science, masks and ΔE maps."""

from __future__ import annotations

import numpy as np
import pytest

from showroom.colour.spaces import srgb_to_Lab
from showroom.errors import InputError
from showroom.validate.compare import (
    compare_images,
    compare_with_map,
    delta_e_map,
    delta_e_statistics,
    write_delta_e_map,
)


def _pair(shape=(20, 24), seed=0, noise=0.03):
    rng = np.random.default_rng(seed)
    a = rng.random((*shape, 3))
    b = np.clip(a + rng.normal(0.0, noise, a.shape), 0.0, 1.0)
    return a, b


def _colour():
    import colour

    return colour


def _lab_colour_science(encoded):
    # The whole chain in colour-science: IEC 61966-2-1 decoding, sRGB → XYZ → Lab (D65, 2°).
    colour = _colour()
    cs = colour.RGB_COLOURSPACES["sRGB"]
    xyz = colour.RGB_to_XYZ(encoded, cs, apply_cctf_decoding=True)
    return colour.XYZ_to_Lab(xyz, cs.whitepoint)


def test_statistics_match_numpy_on_the_same_data():
    rng = np.random.default_rng(11)
    dE = rng.gamma(2.0, 1.5, size=(31, 17))
    s = delta_e_statistics(dE)
    flat = dE.ravel()
    assert s == {
        "mean": pytest.approx(flat.mean(), rel=1e-12),
        "median": pytest.approx(np.median(flat), rel=1e-12),
        "p95": pytest.approx(np.percentile(flat, 95), rel=1e-12),
        "max": pytest.approx(flat.max(), rel=1e-12),
    }
    assert all(type(v) is float for v in s.values())


def test_statistics_hand_values_and_mask():
    # 1..10: mean 5.5, median 5.5, p95 = 9 + 0.55 * (10 - 9) = 9.55 (linear interpolation).
    dE = np.arange(1.0, 11.0).reshape(2, 5)
    assert delta_e_statistics(dE) == {"mean": 5.5, "median": 5.5, "p95": pytest.approx(9.55),
                                      "max": 10.0}
    mask = dE <= 4  # 1, 2, 3, 4
    s = delta_e_statistics(dE, mask)
    assert s["mean"] == 2.5 and s["median"] == 2.5 and s["max"] == 4.0
    assert s["p95"] == pytest.approx(3.85)  # 3 + 0.85 * (4 - 3)
    with pytest.raises(InputError):
        delta_e_statistics(dE, np.zeros_like(dE, dtype=bool))


def test_formulas_against_colour_science_on_pixels():
    colour = _colour()
    diff = colour.difference
    a, b = _pair((6, 7), seed=2)
    r = compare_images(a, b)
    assert r["pixels"] == 42
    assert "D65" in r["lab_reference"] and "2°" in r["lab_reference"]
    # Lab as the colour core computes it, ΔE straight from colour-science: statistics agree.
    la, lb = srgb_to_Lab(a).reshape(-1, 3), srgb_to_Lab(b).reshape(-1, 3)
    references = {
        "dE76": diff.delta_E_CIE1976(la, lb),
        "dE94": diff.delta_E_CIE1994(la, lb, textiles=False),
        "dE94_textiles": diff.delta_E_CIE1994(la, lb, textiles=True),
        "dE00": diff.delta_E_CIE2000(la, lb),
        "CMC": diff.delta_E_CMC(la, lb, l=2, c=1),
    }
    for key, values in references.items():
        assert r[key]["mean"] == pytest.approx(values.mean(), rel=1e-10), key
        assert r[key]["max"] == pytest.approx(values.max(), rel=1e-10), key
        assert r[key]["p95"] == pytest.approx(np.percentile(values, 95), rel=1e-10), key
    # The full chain in colour-science (its tabulated D65 white differs from the matrix white in
    # the 5th decimal, hence the tolerance).
    full = diff.delta_E_CIE2000(_lab_colour_science(a), _lab_colour_science(b))
    np.testing.assert_allclose(delta_e_map(a, b), full, atol=0.02)


def test_known_pair_of_colours():
    # Sharma, Wu & Dalal (2005) test pair 1: Lab (50, 2.6772, -79.7751) vs (50, 0, -82.7485),
    # ΔE00 = 2.0425.  Made into sRGB-encoded (out-of-gamut, unclipped) one-pixel images.
    from showroom.colour.spaces import Lab_to_linear_srgb
    from showroom.colour.encoding import srgb_encode

    lab1 = np.array([[[50.0, 2.6772, -79.7751]]])
    lab2 = np.array([[[50.0, 0.0, -82.7485]]])
    a = srgb_encode(Lab_to_linear_srgb(lab1))
    b = srgb_encode(Lab_to_linear_srgb(lab2))
    r = compare_images(a, b)
    assert r["dE00"]["mean"] == pytest.approx(2.0425, abs=1e-3)
    assert r["dE76"]["mean"] == pytest.approx(np.hypot(2.6772, 82.7485 - 79.7751), abs=1e-3)


def test_identical_images_give_zero():
    a, _ = _pair()
    r = compare_images(a, a.copy())
    for key in ("dE76", "dE94", "dE00", "CMC"):
        assert r[key] == {"mean": 0.0, "median": 0.0, "p95": 0.0, "max": 0.0}


def test_mask_selects_pixels():
    a, b = _pair((10, 12), seed=5)
    b[:5] = a[:5]  # top half identical
    mask = np.zeros((10, 12), bool)
    mask[:5] = True
    r = compare_images(a, b, mask=mask)
    assert r["pixels"] == 60 and r["masked"]
    assert r["dE00"]["max"] == 0.0
    r2 = compare_images(a, b, mask=~mask)
    dE = _colour().difference.delta_E_CIE2000(srgb_to_Lab(a[5:]), srgb_to_Lab(b[5:]))
    assert r2["dE00"]["mean"] == pytest.approx(dE.mean(), rel=1e-10)


def test_bad_inputs():
    a, b = _pair((10, 12))
    with pytest.raises(InputError, match=r"12x10.*12x9"):
        compare_images(a, b[:9])
    with pytest.raises(InputError, match="mask"):
        compare_images(a, b, mask=np.ones((9, 12), bool))
    with pytest.raises(InputError, match="no pixels"):
        compare_images(a, b, mask=np.zeros((10, 12), bool))
    with pytest.raises(InputError):
        compare_images(a[..., :2], b[..., :2])
    with pytest.raises(InputError, match="unknown S-CIELAB"):
        compare_images(a, b, scielab={"distance": 3})


def test_inputs_not_modified():
    a, b = _pair()
    a0, b0 = a.copy(), b.copy()
    compare_images(a, b, scielab={"samples_per_degree": 20})
    np.testing.assert_array_equal(a, a0)
    np.testing.assert_array_equal(b, b0)


def test_scielab_block():
    a, b = _pair((16, 16), seed=9)
    r = compare_images(a, b, scielab={"viewing_distance_mm": 500, "dpi": 300})
    sc = r["scielab"]
    assert set(sc["dE00"]) == {"mean", "median", "p95", "max"}
    # 2 * 500 mm * tan(0.5°) * 300 / 25.4 mm = 103.07 samples per degree.
    assert sc["samples_per_degree"] == pytest.approx(103.07, abs=0.01)
    assert sc["viewing_distance_mm"] == 500 and sc["dpi"] == 300
    # Independent noise is fine detail: the eye's blur removes most of it.
    assert sc["dE00"]["mean"] < 0.5 * r["dE00"]["mean"]
    # Uniform images: S-CIELAB equals plain CIELAB.
    ua = np.full((8, 8, 3), [0.4, 0.5, 0.6])
    ub = np.full((8, 8, 3), [0.42, 0.5, 0.58])
    ru = compare_images(ua, ub, scielab={})
    assert ru["scielab"]["dE00"]["mean"] == pytest.approx(ru["dE00"]["mean"], rel=1e-9)
    assert ru["scielab"]["dE76"]["max"] == pytest.approx(ru["dE76"]["max"], rel=1e-9)


def test_delta_e_map_matches_colour_science():
    a, b = _pair((5, 6), seed=4)
    la, lb = srgb_to_Lab(a), srgb_to_Lab(b)
    diff = _colour().difference
    np.testing.assert_allclose(delta_e_map(a, b), diff.delta_E_CIE2000(la, lb), rtol=1e-12)
    np.testing.assert_allclose(delta_e_map(a, b, "CIE 1976"), diff.delta_E_CIE1976(la, lb),
                               rtol=1e-12)
    assert delta_e_map(a, b).shape == (5, 6)


def test_compare_with_map_is_compare_images_plus_the_map():
    a, b = _pair((9, 11), seed=6)
    mask = np.zeros((9, 11), bool)
    mask[2:7, 3:9] = True
    report, dE = compare_with_map(a, b, mask=mask)
    assert report == compare_images(a, b, mask=mask)
    np.testing.assert_allclose(dE, delta_e_map(a, b), rtol=1e-12)
    assert dE.shape == (9, 11)


def test_write_png_map(tmp_path):
    import OpenImageIO as oiio

    a, b = _pair((30, 40), seed=1)
    dE = delta_e_map(a, b)
    mask = np.zeros((30, 40), bool)
    mask[5:25, 5:35] = True
    out = write_delta_e_map(tmp_path / "map.png", dE, mask=mask, title="test")
    assert out.exists()
    inp = oiio.ImageInput.open(str(out))
    assert inp is not None
    spec = inp.spec()
    pixels = inp.read_image(0, 0, 0, 3, "uint8")
    inp.close()
    assert spec.width >= 400 and spec.nchannels >= 3
    # A heat map has colour: many distinct colours, and the grey (128, 128, 128) outside the mask.
    flat = np.asarray(pixels).reshape(-1, 3)
    assert len(np.unique(flat, axis=0)) > 50
    assert np.any(np.all(np.abs(flat.astype(int) - 128) <= 1, axis=1))
    assert [p.name for p in tmp_path.iterdir()] == ["map.png"]  # no temporary left behind


def test_write_exr_map_round_trips(tmp_path):
    import OpenImageIO as oiio

    a, b = _pair((12, 9), seed=3)
    dE = delta_e_map(a, b)
    mask = np.ones((12, 9), bool)
    mask[0] = False
    write_delta_e_map(tmp_path / "map.exr", dE, mask=mask)
    inp = oiio.ImageInput.open(str(tmp_path / "map.exr"))
    spec = inp.spec()
    data = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, "float"))
    inp.close()
    assert tuple(spec.channelnames) == ("dE", "mask")
    np.testing.assert_allclose(data[1:, :, 0], dE[1:], rtol=1e-6)  # float32
    assert np.all(data[0, :, 0] == 0) and np.all(data[0, :, 1] == 0)
    write_delta_e_map(tmp_path / "raw.exr", dE)
    inp = oiio.ImageInput.open(str(tmp_path / "raw.exr"))
    assert inp.spec().nchannels == 1
    inp.close()


def test_write_map_rejects_other_formats(tmp_path):
    with pytest.raises(InputError, match="png or .exr"):
        write_delta_e_map(tmp_path / "map.jpg", np.zeros((4, 4)))
    assert not any(tmp_path.iterdir())
