"""The files that ship inside the package (the bundled scenes, read through importlib.resources)
and the user's cache, where what is generated from them goes.

A wheel installs them beside the code (``showroom/scenes/*.toml``, declared as package data in
pyproject.toml), so nothing here depends on a checkout's layout: ``showroom demo`` and the
cross-validation find their scenes the same way from a clone, an editable install or a wheel.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from ..errors import InputError

__all__ = ["scenes_dir", "bundled_scene", "user_cache_dir", "CACHE_FOLDER"]

# The [assets] folder of a scene file that means the user's cache (the bundled scenes use it: an
# installed package's own folder may not be writable, and is no place for generated files).
CACHE_FOLDER = "@cache"


def user_cache_dir() -> Path:
    """Where generated assets are cached: ``$XDG_CACHE_HOME/showroom/assets`` (the XDG Base
    Directory specification), ``~/.cache/showroom/assets`` by default.

    Examples
    --------
    >>> user_cache_dir().parts[-2:]
    ('showroom', 'assets')
    """
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "showroom" / "assets"


def scenes_dir() -> Path:
    """The folder of the bundled scene files (cups, swatch board, living room).

    Examples
    --------
    >>> sorted(p.name for p in scenes_dir().glob("*.toml"))[:2]
    ['cups.toml', 'living-room.toml']
    """
    folder = resources.files("showroom") / "scenes"
    path = Path(str(folder))
    if not path.is_dir():  # a zipped install: the scene loader needs real files
        raise InputError("the bundled scenes are not on the file system (a zipped install?); "
                         "install showroom as a regular wheel", str(path))
    return path


def bundled_scene(name: str) -> Path:
    """The path of a bundled scene by its name (``"cups"`` or ``"cups.toml"``).

    Raises
    ------
    InputError
        No bundled scene has that name (the message lists those that do).
    """
    stem = name[:-5] if name.endswith(".toml") else name
    path = scenes_dir() / f"{stem}.toml"
    if not path.is_file():
        names = ", ".join(sorted(p.stem for p in scenes_dir().glob("*.toml")))
        raise InputError(f"no bundled scene {name!r}; the bundled scenes are: {names}")
    return path
