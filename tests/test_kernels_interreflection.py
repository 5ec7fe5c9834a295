"""The fused interreflection kernels against the float reference and colour-science.

The reference is :func:`showroom.texture.mapping.recolour` (float64 numpy on the decoded image)
followed by ``rint(top·v)``; sRGB curves and CIEDE2000 come from colour-science.
"""

import colour
import numpy as np
import pytest

from conftest import shared_file
from showroom.io.targets import parse_target
from showroom.errors import InputError
from showroom.io.images import Image, read_image
from showroom.shading import (
    LOG_FLOOR,
    body_for_mean,
    interreflection_coefficients,
    interreflection_matrix,
)
from showroom.kernels import deep as D
from showroom.kernels import interreflection as KI
from showroom.kernels.colour_table import colour_counts, counted_colours, lookup_codes
from showroom.texture import fused_interreflection as K
from showroom.texture.engine import recolour_image
from showroom.texture.mapping import RIDGE, recolour


def decode(codes, top):
    """IEC 61966-2-1 decoding by colour-science (not the project's own curve)."""
    return colour.cctf_decoding(np.asarray(codes, np.float64) / top, function="sRGB")


def mean_colour_dE00(lin_a, lin_b):
    """CIEDE2000 between two mean linear-sRGB colours, colour-science all the way."""
    lab = [colour.XYZ_to_Lab(colour.RGB_to_XYZ(v, "sRGB")) for v in (lin_a, lin_b)]
    return float(colour.delta_E(lab[0], lab[1], method="CIE 2000"))


@pytest.fixture(autouse=True, params=["colour table", "three passes"])
def eight_bit_path(request, monkeypatch):
    """Every test on both 8-bit paths: the table of colours (from ¼ Mpix) and the three passes."""
    monkeypatch.setattr(K, "COLOUR_TABLE_MIN_PIXELS",
                        0 if request.param == "colour table" else 1 << 62)
    return request.param


@pytest.fixture
def fabric(rng):
    """A 96×128 8-bit texture made the way the model describes yarn: ``V = g·R^m`` with shading
    ``g`` and a chromaticity shift ``m`` that follows it, plus sensor noise."""
    yy, xx = np.mgrid[0:96, 0:128]
    weave = 0.5 + 0.5 * np.sin(xx * 0.9) * np.cos(yy * 0.7)
    g = 0.35 + 0.6 * weave + 0.05 * rng.standard_normal((96, 128))
    m = 0.8 + 0.6 * (1 - weave)
    body = np.array([0.55, 0.25, 0.12])
    lin = np.clip(g[..., None] * body ** m[..., None], 0, 1)
    enc = colour.cctf_encoding(lin, function="sRGB")
    enc = enc + 0.004 * rng.standard_normal(enc.shape)
    return np.clip(np.rint(enc * 255), 0, 255).astype(np.uint8)


def reference(src, target, mask=None, **params):
    top = np.iinfo(src.dtype).max
    ref = recolour(src / top, target, "interreflection", mask, **params)
    return ref, np.rint(ref.rgb * top).astype(np.int64)


