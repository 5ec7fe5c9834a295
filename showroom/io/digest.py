"""Content digests of input files: the SHA-256 of a file's bytes, and the files a glTF product
is made of, so that a cache key or a batch job changes exactly when an input's bytes do.
"""

from __future__ import annotations

import hashlib
import json
import threading
from pathlib import Path
from urllib.parse import unquote

__all__ = ["sha256_of_file", "file_sha256", "gltf_files"]

_DIGESTS: dict[tuple[str, int, int], str] = {}
_LOCK = threading.Lock()


def sha256_of_file(path: str | Path) -> str:
    """SHA-256 of the bytes of ``path`` as they are now, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_sha256(path: str | Path) -> str:
    """:func:`sha256_of_file`, remembered while the file's size and modification time stay (an
    input read again and again: a texture in every job of a batch)."""
    p = Path(path)
    st = p.stat()
    key = (str(p.resolve()), st.st_size, st.st_mtime_ns)
    with _LOCK:
        hit = _DIGESTS.get(key)
    if hit is None:
        hit = sha256_of_file(p)
        with _LOCK:
            _DIGESTS[key] = hit
    return hit


def gltf_files(path: str | Path) -> list[Path]:
    """The files a glTF product is made of: ``path`` first, then, for a ``.gltf`` (JSON), the
    buffers and images its URIs name that exist (glTF 2.0 §3.6: relative, percent-encoded;
    ``data:`` URIs are in the file already).  A GLB, or a file that is not readable JSON (its
    reader says what is wrong with it), is itself alone."""
    path = Path(path)
    if path.suffix.lower() != ".gltf":
        return [path]
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return [path]
    out = [path]
    for item in [*(doc.get("buffers") or []), *(doc.get("images") or [])]:
        uri = item.get("uri") if isinstance(item, dict) else None
        if isinstance(uri, str) and not uri.startswith("data:"):
            f = path.parent / unquote(uri)
            if f.is_file():
                out.append(f)
    return out
