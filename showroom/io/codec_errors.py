"""OpenImageIO and the codec libraries under it: their errors as one line a user can act on.

OpenImageIO keeps a pending error per handle and one global one (read, and so cleared, by
:func:`drain_oiio_error`); its messages run over several lines and :func:`oiio_message` folds
them into one.  Codec libraries (libpng, libjpeg) print their own complaints on the process's
stderr: :func:`quiet_codecs` captures them while a file is read, and :func:`codec_reason` turns
them into the reason the one-line error gives.

:func:`open_image` opens a file for reading and refuses, from its header alone and before any
pixel is decoded, an image of more than :func:`max_pixels` pixels (``SHOWROOM_MAX_PIXELS``,
default 100 million: a decompression bomb of a few kilobytes cannot claim gigabytes), and a file
name OpenImageIO cannot be given (one that is not valid UTF-8).
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading
from typing import Iterator

from ..errors import InputError, printable

__all__ = ["oiio_module", "drain_oiio_error", "codec_reason", "oiio_message", "quiet_codecs",
           "open_image", "oiio_name", "max_pixels", "shown_name", "MAX_PIXELS_ENV", "DEFAULT_MAX_PIXELS"]

# The most pixels (width x height x depth) an image file may claim before it is decoded: 100
# million, 400 MB as 8-bit RGBA and 1.6 GB as float RGBA (docs/guide.md §Limits).
MAX_PIXELS_ENV = "SHOWROOM_MAX_PIXELS"
DEFAULT_MAX_PIXELS = 100_000_000


def oiio_module():
    """The OpenImageIO module, imported when an image is first read or written."""
    import OpenImageIO as oiio

    return oiio


def max_pixels() -> int:
    """The pixel-count limit: ``SHOWROOM_MAX_PIXELS`` when set (a positive whole number, ``1e9``
    and ``200_000_000`` spellings accepted), else :data:`DEFAULT_MAX_PIXELS`."""
    raw = os.environ.get(MAX_PIXELS_ENV, "").strip()
    if not raw:
        return DEFAULT_MAX_PIXELS
    try:
        value = float(raw.replace("_", ""))
    except ValueError:
        value = 0.0
    if not (value >= 1 and value == int(value)):
        raise InputError(f"{MAX_PIXELS_ENV}={raw!r} is not a positive whole number of pixels")
    return int(value)


def shown_name(path: str | bytes | os.PathLike) -> str:
    """A file name as it can be printed: bytes that are not UTF-8 as ``\\xe9`` escapes
    (:func:`showroom.errors.printable`)."""
    return printable(os.fsdecode(os.fspath(path)))


def oiio_name(path: str | bytes | os.PathLike, *, label: str | None = None) -> str:
    """``path`` as the text OpenImageIO takes (it accepts UTF-8 names only); an
    :class:`InputError` naming the file (or ``label``) where the name is not valid UTF-8."""
    name = os.fspath(path)
    name = os.fsdecode(name) if isinstance(name, bytes) else name
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        message = ("the file name is not valid UTF-8, which the image library cannot open or "
                   "write; rename the file")
        raise (InputError(f"{label}: {message}") if label
               else InputError(message, shown_name(path))) from None
    return name


def open_image(path: str | bytes | os.PathLike, config=None, *, label: str | None = None):
    """``OpenImageIO.ImageInput.open`` of ``path`` (with ``config`` when given) whose header has
    been checked: ``None`` where OpenImageIO cannot open it (its error pending, as after
    ``ImageInput.open``); an :class:`InputError` naming the file (or ``label``, for an image that
    has no file of its own) for a name that is not valid UTF-8 or an image of more pixels than
    :func:`max_pixels`, refused before any pixel is decoded so memory stays bounded."""
    def refuse(message: str) -> InputError:
        return InputError(f"{label}: {message}") if label else InputError(message, shown_name(path))

    name = oiio_name(path, label=label)
    oiio = oiio_module()
    inp = oiio.ImageInput.open(name) if config is None else oiio.ImageInput.open(name, config)
    if inp is None:
        return None
    spec = inp.spec()
    pixels = max(spec.width, 0) * max(spec.height, 0) * max(spec.depth, 1)
    limit = max_pixels()
    if pixels > limit:
        inp.close()
        drain_oiio_error()
        size = f"{spec.width}x{spec.height}" + (f"x{spec.depth}" if spec.depth > 1 else "")
        raise refuse(f"header claims a {size} image ({pixels:,} pixels), over the limit of "
                     f"{limit:,} ({MAX_PIXELS_ENV}); not decoded: probably a corrupt or malicious "
                     "header, or set the limit higher")
    return inp


def drain_oiio_error(obj=None) -> str:
    """Read (and so clear) OpenImageIO's pending error message."""
    oiio = oiio_module()
    msg = ""
    if obj is not None:
        try:
            msg = obj.geterror()
        except Exception:  # noqa: BLE001 - some handles have no geterror
            msg = ""
    glob = oiio.geterror()
    return oiio_message(msg or glob or "")


