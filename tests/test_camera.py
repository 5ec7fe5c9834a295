"""Camera characterisation: chart patch extraction (homography) and RGB → XYZ models."""

from __future__ import annotations

import colour
import numpy as np
import pytest
from conftest import shared_file

from showroom.characterisation.camera import (
    CameraModel,
    fit_camera,
    lab_as_srgb,
    load_camera_model,
    reference_chart,
    save_camera_model,
)
from showroom.characterisation.chart import (
    ChartLayout,
    check_chart,
    homography,
    parse_corners,
    patch_centres,
    sample_boxes,
    sample_chart,
    sample_image,
)
from showroom.errors import InputError

# The chart corners in the two real photographs (2879×1294), read off the image by eye at 8×
# zoom: the outer corners of dark skin, bluish green, black and white (the black patch's corner
# from the Passport's corner marks, which sit ~7 px outside each corner patch).
PHOTO_CORNERS = "1319.5,959,1711,954,1713,1213,1321,1218"


def reference_srgb() -> np.ndarray:
    """The 24 reference colours as sRGB in [0, 1] (colour-science, D50 → D65 by Bradford)."""
    ref = reference_chart()
    rgb = colour.XYZ_to_sRGB(ref.XYZ, ref.white_xy, chromatic_adaptation_transform="Bradford")
    return np.clip(rgb, 0, 1)


def projective(src, dst):
    """skimage's projective transform from four point pairs (whichever API this version has)."""
    from skimage.transform import ProjectiveTransform

    if hasattr(ProjectiveTransform, "from_estimate"):
        t = ProjectiveTransform.from_estimate(src, dst)
    else:  # scikit-image < 0.26
        t = ProjectiveTransform()
        t.estimate(src, dst)
    assert t
    return t


def render_chart(colours, gap=0.3, scale=20, shape=(300, 400), seed=None):
    """A 6×4 chart drawn in its own plane (``scale`` px a patch) and warped into an image by a
    perspective transform with skimage (an implementation independent of the code under test).
    Returns the image and the four corners in image coordinates."""
    from skimage.transform import warp

    pitch = 1 + gap
    w, h = (6 + 5 * gap) * scale, (4 + 3 * gap) * scale
    margin = scale
    plane = np.full((int(h + 2 * margin), int(w + 2 * margin), 3), 0.05)
    for k, c in enumerate(colours):
        i, j = divmod(k, 6)
        y0, x0 = margin + i * pitch * scale, margin + j * pitch * scale
        plane[int(round(y0)):int(round(y0 + scale)), int(round(x0)):int(round(x0 + scale))] = c
    src = np.array([[margin, margin], [margin + w, margin], [margin + w, margin + h],
                    [margin, margin + h]])
    dst = np.array([[60.0, 50.0], [330.0, 70.0], [340.0, 250.0], [45.0, 230.0]])
    t = projective(src, dst)
    image = warp(plane, t.inverse, output_shape=shape, order=0, cval=0.5)
    if seed is not None:
        image = image + 0.004 * np.random.default_rng(seed).standard_normal(image.shape)
    return image, dst


# --- chart geometry ---------------------------------------------------------------------------


def test_homography_matches_skimage():
    src = np.array([[0.0, 0.0], [7.5, 0.0], [7.5, 4.9], [0.0, 4.9]])
    dst = np.array([[60.0, 50.0], [330.0, 70.0], [340.0, 250.0], [45.0, 230.0]])
    t = projective(src, dst)
    np.testing.assert_allclose(homography(src, dst), t.params / t.params[2, 2], rtol=1e-9,
                               atol=1e-9)


def test_patch_means_of_a_warped_chart_are_the_patch_colours():
    colours = reference_srgb()
    image, corners = render_chart(colours, gap=0.3)
    sample = sample_chart(image, corners)  # the default layout assumes gap 0.25: immaterial
    np.testing.assert_allclose(sample.means, colours, atol=1e-12)
    assert sample.stds.max() < 1e-9 and sample.counts.min() >= 30
    # The centres: the chart-plane centres through skimage's transform.
    lay = ChartLayout(gap=0.3)
    t = projective(np.array([[0, 0], [lay.size[0], 0], [lay.size[0], lay.size[1]],
                             [0, lay.size[1]]], dtype=float), corners)
    j, i = np.meshgrid(np.arange(6), np.arange(4))
    plane = np.stack([j.ravel() * 1.3 + 0.5, i.ravel() * 1.3 + 0.5], axis=-1)
    np.testing.assert_allclose(patch_centres(corners, lay), t(plane), atol=1e-9)
    assert check_chart(sample, reference_chart().XYZ[:, 1]) > 0.95


