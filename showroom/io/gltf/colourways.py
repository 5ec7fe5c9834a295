"""Colourways files (TOML or JSON): what each material of a product becomes in a colourway.

The format is described in :mod:`showroom.io.gltf.export`; :func:`parse_colourways` checks
parsed data, :func:`load_colourways` reads a file.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ...colour.spaces import XYZ_to_linear_srgb
from ...colour.targets import ColourTarget
from ...errors import InputError
from ..targets import parse_target

__all__ = ["MaterialColour", "ExportColourway", "COLOURWAY_KEYS", "parse_colourways",
           "load_colourways", "sheen_colour_for", "sheen_colour_shifted"]

COLOURWAY_KEYS = ("name", "base_variant", "materials")
_MATERIAL_COLOUR_KEYS = ("target", "sheen", "sheen_roughness")


@dataclass(frozen=True)
class MaterialColour:
    """One material's colour in a colourway: ``target`` (the mean base colour), ``sheen`` the
    sheen colour (linear Rec. 709 in 0–1; None: derived from the target), ``sheen_roughness``
    (None: the source's)."""

    target: ColourTarget
    sheen: tuple[float, float, float] | None = None
    sheen_roughness: float | None = None


@dataclass(frozen=True)
class ExportColourway:
    """A named colourway: ``materials`` maps material (or part) names to their colours;
    ``base_variant`` the existing variant whose materials it starts from (None: the defaults)."""

    name: str
    materials: Mapping[str, MaterialColour]
    base_variant: str | None = None


def _colour_value(value, where: str, allow_files: bool, base_dir) -> ColourTarget:
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"{where}: expected a colour such as 'lab:58,-16,12' or '#8a3324'")
    text = value.strip()
    if text.lower().startswith("spectrum:") and not allow_files:
        raise InputError(f"{where}: spectrum files are not accepted here; give lab:, lch: or #hex")
    if text.lower() == "mean":
        raise InputError(f"{where}: 'mean' keeps the colour it has; give a colour")
    try:
        return parse_target(text, base_dir)
    except InputError as exc:
        raise InputError(f"{where}: {exc.message}") from None


def _sheen_value(value, where: str, allow_files: bool, base_dir) -> tuple[float, float, float]:
    if isinstance(value, list):
        try:
            rgb = [float(v) for v in value]
        except (TypeError, ValueError):
            rgb = []
        if len(rgb) != 3 or not all(0.0 <= v <= 1.0 for v in rgb):  # also rejects NaN
            raise InputError(f"{where}: expected [r, g, b] linear values in 0-1")
        return rgb[0], rgb[1], rgb[2]
    target = _colour_value(value, where, allow_files, base_dir)
    r, g, b = (float(v) for v in np.clip(target.linear_srgb(), 0.0, 1.0))
    return r, g, b


def _material_colour(value, where: str, allow_files: bool, base_dir) -> MaterialColour:
    if isinstance(value, str):
        value = {"target": value}
    if not isinstance(value, dict):
        raise InputError(f"{where}: expected a colour or a table with target, sheen, "
                         "sheen_roughness")
    unknown = sorted(set(value) - set(_MATERIAL_COLOUR_KEYS))
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r}; allowed: "
                         f"{', '.join(_MATERIAL_COLOUR_KEYS)}")
    if "target" not in value:
        raise InputError(f"{where}: missing 'target'")
    target = _colour_value(value["target"], f"{where}.target", allow_files, base_dir)
    sheen = None
    if "sheen" in value:
        sheen = _sheen_value(value["sheen"], f"{where}.sheen", allow_files, base_dir)
    rough = value.get("sheen_roughness")
    if rough is not None:
        if isinstance(rough, bool) or not isinstance(rough, (int, float)) or not 0 <= rough <= 1:
            raise InputError(f"{where}.sheen_roughness: expected a number in 0-1")
        rough = float(rough)
    return MaterialColour(target, sheen, rough)


