"""Where a TOML file's fields are, and typed look-ups that say so (scene and catalogue files).

:class:`SceneError` locates an error by line and field; :class:`_LineIndex` scans a TOML text for
its table headers and ``key =`` lines (array items counted), which is what a user looks for (the
file parsed: tomllib itself reports where a file is malformed); :class:`FieldContext` turns any
:class:`~showroom.errors.InputError` raised inside into one located at a field.  Used by
:mod:`showroom.io.scene_toml` and the catalogue files of :mod:`showroom.app.batch_catalogue`.
"""

from __future__ import annotations

import difflib
import os
import re
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError

__all__ = ["SceneError", "FieldContext", "check_keys", "field_number", "field_int", "field_str",
           "field_vec"]


class SceneError(InputError):
    """A scene-file error located by ``line`` (1-based) and ``field`` (``objects[2].material``)."""

    def __init__(self, message: str, path=None, line: int | None = None,
                 field: str | None = None):
        super().__init__(message, path)
        self.line = line
        self.field = field

    def __str__(self) -> str:
        where = "" if self.path is None else self.path
        if self.line is not None:
            where += f":{self.line}"
        head = f"{where}: " if where else ""
        return f"{head}{self.field}: {self.message}" if self.field else f"{head}{self.message}"


# --- where keys are ------------------------------------------------------------------------------

_BARE = r"[A-Za-z0-9_-]+"
_KEY = rf'(?:{_BARE}|"(?:[^"\\]|\\.)*"|\'[^\']*\')'
_DOTTED = re.compile(rf"\s*({_KEY}(?:\s*\.\s*{_KEY})*)\s*=")


def _split_key(text: str) -> tuple[str, ...]:
    parts = re.findall(_KEY, text)
    return tuple(p[1:-1] if p[0] in "\"'" else p for p in parts)


def _strip_comment(line: str) -> str:
    out, quote = [], None
    for ch in line:
        if quote:
            out.append(ch)
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
            out.append(ch)
        elif ch == "#":
            break
        else:
            out.append(ch)
    return "".join(out)


def _bracket_depth(text: str) -> int:
    depth, quote = 0, None
    for ch in text:
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
    return depth


class _LineIndex:
    """Line numbers of the table headers and keys of a TOML text, by field path
    (``("objects", 2, "material")``).  Approximate where TOML is exotic; never wrong silently:
    an unknown path falls back to its nearest known parent."""

    def __init__(self, text: str):
        self.lines: dict[tuple, int] = {}
        counters: dict[tuple, int] = {}
        arrays: set[tuple] = set()
        table: tuple = ()
        depth, multiline = 0, None
        for n, raw in enumerate(text.splitlines(), 1):
            if multiline:
                if raw.count(multiline) % 2 == 1:
                    multiline = None
                continue
            line = _strip_comment(raw)
            if depth > 0:
                depth += _bracket_depth(line)
                continue
            s = line.strip()
            if not s:
                continue
            header = re.match(r"^\[\[\s*(.+?)\s*\]\]$", s) or re.match(r"^\[\s*(.+?)\s*\]$", s)
            if header:
                names = _split_key(header.group(1))
                resolved: tuple = ()
                for k, name in enumerate(names):
                    resolved += (name,)
                    if resolved in arrays and k < len(names) - 1:
                        resolved += (counters[resolved],)
                if s.startswith("[["):
                    arrays.add(resolved)
                    counters[resolved] = counters.get(resolved, -1) + 1
                    self.lines.setdefault(resolved, n)
                    resolved += (counters[resolved],)
                self.lines[resolved] = n
                table = resolved
                continue
            m = _DOTTED.match(line)
            if not m:
                continue
            dotted = _split_key(m.group(1))
            for k in range(1, len(dotted) + 1):  # a.b.c = … also defines a and a.b here
                self.lines.setdefault(table + dotted[:k], n)
            key = table + dotted
            value = line[m.end():]
            for delim in ('"""', "'''"):
                if value.count(delim) == 1:
                    multiline = delim
            depth = _bracket_depth(value)
            if value.strip().startswith("{"):  # inline table: its keys are on this line
                for sub in re.finditer(rf"[{{,]\s*({_KEY}(?:\s*\.\s*{_KEY})*)\s*=", value):
                    self.lines.setdefault(key + _split_key(sub.group(1)), n)

    def line(self, path: tuple) -> int | None:
        path = tuple(path)
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return None


def _field(path: tuple) -> str:
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            name = p if re.fullmatch(_BARE, p) else f'"{p}"'
            out += f".{name}" if out else name
    return out


class FieldContext:
    """A parsed TOML file's path and line index: errors located at a field's line."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.base = path.parent
        self.index = _LineIndex(text)

    def error(self, where: tuple, message: str) -> SceneError:
        return SceneError(message, self.path, self.index.line(where), _field(where) or None)

    @contextmanager
    def at(self, where: tuple):
        """Turn an :class:`InputError` raised inside into one located at ``where``."""
        try:
            yield
        except SceneError:
            raise
        except InputError as exc:
            raise self.error(where, str(exc)) from None

    def file(self, where: tuple, value, what: str = "file") -> Path:
        if not isinstance(value, str) or not value.strip():
            raise self.error(where, f"expected a {what} path (a string)")
        p = Path(value).expanduser()
        p = Path(os.path.abspath(p if p.is_absolute() else self.base / p))
        if not p.is_file():
            raise self.error(where, f"no such {what} {value!r}")
        return p


# --- typed look-ups ------------------------------------------------------------------------------


def check_keys(ctx: FieldContext, table, where: tuple, allowed, required=()) -> None:
    """Refuse a key of ``table`` outside ``allowed`` (naming the nearest) or a missing one."""
    if not isinstance(table, dict):
        raise ctx.error(where, f"expected a table, got {type(table).__name__}")
    for key in table:
        if key not in allowed:
            near = difflib.get_close_matches(key, list(allowed), n=1)
            hint = f"did you mean {near[0]!r}? " if near else ""
            raise ctx.error(where + (key,), f"unknown key; {hint}allowed: {', '.join(allowed)}")
    for key in required:
        if key not in table:
            raise ctx.error(where, f"missing required field {key!r}")


def field_number(ctx, value, where, lo=None):
    """``value`` as a finite float (at least ``lo``), else an error at ``where``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(where, f"expected a number, got {value!r}")
    if value != value or value in (float("inf"), float("-inf")):
        raise ctx.error(where, f"expected a finite number, got {value!r}")
    if lo is not None and value < lo:
        raise ctx.error(where, f"must be at least {lo:g}, got {value!r}")
    return float(value)


def field_int(ctx, value, where):
    """``value`` as a whole number (not a bool), else an error at ``where``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ctx.error(where, f"expected a whole number, got {value!r}")
    return value


def field_str(ctx, value, where):
    """``value`` as a non-empty string, else an error at ``where``."""
    if not isinstance(value, str) or not value:
        raise ctx.error(where, f"expected a non-empty string, got {value!r}")
    return value


def field_vec(ctx, value, where, n=3):
    """``value`` as ``n`` finite floats (one number repeated where ``n`` is not 3)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and n != 3:
        value = [value] * n
    if not isinstance(value, list) or len(value) != n:
        raise ctx.error(where, f"expected {n} numbers, got {value!r}")
    return tuple(field_number(ctx, v, where) for v in value)
