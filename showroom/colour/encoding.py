"""The sRGB transfer function (IEC 61966-2-1:1999): how stored values relate to linear light.

The lowest colour module: image reading and writing (:mod:`showroom.io.images`) and every colour
conversion need it.  Written out (not ``colour.cctf_*``) because it sits in every hot path;
tests/test_colour.py checks it against colour-science.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["srgb_decode", "srgb_encode"]


def srgb_decode(encoded: npt.ArrayLike) -> np.ndarray:
    """Encoded sRGB in [0, 1] → linear sRGB (IEC 61966-2-1 eq. 1)."""
    v = np.asarray(encoded)
    v = v.astype(np.float64) if v.dtype.kind != "f" else v
    return np.where(v <= 0.04045, v / 12.92, ((np.maximum(v, 0.04045) + 0.055) / 1.055) ** 2.4)


def srgb_encode(linear: npt.ArrayLike) -> np.ndarray:
    """Linear sRGB → encoded sRGB (IEC 61966-2-1 eq. 2); negatives stay linear, not NaN."""
    v = np.asarray(linear)
    v = v.astype(np.float64) if v.dtype.kind != "f" else v
    return np.where(
        v <= 0.0031308, v * 12.92, 1.055 * np.maximum(v, 0.0031308) ** (1 / 2.4) - 0.055
    )
