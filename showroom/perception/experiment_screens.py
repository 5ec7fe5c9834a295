"""Psychophysics kit, the screens: CIELAB → drive values, and back.

An experiment's stimuli (:mod:`showroom.perception.experiment`) are specified in CIELAB and shown
as 8-bit drive values, through a characterised display (:mod:`showroom.characterisation.display`)
or through sRGB (IEC 61966-2-1) when no profile is given.  Both screens answer the same five
questions (CIELAB ↔ XYZ relative to their white, XYZ → linear scalars, scalars → codes, codes →
the XYZ displayed) and describe themselves for the design file.
"""

from __future__ import annotations

import numpy as np

from ..colour.encoding import srgb_decode, srgb_encode
from ..colour.spaces import Lab_to_XYZ, XYZ_to_Lab, XYZ_to_linear_srgb, linear_srgb_to_XYZ

_GAMUT_TOLERANCE = 1e-6


class SRGBScreen:
    """A screen taken as sRGB (IEC 61966-2-1); CIELAB relative to its white (D65, 2°)."""
    kind = "srgb"

    def Lab_to_XYZ(self, lab):

        return Lab_to_XYZ(lab)

    def XYZ_to_Lab(self, xyz):

        return XYZ_to_Lab(xyz)

    def scalars(self, xyz):

        return XYZ_to_linear_srgb(xyz)

    def codes(self, scalars) -> np.ndarray:

        return np.round(srgb_encode(np.clip(scalars, 0.0, 1.0)) * 255.0).astype(np.uint8)

    def displayed_XYZ(self, codes):

        return linear_srgb_to_XYZ(srgb_decode(np.asarray(codes, dtype=np.float64) / 255.0))

    def describe(self) -> dict:
        return {
            "kind": "srgb",
            "note": "no display profile given: drive values are sRGB (IEC 61966-2-1); CIELAB is "
                    "relative to sRGB's white (D65, 2°). Characterise the screen "
                    "(showroom characterise display) and pass --display for a real experiment.",
        }


class ProfileScreen:
    """A characterised display; CIELAB relative to its own white (CIE 122-1996)."""
    kind = "display profile"

    def __init__(self, profile, source: str = ""):
        self.profile = profile
        self.source = source

    def Lab_to_XYZ(self, lab):
        return self.profile.Lab_to_XYZ(lab)

    def XYZ_to_Lab(self, xyz):
        return self.profile.XYZ_to_Lab(xyz)

    def scalars(self, xyz):
        return self.profile.scalars_of_XYZ(xyz)

    def codes(self, scalars) -> np.ndarray:
        drive, _ = self.profile.drive_of_scalars(np.clip(scalars, 0.0, 1.0))
        return np.round(drive / self.profile.max_drive * 255.0).astype(np.uint8)

    def displayed_XYZ(self, codes):
        return self.profile.forward(np.asarray(codes, dtype=np.float64) / 255.0
                                    * self.profile.max_drive)

    def describe(self) -> dict:
        p = self.profile
        notes = ["drive values from the display profile's inverse (CIE 122-1996); CIELAB is "
                 "relative to the display's white"]
        if p.bit_depth != 8:
            notes.append(f"the profile is {p.bit_depth}-bit; the page's 8-bit PNGs hold drive "
                         f"values rescaled to 0-255 (a browser shows 8 bits)")
        return {"kind": "display profile", "profile": self.source, "model": p.model,
                "bit_depth": p.bit_depth, "white_XYZ": p.white.tolist(),
                "white_xy": p.white_xy.tolist(), "note": "; ".join(notes)}


def in_gamut(scalars) -> np.ndarray:
    s = np.asarray(scalars)
    return np.asarray(((s >= -_GAMUT_TOLERANCE) & (s <= 1 + _GAMUT_TOLERANCE)).all(axis=-1))
