"""Outputs that appear whole or not at all.

A file is written to a temporary name beside its destination and renamed onto it when complete
(:func:`atomic_path`), so a failed or interrupted write leaves no partial output under the
destination's name; :func:`clean_partials` removes the temporaries a killed run (``kill -9``)
left behind.  :func:`staged_files` does the same for a set of files that appear together, and
:func:`replaced_folder` for a report folder written anew by each run.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import resource
import shutil
import tempfile
import uuid
from pathlib import Path
from typing import Iterable, Iterator

from ..errors import InputError

__all__ = ["atomic_path", "staged_files", "StagedFiles", "replaced_folder", "clean_partials",
           "space_problem", "room_errno_text"]


def atomic_path(path: str | Path) -> contextlib.AbstractContextManager[Path]:
    """A context manager yielding a temporary path beside ``path``; renamed onto it on success."""
    import contextlib

    @contextlib.contextmanager
    def _ctx():
        dest = Path(path)
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.stem}.", suffix=dest.suffix, dir=dest.parent)
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a finished file has the usual mode
        try:
            yield Path(tmp)
            os.replace(tmp, dest)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise

    return _ctx()

@contextlib.contextmanager
def replaced_folder(out: str | Path, marker: str, writer: str, option: str) -> Iterator[Path]:
    """A report folder that a run writes anew: the block writes into a hidden folder beside
    ``out``, which replaces ``out`` once the block completes and is removed if it fails.  The
    file ``marker`` in it says ``writer`` made it; an ``out`` without one (a folder this command
    did not write) is refused before any work, never deleted (``option`` names where to choose
    another)."""
    out = Path(out)
    if out.exists() and not (out / marker).exists():
        raise InputError(f"exists and was not written by '{writer}'; choose another {option}",
                         out)
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (work / marker).write_text(f"written by {writer}\n")
        yield work
        if out.exists():
            shutil.rmtree(out)
        work.rename(out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


class StagedFiles:
    """The files of one :func:`staged_files` block: :meth:`path` gives each its temporary name;
    ``destinations`` lists their final paths in the order they were staged."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.destinations: list[Path] = []
        self._temporaries: list[Path] = []

    def path(self, name: str) -> Path:
        """A hidden temporary path in the folder for the file ``name`` (a fresh name rather
        than mkstemp's, so the file gets the usual permissions, umask)."""
        dest = self.folder / name
        tmp = self.folder / f".{dest.stem}.{uuid.uuid4().hex}{dest.suffix}"
        self.destinations.append(dest)
        self._temporaries.append(tmp)
        return tmp


@contextlib.contextmanager
def staged_files(folder: str | Path, what: str = "folder") -> Iterator[StagedFiles]:
    """Files that appear together or not at all in ``folder`` (created if missing; ``what``
    names it in the error if it is a file): each is written to its :meth:`StagedFiles.path`
    and, once the block completes, every one is renamed onto its name (``os.replace``); if the
    block fails, the temporaries are removed."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"the {what} is a file; give a folder", folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = StagedFiles(folder)
    try:
        yield files
        for tmp, dest in zip(files._temporaries, files.destinations):
            os.replace(tmp, dest)
    except BaseException:
        for tmp in files._temporaries:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        raise


# A temporary name of atomic_path (mkstemp: eight characters of [a-z0-9_]) or a staged
# ".NAME.partial.EXT" of a command that renames its outputs only when all are done.
_PARTIAL = r"\.{stem}\.(?:partial|[a-z0-9_]{{8}})(?:\.[a-z0-9_]{{8}})?{suffix}"


def clean_partials(destinations: Iterable[str | Path],
                   keep: Iterable[str | Path] = ()) -> list[Path]:
    """Remove the temporary files an interrupted run (``kill -9``) left beside ``destinations``.

    They are this package's by name: ``.NAME.XXXXXXXX.EXT`` (:func:`atomic_path`), and
    ``.NAME.partial.EXT`` / ``..NAME.partial.XXXXXXXX.EXT`` (outputs staged until a batch
    finishes), for each destination ``NAME.EXT``, except those in ``keep``.  Returns the files
    removed.
    """
    keep = {Path(k) for k in keep}
    removed = []
    by_folder: dict[Path, list[Path]] = {}
    for d in destinations:
        d = Path(d)
        by_folder.setdefault(d.parent, []).append(d)
    for folder, dests in by_folder.items():
        if not folder.is_dir():
            continue
        patterns = [re.compile(r"\.?" + _PARTIAL.format(stem=re.escape(d.stem),
                                                          suffix=re.escape(d.suffix)))
                    for d in dests]
        for f in folder.iterdir():
            if f in keep:
                continue
            if f.name.startswith(".") and any(p.fullmatch(f.name) for p in patterns):
                with contextlib.suppress(OSError):
                    if f.is_file():
                        f.unlink()
                        removed.append(f)
    return removed


_LOW_SPACE = 64 * 1024  # bytes free below which a failed write is put down to a full disk


def space_problem(path: str | Path, free_below: int = _LOW_SPACE) -> str | None:
    """Why a write under ``path`` (a file or a folder of them) failed for want of room, in
    words — the file system has under ``free_below`` bytes free, or a file there reached the
    process's file-size limit (``ulimit -f``, RLIMIT_FSIZE: larger writes fail with EFBIG) — or
    None if neither holds.  A codec that ignores a failed write (libpng through OpenImageIO)
    leaves a file cut at exactly the limit: ``free_below=1`` checks a write that reported
    success."""
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    with contextlib.suppress(OSError):
        st = os.statvfs(folder)
        if st.f_bavail * st.f_frsize < free_below:
            return "the disk is full (no space left on the device)"
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit == resource.RLIM_INFINITY:
        return None
    files = [path] if path.is_file() else [Path(d, f) for d, _, fs in os.walk(path) for f in fs]
    for f in files:
        with contextlib.suppress(OSError):
            if f.stat().st_size >= limit:
                return f"a file reached the file-size limit ({limit} bytes, ulimit -f)"
    return None


def room_errno_text(code: int | None) -> str | None:
    """A write's ``errno`` as :func:`space_problem` words, or None if it is not about room."""
    return {errno.ENOSPC: "the disk is full (no space left on the device)",
            errno.EDQUOT: "the disk quota is used up",
            errno.EFBIG: "a file reached the file-size limit (ulimit -f)"}.get(code or 0)
