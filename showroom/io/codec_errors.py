"""OpenImageIO and the codec libraries under it: their errors as one line a user can act on.

OpenImageIO keeps a pending error per handle and one global one (read, and so cleared, by
:func:`drain_oiio_error`); its messages run over several lines and :func:`oiio_message` folds
them into one.  Codec libraries (libpng, libjpeg) print their own complaints on the process's
stderr: :func:`quiet_codecs` captures them while a file is read, and :func:`codec_reason` turns
them into the reason the one-line error gives.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading
from typing import Iterator

__all__ = ["oiio_module", "drain_oiio_error", "codec_reason", "oiio_message", "quiet_codecs"]


def oiio_module():
    """The OpenImageIO module, imported when an image is first read or written."""
    import OpenImageIO as oiio

    return oiio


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