def test_explicit_boxes():
    colours = reference_srgb()
    image, corners = render_chart(colours)
    centres = patch_centres(corners, ChartLayout(gap=0.3))
    boxes = np.concatenate([centres - 3, centres + 3], axis=1)
    sample = sample_boxes(image, boxes)
    np.testing.assert_allclose(sample.means, colours, atol=1e-12)


def test_chart_not_found():
    colours = reference_srgb()
    image, corners = render_chart(colours, seed=1)
    ref_y = reference_chart().XYZ[:, 1]
    with pytest.raises(InputError, match="outside the 400x300 image"):
        sample_chart(image, corners + [0, 100])
    with pytest.raises(InputError, match="clockwise"):
        sample_chart(image, corners[::-1])
    # Rotated by 180° (the corner list starting at the black patch): still clockwise and
    # convex, but the lightness order is reversed.
    with pytest.raises(InputError, match="lightness order") as exc:
        check_chart(sample_chart(image, np.roll(corners, 2, axis=0)), ref_y)
    assert "\n" not in str(exc.value)
    # Corners a patch off: the sampled squares straddle patch edges.
    shifted = corners + [12, 0]
    with pytest.raises(InputError, match="varies by"):
        check_chart(sample_chart(image, shifted, fraction=0.9), ref_y)
    with pytest.raises(InputError, match="eight"):
        parse_corners("1,2,3")


# --- models -----------------------------------------------------------------------------------


def test_a_linear_camera_is_recovered_exactly():
    ref = reference_chart()
    a = np.array([[0.9, 0.3, 0.05], [0.35, 1.1, 0.1], [0.02, 0.15, 1.2]])  # XYZ → camera RGB
    rgb = ref.XYZ @ a.T
    for method in ("3x3", "root-polynomial"):
        model = fit_camera(rgb, ref.XYZ, method, white_xy=ref.white_xy)
        np.testing.assert_allclose(model.apply(rgb), ref.XYZ, atol=1e-9)
        assert model.errors["training"]["max"] < 1e-6
        assert model.errors["leave_one_out"]["max"] < 1e-6
    np.testing.assert_allclose(fit_camera(rgb, ref.XYZ, "3x3").matrix, np.linalg.inv(a),
                               atol=1e-9)


def test_a_real_camera_simulated_from_its_sensitivities():
    """The Nikon D5100's measured sensitivities (colour-science) on the ColorChecker under D50:
    not a linear transform of the CIE observer, so the 3×3 leaves an error that root-polynomial
    terms reduce (a superset of the 3×3 terms cannot fit worse), and leave-one-out exceeds the
    training error."""
    import warnings

    cam = colour.MSDS_CAMERA_SENSITIVITIES["Nikon 5100 (NPL)"]
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    d50 = colour.SDS_ILLUMINANTS["D50"]
    sds = list(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"].values())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", colour.utilities.ColourRuntimeWarning)
        # The camera's responses: the same integration with its sensitivities as the "observer".
        rgb = np.array([colour.sd_to_XYZ(sd, cam, d50) for sd in sds]) / 100.0
        xyz = np.array([colour.sd_to_XYZ(sd, cmfs, d50) for sd in sds]) / 100.0
        white = colour.XYZ_to_xy(colour.sd_to_XYZ(d50, cmfs) / 100.0)
    m3 = fit_camera(rgb, xyz, "3x3", white_xy=white)
    rp = fit_camera(rgb, xyz, "root-polynomial", 2, white_xy=white)
    assert 0.05 < m3.errors["training"]["mean"] < 3.0
    assert rp.errors["training"]["mean"] <= m3.errors["training"]["mean"]
    for m in (m3, rp):
        assert m.errors["leave_one_out"]["mean"] >= m.errors["training"]["mean"]
    # The fitted 3×3 is colour-science's least-squares colour-correction matrix.
    np.testing.assert_allclose(m3.matrix, colour.characterisation.matrix_colour_correction(
        rgb, xyz, method="Cheung 2004", terms=3), rtol=1e-8)


