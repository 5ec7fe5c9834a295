"""A killed product run resumed: its finished renders kept, keyed by what determines them, and
reused by the next run into the same place (docs/outputs.md §Resume).

A product run (:mod:`showroom.pipeline.product`) spends its time in the renders of its grid: the
original under D65, each colourway × illuminant physically (two seeds) and as a preview.  Each
finished render is recorded in the run's **cell store**, ``.OUT.PID.cells`` beside its staging
folder (:func:`showroom.pipeline.output.cells_path`): one folder per render, named by its
**key**, the SHA-256 of

* the scene it rendered, every field of it but the folder of generated assets it used (where
  the files are kept, not what they hold): geometry, materials, lights, camera, size, samples
  and seed, each file the scene names by the SHA-256 of its bytes (the colourway's recoloured
  texture included; a ``.gltf`` file with the files its URIs name);
* the back-end and its options (Mitsuba variant, the noise floor's extra seeds);
* the code: the bytes of the modules that turn a scene into pixels (the renderer and the units
  below it) and the renderers' versions.

A cell holds the arrays the renderer returned (``.npy``, exact) and ``cell.json`` with the rest,
written into a temporary folder (``KEY.PID.tmp``) renamed into place when whole, so a kill at
any moment leaves finished cells and no half one; a temporary folder a kill left (even one whose
``cell.json`` was written, killed before its rename) is not a finished cell: neither counted nor
reused, and removed with the store.  The next run into the same ``-o`` takes the store over (under
the output's lock) and, for each render it needs, reuses the cell of the same key instead of
rendering: the files it then writes from those arrays are the ones the killed run would have
written.  A finished run removes its store; so does a failed one, except when interrupted (Ctrl-C),
which keeps it for the rerun.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import logging
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..io.digest import file_sha256, gltf_files
from ..model.scene import Scene
from ..render.backends import render_scene
from ..render.protocol import RenderResult
from ..version import __version__
from .output import cells_path

log = logging.getLogger("showroom")

__all__ = ["RenderCells", "render_key", "code_version"]

_CELL = "cell.json"
_TMP = ".tmp"  # a cell being written: KEY.PID.tmp (RenderCells._save)


def _finished_cell(folder: Path) -> bool:
    """Whether ``folder`` of a store is a finished cell: renamed into place (not a ``.tmp``
    folder a kill left before its rename) and holding its ``cell.json``."""
    return not folder.name.endswith(_TMP) and (folder / _CELL).is_file()


def _fields(value: Any) -> list[str]:
    """The fields of a dataclass that go into a key: all but a scene's ``assets`` (the folder
    its generated files were kept in: the files it names are keyed by their bytes)."""
    names = [f.name for f in dataclasses.fields(value)]
    return [n for n in names if n != "assets"] if isinstance(value, Scene) else names


def _canon(value: Any) -> Any:
    """A JSON-able form of ``value`` that changes exactly when what it renders changes: files
    by their bytes' hash, arrays by theirs, floats exactly."""
    if isinstance(value, Path):
        if not value.is_file():
            return {"path": str(value)}
        return {"file": file_sha256(value), "refs": [file_sha256(p) for p in gltf_files(value)[1:]]}
    if isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        return {"array": hashlib.sha256(a.tobytes()).hexdigest(), "dtype": a.dtype.str,
                "shape": list(a.shape)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__,
                **{name: _canon(getattr(value, name)) for name in _fields(value)}}
    if isinstance(value, Mapping):
        return {str(k): _canon(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, (list, tuple)):
        return [_canon(v) for v in value]
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return _canon(value.item())
    if isinstance(value, float):
        return repr(value)  # exact
    if value is None or isinstance(value, (str, int, bool)):
        return value
    return {"object": type(value).__qualname__, "repr": repr(value)}


# The units a render is made by (docs/architecture.md §Layers: the renderer and what it is built
# on); what the layers above change reaches a render only through its scene, which is in the key.
_RENDER_UNITS = ("errors.py", "version.py", "shading.py", "colour/**/*.py", "model/**/*.py",
                 "io/**/*.py", "kernels/**/*.py", "texture/**/*.py", "assets/mesh*.py",
                 "assets/weave*.py", "render/**/*.py")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 of the modules of the units that turn a scene into pixels (``_RENDER_UNITS``), with
    the package's version and the renderers': a change of that code changes every key."""
    from importlib import metadata

    h = hashlib.sha256(__version__.encode())
    for dist in ("mitsuba", "pyrender"):
        try:
            h.update(f"{dist} {metadata.version(dist)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{dist} none".encode())
    root = Path(__file__).resolve().parents[1]
    files = {p for pattern in _RENDER_UNITS for p in root.glob(pattern)}
    for p in sorted(files):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def render_key(scene: Any, options: Mapping[str, Any]) -> str:
    """The key of one render (module docstring): ``scene`` with the back-end ``options`` that
    change its pixels."""
    doc = {"scene": _canon(scene), "options": _canon(dict(options)), "code": code_version()}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _split(value: Any, arrays: dict[str, np.ndarray], where: str) -> Any:
    """``value`` with its arrays moved into ``arrays`` (replaced by ``{"npy": name}``)."""
    if isinstance(value, np.ndarray):
        arrays[where] = value
        return {"npy": where}
    if isinstance(value, Mapping):
        return {str(k): _split(v, arrays, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return {"list": [_split(v, arrays, f"{where}.{i}") for i, v in enumerate(value)]}
    return value


def _join(value: Any, folder: Path) -> Any:
    if isinstance(value, dict) and set(value) == {"npy"}:
        return np.load(folder / f"{value['npy']}.npy", allow_pickle=False)
    if isinstance(value, dict) and set(value) == {"list"}:
        return [_join(v, folder) for v in value["list"]]
    if isinstance(value, dict):
        return {k: _join(v, folder) for k, v in value.items()}
    return value


class RenderCells:
    """The renders of one product run, each reused from the cell store where a killed run into
    the same place finished it (module docstring).  ``store`` None: no store (the run's folder
    is not a staging folder of :mod:`showroom.pipeline.output`), every render is made."""

    def __init__(self, folder: Path):
        self.store = cells_path(folder)
        self.taken_over = 0  # cells the store held when the run began
        if self.store is not None and self.store.is_dir():
            self.taken_over = sum(1 for p in self.store.iterdir() if _finished_cell(p))
        self.made = self.reused = 0

    def render(self, scene: Any, **options: Any) -> RenderResult:
        """:func:`~showroom.render.backends.render_scene` of ``scene``, or the finished cell of
        the same key.  ``session`` and ``progress`` do not change the pixels: not in the key."""
        if self.store is None:
            self.made += 1
            return render_scene(scene, **options)
        keyed = {k: v for k, v in options.items() if k not in ("session", "progress")}
        key = render_key(scene, keyed)
        cell = self.store / key
        if (cell / _CELL).is_file():
            result = self._load(cell)
            if result is not None:
                self.reused += 1
                return result
        result = render_scene(scene, **options)
        self.made += 1
        self._save(cell, result)
        return result

    def summary(self) -> str | None:
        """One line on what was reused (None where the run began with no store to resume)."""
        total = self.made + self.reused
        if self.reused:
            return (f"resumed: {self.reused} of {total} renders from the interrupted run "
                    f"(the same inputs and code), {self.made} rendered now")
        if self.taken_over:
            return (f"not resumed: the interrupted run's {self.taken_over} finished renders "
                    "were of other inputs or code; all rendered now")
        return None

    def _save(self, cell: Path, result: RenderResult) -> None:
        arrays: dict[str, np.ndarray] = {}
        record = {f.name: _split(getattr(result, f.name), arrays, f.name)
                  for f in dataclasses.fields(result) if f.name != "timings"}
        tmp = cell.with_name(f"{cell.name}.{os.getpid()}{_TMP}")
        try:
            text = json.dumps(record, allow_nan=True)
            shutil.rmtree(tmp, ignore_errors=True)
            self.store.mkdir(exist_ok=True)  # type: ignore[union-attr]
            tmp.mkdir()
            for name, a in arrays.items():
                np.save(tmp / f"{name}.npy", a, allow_pickle=False)
            (tmp / _CELL).write_text(text, encoding="utf-8")  # last: the cell is whole
            os.replace(tmp, cell)
        except (TypeError, ValueError, OSError) as exc:  # not kept: the run goes on without it
            log.debug("render not kept for a resume: %s", exc)
            shutil.rmtree(tmp, ignore_errors=True)

    @staticmethod
    def _load(cell: Path) -> RenderResult | None:
        try:
            record = _join(json.loads((cell / _CELL).read_text(encoding="utf-8")), cell)
        except (OSError, ValueError) as exc:
            log.debug("render cell %s not reused: %s", cell.name, exc)
            return None
        record["notes"] = tuple(record.get("notes", ()))
        # nothing was rendered now: no seconds to account (the profile is this run's)
        return RenderResult(**record, timings={"render": 0.0, "total": 0.0})
