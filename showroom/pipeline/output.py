"""The output folder of a run, built beside its destination and renamed into place at the end.

A failed or interrupted run leaves the previous complete folder (or none), never a half one
(docs/architecture.md §Errors, docs/outputs.md); a folder that holds anything but a previous
output of the same kind is refused rather than replaced.

* **One writer**: :func:`prepare_output` takes an exclusive lock (``flock``) on ``.OUT.lock``
  beside ``OUT`` until :func:`finish_output` or :func:`abandon_output`; a second run into the
  same ``-o`` is refused with one line naming the process that holds it.
* **kill -9 at any moment**: the run is built in ``.OUT.PID.partial`` and renamed onto ``OUT``
  (the old folder first moved to ``.OUT.PID.old``, removed after).  Under the lock, the next run
  removes what a killed one left and, where the kill fell between the two renames (no ``OUT``,
  an ``.old`` with its marker), puts the previous output back first.
* **Resume**: a run's finished renders are kept in ``.OUT.PID.cells`` (:func:`cells_path`,
  :mod:`showroom.pipeline.resume`).  The next run takes the newest store a killed (or
  interrupted) run left over to its own name and reuses what it needs; a finished or failed run
  removes its store (an interrupted one keeps it for the rerun).
* **Disk full**: :func:`abandon_output` turns a write that failed for want of room (no space
  left, or the file-size limit of ``ulimit -f``) into one :class:`~showroom.errors.OutputError`
  naming ``OUT``, after removing the partial folder.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
from pathlib import Path

from ..errors import InputError, OutputError
from ..io.atomic import room_errno_text, space_problem

__all__ = ["RESULTS_FILE", "prepare_output", "finish_output", "abandon_output", "lock_path",
           "cells_path"]

RESULTS_FILE = "results.json"

_HELD: dict[Path, int] = {}  # staging folder → the lock's file descriptor


def lock_path(out: Path) -> Path:
    """The lock file of an output folder: ``.OUT.lock`` beside it."""
    out = Path(out)
    return out.with_name(f".{out.name}.lock")


def _cells_of(tmp: Path) -> Path:
    return tmp.with_name(tmp.name.removesuffix(".partial") + ".cells")


def cells_path(folder: Path) -> Path | None:
    """The cell store of a run (``.OUT.PID.cells`` beside its staging folder ``.OUT.PID.partial``,
    :mod:`showroom.pipeline.resume`), or None where ``folder`` is not a staging folder this
    process holds the lock of."""
    folder = Path(folder)
    return _cells_of(folder) if folder in _HELD else None


def _lock(out: Path) -> int:
    """An exclusive lock on ``out``'s lock file (its descriptor), or a one-line refusal."""
    import fcntl

    path = lock_path(out)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode("ascii", "replace").strip() or "?"
            os.close(fd)
            raise InputError(f"another showroom run (process {holder}) is writing this "
                             "folder; wait for it to finish or choose another -o", out) from None
        try:  # the file may have been removed by the run that held it: lock the one there now
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            return fd
        os.close(fd)


def _unlock(out: Path, fd: int) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(lock_path(out))
    os.close(fd)


def _recover(out: Path, marker: str) -> Path | None:
    """Under the lock: what killed runs left beside ``out`` — the previous output put back where
    a kill fell between :func:`finish_output`'s two renames, then every staging folder removed
    but the newest cell store, which is returned (for the run to resume from)."""
    pattern = re.compile(re.escape(f".{out.name}.") + r"\d+\.(partial|old|cells)")
    left = [p for p in out.parent.iterdir() if pattern.fullmatch(p.name) and p.is_dir()]
    if not out.exists():
        old = [p for p in left if p.name.endswith(".old") and (p / marker).is_file()]
        if old:
            os.replace(max(old, key=lambda p: p.stat().st_mtime), out)
    stores = [p for p in left if p.name.endswith(".cells")]
    keep = max(stores, key=lambda p: p.stat().st_mtime) if stores else None
    for p in left:
        if p != keep and p.exists():
            shutil.rmtree(p, ignore_errors=True)
    return keep


def prepare_output(out: Path, marker: str = RESULTS_FILE) -> Path:
    """A fresh temporary folder beside ``out`` to build the output in, with ``out`` locked for
    this run until :func:`finish_output` or :func:`abandon_output`.

    Raises
    ------
    InputError
        ``out`` is a file, a folder that is not a previous output (no ``marker`` file), in a
        folder this process cannot write, or being written by another run.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("is a file; -o takes a folder", out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not os.access(out.parent, os.W_OK):
        raise InputError("cannot write here", out.parent)
    for staged, held in list(_HELD.items()):  # a failed run whose caller did not abandon it
        if staged.parent == out.parent and staged.name.startswith(f".{out.name}.") and \
                not staged.exists():
            _unlock(out, _HELD.pop(staged, held))
    fd = _lock(out)
    try:
        store = _recover(out, marker)
        if out.is_dir() and any(out.iterdir()) and not (out / marker).is_file():
            raise InputError(f"folder exists and is not a product output (no {marker}); "
                             "choose another -o", out)
        tmp = out.with_name(f".{out.name}.{os.getpid()}.partial")
        tmp.mkdir()
        if store is not None:  # a killed run's finished renders: this run's to resume from
            os.replace(store, _cells_of(tmp))
    except BaseException:
        _unlock(out, fd)
        raise
    _HELD[tmp] = fd
    return tmp


def finish_output(tmp: Path, out: Path) -> None:
    """Put the finished ``tmp`` folder in the place of ``out`` (the old one removed after), and
    release the lock."""
    try:
        old = None
        if out.exists():
            old = out.with_name(f".{out.name}.{os.getpid()}.old")
            os.replace(out, old)
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        shutil.rmtree(_cells_of(tmp), ignore_errors=True)  # done: nothing to resume
    finally:
        fd = _HELD.pop(tmp, None)
        if fd is not None:
            _unlock(out, fd)


def abandon_output(tmp: Path, out: Path, exc: BaseException) -> None:
    """After a failed run: remove ``tmp`` and release the lock.  Where the failure was a write
    without room (disk full, or a file reaching the ``ulimit -f`` limit), raise one
    :class:`OutputError` that names ``out`` instead of the internal file; otherwise return, and
    the caller re-raises ``exc``.  The run's cell store is removed too, except after an
    interruption (``KeyboardInterrupt``: Ctrl-C), where the rerun resumes from it."""
    room = space_problem(tmp) if tmp.exists() else None
    if room is None and isinstance(exc, OSError):
        room = room_errno_text(exc.errno)
    if room is None and isinstance(exc, OutputError):
        room = exc.message.removeprefix("cannot write: ")
    shutil.rmtree(tmp, ignore_errors=True)
    if not isinstance(exc, KeyboardInterrupt) or room is not None:
        shutil.rmtree(_cells_of(tmp), ignore_errors=True)
    fd = _HELD.pop(tmp, None)
    if fd is not None:
        _unlock(out, fd)
    if room is not None and not isinstance(exc, KeyboardInterrupt):
        kept = "the previous output is kept" if out.exists() else "nothing was written"
        raise OutputError(f"{room} while writing the output; {kept}", out) from exc
