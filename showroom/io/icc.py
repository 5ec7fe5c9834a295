"""Embedded ICC profiles: is an image's profile sRGB?

An image read as sRGB must be sRGB: a profile naming other primaries (Display P3, Adobe RGB, …)
is refused rather than misread (:func:`refuse_foreign_profile`).  The profile's tag table is read
directly (ICC.1:2010 §7.3): its description and its colorants, compared with sRGB's
(:func:`icc_profile_check`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

__all__ = ["icc_profile_check"]


# sRGB's colorants as an ICC profile holds them: Bradford-adapted to the D50 PCS (ICC.1:2010
# Annex D; the values of the sRGB IEC61966-2.1 profile's rXYZ, gXYZ, bXYZ tags).
_SRGB_D50_COLORANTS = np.array([[0.4361, 0.2225, 0.0139],
                                [0.3851, 0.7169, 0.0971],
                                [0.1431, 0.0606, 0.7141]])


def _icc_tags(data: bytes) -> dict[bytes, bytes]:
    """The tag table of an ICC profile (ICC.1:2010 §7.3): signature → tag data."""
    import struct

    if len(data) < 132:
        return {}
    (count,) = struct.unpack(">I", data[128:132])
    tags = {}
    for k in range(min(count, 200)):
        at = 132 + 12 * k
        if at + 12 > len(data):
            break
        sig, off, size = struct.unpack(">4sII", data[at:at + 12])
        tags[sig] = data[off:off + size]
    return tags


def _icc_description(tags) -> str:
    """The profile's description: ``desc`` (ICC v2 textDescriptionType) or ``mluc`` (v4)."""
    import struct

    d = tags.get(b"desc", b"")
    try:
        if d[:4] == b"desc":
            (n,) = struct.unpack(">I", d[8:12])
            return d[12:12 + n].split(b"\0")[0].decode("latin-1").strip()
        if d[:4] == b"mluc":
            n, _ = struct.unpack(">II", d[8:16])
            if n:
                length, offset = struct.unpack(">II", d[20:28])
                return d[offset:offset + length].decode("utf-16-be", errors="replace").strip()
    except (struct.error, UnicodeDecodeError):
        pass
    return ""


def _icc_colorants(tags):
    """``rXYZ``, ``gXYZ``, ``bXYZ`` (s15Fixed16Number XYZType) as a 3×3, or ``None``."""
    import struct

    rows = []
    for sig in (b"rXYZ", b"gXYZ", b"bXYZ"):
        t = tags.get(sig, b"")
        if t[:4] != b"XYZ " or len(t) < 20:
            return None
        rows.append([v / 65536.0 for v in struct.unpack(">iii", t[8:20])])
    return np.array(rows)


def icc_profile_check(data: bytes | bytearray | ArrayLike) -> tuple[str, bool]:
    """``(description, is_srgb)`` of an embedded ICC profile.

    sRGB is recognised by its colorants (within 0.002 of sRGB's, D50-adapted), or by name where the
    profile holds no colorants (a LUT profile named sRGB); anything else is not sRGB.
    """
    raw = bytes(bytearray(np.asarray(data, dtype=np.uint8).ravel())) if not isinstance(
        data, (bytes, bytearray)) else bytes(data)
    tags = _icc_tags(raw)
    desc = _icc_description(tags) or "unnamed"
    space = raw[16:20] if len(raw) >= 20 else b""
    if space and space != b"RGB ":
        return desc, False
    colorants = _icc_colorants(tags)
    if colorants is not None:
        return desc, bool(np.allclose(colorants, _SRGB_D50_COLORANTS, atol=2e-3))
    return desc, "srgb" in desc.lower() or "61966" in desc


def refuse_foreign_profile(spec, path) -> None:
    icc = spec.getattribute("ICCProfile")
    if icc is None:
        return
    desc, is_srgb = icc_profile_check(icc)
    if not is_srgb:
        raise InputError(
            f"carries the ICC profile {desc!r}, which is not sRGB, and would be misread as sRGB; "
            "convert it to sRGB first (e.g. ImageMagick: magick IN -profile sRGB.icc OUT)", path)
