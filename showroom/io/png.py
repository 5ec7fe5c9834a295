"""A fast PNG encoder for colourway textures: :func:`fast_png`.

The texture of a picked colour is encoded while a visitor waits (docs/architecture.md
§Rendering: one texture per colour), and OpenImageIO's PNG writer (libpng, zlib's default level
6, adaptive filters) takes about 2 s for a 2048² texture on a 2-core machine.  This writer
filters every row with PNG's *Sub* filter (ISO/IEC 15948:2003 §9.2, filter type 1: each byte
minus the byte one pixel to its left, modulo 256), vectorised over the whole image, and
deflates the rows at zlib level 1 in fixed bands of :data:`BAND_BYTES` compressed on several
threads (zlib releases the interpreter lock) and joined with full flushes into one zlib stream
(RFC 1950/1951).  The bands do not depend on the number of threads, so the same pixels give the
same bytes on every machine.  The file carries what OpenImageIO writes and reads back as the
same image: ``sRGB``, ``gAMA`` and ``cHRM`` chunks (ISO/IEC 15948 §11.3.3) and the
``showroom:encoding`` text (:func:`~showroom.io.images.read_image`).
"""

from __future__ import annotations

import os
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np

__all__ = ["fast_png", "BAND_BYTES", "LEVEL"]

LEVEL = 1  # zlib's fastest level: ~3x the default's size at a tenth of its time
BAND_BYTES = 1 << 20  # filtered bytes per independently deflated band (about 1 MiB)
_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# gAMA 1/2.2 and cHRM with the Rec. 709 primaries and D65 white, as sRGB files carry them
# (ISO/IEC 15948 §11.3.3.5: the values a decoder without sRGB support uses)
_GAMA = struct.pack(">I", 45455)
_CHRM = struct.pack(">8I", 31270, 32900, 64000, 33000, 30000, 60000, 15000, 6000)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)) & 0xFFFFFFFF))


def _sub_filtered(rows: np.ndarray, bpp: int) -> np.ndarray:
    """``(H, 1 + row bytes)``: each row's filter byte (1, Sub) and its bytes minus the bytes
    ``bpp`` to their left (the first pixel as it is)."""
    h, n = rows.shape
    out = np.empty((h, n + 1), np.uint8)
    out[:, 0] = 1
    out[:, 1:bpp + 1] = rows[:, :bpp]
    np.subtract(rows[:, bpp:], rows[:, :-bpp], out=out[:, bpp + 1:])
    return out


def _deflate(data: memoryview) -> bytes:
    """One zlib stream of ``data``: bands deflated apart (full flushes) on up to as many
    threads as there are cores, then joined, with the stream's header and Adler-32."""
    bands = [data[i:i + BAND_BYTES] for i in range(0, len(data), BAND_BYTES)] or [data]

    def band(i: int) -> bytes:
        c = zlib.compressobj(LEVEL, zlib.DEFLATED, -15)
        last = i == len(bands) - 1
        return c.compress(bands[i]) + c.flush(zlib.Z_FINISH if last else zlib.Z_FULL_FLUSH)

    workers = min(len(bands), os.cpu_count() or 1)
    if workers > 1:
        with ThreadPoolExecutor(workers, thread_name_prefix="png") as pool:
            parts = list(pool.map(band, range(len(bands))))
    else:
        parts = [band(i) for i in range(len(bands))]
    header = b"\x78\x01"  # deflate, 32 KiB window, fastest (RFC 1950 §2.2; 0x7801 % 31 == 0)
    return header + b"".join(parts) + struct.pack(">I", zlib.adler32(data) & 0xFFFFFFFF)


def fast_png(codes: np.ndarray) -> bytes:
    """PNG bytes of ``(H, W, 3)`` or ``(H, W, 4)`` (alpha last, unassociated) ``uint8`` or
    ``uint16`` sRGB codes."""
    a = np.asarray(codes)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"fast_png takes (H, W, 3|4) uint8 or uint16 codes, not "
                         f"{a.shape} {a.dtype}")
    h, w, n = a.shape
    depth = 8 * a.dtype.itemsize
    big = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder(">"))  # PNG is big-endian
    rows = big.view(np.uint8).reshape(h, w * n * a.dtype.itemsize)
    filtered = _sub_filtered(rows, n * a.dtype.itemsize)
    colour_type = 2 if n == 3 else 6
    out = [_SIGNATURE, _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour_type, 0, 0,
                                                   0))]
    out += [_chunk(b"sRGB", b"\x03"), _chunk(b"gAMA", _GAMA), _chunk(b"cHRM", _CHRM),
            _chunk(b"tEXt", b"showroom:encoding\x00srgb")]
    out.append(_chunk(b"IDAT", _deflate(filtered.data.cast("B"))))
    out.append(_chunk(b"IEND", b""))
    return b"".join(out)
