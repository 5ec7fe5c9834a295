"""Slow, pure steps of the product flow kept on disk: :func:`cached`.

Finding a glTF product's fabric region (:func:`~showroom.region.combine.auto_texture_region`,
docs/regions.md) takes 15–25 s on a 2-core machine; the web page's first colour on a product
waits for it, and so does every ``showroom product`` run.  Its result depends only on the files
the product is made of, on the step's parameters and on the code that computes it, so it is kept
under the user's cache (``$XDG_CACHE_HOME/showroom/steps``, beside the generated assets of
:func:`~showroom.io.bundled.user_cache_dir`) under a key made of

* the SHA-256 of every file the product reads (a GLB; a ``.gltf`` and the buffers and images its
  URIs name),
* the step's name and parameters,
* the SHA-256 of the source of the module that computes it and of every ``showroom`` module
  that one imports (:func:`code_files`), so a changed algorithm never reads an older result.

A file that changes gets a new key, so nothing stale is read; an entry that does not load (cut
short, written by another Python) is computed again; where the cache cannot be written the step
is simply computed each time.  Entries are written atomically (a temporary file renamed into
place), so concurrent servers and runs share the folder safely; within a process a key is
computed by one caller while the others wait for its result (a page's first request and the
server's warm-up, :mod:`showroom.app.server.warmup`).  Each step keeps its :data:`KEEP` most
recently used entries.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import pickle
import tempfile
import threading
import time
import zlib
from pathlib import Path
from typing import Any, Callable, Iterable

from ..io.bundled import user_cache_dir
from ..io.digest import file_sha256

__all__ = ["cached", "cache_dir", "code_digest", "code_files", "KEEP"]

_FORMAT = 2  # of the entries themselves: a zlib-compressed pickle
KEEP = 64  # entries kept per step (the most recently used)
_LOCK = threading.Lock()
_CODE: dict[str, str] = {}
_BUSY: dict[str, threading.Lock] = {}


def cache_dir() -> Path:
    """The folder of the cached steps: ``$XDG_CACHE_HOME/showroom/steps``."""
    return user_cache_dir().with_name("steps")


def code_files(module: str) -> list[Path]:
    """The source files of ``module`` (a ``showroom`` module's dotted name) and of every
    ``showroom`` module it imports, at the top or inside a function, found by reading their
    import statements (no module is imported; the package's own ``__init__``, the public API
    that imports everything, is not followed)."""
    root = Path(__file__).resolve().parents[1]
    seen: dict[str, Path] = {}
    todo = [module]
    while todo:
        name = todo.pop()
        if name in seen or not (name == "showroom" or name.startswith("showroom.")):
            continue
        rel = root.joinpath(*name.split(".")[1:])
        f = next((c for c in (rel.parent / f"{rel.name}.py", rel / "__init__.py")
                  if c.is_file()), None)
        if f is None:
            continue
        seen[name] = f
        package = name if f.name == "__init__.py" else name.rpartition(".")[0]
        if name == "showroom":
            continue  # the public API imports everything; no step runs through it
        for node in ast.walk(ast.parse(f.read_bytes())):
            if isinstance(node, ast.Import):
                todo += [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = package.split(".")
                base = base[:len(base) - node.level + 1] if node.level else []
                target = ".".join([*base, *([node.module] if node.module else [])])
                todo += [target, *(f"{target}.{a.name}" for a in node.names)]
    return [seen[k] for k in sorted(seen)]


def code_digest(module: str) -> str:
    """SHA-256 of the source of ``module`` and of what it imports (:func:`code_files`), with
    the version; once per process and module."""
    with _LOCK:
        if module in _CODE:
            return _CODE[module]
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for f in [*code_files(module), root / "version.py"]:
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    with _LOCK:
        _CODE[module] = h.hexdigest()
    return _CODE[module]


def _key(step: str, module: str, files: Iterable[Path], params: dict) -> str:
    text = json.dumps({"step": step, "format": _FORMAT, "code": code_digest(module),
                       "files": [file_sha256(f) for f in files], "params": params},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def cached(step: str, module: str, files: Iterable[Path], params: dict,
           compute: Callable[[], Any]) -> Any:
    """``compute()``, or what it returned before for the same ``step``, the same content of
    ``files``, the same ``params`` (JSON-able) and the same source of ``module``, the module
    whose function ``compute`` calls, and of what it imports (module docstring)."""
    key = _key(step, module, files, params)
    entry = cache_dir() / step / f"{key}.pickle"
    with _LOCK:
        busy = _BUSY.setdefault(key, threading.Lock())
    with busy:  # one computation of a key at a time in this process: the others read it
        try:
            return _read(entry)
        except FileNotFoundError:
            pass
        except Exception:  # noqa: BLE001 - a damaged or foreign entry is computed again
            pass
        value = compute()
        _write(entry, value)
        return value


def _read(entry: Path) -> Any:
    value = pickle.loads(zlib.decompress(entry.read_bytes()))
    os.utime(entry)  # recently used: kept longest (:func:`_prune`)
    return value


def _write(entry: Path, value: Any) -> None:
    tmp = None
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=entry.parent, prefix=".", suffix=".part")
        with os.fdopen(fd, "wb") as f:  # a region mask packs well: 4 MB -> ~0.1 MB
            f.write(zlib.compress(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL), 1))
        os.replace(tmp, entry)
        _prune(entry.parent)
    except OSError:  # a read-only or full cache: the step runs each time
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


def _prune(folder: Path) -> None:
    """The :data:`KEEP` most recently used entries of a step's folder kept, the others and any
    temporary file older than an hour (a process killed while writing) removed."""
    now = time.time()
    entries = []
    for f in folder.iterdir():
        try:
            st = f.stat()
        except OSError:
            continue
        if f.suffix == ".part":
            if now - st.st_mtime > 3600:
                f.unlink(missing_ok=True)
        else:
            entries.append((st.st_mtime, f))
    for _, f in sorted(entries, reverse=True)[KEEP:]:
        f.unlink(missing_ok=True)
