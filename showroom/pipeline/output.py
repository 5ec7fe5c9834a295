"""The output folder of a run, built beside its destination and renamed into place at the end.

A failed or interrupted run leaves the previous complete folder (or none), never a half one
(docs/architecture.md §Errors); a folder that holds anything but a previous output of the same
kind is refused rather than replaced.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from ..errors import InputError

__all__ = ["RESULTS_FILE", "prepare_output", "finish_output"]

RESULTS_FILE = "results.json"


def prepare_output(out: Path, marker: str = RESULTS_FILE) -> Path:
    """A fresh temporary folder beside ``out`` to build the output in.

    Raises
    ------
    InputError
        ``out`` is a file, a folder that is not a previous output (no ``marker`` file), or in a
        folder this process cannot write.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("is a file; -o takes a folder", out)
    if out.is_dir() and any(out.iterdir()) and not (out / marker).is_file():
        raise InputError(f"folder exists and is not a product output (no {marker}); "
                         "choose another -o", out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not os.access(out.parent, os.W_OK):
        raise InputError("cannot write here", out.parent)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    return tmp


def finish_output(tmp: Path, out: Path) -> None:
    """Put the finished ``tmp`` folder in the place of ``out`` (the old one removed after)."""
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.{os.getpid()}.old")
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
