"""The fused separation and transfer (what ``showroom separate`` and ``transfer`` run) against the
numpy path, :func:`separate_image` and :func:`synthesise_transfer`, which tests/test_separation.py
and tests/test_transfer.py check against constructions with known α, β, V_B and V_S."""

import json

import numpy as np
import pytest

from showroom.app.cli import main
from showroom.errors import InputError
from showroom.io.images import Image, read_image, write_image
from showroom.synthesis import transfer as T
from showroom.synthesis import transfer_fast as TF
from test_separation import V_S, build, sphere

V_B_RIGHT = np.array([0.15, 0.35, 0.5])


def two_coloured(rng, h=60, w=80, dtype=np.float64, quantise=False):
    """A sphere whose right half has another body colour, on a dim ground, with noise; the three
    region masks (left half, right half, ground)."""
    alpha, beta, on = sphere(h, w)
    xx = np.mgrid[:h, :w][1]
    left = on & (xx < w // 2)
    img = np.where(left[..., None], build(alpha, beta), build(alpha, beta, vb=V_B_RIGHT))
    img = np.where(on[..., None], img, 0.04 * np.array([0.6, 0.5, 0.4]))
    img = np.clip(img + rng.normal(0, 0.003, img.shape), 0, 1)
    if quantise:  # 8-bit codes: many exactly tied angles at the R_B threshold
        img = np.round(img * 255) / 255
    return img.astype(dtype), [left, on & ~left, ~on]


def assert_same_separation(fast, ref, tol):
    assert fast.shape == ref.shape and len(fast.regions) == len(ref.regions)
    np.testing.assert_array_equal(fast.V_S, ref.V_S)
    for f, r in zip(fast.regions, ref.regions):
        np.testing.assert_array_equal(f.mask, r.mask)
        fb, rb = f.body, r.body
        assert (fb.pixels, fb.usable_pixels, fb.fraction) == (rb.pixels, rb.usable_pixels,
                                                            rb.fraction)
        np.testing.assert_allclose(fb.V_B, rb.V_B, atol=tol)
        np.testing.assert_allclose(fb.eta, rb.eta, rtol=tol)
        np.testing.assert_allclose(fb.V_BR, rb.V_BR, atol=tol)
        assert fb.alpha_R == pytest.approx(rb.alpha_R, abs=tol)
        assert fb.min_angle == pytest.approx(rb.min_angle, abs=1e3 * tol)
        assert fb.angle_to_V_S == pytest.approx(rb.angle_to_V_S, abs=1e3 * tol)
        assert fb.line_rms == pytest.approx(rb.line_rms, abs=tol)
        assert fb.samples.shape == rb.samples.shape
        np.testing.assert_allclose(f.alpha, r.alpha, atol=tol)
        np.testing.assert_allclose(f.beta, r.beta, atol=tol)
    d_fast, d_ref = fast.to_dict(), ref.to_dict()
    assert d_fast.keys() == d_ref.keys()


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("regions", ["whole", "mask", "three"])
def test_separation_matches_the_numpy_path(rng, dtype, regions):
    img, masks = two_coloured(rng, dtype=dtype)
    alpha, beta, on = sphere(60, 80)
    arg = {"whole": None, "mask": on, "three": masks}[regions]
    ref = T.separate_image(img.astype(np.float64), V_S, arg)
    fast = TF.separate_image_fast(img, V_S, arg)
    # float32: the angle keys are float32 cosines, so pixels within rounding of the R_B threshold
    # may swap; the fit moves by far less than the 8-bit chromaticity noise.
    assert_same_separation(fast, ref, 1e-10 if dtype == np.float64 else 2e-5)


def test_separation_takes_ties_like_the_numpy_path(rng):
    img, masks = two_coloured(rng, quantise=True)
    ref = T.separate_image(img, V_S, masks)
    fast = TF.separate_image_fast(img, V_S, masks)
    assert_same_separation(fast, ref, 1e-10)
    for r in fast.regions:  # exactly ceil(10 % of the usable pixels), ties included
        assert r.body.pixels == int(np.ceil(0.1 * r.body.usable_pixels))


@pytest.mark.parametrize("method", ["dichromatic", "residual"])
@pytest.mark.parametrize("regions", ["whole", "three"])
def test_transfer_matches_the_numpy_path(rng, method, regions):
    img, masks = two_coloured(rng)
    arg = None if regions == "whole" else masks
    sep = T.separate_image(img, V_S, arg)
    fast_sep = TF.separate_image_fast(img, V_S, arg)
    # Bright enough that some pixels leave [0, 1] (counted, not clipped).
    targets = ([np.array([0.9, 0.6, 1.0])] if regions == "whole" else
               [np.array([0.1, 0.25, 0.5]), np.array([0.6, 0.2, 0.1]), np.array([1.3, 0.9, 0.2])])
    vs_new = np.array([1.0, 0.8, 0.5])
    ref, ref_report = T.synthesise_transfer(img, sep, targets, vs_new, method)
    out, report = TF.synthesise_transfer_fast(img, fast_sep, targets, vs_new, method)
    assert out.dtype == np.float64 and out.shape == img.shape
    np.testing.assert_allclose(out, ref, atol=1e-12)  # unclipped, like the numpy path
    assert report["out_of_range_pixels"] == ref_report["out_of_range_pixels"] > 0
    assert report["method"] == ref_report["method"]
    for a, b in zip(report["regions"], ref_report["regions"]):
        assert a["out_of_range_pixels"] == b["out_of_range_pixels"]
        np.testing.assert_allclose(a["V_B2_scaled"], b["V_B2_scaled"], rtol=1e-12)
    # The construction itself: the left half, V_S' for the highlight, V_B2' through V_BR.
    alpha, beta, on = sphere(60, 80)
    r0 = sep.regions[0]
    expected = r0.alpha[:, None] * targets[0] / r0.body.alpha_R + r0.beta[:, None] * vs_new
    if method == "dichromatic":
        np.testing.assert_allclose(out[r0.mask], expected, atol=1e-12)


def test_refusals_are_the_numpy_paths(rng):
    alpha, beta, on = sphere(60, 80)
    grey = build(alpha, beta, vb=V_S / V_S.sum())
    dark = np.full((8, 8, 3), 1e-3)
    nan = build(alpha, beta)
    nan[3, 3, 1] = np.nan
    img, masks = two_coloured(rng)
    masks_grey = [masks[0], masks[1] | masks[2]]
    cases = [(grey, None, {}), (dark, None, {}), (nan, None, {}), (img, None, {"fraction": 0}),
             (np.where(masks[0][..., None], grey, img), masks_grey, {})]
    for image, m, kw in cases:
        with pytest.raises(InputError) as ref:
            T.separate_image(image, V_S, m, **kw)
        with pytest.raises(InputError) as fast:
            TF.separate_image_fast(image, V_S, m, **kw)
        assert str(fast.value) == str(ref.value)


def _write(path, arr):
    write_image(path, Image(arr.astype(np.float32), encoding="linear", assumed=False),
                bit_depth="float")
    return path


@pytest.mark.parametrize("regions", [1, 3])
def test_transfer_command_takes_the_fused_path(rng, tmp_path, monkeypatch, capsys, regions):
    img, masks = two_coloured(rng)
    src = _write(tmp_path / "two.exr", img)
    args = ["transfer", str(src), "-o", str(tmp_path / "o.exr"),
            "--illuminant-colour", ",".join(map(str, V_S)), "--json"]
    if regions == 3:
        names = []
        for j, m in enumerate(masks):
            write_image(tmp_path / f"m{j}.png", np.repeat(m[..., None], 3, -1).astype(float),
                        bit_depth="uint8")
            names.append(str(tmp_path / f"m{j}.png"))
        args += ["--regions", *names, "--body", "#aa3322", "--body", "#2233aa", "--body",
                 "#808020"]
    else:
        args += ["--body", "#aa3322"]
    # The numpy path, computed before the command runs, then taken away from it.
    linear = read_image(src).linear_rgb()
    sep = T.separate_image(linear, V_S, masks if regions == 3 else None)
    colours = ["#aa3322", "#2233aa", "#808020"][:regions]
    from showroom.io.targets import parse_target

    targets = [T.body_from_colour(parse_target(c).linear_srgb(), V_S) for c in colours]
    ref, _ = T.synthesise_transfer(linear, sep, targets)

    def refused(*a, **k):
        raise AssertionError("the numpy path was called")

    monkeypatch.setattr(T, "separate_image", refused)
    monkeypatch.setattr(T, "synthesise_transfer", refused)
    assert main(args) == 0
    rep = json.loads(capsys.readouterr().out)
    assert len(rep["source"]["regions"]) == regions
    for got, want in zip(rep["source"]["regions"], sep.to_dict()["regions"]):
        assert got["R_B_pixels"] == want["R_B_pixels"]
        np.testing.assert_allclose(got["V_B"], want["V_B"], atol=1e-7)
    out = read_image(tmp_path / "o.exr").rgb
    np.testing.assert_allclose(out, np.clip(ref, 0, None).astype(np.float32), rtol=1e-6,
                               atol=1e-7)


def test_separate_command_takes_the_fused_path(rng, tmp_path, monkeypatch, capsys):
    img, masks = two_coloured(rng)
    src = _write(tmp_path / "two.exr", img)
    ref = T.separate_image(read_image(src).linear_rgb(), V_S)
    monkeypatch.setattr(T, "separate_image", lambda *a, **k: pytest.fail("numpy path called"))
    assert main(["separate", str(src), "--illuminant-colour", ",".join(map(str, V_S)),
                 "--json", "--plots", str(tmp_path / "plots")]) == 0
    rep = json.loads(capsys.readouterr().out)
    want = ref.to_dict()["regions"][0]
    got = rep["regions"][0]
    assert got["R_B_pixels"] == want["R_B_pixels"] and got["pixels"] == want["pixels"]
    np.testing.assert_allclose(got["V_B"], want["V_B"], atol=1e-10)
    assert got["beta_nonzero_fraction"] == pytest.approx(want["beta_nonzero_fraction"])
    import OpenImageIO as oiio

    alpha = np.asarray(oiio.ImageBuf(str(tmp_path / "plots" / "alpha.exr")).get_pixels())[..., 0]
    np.testing.assert_allclose(alpha, ref.alpha_map(), atol=1e-3)
