"""Colour targets: the device-independent colour a fabric is mapped or dyed to.

A target is CIELAB relative to an illuminant and observer (the textile default D65 and the CIE
1964 10° observer, ISO 105-J01), a measured reflectance, an sRGB value, or the image's own mean
(the chapter's self-reproduction protocol).  It is carried into sRGB through a CAT02 chromatic
adaptation between the two white points.  The text syntax users type is read by
:func:`showroom.io.targets.parse_target`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .cie import OBSERVER_2, TEXTILE_ILLUMINANT, TEXTILE_OBSERVER, whitepoint_xy
from .encoding import srgb_decode, srgb_encode
from .spaces import Lab_to_XYZ, XYZ_to_linear_srgb, linear_srgb_to_Lab, linear_srgb_to_XYZ

__all__ = ["ColourTarget", "TARGET_SYNTAX"]

TARGET_SYNTAX = (
    "lab:L,a,b[,ILLUMINANT[,OBSERVER]] | lch:L,C,h[,ILLUMINANT[,OBSERVER]] | #rrggbb | "
    "srgb:r,g,b (0-255, or 0-1 with decimals) | srgb255:r,g,b (0-255, decimals allowed, as "
    "analyse prints means) | spectrum:FILE[,ILLUMINANT[,OBSERVER]] | mean"
)


@dataclass(frozen=True)
class ColourTarget:
    """A device-independent colour to map or dye to.

    ``Lab`` is relative to ``illuminant`` and ``observer``; ``spectrum`` is the reflectance
    (a colour-science ``SpectralDistribution``) where the target was given as one.  ``kind`` is
    ``"mean"`` for the image's own mean colour, resolved against the image later.

    Examples
    --------
    >>> t = ColourTarget("lab", "lab:50,0,0", Lab=np.array([50.0, 0.0, 0.0]))
    >>> t.in_srgb_gamut()
    True
    """

    kind: str
    text: str
    Lab: np.ndarray | None = None
    illuminant: str = TEXTILE_ILLUMINANT
    observer: str = TEXTILE_OBSERVER
    spectrum: object | None = field(default=None, repr=False)
    srgb_given: np.ndarray | None = None

    @property
    def is_mean(self) -> bool:
        return self.kind == "mean"

    def XYZ(self) -> np.ndarray:
        """Tristimulus values relative to the target's own illuminant and observer (white Y = 1)."""
        if self.srgb_given is not None:
            return linear_srgb_to_XYZ(srgb_decode(self.srgb_given))
        if self.Lab is None:
            raise ValueError(f"target {self.text!r} ({self.kind}) has no colour of its own")
        return Lab_to_XYZ(self.Lab, whitepoint_xy(self.illuminant, self.observer))

    def linear_srgb(self) -> np.ndarray:
        """Linear sRGB ``(3,)``, unclipped: components outside [0, 1] are out of gamut."""
        if self.srgb_given is not None:
            return srgb_decode(self.srgb_given)
        return XYZ_to_linear_srgb(self.XYZ(), whitepoint_xy(self.illuminant, self.observer))

    def srgb(self) -> np.ndarray:
        """Encoded sRGB ``(3,)`` in [0, 1] before clipping."""
        return srgb_encode(self.linear_srgb())

    def in_srgb_gamut(self, tolerance: float = 1e-6) -> bool:
        rgb = self.linear_srgb()
        return bool(np.all(rgb >= -tolerance) and np.all(rgb <= 1 + tolerance))

    def describe(self) -> dict:
        """A JSON-ready description: the text, CIELAB with its reference and sRGB."""
        if self.is_mean:
            return {"target": self.text, "kind": "mean"}
        lab = self.Lab if self.srgb_given is None and self.Lab is not None else linear_srgb_to_Lab(
            self.linear_srgb())
        ill, obs = (
            ("D65", OBSERVER_2) if self.srgb_given is not None else (self.illuminant, self.observer)
        )
        return {
            "target": self.text,
            "kind": self.kind,
            "Lab": [round(float(v), 4) for v in lab],
            "illuminant": ill,
            "observer": obs,
            "srgb": [round(float(v), 6) for v in self.srgb()],
            "in_srgb_gamut": self.in_srgb_gamut(),
        }