def compare(src, target, mask=None, exact=0.995, **params):
    top = np.iinfo(src.dtype).max
    out, report = recolour_image(Image(src), target, "interreflection", mask, **params)
    ref, ref_int = reference(src, target, mask, **params)
    assert report["fast_path"]
    diff = np.abs(out.rgb.astype(np.int64) - ref_int)
    assert diff.max() <= 1
    assert (diff == 0).all(axis=-1).mean() > exact
    assert abs(report["clipped_pixels"] - ref.clipped_pixels) <= max(2, ref.clipped_pixels // 500)
    assert report["region_pixels"] == ref.region_pixels
    region = mask if mask is not None else np.ones(src.shape[:2], bool)
    fast_mean = decode(out.rgb[region], top).mean(axis=0)
    ref_mean = decode(ref_int[region], top).mean(axis=0)
    assert mean_colour_dE00(fast_mean, ref_mean) < 0.01
    if mask is not None:
        np.testing.assert_array_equal(out.rgb[~mask], src[~mask])
    return out, report, ref


def test_code_histograms_are_bincounts(fabric):
    hist = KI.code_histograms(fabric)
    for n in range(3):
        np.testing.assert_array_equal(hist[n], np.bincount(fabric[..., n].ravel(), minlength=256))
    mask = fabric[..., 0] > 90
    hist = KI.code_histograms(fabric, mask)
    np.testing.assert_array_equal(hist[2], np.bincount(fabric[..., 2][mask], minlength=256))
    deep = fabric.astype(np.uint16) * 257
    hist = KI.code_histograms(deep, mask)
    np.testing.assert_array_equal(hist[1], np.bincount(deep[..., 1][mask], minlength=65536))


def test_histogram_statistics_are_the_region_means(fabric):
    n, mean_lv, mean_enc, mean_lin = K.histogram_statistics(KI.code_histograms(fabric))
    lin = decode(fabric.reshape(-1, 3), 255)
    assert n == fabric.shape[0] * fabric.shape[1]
    np.testing.assert_allclose(mean_lv, np.log(np.maximum(lin, LOG_FLOOR)).mean(0), atol=1e-12)
    np.testing.assert_allclose(mean_enc, fabric.reshape(-1, 3).mean(0) / 255, atol=1e-12)
    np.testing.assert_allclose(mean_lin, lin.mean(0), atol=1e-12)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_synthesis_codes_are_rint_of_the_srgb_encoding(rng, dtype):
    # U = exp(W·log V + b) for a fixed W, b: the code must be rint(top·encode(U)), colour-science's
    # encoding, for every pixel up to float rounding at the thresholds.
    top = np.iinfo(dtype).max
    src = rng.integers(0, top + 1, (64, 96, 3)).astype(dtype)
    W = np.array([[0.9, 0.2, -0.1], [0.1, 1.1, 0.05], [-0.2, 0.3, 1.2]])
    b = np.array([0.1, -0.3, 0.2])
    out, clipped = KI.synthesise_codes(src, W, b)
    lv = np.log(np.maximum(decode(src, top), LOG_FLOOR))
    U = np.exp(lv @ W.T + b)
    enc = colour.cctf_encoding(np.clip(U, 0, 1), function="sRGB")
    ref = np.rint(enc * top).astype(np.int64)
    diff = np.abs(out.astype(np.int64) - ref)
    assert diff.max() <= 1 and (diff == 0).mean() > 0.9999
    assert clipped == int((U > 1).any(axis=-1).sum())


def test_body_from_the_m_histogram_matches_the_exact_solve(fabric):
    # The binning error of the g-weighted m histogram, against body_for_mean on every pixel.
    hist = KI.code_histograms(fabric)
    n, mean_lv, _, _ = K.histogram_statistics(hist)
    P, q = interreflection_matrix(np.exp(mean_lv), RIDGE)
    lo, hi = K.coefficient_range(hist, P, q)
    m_lo, m_hi = lo[1], hi[1]
    lin = np.maximum(decode(fabric.reshape(-1, 3), 255), LOG_FLOOR)
    coeffs = interreflection_coefficients(lin, np.exp(mean_lv), RIDGE)
    assert np.all(lo <= coeffs.min(axis=0)) and np.all(coeffs.max(axis=0) <= hi)
    for target in ([0.05, 0.2, 0.4], [0.6, 0.08, 0.01]):
        exact = body_for_mean(coeffs, target)
        # The error is second order in the bin width (≤ x²Δ²/8): loose at 256 bins, ~1e-7 at the
        # default (measured 1.3e-6–4e-6 on the Beach knit, whose m spans 52 units, 5e-8–4e-7 on
        # the wicker).
        for nbins, tol in ((K.m_bins(m_lo, m_hi), 1e-5), (256, 1e-3)):
            hist_m = KI.m_histogram(fabric, P, q, m_lo, m_hi, nbins, log_g_max=hi[0])
            binned = K.body_from_m_histogram(*hist_m, n, np.array(target), log_g_max=hi[0])
            np.testing.assert_allclose(binned, exact, rtol=tol)
            # What that does to the mapped mean colour: far below 0.01 ΔE00.
            ls = np.log(np.maximum(binned, LOG_FLOOR))
            mean = np.exp(coeffs[:, :1] + coeffs[:, 1:] * ls).mean(axis=0)
            assert mean_colour_dE00(mean, target) < (1e-4 if tol < 1e-4 else 5e-3)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("target", ["lab:45,25,-30", "mean", "#3a6e9a"])
def test_fast_path_matches_the_float_reference(fabric, dtype, masked, target):
    src = fabric.astype(dtype) * (257 if dtype == np.uint16 else 1)
    mask = (fabric[..., 1] > 60) if masked else None
    compare(src, parse_target(target), mask, exact=0.995 if dtype == np.uint8 else 0.99)


def test_ridge_is_passed_through(fabric):
    compare(fabric, parse_target("lab:60,-20,30"), ridge=0.3)


def test_report_has_the_reference_path_keys(fabric):
    target = parse_target("lab:60,90,-90")  # out of the sRGB gamut: clipped, with the note
    _, fast = recolour_image(Image(fabric), target, "interreflection")
    slow = recolour(fabric / 255, target, "interreflection").report()
    assert fast["fast_path"]
    assert fast.keys() - {"fast_path"} == slow.keys()
    assert not fast["target_in_srgb_gamut"] and "outside the sRGB gamut" in fast["notes"][0]
    assert fast["target_srgb"] == slow["target_srgb"]
    assert fast["clipped_pixels"] > 0


def test_input_is_not_modified(fabric):
    before = fabric.copy()
    recolour_image(Image(fabric), parse_target("lab:45,25,-30"), "interreflection")
    np.testing.assert_array_equal(fabric, before)


def test_constant_image_and_empty_mask_are_input_errors():
    flat = np.full((16, 16, 3), 120, np.uint8)
    with pytest.raises(InputError, match="constant"):
        K.recolour_interreflection(flat, parse_target("lab:50,0,0"))
    with pytest.raises(InputError, match="selects no pixels"):
        K.recolour_interreflection(flat, parse_target("lab:50,0,0"), np.zeros((16, 16), bool))


def test_nearly_constant_region_takes_the_exact_luminance_test():
    # One pixel of 4096 one code darker in blue: σ_Y ≈ 1.4e-7, under the threshold, and the
    # marginals alone cannot tell; the reference calls it constant too.
    img = np.full((64, 64, 3), 120, np.uint8)
    img[3, 5, 2] = 119
    with pytest.raises(InputError, match="constant"):
        recolour(img / 255.0, parse_target("lab:50,0,0"), "interreflection")
    with pytest.raises(InputError, match="constant"):
        K.recolour_interreflection(img, parse_target("lab:50,0,0"))


@pytest.mark.parametrize("dy, constant", [(1, True), (40, False)])
def test_sixteen_bit_constant_test_off_the_sampled_rows(dy, constant):
    # 16-bit regions look at every 16th row first (σ ≥ σ_S·√(|S|/N)); a region whose only
    # texture lies off those rows must still be judged on all its pixels, as the reference does:
    # a hundred pixels one code up (σ_Y ≈ 1.4e-6) is constant, forty codes up (5.6e-5) is not.
    img = np.full((64, 64, 3), 30000, np.uint16)
    img[5, :50, 1] += dy
    img[7, :50, 1] += dy
    target = parse_target("lab:50,0,0")
    if constant:
        with pytest.raises(InputError, match="constant"):
            recolour(img / 65535.0, target, "interreflection")
        with pytest.raises(InputError, match="constant"):
            K.recolour_interreflection(img, target)
    else:
        recolour(img / 65535.0, target, "interreflection")  # the reference maps it
        compare(img, target, exact=0.99)


def test_sixteen_bit_exponential_and_encoding_against_numpy_and_colour_science(rng):
    # The 16-bit synthesis computes e^y (y ≤ 0), log x and rint(65535·encode(e^u)) itself:
    # against numpy's exp and log and colour-science's IEC 61966-2-1 encoding, over the whole
    # range it meets.
    u = np.concatenate([rng.uniform(-30, 0, 200_000), np.log(rng.uniform(1e-6, 1, 200_000)),
                        [0.0, -1e-12, np.log(0.0031308), -700.0, 0.3]])
    out = np.empty((u.size, 3))
    D.elementwise(u, 65535, out)
    np.testing.assert_allclose(out[:-1, 1], np.exp(u[:-1]), rtol=1e-12, atol=0)
    np.testing.assert_allclose(out[:, 2], np.log(np.exp(u)), rtol=0, atol=1e-13)  # log_pos
    enc = colour.cctf_encoding(np.exp(np.minimum(u, 0.0)), function="sRGB")
    want = np.rint(enc * 65535)
    assert np.abs(out[:, 0] - want).max() <= 1
    assert (out[:, 0] == want).mean() > 0.99999
    assert out[-1, 0] == 65535  # U > 1 clips to the top code


def test_real_knit_crop_matches_the_float_reference():
    path = shared_file("materials-variants-shoe", "glTF", "diffuseBeach.jpg")
    img = read_image(str(path)).rgb[768:1024, 1024:1280]
    # A near-grey knit: the ridge-limited m spans tens of units, the hard case for the binning.
    for target in ("lab:45,25,-30", "lab:70,-10,20", "mean"):
        compare(img, parse_target(target))
    mask = img[..., 1] > 100
    compare(img, parse_target("lab:45,25,-30"), mask)


def test_fast_path_raises_the_ridge_like_the_reference():
    # Pixels with m < 0 make a deep target unreachable at the default ridge (test_mapping has the
    # float case); the integer path must take the same way out and land on the same codes.
    from showroom.io.targets import parse_target
    from showroom.colour.encoding import srgb_encode
    from showroom.io.images import Image
    from showroom.texture.engine import recolour_image
    from showroom.texture.mapping import recolour

    rng = np.random.default_rng(7)
    g = rng.uniform(0.3, 1.2, (60, 80))
    m = np.where(rng.random((60, 80)) < 0.15, rng.uniform(-1.5, -0.5, (60, 80)),
                 rng.uniform(0.8, 1.3, (60, 80)))
    V = np.clip(g[..., None] * np.array([0.55, 0.35, 0.3]) ** m[..., None], 1e-3, 1)
    src = np.rint(srgb_encode(V) * 255).astype(np.uint8)
    target = parse_target("srgb:0.1,0.05,0.38")
    out, report = recolour_image(Image(src), target, "interreflection")
    assert report["fast_path"] and any("ridge raised" in n for n in report["notes"])
    ref = recolour(src / 255.0, target, "interreflection")
    diff = np.abs(out.rgb.astype(int) - np.rint(ref.rgb * 255).astype(int))
    assert diff.max() <= 1 and (diff == 0).mean() > 0.995


def test_colour_counts_are_the_distinct_colours(fabric):
    # The 8-bit path's count of each colour against numpy's unique rows.
    for mask in (None, fabric[..., 0] > 90):
        keys, counts = colour_counts(fabric, mask)
        region = fabric[mask] if mask is not None else fabric.reshape(-1, 3)
        packed = (region[:, 0].astype(np.int64) | region[:, 1].astype(np.int64) << 8
                  | region[:, 2].astype(np.int64) << 16)
        want_keys, want_counts = np.unique(packed, return_counts=True)
        np.testing.assert_array_equal(keys, want_keys)
        np.testing.assert_array_equal(counts, want_counts)


def unique_colours(region):
    packed = (region[:, 0].astype(np.int64) | region[:, 1].astype(np.int64) << 8
              | region[:, 2].astype(np.int64) << 16)
    return np.unique(packed, return_counts=True)


@pytest.mark.parametrize("pixels", [1, 2, 3, 4, 5, 7, 12, 13, 4097])
def test_colour_counts_of_every_tail_and_misaligned_bytes(rng, pixels):
    # The whole-image count reads four pixels as three 32-bit words: every remainder of the
    # pixel count past the words, and bytes that do not start on a word (the byte loop), count
    # the same as numpy; so does the look-up that writes words back.
    img = rng.integers(0, 256, (1, pixels, 3), dtype=np.uint8)
    img[0, ::3] = img[0, 0]  # repeated colours too
    buf = np.empty(img.size + 1, np.uint8)
    shifted = buf[1:].reshape(img.shape)  # one byte off the allocation's alignment
    shifted[...] = img
    for src in (img, shifted):
        keys, counts = colour_counts(src)
        want_keys, want_counts = unique_colours(src.reshape(-1, 3))
        np.testing.assert_array_equal(keys, want_keys)
        np.testing.assert_array_equal(counts, want_counts)
        with counted_colours(src) as (keys, _, table):
            table[keys] = (keys + 0x010203) & 0xFFFFFF  # each colour to a known new one
            out = lookup_codes(src, None, table).reshape(-1, 3).astype(np.int64)
        flat = src.reshape(-1, 3).astype(np.int64)
        key = flat[:, 0] | flat[:, 1] << 8 | flat[:, 2] << 16
        new = (key + 0x010203) & 0xFFFFFF
        want = np.stack([new & 255, (new >> 8) & 255, new >> 16], axis=1)
        np.testing.assert_array_equal(out, want)


def test_colour_tables_are_clean_for_the_next_image(fabric, rng):
    # The process keeps its count tables between calls and clears only what a call wrote: a
    # second image (and a call that failed half-way) must count exactly as numpy does.
    colour_counts(fabric)
    with pytest.raises(InputError):
        K.recolour_interreflection(np.zeros_like(fabric), parse_target("lab:50,0,0"))
    other = rng.integers(0, 256, fabric.shape, dtype=np.uint8)
    for src in (other, fabric):
        keys, counts = colour_counts(src)
        want_keys, want_counts = unique_colours(src.reshape(-1, 3))
        np.testing.assert_array_equal(keys, want_keys)
        np.testing.assert_array_equal(counts, want_counts)


def test_colour_counts_from_threads_at_once(fabric, rng):
    # Calls in several threads at once (the web server's) each get tables of their own.
    from concurrent.futures import ThreadPoolExecutor

    images = [rng.integers(0, 256, fabric.shape, dtype=np.uint8) for _ in range(6)]
    with ThreadPoolExecutor(3) as pool:
        got = list(pool.map(colour_counts, images))
    for src, (keys, counts) in zip(images, got):
        want_keys, want_counts = unique_colours(src.reshape(-1, 3))
        np.testing.assert_array_equal(keys, want_keys)
        np.testing.assert_array_equal(counts, want_counts)


def test_many_colours_odd_shape_and_strided_input(rng):
    # A 8-bit image with ~200 000 distinct colours (the per-colour kernels split their work into
    # chunks past 65 536), an odd width and height, taken as a strided view.
    lin = rng.uniform(0.02, 0.9, (333, 1201, 3)) * rng.uniform(0.5, 1.0, (333, 1201, 1))
    big = np.rint(colour.cctf_encoding(lin, function="sRGB") * 255).astype(np.uint8)
    view = big[::2, ::3]  # not contiguous
    assert not view.flags.c_contiguous
    keys, _ = colour_counts(np.ascontiguousarray(big))
    assert len(keys) > 2 * 65536
    compare(big, parse_target("lab:45,25,-30"))
    compare(view, parse_target("lab:60,-20,30"), mask=view[..., 1] > 100)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_one_pixel_and_one_row_images(dtype):
    # A single pixel has no texture (refused like the reference); a 1×5 strip is mapped.
    top = np.iinfo(dtype).max
    one = np.array([[[top // 3, top // 2, top // 5]]], dtype)
    with pytest.raises(InputError, match="constant"):
        recolour_image(Image(one), parse_target("lab:50,0,0"), "interreflection")
    with pytest.raises(InputError, match="constant"):
        recolour(one / top, parse_target("lab:50,0,0"), "interreflection")
    strip = (np.array([[[40, 90, 20], [200, 150, 120], [90, 60, 30], [120, 140, 60],
                        [10, 20, 30]]]) * (top / 255)).astype(dtype)
    compare(strip, parse_target("lab:50,10,10"), exact=0.79)