def oiio_message(text: str, file_bytes: int | None = None) -> str:
    """OpenImageIO's error text (often several lines) as one line a user can act on.

    Its refusal of an image larger than ``limits:imagesize_MB`` ("Uncompressed image size … exceeds
    the … limit. / Image claimed to be W×H … / If this is a valid file, raise the OIIO attribute …")
    and its PNG check ("png header claims a N MB image from a K byte file") both become "header
    claims a N MB image …; probably a corrupt or malicious header".
    """
    lines = [ln.strip() for ln in str(text or "").splitlines() if ln.strip()]
    joined = " ".join(lines)
    size = re.search(r"image size ([\d.]+) MB exceeds the (\d+) MB limit", joined)
    claim = re.search(r"claimed to be (\d+)x(\d+), (\d+)-channel (\w+)", joined)
    if size:
        dims = f" ({claim[1]}x{claim[2]}, {claim[3]} channels {claim[4]})" if claim else ""
        src = f" from a {file_bytes} byte file" if file_bytes is not None else ""
        return (f"header claims a {float(size[1]):.0f} MB image{dims}{src}, over the "
                f"{size[2]} MB that images are read to; probably a corrupt or malicious header")
    png = re.search(r"header claims an? ([\d.]+) MB image from an? (\d+) byte file", joined)
    if png:
        return (f"header claims a {float(png[1]):.0f} MB image from a {png[2]} byte file; "
                "probably a corrupt or malicious header")
    lines = [ln for ln in lines if "raise the OIIO attribute" not in ln] or lines
    return "; ".join(dict.fromkeys(lines))


@contextlib.contextmanager
def quiet_codecs() -> Iterator[list[str]]:
    """Capture what codec libraries print on file descriptor 2 while a file is read.

    Yields a list that holds, after the block, the captured text (one string, maybe empty); the
    caller folds it into its own one-line message.  fd 2 belongs to the whole process, so reads
    that capture it take turns: a read in another thread meanwhile would print its codec's
    complaints into this one's capture (a good file reported damaged).  A thread that waits
    longer than a minute, or where fd 2 cannot be redirected, runs without capture.
    """
    box: list[str] = []
    if not _FD2_LOCK.acquire(timeout=60):
        yield box
        box.append("")
        return
    try:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError, AttributeError):
            yield box
            box.append("")
            return
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 2)
            try:
                yield box
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                sink.seek(0)
                box.append(sink.read(4000).decode("utf-8", errors="replace"))
    finally:
        _FD2_LOCK.release()


_FD2_LOCK = threading.RLock()


def codec_reason(captured: list[str]) -> str:
    """The codec's own complaint, one line: ``libpng error: IDAT: …`` → ``libpng: IDAT: …``."""
    text = (captured[0] if captured else "").strip()
    if not text:
        return ""
    lines = [re.sub(r"^(lib\w+) (?:error|warning):\s*", r"\1: ", ln.strip())
             for ln in text.splitlines() if ln.strip()]
    return "; ".join(dict.fromkeys(lines))
