"""Image files through OpenImageIO: PNG, TIFF, JPEG, EXR; 8/16-bit integer, half and float.

An :class:`Image` keeps the pixels as stored (``uint8``, ``uint16`` or ``float32``), the colour
channels apart from any alpha or extra channels (carried through untouched), and its colour
encoding read from the file's metadata.  An untagged integer image is taken as sRGB and the image
says it assumed so; an untagged float image (EXR) is taken as linear Rec. 709/sRGB primaries.  An
EXR tagged as CIE XYZ (the renderer's own output: channels X, Y, Z, the OpenEXR chromaticities of
XYZ, ``showroom:encoding=xyz``) is kept as XYZ and reads as linear sRGB through the IEC 61966-2-1
matrix, unadapted (the fixed-white-balance device of the image pipeline).  An embedded ICC profile
other than sRGB (Display P3, Adobe RGB, …) is refused rather than misread as sRGB.

Codec libraries (libpng, libjpeg) print their own complaints on the process's stderr; those are
captured while a file is read and folded into the one-line error, so a damaged file gets one line.

Writing goes to a temporary file in the destination folder and is renamed into place, so a failed
write leaves no partial output; writing over an input file is refused by the CLI layer.

The codec errors (:mod:`.codec_errors`), the ICC check (:mod:`.icc`) and the atomic outputs
(:mod:`.atomic`) are modules of their own.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..colour.encoding import srgb_decode, srgb_encode
from ..errors import InputError, OutputError, ShowroomError

# Three concerns of their own (codec errors, ICC profiles, atomic outputs) live in their modules;
# their names stay importable from here.
from .atomic import atomic_path, space_problem
from .codec_errors import (codec_reason, drain_oiio_error, oiio_message, oiio_module, oiio_name,
                           open_image, quiet_codecs, shown_name)
from .icc import icc_profile_check, refuse_foreign_profile  # noqa: F401  (re-exported)

__all__ = [
    "Image",
    "read_image",
    "write_image",
    "write_planes",
    "read_mask",
    "ENCODINGS",
    "IMAGE_EXTENSIONS",
    "read_job_key",
    "read_image_size",
    "read_texture_pixels",
]

# Colour encodings an image can carry: sRGB-encoded, linear sRGB (Rec. 709 primaries), CIE XYZ.
ENCODINGS = ("srgb", "linear", "xyz")

_INT_FORMATS: dict[str, type[np.unsignedinteger]] = {"uint8": np.uint8, "uint16": np.uint16}
_LINEAR_NAMES = ("linear", "lin_", "scene_linear", "acescg", "aces2065")
_EXTENSIONS = {".png", ".tif", ".tiff", ".jpg", ".jpeg", ".exr"}
IMAGE_EXTENSIONS = tuple(sorted(_EXTENSIONS))
# The OpenEXR chromaticities of CIE XYZ as primaries (OpenEXR technical introduction, "CIE XYZ").
XYZ_CHROMATICITIES = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1 / 3, 1 / 3)
# The bit depths write_image writes (its ``bit_depth``).
BIT_DEPTHS = ("uint8", "uint16", "half", "float")


@dataclass(frozen=True)
class Image:
    """An image as read: colour channels, extra channels and colour metadata.

    ``rgb`` is ``(H, W, 3)`` in the stored dtype; ``extra`` is ``(H, W, k)`` (alpha and any other
    channels) or ``None``; ``encoding`` is ``"srgb"`` or ``"linear"``; ``assumed`` says whether the
    encoding came from a default rather than the file's metadata.
    """
    rgb: np.ndarray
    encoding: str = "srgb"
    assumed: bool = True
    extra: np.ndarray | None = None
    extra_names: tuple[str, ...] = ()
    path: str | None = None
    metadata: dict = field(default_factory=dict)

    @property
    def dtype(self) -> np.dtype:
        return self.rgb.dtype

    @property
    def shape(self) -> tuple[int, int]:
        return self.rgb.shape[:2]

    @property
    def bit_depth(self) -> str:
        return {"uint8": "uint8", "uint16": "uint16"}.get(self.rgb.dtype.name, "float")

    @property
    def stored_depth(self) -> str:
        """The file's own bit depth (one of :data:`BIT_DEPTHS`): integers as read, ``half`` or
        ``float`` as the file stored them (a half EXR is read as float32)."""
        fmt = str(self.metadata.get("oiio:format", ""))
        return fmt if fmt in ("half", "float") else self.bit_depth

    def float_rgb(self) -> np.ndarray:
        """Colour channels as float64 in their own encoding; integers scaled to [0, 1]."""
        a = self.rgb
        if a.dtype.kind == "u":
            return a.astype(np.float64) / np.iinfo(a.dtype).max
        return a.astype(np.float64)

    def linear_rgb(self) -> np.ndarray:
        """Colour channels as linear-light float64 sRGB (XYZ through the IEC 61966-2-1 matrix)."""
        v = self.float_rgb()
        if self.encoding == "xyz":
            return v @ _srgb_xyz_matrices()[1].T
        return srgb_decode(v) if self.encoding == "srgb" else v

    def encoded_rgb(self) -> np.ndarray:
        """Colour channels as sRGB-encoded float64 in [0, 1] (encoded if the file was linear)."""
        if self.encoding == "srgb":
            return self.float_rgb()
        return srgb_encode(np.clip(self.linear_rgb(), 0, None))

    def xyz(self) -> np.ndarray:
        """CIE XYZ float64 (white Y = 1): stored XYZ, or linear sRGB through the matrix (D65)."""
        if self.encoding == "xyz":
            return self.float_rgb()
        return self.linear_rgb() @ _srgb_xyz_matrices()[0].T

    def with_linear(self, linear: np.ndarray) -> "Image":
        """A copy holding linear sRGB values ``linear`` in this image's own encoding and dtype
        family: encoded for sRGB, as given for linear, through the matrix for XYZ; integers are
        clipped to [0, 1] and quantised, floats stored as float32."""
        v = self.encode_linear(linear)
        if self.rgb.dtype.kind == "u":
            top = np.iinfo(self.rgb.dtype).max
            return self.with_rgb(np.rint(np.clip(v, 0, 1) * top).astype(self.rgb.dtype))
        return self.with_rgb(v.astype(np.float32))

    def encode_linear(self, linear: np.ndarray) -> np.ndarray:
        """Linear sRGB values as float64 in this image's encoding (sRGB-encoded after clipping at
        0, linear as given, XYZ through the matrix), not quantised."""
        v = np.asarray(linear, dtype=np.float64)
        if self.encoding == "xyz":
            return v @ _srgb_xyz_matrices()[0].T
        if self.encoding == "srgb":
            return srgb_encode(np.clip(v, 0, None))
        return v

    def as_linear_srgb(self) -> "Image":
        """This image as float32 linear sRGB (for code that works in linear sRGB only)."""
        return replace(self, rgb=self.linear_rgb().astype(np.float32), encoding="linear")

    def with_rgb(self, rgb: np.ndarray, encoding: str | None = None) -> "Image":
        """A copy with new colour channels (same extra channels and metadata)."""
        if rgb.shape[:2] != self.shape or rgb.shape[-1] != 3:
            raise ValueError("rgb must be (H, W, 3) with the image's height and width!")
        return replace(self, rgb=rgb, encoding=encoding or self.encoding)

    def colour_note(self) -> str:
        """One line stating the colour encoding and whether it was assumed."""
        name = {"srgb": "sRGB-encoded", "xyz": "linear CIE XYZ"}.get(
            self.encoding, "linear (Rec. 709 primaries)")
        if self.assumed:
            return f"{name} (assumed: the file carries no colour-space tag)"
        return f"{name} (from the file's metadata)"


_DESCRIPTION_TAG = "showroom-encoding="
_JOB_TAG = "showroom-job="


def _srgb_xyz_matrices():
    """(linear sRGB → XYZ, its exact inverse), D65 white Y = 1 (IEC 61966-2-1 eq. 3, as
    colour-science derives it from the primaries; the same matrices as showroom.colorimetry)."""
    global _M_XYZ
    if _M_XYZ is None:
        import colour

        m = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ, dtype=np.float64)
        _M_XYZ = (m, np.linalg.inv(m))
    return _M_XYZ


_M_XYZ = None


def _recorded(spec, name: str, in_description: str):
    """A value this package recorded in a file: the attribute ``showroom:NAME`` (PNG, EXR) or,
    where a format keeps no such attribute (TIFF), the word after ``in_description`` in the
    image description (written by :func:`write_image`); ``None`` where there is none."""
    value = spec.getattribute(f"showroom:{name}")
    if value is None:
        desc = str(spec.getattribute("ImageDescription") or "")
        if in_description in desc:
            value = desc.split(in_description, 1)[1].split()[0]
    return value


def _own_tag(spec):
    """The encoding this package recorded: an attribute (PNG, EXR) or the TIFF description."""
    return _recorded(spec, "encoding", _DESCRIPTION_TAG)


def _is_xyz(spec, own) -> bool:
    """Tagged as CIE XYZ: our tag, a colour-space name, channels X, Y, Z or XYZ chromaticities."""
    if own == "xyz":
        return True
    cs = str(spec.getattribute("oiio:ColorSpace") or "").lower()
    if "xyz" in cs:
        return True
    if [str(n).upper() for n in tuple(spec.channelnames)[:3]] == ["X", "Y", "Z"]:
        return True
    chroma = spec.getattribute("chromaticities")
    try:
        return chroma is not None and np.allclose(np.asarray(chroma, dtype=float),
                                                  XYZ_CHROMATICITIES, atol=1e-4)
    except (TypeError, ValueError):
        return False


def _encoding_from_spec(spec, is_float: bool) -> tuple[str, bool]:
    cs = str(spec.getattribute("oiio:ColorSpace") or "").lower()
    own = _own_tag(spec)
    if _is_xyz(spec, own):
        return "xyz", False
    if own in ENCODINGS:
        return own, False
    has_icc = spec.getattribute("ICCProfile") is not None
    explicit_srgb = (
        has_icc
        or spec.getattribute("png:sRGB") is not None
        or spec.getattribute("Exif:ColorSpace") == 1
        or spec.getattribute("showroom:encoding") is not None
    )
    tagged_linear = any(k in cs for k in _LINEAR_NAMES) or spec.getattribute(
        "showroom:encoding"
    ) == "linear"
    if tagged_linear:
        return "linear", False
    if is_float:
        # OpenEXR holds scene-linear values by definition unless tagged otherwise.
        if "srgb" in cs and spec.getattribute("showroom:encoding") == "srgb":
            return "srgb", False
        return "linear", not bool(cs)
    # OpenImageIO reports 'srgb_rec709_scene' for every PNG and JPEG, tagged or not, so only a
    # real tag (ICC profile, sRGB chunk, EXIF colour space, our own attribute) counts as metadata.
    return "srgb", not explicit_srgb


def read_image(path: str | Path, *, grey: bool = False) -> Image:
    """Read an image file; raises :class:`InputError` naming the file on any problem.

    ``grey``: a one-channel image (grey, or grey and alpha) is taken as RGB with three equal
    channels (a glTF texture may be grey); otherwise it is refused."""
    path = Path(path)
    if not path.exists():
        raise InputError("no such file", shown_name(path))
    if path.is_dir():
        raise InputError("is a folder, not an image", shown_name(path))
    if path.stat().st_size == 0:
        raise InputError("empty file", shown_name(path))
    oiio = oiio_module()
    # Keep alpha as stored: by default OpenImageIO premultiplies PNG and TIFF colour by alpha.
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    size = path.stat().st_size
    with quiet_codecs() as said:
        inp = open_image(path, config)
        msg = oiio_message(_drain_oiio_error_text(), size) if inp is None else ""
    if inp is None:
        reason = msg or codec_reason(said) or "unknown format"
        raise InputError(f"cannot read image ({reason})", path)
    try:
        spec = inp.spec()
        fmt = str(spec.format)
        nch = spec.nchannels
        if spec.width <= 0 or spec.height <= 0:
            raise InputError("image has no pixels", path)
        if nch < 3 and not (grey and nch in (1, 2)):
            raise InputError(
                f"has {nch} channel(s); an RGB image (3 channels, optionally with alpha) is "
                "needed: convert greyscale images to RGB first",
                path,
            )
        refuse_foreign_profile(spec, path)
        want = fmt if fmt in _INT_FORMATS else "float"
        with quiet_codecs() as said:
            # Halves are read as stored and widened (exactly) to float32 below: OpenImageIO's
            # own conversion copies the pixels once more, 0.60 against 0.45 s for a 24-Mpix
            # EXR (benchmarks/bench_recolour_command.py).
            data = inp.read_image(0, 0, 0, nch, "half" if fmt == "half" else want)
            err = drain_oiio_error(inp)
        codec = codec_reason(said)
        if data is None or (err and "error" in err.lower()) or "error" in codec.lower():
            reason = codec or err or "truncated"  # the codec's own words say most
            raise InputError(f"damaged or truncated image ({reason})", path)
        encoding, assumed = _encoding_from_spec(spec, want == "float")
        names = tuple(spec.channelnames)
        metadata = {a.name: a.value for a in spec.extra_attribs if _jsonable(a.value)}
        metadata["oiio:format"] = fmt
    finally:
        inp.close()
        drain_oiio_error()
    data = np.asarray(data)
    if data.ndim == 2:
        data = data[:, :, None]
    if want == "float":
        data = data.astype(np.float32, copy=False)
        if not np.all(np.isfinite(data)):
            bad = int(np.count_nonzero(~np.isfinite(data[..., :3]).all(axis=-1)))
            raise InputError(
                f"contains NaN or infinite values in {bad} pixel(s); clean the image first", path
            )
    if nch < 3:  # grey (and alpha): the grey channel three times
        names = ("R", "G", "B", *names[1:])
        data = np.concatenate([np.repeat(data[..., :1], 3, axis=-1), data[..., 1:]], axis=-1)
        nch += 2
    rgb = np.ascontiguousarray(data[..., :3])
    extra = np.ascontiguousarray(data[..., 3:]) if nch > 3 else None
    return Image(
        rgb=rgb,
        encoding=encoding,
        assumed=assumed,
        extra=extra,
        extra_names=names[3:],
        path=str(path),
        metadata=metadata,
    )


def _drain_oiio_error_text() -> str:
    """OpenImageIO's pending global error, all lines (cleared)."""
    return str(oiio_module().geterror() or "")