def test_root_polynomial_is_exposure_invariant():
    # Finlayson et al. 2015: fitted on k·RGB, the model gives the same XYZ for k·RGB.
    ref = reference_chart()
    rng = np.random.default_rng(3)
    rgb = np.abs(ref.XYZ @ rng.uniform(0.1, 1.0, (3, 3)).T) ** 1.1
    m1 = fit_camera(rgb, ref.XYZ, "root-polynomial", 2)
    m2 = fit_camera(4.0 * rgb, ref.XYZ, "root-polynomial", 2)
    np.testing.assert_allclose(m2.apply(4.0 * rgb), m1.apply(rgb), rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(m2.apply(0.5 * 4.0 * rgb), 0.5 * m1.apply(rgb), rtol=1e-7,
                               atol=1e-10)


def test_too_few_patches_and_nan():
    ref = reference_chart()
    with pytest.raises(InputError, match="too few patches"):
        fit_camera(ref.XYZ[:6], ref.XYZ[:6], "root-polynomial", 2)
    bad = ref.XYZ.copy()
    bad[3, 0] = np.nan
    with pytest.raises(InputError, match="NaN"):
        fit_camera(bad, ref.XYZ)


def test_model_json_round_trip(tmp_path):
    ref = reference_chart()
    rgb = ref.XYZ @ np.array([[0.9, 0.3, 0.05], [0.35, 1.1, 0.1], [0.02, 0.15, 1.2]]).T
    model = fit_camera(rgb ** 0.9, ref.XYZ, "root-polynomial", 2, white_xy=ref.white_xy)
    save_camera_model(model, tmp_path / "cam.json")
    again = load_camera_model(tmp_path / "cam.json")
    assert isinstance(again, CameraModel) and again.degree == 2
    np.testing.assert_allclose(again.apply(rgb), model.apply(rgb), rtol=1e-12)
    (tmp_path / "bad.json").write_text('{"format": "showroom camera model", "model": "3x3", '
                                       '"matrix": [[1, 0], [0, 1]], "white_xy": [0.3, 0.3]}')
    with pytest.raises(InputError, match="matrix must be 3×3"):
        load_camera_model(tmp_path / "bad.json")


def test_lab_as_srgb_carries_cielab_through_srgb():
    lab = np.array([[50.0, 60.0, -70.0], [95.0, -5.0, 3.0], [5.0, 30.0, 20.0]])
    enc = lab_as_srgb(lab)
    cs = colour.RGB_COLOURSPACES["sRGB"]
    xyz = colour.RGB_to_XYZ(enc, cs, apply_cctf_decoding=True)
    # Out-of-gamut values (negative, above 1) included: colour-science's sRGB decoding mirrors
    # negatives, so compare with the same white and the showroom decoding where they differ.
    from showroom.colour.spaces import srgb_to_Lab

    np.testing.assert_allclose(srgb_to_Lab(enc), lab, atol=1e-9)
    inside = np.all((enc >= 0) & (enc <= 1), axis=1)
    white = colour.XYZ_to_xy(cs.matrix_RGB_to_XYZ.sum(axis=1))
    np.testing.assert_allclose(colour.XYZ_to_Lab(xyz[inside], white), lab[inside], atol=1e-9)


# --- references -------------------------------------------------------------------------------


def test_reference_csv_matches_colour_science_chart():
    # X-Rite's post-2014 sRGB table (8-bit, D65) against colour-science's post-2014 xyY (D50):
    # two outside sources of one chart agree to a median 0.14 ΔE00 once adapted (Bradford);
    # cyan is outside sRGB (R clipped to 0 in the table) and differs by 3.4.
    path = shared_file("colorchecker-photos", "color_data", "xrite_post-2014.csv")
    a = reference_chart()
    b = reference_chart(path)
    assert b.labels == a.labels
    np.testing.assert_allclose(b.white_xy, [0.3127, 0.3290], atol=1e-4)
    xyz = colour.chromatic_adaptation(b.XYZ, colour.xy_to_XYZ(b.white_xy),
                                      colour.xy_to_XYZ(a.white_xy), transform="Bradford")
    dE = colour.delta_E(colour.XYZ_to_Lab(xyz, a.white_xy), a.Lab)
    assert np.median(dE) < 0.2
    assert np.delete(dE, 17).max() < 0.6 and 2.5 < dE[17] < 4.5


def test_reference_csv_forms(tmp_path):
    ref = reference_chart()
    d50 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D50"]
    lab = colour.XYZ_to_Lab(ref.XYZ, d50)  # a CSV's CIELAB is read as relative to CIE D50
    p = tmp_path / "lab.csv"
    p.write_text("L,a,b\n" + "\n".join(",".join(f"{v:.6f}" for v in row) for row in lab))
    np.testing.assert_allclose(reference_chart(p).XYZ, ref.XYZ, atol=1e-6)
    p = tmp_path / "xyz.csv"
    p.write_text("X,Y,Z\n" + "\n".join(",".join(f"{100 * v:.6f}" for v in row)
                                       for row in ref.XYZ))
    np.testing.assert_allclose(reference_chart(p).XYZ, ref.XYZ, atol=1e-7)
    p.write_text("X,Y,Z\n1,2,3\n")
    with pytest.raises(InputError, match="1 reference rows"):
        reference_chart(p)


# --- the real photographs ---------------------------------------------------------------------


@pytest.mark.parametrize("name", ["below_fishbox.jpg", "below_fishbox2.jpg"])
def test_real_photograph_of_a_colorchecker(name):
    from showroom.io.images import read_image

    image = read_image(shared_file("colorchecker-photos", name))
    ref = reference_chart()
    sample = sample_image(image, corners=parse_corners(PHOTO_CORNERS))
    # The same as sampling the whole decoded image.
    full = sample_chart(image.linear_rgb(), parse_corners(PHOTO_CORNERS),
                        encoded=image.encoded_rgb())
    np.testing.assert_allclose(sample.means, full.means, rtol=1e-12)
    np.testing.assert_allclose(sample.centres, full.centres, rtol=1e-12)
    # Each sampled square lies inside one printed patch: a few code values of noise.
    assert sample.encoded_stds.max() < 3.0 / 255 and sample.counts.min() > 500
    # The neutral row (patches 19-24, reflectance falling from white to black) in order.
    y = sample.means @ [0.2126, 0.7152, 0.0722]
    assert np.all(np.diff(y[18:]) < 0)
    assert check_chart(sample, ref.XYZ[:, 1], ref.labels) > 0.95
    m3 = fit_camera(sample.means, ref.XYZ, "3x3", white_xy=ref.white_xy, labels=ref.labels)
    rp = fit_camera(sample.means, ref.XYZ, "root-polynomial", 2, white_xy=ref.white_xy)
    # Measured on these photographs (in-camera JPEG, outdoor light, the black patch lifted by
    # flare): 3×3 mean 4.88 / LOO 5.46, root-polynomial 4.06 / 5.10 ΔE00.
    assert 3.5 < m3.errors["training"]["mean"] < 6.0
    assert rp.errors["training"]["mean"] < m3.errors["training"]["mean"]
    assert m3.errors["leave_one_out"]["mean"] < 6.5
    worst = max(m3.errors["patches"], key=lambda p: p["dE00"])
    assert worst["patch"] == "black 2 (1.5 D)"


def test_sample_image_decodes_only_the_chart_and_agrees_with_the_whole_image():
    from showroom.io.images import Image

    image, corners = render_chart(reference_srgb(), seed=2)
    img = Image(rgb=np.clip(np.rint(image * 255), 0, 255).astype(np.uint8))
    centres = patch_centres(corners, ChartLayout(gap=0.3))
    boxes = np.concatenate([centres - 3, centres + 3], axis=1)
    for kw in ({"corners": corners}, {"boxes": boxes}):
        a = sample_image(img, **kw)
        b = (sample_chart(img.linear_rgb(), corners, encoded=img.encoded_rgb()) if "corners" in kw
             else sample_boxes(img.linear_rgb(), boxes, encoded=img.encoded_rgb()))
        np.testing.assert_allclose(a.means, b.means, rtol=1e-12)
        np.testing.assert_allclose(a.encoded_stds, b.encoded_stds, atol=1e-12)
        np.testing.assert_allclose(a.centres, b.centres, rtol=1e-12)
    with pytest.raises(InputError, match="outside the 400x300 image"):
        sample_image(img, boxes=boxes + [0, 0, 0, 100])
