"""Recolouring whole images: the fast integer path and the float reference, behind one call.

:func:`recolour_image` takes an :class:`~showroom.io.images.Image` as read and returns one in the
same encoding (bit depth is chosen on writing).  Integer sRGB images mapped by a method that is an
affine function of equation (6.2)'s Y — (6.3) and (6.4) — go through the fused kernels of
:mod:`showroom.kernels.luma` (here), and by the interreflection method through
:mod:`showroom.texture.fused_interreflection`; half and float images (linear EXR in, linear EXR
out) by every method through :mod:`showroom.texture.fused_float`; integer sRGB images by
``linear`` through :mod:`showroom.texture.fused_linear` (8-bit from ¼ Mpix through the table of
their colours); everything else (linear integer files) through
:func:`showroom.texture.mapping.recolour`.
"""

from __future__ import annotations

import numpy as np

from ..colour.encoding import srgb_decode
from ..colour.targets import ColourTarget
from ..errors import InputError
from ..io.images import Image
from ..kernels.code_tables import decode_tables
from ..kernels.luma import affine_luma, luma_moments
from ..kernels.reduce import masked_table_mean
from .fused_float import recolour_float
from . import fused_interreflection
from .fused_interreflection import recolour_interreflection
from .fused_linear import recolour_linear, recolour_linear_colours
from .mapping import (
    MappingResult,
    recolour,
    require_pixels,
    require_texture,
    scaled_gain,
    target_from_means,
    validate_method,
)

__all__ = ["recolour_image", "region_mean_linear", "FAST_METHODS"]

# Methods with a fused path on the stored integers: offset_n + gain_n·Y in one pass ("additive",
# "scaled"), and the interreflection model in two (8-bit, from ¼ Mpix: a table of the colours
# present) or three (fused_interreflection).  8-bit "linear" images from ¼ Mpix take the table of
# colours too; smaller ones, and 16-bit ones, the fused kernel of fused_linear.
FAST_METHODS = ("additive", "scaled", "interreflection")


def _fast(image: Image, target: ColourTarget, method: str, mask, **params) -> MappingResult:
    src = image.rgb
    top = float(np.iinfo(src.dtype).max)
    mean_y, sigma_y, n = luma_moments(src, mask)
    require_pixels(n)
    mean_y, sigma_y = mean_y / top, sigma_y / top
    require_texture(sigma_y)
    mean_enc = mean_lin = None  # read only for the mean target
    if target.is_mean:
        region = src[mask] if mask is not None else src.reshape(-1, 3)
        mean_enc = region.mean(axis=0, dtype=np.float64) / top
        mean_lin = srgb_decode(mean_enc)
    t_enc, t_lin, in_gamut, notes = target_from_means(target, mean_enc, mean_lin)
    gain = np.ones(3) if method == "additive" else scaled_gain(t_enc, mean_y, sigma_y, **params)
    offset = top * (t_enc - gain * mean_y)
    out, clipped = affine_luma(src, offset, gain, mask)
    return MappingResult(out, method, clipped, n, t_enc, in_gamut, notes)


def _colour_table(image: Image) -> bool:
    """8-bit sRGB images large enough for the table of their colours (kernels.colour_table)."""
    h, w = image.shape
    return (image.rgb.dtype == np.uint8 and image.encoding == "srgb"
            and fused_interreflection.COLOUR_TABLE_MIN_PIXELS <= h * w < 2**32)


def recolour_image(image: Image, target: ColourTarget, method: str | None = None, mask=None,
                   **params) -> tuple[Image, dict]:
    """Recolour an image; returns the new image (same encoding and dtype family) and a report."""
    m = validate_method(method)
    if mask is not None and mask.shape != image.shape:
        raise InputError(
            f"mask is {mask.shape[1]}x{mask.shape[0]} but the image is "
            f"{image.shape[1]}x{image.shape[0]}"
        )
    known = set(params) <= set(m.params)
    fast = (
        m.name in FAST_METHODS
        and image.rgb.dtype in (np.uint8, np.uint16)
        and image.encoding == "srgb"
        and known
    )
    if image.rgb.dtype.kind == "f" and known:  # half and float files, every method
        fast = True
        result = recolour_float(image.rgb, image.encoding, target, m.name, mask, **params)
        rgb = result.rgb
    elif m.name == "linear" and known and _colour_table(image):
        fast = True
        result = recolour_linear_colours(image.rgb, target, mask)
        rgb = result.rgb
    elif (m.name == "linear" and known and image.rgb.dtype in (np.uint8, np.uint16)
          and image.encoding == "srgb"):
        fast = True
        result = recolour_linear(image.rgb, target, mask)
        rgb = result.rgb
    elif fast and m.name == "interreflection":
        result = recolour_interreflection(image.rgb, target, mask, **params)
        rgb = result.rgb
    elif fast:
        result = _fast(image, target, m.name, mask, **params)
        rgb = result.rgb
    else:
        result = recolour(image.encoded_rgb(), target, m.name, mask, **params)
        rgb = result.rgb if image.encoding == "srgb" else srgb_decode(result.rgb)
        if image.rgb.dtype.kind == "u":  # back to the stored integers: bit depth is kept
            top = np.iinfo(image.rgb.dtype).max
            rgb = np.rint(np.clip(rgb, 0, 1) * top).astype(image.rgb.dtype)
        else:
            rgb = rgb.astype(np.float32)
    report = result.report()
    report["fast_path"] = fast
    return image.with_rgb(rgb), report


def region_mean_linear(image, region: np.ndarray | None = None) -> np.ndarray:
    """The mean linear sRGB (float64) of ``image`` (an :class:`~showroom.io.images.Image`) over
    ``region`` (``(H, W)`` bool; None: every pixel), NaN for an empty region: the numbers of
    ``image.linear_rgb()[region].mean(axis=0)`` (sRGB codes exactly, floats to float64
    rounding) without its float64 copy of the whole image, which cost more than recolouring it
    (a 24-Mpix 8-bit image: 2 s of decoding against 0.1 s here;
    ``benchmarks/bench_recolour_command.py``).  sRGB integer codes are decoded by table in one
    pass (IEC 61966-2-1 eq. 1, :func:`~showroom.kernels.code_tables.decode_tables`), linear
    floats summed as stored, other images the long way."""
    rgb = image.rgb
    mask = np.ones(image.shape, dtype=bool) if region is None else region
    if image.encoding == "srgb" and rgb.dtype in (np.uint8, np.uint16) and rgb.ndim == 3:
        return masked_table_mean(rgb, mask, decode_tables(np.iinfo(rgb.dtype).max)[0])
    if image.encoding == "linear" and rgb.dtype.kind == "f":
        px = rgb.reshape(-1, 3) if region is None else rgb[region]
        if not len(px):
            return np.full(3, np.nan)
        # a channel at a time: a third of the time of numpy's mean over axis 0 of (N, 3)
        return np.array([px[:, c].sum(dtype=np.float64) for c in range(3)]) / len(px)
    return np.asarray(image.linear_rgb())[mask].mean(axis=0)