def _jsonable(v) -> bool:
    return isinstance(v, (str, int, float))


def _to_storage(values: np.ndarray, dtype: str) -> tuple[np.ndarray, int]:
    """Float [0, 1] (or stored integers) → the array to write and the count of clipped pixels."""
    if dtype in _INT_FORMATS:
        np_t = _INT_FORMATS[dtype]
        if values.dtype == np_t:
            return values, 0
        top = np.iinfo(np_t).max
        v = np.asarray(values, dtype=np.float64)
        clipped = int(np.count_nonzero(((v < 0) | (v > 1)).any(axis=-1)))
        return np.clip(np.rint(v * top), 0, top).astype(np_t), clipped
    return np.asarray(values, dtype=np.float32), 0


# A PNG deflated for speed: zlib level 1, rows unfiltered (PNG filter type "none", ISO/IEC
# 15948 §9): a quarter to a third of libpng's default time (level 6, adaptive row filters) for a
# rendered 192² picture (10.5 -> 2.3 ms here), its file 15-20 % larger; for the many small
# pictures of a product run, not for a texture or a user's photograph.
QUICK_PNG = {"png:compressionLevel": 1, "png:filter": 8}


def write_image(
    path: str | Path,
    image: Image | np.ndarray,
    *,
    bit_depth: str | None = None,
    encoding: str | None = None,
    job: str | None = None,
    quick: bool = False,
) -> int:
    """Write an image atomically; returns the number of pixels clipped on quantisation.

    ``bit_depth`` is ``uint8``, ``uint16``, ``half`` or ``float`` (default: as the image, or
    ``half`` for EXR and ``uint8`` for other formats given a float array).  Float data in an
    integer format are taken in [0, 1].  Extra channels are written back as they were.  XYZ
    images stay XYZ in EXR (channels X, Y, Z, tagged as the renderer tags them) and become sRGB in
    every other format.  ``job`` is a key recorded in the file (:func:`read_job_key`), so that a
    rerun can tell an output it already made.  ``quick``: a PNG deflated for speed
    (:data:`QUICK_PNG`), the same pixels.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in _EXTENSIONS:
        raise InputError(
            f"unsupported output format {ext or '(none)'}; use one of "
            f"{', '.join(sorted(_EXTENSIONS))}",
            path,
        )
    if isinstance(image, np.ndarray):
        arr = image
        image = Image(rgb=arr[..., :3], encoding=encoding or "srgb", assumed=False,
                      extra=arr[..., 3:] if arr.shape[-1] > 3 else None)
    enc = encoding or image.encoding
    if enc == "xyz" and ext != ".exr":  # only EXR says "XYZ": elsewhere the pixels become sRGB
        lin = Image(rgb=np.asarray(image.rgb), encoding="xyz").linear_rgb()
        tol = 1e-4  # the matrix round trip is exact only to ~1e-7; a white stays unclipped
        out = int(np.count_nonzero(((lin < -tol) | (lin > 1 + tol)).any(axis=-1)))
        image = replace(image, rgb=srgb_encode(np.clip(lin, 0, 1)), encoding="srgb")
        enc = "srgb"
        clipped_xyz = out
    else:
        clipped_xyz = 0
    depth = bit_depth or (image.bit_depth if image.bit_depth != "float" else None)
    if depth is None:
        depth = "half" if ext == ".exr" else "uint8"
    if ext in (".jpg", ".jpeg") and depth != "uint8":
        depth = "uint8"  # JPEG holds 8 bits only
    if ext == ".png" and depth not in _INT_FORMATS:
        depth = "uint16"
    if ext == ".exr" and depth in _INT_FORMATS:
        depth = "half"  # EXR stores float; integer data become [0, 1] floats
    rgb, clipped = _to_storage(_as_unit(image.rgb, depth), depth)
    clipped = max(clipped, clipped_xyz)
    planes = [rgb]
    names = ["X", "Y", "Z"] if enc == "xyz" else ["R", "G", "B"]
    if image.extra is not None:
        extra, _ = _to_storage(_as_unit(image.extra, depth), depth)
        planes.append(extra)
        names += list(image.extra_names) or (
            ["A"] if image.extra.shape[-1] == 1 else [f"extra{i}" for i in range(image.extra.shape[-1])]
        )
    data = np.ascontiguousarray(np.concatenate(planes, axis=-1) if len(planes) > 1 else rgb)
    attributes: dict[str, Any] = {
        "oiio:ColorSpace": {"srgb": "srgb_rec709_scene", "xyz": "CIE-XYZ"}.get(
            enc, "lin_rec709_scene"),
        "showroom:encoding": enc,
    }
    if enc == "xyz":
        attributes["chromaticities"] = ("float[8]", XYZ_CHROMATICITIES)
    if job:
        attributes["showroom:job"] = str(job)
    if ext in (".tif", ".tiff", ".jpg", ".jpeg"):
        # TIFF and JPEG keep no such attributes: say it in the description
        attributes["ImageDescription"] = f"{_DESCRIPTION_TAG}{enc}" + (
            f" {_JOB_TAG}{job}" if job else "")
    if quick and ext == ".png":
        attributes.update(QUICK_PNG)
    write_planes(path, data, names, depth, attributes)
    return clipped


def read_image_size(path: str | Path) -> tuple[int, int]:
    """``(width, height)`` from an image file's header, no pixel decoded; an :class:`InputError`
    naming the file where it cannot be opened (or claims over the pixel limit of
    :func:`~showroom.io.codec_errors.max_pixels`)."""
    path = Path(path)
    with quiet_codecs() as said:
        inp = open_image(path)
        msg = oiio_message(_drain_oiio_error_text(), path.stat().st_size) if inp is None else ""
    if inp is None:
        raise InputError(f"cannot read image ({msg or codec_reason(said) or 'unknown format'})",
                         shown_name(path))
    try:
        spec = inp.spec()
        return int(spec.width), int(spec.height)
    finally:
        inp.close()
        drain_oiio_error()


def read_texture_pixels(path: str | Path, channels: int | None = None, *,
                        stored: bool = False) -> np.ndarray:
    """A texture file's pixels ``(H, W, C)`` as stored, float32 (no decoding), its first
    ``channels`` channels (default all); with ``stored``, an 8- or 16-bit integer file's in its
    own dtype (the preview's textures, decoded by a table of every code).  The package's one
    plain texture reader, which the renderers and the catalogue decode as they need.  An
    :class:`InputError` naming the file where it cannot be opened, is damaged or truncated, or
    holds NaN or infinite values."""
    oiio = oiio_module()
    inp = open_image(path)
    if inp is None:
        msg = oiio_message(oiio.geterror()) or "unknown format"
        raise InputError(f"cannot read texture ({msg})", path)
    try:
        spec = inp.spec()
        fmt = str(spec.format)
        fmt = fmt if stored and fmt in _INT_FORMATS and spec.get_int_attribute(
            "oiio:BitsPerSample", 0) in (0, 8, 16) else "float"
        n = spec.nchannels
        data = inp.read_image(0, 0, 0, n if channels is None else min(n, channels), fmt)
        err = inp.geterror()
    finally:
        inp.close()
    if data is None or (err and "error" in err.lower()):
        raise InputError(f"damaged or truncated texture ({err.strip() or 'no pixels'})", path)
    data = np.asarray(data, dtype=np.float32) if fmt == "float" else np.asarray(data)
    if data.ndim == 2:
        data = data[..., None]
    if fmt == "float" and not np.all(np.isfinite(data)):
        raise InputError("texture contains NaN or infinite values", path)
    return data


def read_job_key(path: str | Path) -> str | None:
    """The ``job`` key :func:`write_image` recorded in a file, or ``None`` (no file, no key, or
    not readable: a file that cannot be read is not a finished output)."""
    path = Path(path)
    if not path.is_file():
        return None
    with quiet_codecs():
        try:
            inp = open_image(path)
        except InputError:  # a name OpenImageIO cannot take, or a header over the pixel limit
            inp = None
        if inp is None:
            drain_oiio_error()
            return None
        try:
            spec = inp.spec()
            key = _recorded(spec, "job", _JOB_TAG)
        finally:
            inp.close()
            drain_oiio_error()
    return None if key is None else str(key)


def write_planes(path: str | Path, data: np.ndarray, names: Sequence[str], depth: str,
                 attributes: dict | None = None) -> None:
    """Write ``(H, W, n)`` channels as stored (``depth``: uint8, uint16, half, float), atomically.

    The low-level writer under :func:`write_image`, also for data that are not colour (ΔE maps,
    single-channel height maps).  Alpha, where a channel is named ``A``, is written unassociated.
    """
    path = Path(path)
    oiio_name(path)  # a name OpenImageIO cannot take is refused before anything is written
    oiio = oiio_module()
    data = np.ascontiguousarray(data if data.ndim == 3 else data[..., None])
    h, w, n = data.shape
    spec = oiio.ImageSpec(w, h, n, {"half": "half", "float": "float"}.get(depth, depth))
    spec.channelnames = tuple(names)
    if "A" in names:
        spec.alpha_channel = list(names).index("A")
    spec.attribute("oiio:UnassociatedAlpha", 1)  # alpha written back as it was read
    for key, value in (attributes or {}).items():
        if isinstance(value, tuple) and len(value) == 2 and isinstance(value[0], str):
            spec.attribute(key, value[0], value[1])  # (OpenImageIO type, value), e.g. float[8]
        else:
            spec.attribute(key, value)
    if path.suffix.lower() in (".jpg", ".jpeg"):
        spec.attribute("Compression", "jpeg:95")
    with atomic_path(path) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise InputError(f"cannot write ({drain_oiio_error()})", path)
        written = False
        try:
            if not out.open(str(tmp), spec) or not out.write_image(data):
                raise _write_error(drain_oiio_error(out), tmp, path)
            written = True
        finally:
            closed = out.close()  # the codec flushes here: a full disk can fail only now
        if written and not closed:
            raise _write_error(drain_oiio_error(out), tmp, path)
        room = space_problem(tmp, free_below=1)  # a codec may drop a failed write silently
        if room is not None:
            raise OutputError(f"cannot write: {room}", path)


def _write_error(message: str, tmp: Path, path: Path) -> ShowroomError:
    """A failed image write as one error: for want of room (:func:`space_problem`) an
    :class:`OutputError`, else the codec's message."""
    room = space_problem(tmp)
    if room is not None:
        return OutputError(f"cannot write: {room}", path)
    return InputError(f"cannot write ({message})", path)


def _as_unit(values: np.ndarray, depth: str) -> np.ndarray:
    """Integer data into a different integer depth or float go through [0, 1]."""
    if values.dtype.kind == "u" and values.dtype.name != depth:
        return values.astype(np.float64) / np.iinfo(values.dtype).max
    return values


def write_mask(path: str | Path, mask: ArrayLike) -> Path:
    """Write a boolean (or 0–1 coverage, thresholded at one half) ``(H, W)`` mask as an 8-bit
    grey-as-RGB PNG, white = in: the form :func:`read_mask` and every ``--mask`` option read."""
    m = np.asarray(mask)
    if m.ndim != 2:
        raise ValueError("a mask must be (H, W)!")
    on = m if m.dtype == bool else m >= 0.5
    write_image(path, np.repeat(on[..., None].astype(np.float64), 3, -1), bit_depth="uint8",
                encoding="srgb")
    return Path(path)


def read_mask(path: str | Path, shape: tuple[int, int] | None = None) -> np.ndarray:
    """A mask image → boolean ``(H, W)`` (white = in: the mean of its channels above one half).

    ``shape`` is the image the mask must match; a mismatch is an :class:`InputError`.
    """
    path = Path(path)
    if not path.exists():
        raise InputError("no such mask file", shown_name(path))
    if path.is_dir():
        raise InputError("is a folder, not a mask image", shown_name(path))
    with quiet_codecs() as said:
        inp = open_image(path)
        msg = oiio_message(_drain_oiio_error_text(), path.stat().st_size) if inp is None else ""
    if inp is None:
        raise InputError(f"cannot read mask ({msg or codec_reason(said) or 'unknown format'})",
                         path)
    try:
        spec = inp.spec()
        with quiet_codecs() as said:
            data = inp.read_image(0, 0, 0, min(spec.nchannels, 3), "float")
            err = drain_oiio_error(inp)
        codec = codec_reason(said)
        if data is None or "error" in codec.lower():
            reason = codec or err or "truncated"
            raise InputError(f"cannot read mask pixels ({reason})", path)
    finally:
        inp.close()
        drain_oiio_error()
    data = np.asarray(data)
    if data.ndim == 3:
        data = data.mean(axis=-1)
    if shape is not None and tuple(data.shape) != tuple(shape):
        raise InputError(
            f"mask is {data.shape[1]}x{data.shape[0]} but the image is {shape[1]}x{shape[0]}",
            path,
        )
    mask = data > 0.5
    if not mask.any():
        raise InputError("mask selects no pixels (white = in)", path)
    return mask