def parse_colourways(data, base_dir: str | Path | None = None, *,
                     allow_files: bool = True) -> tuple[ExportColourway, ...]:
    """Colourways from parsed TOML/JSON: ``{"colourways": [...]}`` or a list of tables
    (module docstring).  ``allow_files=False`` refuses ``spectrum:FILE`` targets (for data
    from a client: no path of theirs reaches the file system).  Raises :class:`InputError`."""
    if isinstance(data, dict):
        unknown = sorted(set(data) - {"colourways"})
        if unknown:
            raise InputError(f"unknown top-level key {unknown[0]!r}; expected 'colourways'")
        data = data.get("colourways")
    if not isinstance(data, list) or not data:
        raise InputError("expected a non-empty list of colourways ([[colourways]] tables)")
    out, names = [], set()
    for i, cw in enumerate(data):
        where = f"colourways[{i}]"
        if not isinstance(cw, dict):
            raise InputError(f"{where}: expected a table with name and materials")
        unknown = sorted(set(cw) - set(COLOURWAY_KEYS))
        if unknown:
            raise InputError(f"{where}: unknown key {unknown[0]!r}; allowed: "
                             f"{', '.join(COLOURWAY_KEYS)}")
        name = cw.get("name")
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"{where}: missing 'name'")
        name = name.strip()
        if name in names:
            raise InputError(f"{where}: colourway name {name!r} is used twice")
        names.add(name)
        base = cw.get("base_variant")
        if base is not None and (not isinstance(base, str) or not base):
            raise InputError(f"{where}.base_variant: expected a variant name")
        mats = cw.get("materials")
        if not isinstance(mats, dict) or not mats:
            raise InputError(f"{where}: expected a non-empty 'materials' table of "
                             "material = colour")
        colours = {str(k): _material_colour(v, f"{where}.materials.{k}", allow_files, base_dir)
                   for k, v in mats.items()}
        out.append(ExportColourway(name, colours, base))
    return tuple(out)


def load_colourways(path: str | Path, *, allow_files: bool = True) -> tuple[ExportColourway, ...]:
    """Read a colourways file (TOML, or JSON by its ``.json`` suffix); relative spectrum files
    are relative to it."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such colourways file", path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("not UTF-8 text (a TOML or JSON colourways file is)", path) from None
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        kind = "JSON" if path.suffix.lower() == ".json" else "TOML"
        raise InputError(f"malformed {kind}: {exc}", path) from None
    try:
        return parse_colourways(data, path.parent, allow_files=allow_files)
    except InputError as exc:
        raise exc.with_path(path)


# --- a colourway's sheen colour (docs/outputs.md §Factor parts) ---------------------------


def sheen_colour_for(strength: float, target_xyz) -> tuple:
    """A colourway's sheen colour: the source's sheen strength (its largest channel) in the
    target's hue (linear sRGB scaled to a largest channel of 1), as a velvet dyed in that colour
    has; the source's own sheen hue would tint the new colour back towards the old."""
    t = np.clip(XYZ_to_linear_srgb(np.asarray(target_xyz, dtype=np.float64)), 0.0, None)
    top = float(t.max())
    hue = t / top if top > 0 else np.ones(3)
    return tuple(float(v) for v in np.clip(strength * hue, 0.0, 1.0))


def sheen_colour_shifted(sheen_colour, base_factor, target_factor) -> tuple:
    """A factor part's sheen colour in a colourway: the material's own sheen colour with its
    hue moved as the base colour's moves — each channel times the ratio of the target's to the
    base colour's chromaticity (linear sRGB over its largest channel; a von Kries-like
    transfer) — and its strength (largest channel) kept.  A target equal to the base colour
    leaves the sheen as authored (the sofa's Pale Pink sheen is paler than its base, Navy's
    base is near black under a blue sheen: :func:`sheen_colour_for` would change both)."""
    old = np.clip(np.asarray(sheen_colour, np.float64)[:3], 0.0, 1.0)

    def hue(c: Any) -> np.ndarray:
        c = np.clip(np.asarray(c, np.float64)[:3], 0.0, None)
        top = float(c.max())
        return c / top if top > 0 else np.ones(3)

    new = old * hue(target_factor) / np.maximum(hue(base_factor), 1e-3)
    top = float(new.max())
    if not top > 0:
        return tuple(float(v) for v in old)
    return tuple(float(v) for v in np.clip(new * (float(old.max()) / top), 0.0, 1.0))
