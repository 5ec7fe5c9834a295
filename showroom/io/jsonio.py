"""JSON results: numpy values made plain, written atomically.

The lowest layer owns this so that every layer can write its results (profiles, manifests, reports)
without reaching up into the command-line layer.  Non-finite floats become ``null``: JSON has no
NaN or infinity, and a reader should see "no value", not a parse error.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .atomic import atomic_path

__all__ = ["to_jsonable", "write_json", "dumps"]


def to_jsonable(obj: Any) -> Any:
    """``obj`` with numpy arrays and scalars, tuples and paths turned into JSON types.

    Dictionary keys become strings; NaN and ±inf become ``None``.  The input is not modified.
    """
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not (obj == obj and abs(obj) != float("inf")):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps(obj: Any) -> str:
    """Indented JSON text of ``obj`` (through :func:`to_jsonable`), UTF-8 characters kept."""
    return json.dumps(to_jsonable(obj), indent=2, ensure_ascii=False)


def write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as JSON to ``path`` atomically (temporary file, then rename)."""
    with atomic_path(path) as tmp:
        tmp.write_text(dumps(obj) + "\n")
