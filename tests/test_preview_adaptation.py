"""The exact preview under a warm light keeps what the adapted observer sees: its colours are
computed in that observer's space and clipped only at display encoding, so that a saturated
orange under CIE A (whose unadapted linear sRGB has its blue below 0, as the sheen chair's mango
velvet has) comes back as colour-science adapts it (CAT02 von Kries, CIE 159:2004), not with the
clipped blue amplified by the adaptation into a pink.  Reference numbers: colour-science's own spectral integration and
chromatic adaptation, not the code under test."""

from __future__ import annotations

import colour
import numpy as np
import pytest

from showroom.render.preview import accuracy as acc
from showroom.render.preview import colour as pc
from showroom.render.preview import configure_environment
from showroom.model.spectrum import Spectrum

CMFS_2 = "CIE 1931 2 Degree Standard Observer"


def _gl():
    configure_environment()
    try:
        from showroom.render.preview.env import import_pyrender

        import_pyrender()
    except Exception as exc:  # noqa: BLE001 - no OpenGL here
        pytest.skip(f"no off-screen OpenGL: {exc}")


def _orange_sd():
    """A saturated orange dye: 0.03 with a Gaussian of 0.7 at 600 nm (σ 25 nm)."""
    lam = np.arange(360.0, 831.0, 1.0)
    return lam, 0.03 + 0.7 * np.exp(-0.5 * ((lam - 600.0) / 25.0) ** 2)


def _adapted_lab(xyz, white_xyz):
    """XYZ (white Y = 1) → CIELAB (D65) as seen adapted to ``white_xyz`` (colour-science)."""
    d65 = colour.xy_to_XYZ(colour.RGB_COLOURSPACES["sRGB"].whitepoint)
    a = colour.chromatic_adaptation(np.asarray(xyz, float), np.asarray(white_xyz, float), d65,
                                    method="Von Kries", transform="CAT02")
    return colour.XYZ_to_Lab(a, colour.RGB_COLOURSPACES["sRGB"].whitepoint)


def _reference(lam, values, illuminant="A"):
    shape = colour.SpectralShape(360, 830, 1)
    cmfs = colour.MSDS_CMFS[CMFS_2].copy().align(shape)
    ill = colour.SDS_ILLUMINANTS[illuminant].copy().align(shape)
    sd = colour.SpectralDistribution(dict(zip(lam, values)))
    xyz = colour.sd_to_XYZ(sd, cmfs, ill, method="Integration") / 100.0
    white = colour.sd_to_XYZ(colour.sd_ones(shape), cmfs, ill, method="Integration") / 100.0
    return xyz, white


def test_the_orange_dye_lies_outside_srgb_under_A_unadapted_and_inside_adapted():
    # The premise (colour-science): unadapted under A a channel is below 0, adapted none is.
    lam, v = _orange_sd()
    xyz, white = _reference(lam, v)
    m = colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB
    assert (m @ xyz)[2] < -0.02
    d65 = colour.xy_to_XYZ(colour.RGB_COLOURSPACES["sRGB"].whitepoint)
    adapted = colour.chromatic_adaptation(xyz, white, d65, method="Von Kries",
                                          transform="CAT02")
    assert (m @ adapted).min() > 0


def test_adaptation_maps_the_lights_white_to_srgb_white():
    a = pc.adaptation(Spectrum.from_sd(colour.SDS_ILLUMINANTS["A"], name="A"))
    white = pc.illuminant_rgb(Spectrum.from_sd(colour.SDS_ILLUMINANTS["A"], name="A"), adapt=a)
    np.testing.assert_allclose(white, 1.0, atol=2e-3)


def test_a_saturated_orange_under_A_keeps_its_adapted_colour():
    _gl()
    from showroom.render.preview import Preview

    lam, v = _orange_sd()
    dye = Spectrum(lam, v, name="orange600")
    scene = acc.patch_board([dye, Spectrum.constant(0.5)], ["orange", "grey"], "A", cell_px=16)
    with Preview(scene) as p:
        lin = p.linear()
        assert "m00" not in p.info().get("materials_clipped_to_srgb", [])
    m = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ
    got_xyz = acc.cell_means(lin, 2) @ m.T
    xyz, white = _reference(lam, v)
    want = _adapted_lab(xyz, white)
    got = _adapted_lab(got_xyz[0], white)
    # The old order (clip the unadapted colour, adapt afterwards) is 12.3 ΔE00 off here,
    # and the material was flagged clipped; now it is 0.0.
    assert colour.delta_E(got, want, method="CIE 2000") < 0.3
    # and the grey patch lands on its own adapted L* 76.07 (Y 0.5) with a*, b* ≈ 0
    grey = _adapted_lab(got_xyz[1], white)
    np.testing.assert_allclose(grey, [76.07, 0.0, 0.0], atol=0.3)
