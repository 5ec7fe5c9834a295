"""Device profiles and measurement tables: JSON profiles, CSV and CGATS measurement files.

Measurement files (display ramps, patch lists, chart references) are tables of numbers:

* CSV (``,``, ``;`` or tab), with a header row naming the columns (``R,G,B,X,Y,Z``, any case), or
  without one where a reader knows the column order (the 24-row chart references);
* CGATS.17 text as instruments and ArgyllCMS write it: ``BEGIN_DATA_FORMAT`` names the fields
  (``SAMPLE_ID RGB_R RGB_G RGB_B XYZ_X XYZ_Y XYZ_Z``), ``BEGIN_DATA`` … ``END_DATA`` the rows.

Every problem (a missing column, a non-numeric or non-finite value, a ragged row) is an
:class:`~showroom.errors.InputError` naming the file and the line.  Profiles are JSON documents
with a ``"format"`` key; they are written atomically.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

from ..errors import InputError
from .atomic import atomic_path

__all__ = [
    "Table",
    "COLUMN_ALIASES",
    "read_table",
    "numeric_columns",
    "write_csv",
    "json_document",
    "read_json_document",
    "document_fields",
    "load_json_document",
    "write_json_document",
]

# Column name → the names a file may use for it (CGATS.17 / ISO 28178 field names beside the
# short ones).  Matching ignores case.
COLUMN_ALIASES = {
    "R": ("R", "RGB_R", "RED"),
    "G": ("G", "RGB_G", "GREEN"),
    "B": ("B", "RGB_B", "BLUE"),
    "X": ("X", "XYZ_X"),
    "Y": ("Y", "XYZ_Y"),
    "Z": ("Z", "XYZ_Z"),
}
_NUMBER = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")


@dataclass(frozen=True)
class Table:
    """A table as read: field names (``None`` for a headerless CSV), rows of text cells.

    ``lines`` holds each row's line number in the file (for error messages); ``keywords`` the
    CGATS header keywords (``ORIGINATOR``, ``DEVICE_CLASS``, …); ``kind`` is ``csv`` or ``cgats``.
    """
    fields: tuple[str, ...] | None
    rows: tuple[tuple[str, ...], ...]
    lines: tuple[int, ...]
    path: str
    kind: str = "csv"
    keywords: dict = field(default_factory=dict)
    first_line: str = ""

    def column(self, name: str, aliases=None) -> int | None:
        """Index of a column by name or any alias (case-insensitive); ``None`` if absent."""
        if self.fields is None:
            return None
        names = [n.upper() for n in (aliases or COLUMN_ALIASES.get(name, (name,)))]
        upper = [f.upper() for f in self.fields]
        return next((upper.index(n) for n in names if n in upper), None)


def _text(path: Path) -> str:
    if not path.exists():
        raise InputError("no such file", path)
    if path.is_dir():
        raise InputError("is a folder, not a measurement file", path)
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise InputError("not a text file (expected CSV or CGATS)", path) from None
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror or exc.__class__.__name__})", path) from None


def _read_cgats(path: Path, text: str) -> Table:
    lines = text.splitlines()
    upper = [ln.strip().upper() for ln in lines]

    def find(tag: str) -> int:
        try:
            return upper.index(tag)
        except ValueError:
            raise InputError(f"CGATS file lacks {tag}", path) from None

    i0, i1, d0, d1 = (find(t) for t in ("BEGIN_DATA_FORMAT", "END_DATA_FORMAT", "BEGIN_DATA",
                                       "END_DATA"))
    keywords: dict[str, str] = {}
    for ln in lines[:i0]:
        kv = ln.strip().split(None, 1)
        if len(kv) == 2 and not kv[0].startswith("#"):
            keywords[kv[0].upper()] = kv[1].strip().strip('"')
    fields = tuple(" ".join(lines[i0 + 1 : i1]).split())
    if not fields:
        raise InputError("CGATS file names no fields between BEGIN_DATA_FORMAT and "
                         "END_DATA_FORMAT", path)
    rows: list[tuple[str, ...]] = []
    numbers: list[int] = []
    for k, ln in enumerate(lines[d0 + 1 : d1]):
        if not ln.strip() or ln.lstrip().startswith("#"):
            continue
        parts = tuple(p.strip('"') for p in re.findall(r'"[^"]*"|\S+', ln))
        if len(parts) != len(fields):
            raise InputError(f"line {d0 + 2 + k}: {len(parts)} values for {len(fields)} fields",
                             path)
        rows.append(parts)
        numbers.append(d0 + 2 + k)
    return Table(fields, tuple(rows), tuple(numbers), str(path), "cgats", keywords,
                 lines[0].strip() if lines else "")


def _read_csv(path: Path, text: str) -> Table:
    sample = "\n".join(text.splitlines()[:20])
    try:
        dialect = csv.Sniffer().sniff(sample, delimiters=",;\t") if sample.strip() else csv.excel
    except csv.Error:
        dialect = csv.excel
    fields: tuple[str, ...] | None = None
    rows: list[tuple[str, ...]] = []
    numbers: list[int] = []
    for i, row in enumerate(csv.reader(io.StringIO(text), dialect)):
        cells = tuple(c.strip() for c in row)
        if not any(cells) or cells[0].startswith("#"):
            continue
        while cells and cells[-1] == "":  # a trailing delimiter
            cells = cells[:-1]
        if fields is None and not rows:
            if all(_NUMBER.match(c) or c.lower() in ("nan", "inf", "-inf") for c in cells):
                fields = ()  # headerless: the first row is data
            else:
                fields = cells
                continue
        width = len(fields) if fields else len(rows[0]) if rows else len(cells)
        if len(cells) != width:
            raise InputError(f"line {i + 1}: {len(cells)} values for {width} columns", path)
        rows.append(cells)
        numbers.append(i + 1)
    return Table(fields or None, tuple(rows), tuple(numbers), str(path), "csv")


def read_table(path: str | Path) -> Table:
    """Read a CSV or CGATS table (see the module notes)."""
    path = Path(path)
    text = _text(path)
    if not text.strip():
        raise InputError("empty file", path)
    if "BEGIN_DATA_FORMAT" in text.upper():
        table = _read_cgats(path, text)
    else:
        table = _read_csv(path, text)
    if not table.rows:
        raise InputError("no data rows", path)
    return table


def numeric_columns(table: Table, names: Sequence[str], *,
                    headerless: Sequence[int] | None = None, what: str = "") -> np.ndarray:
    """The columns ``names`` (e.g. ``("R", "G", "B")``) of ``table`` as an ``(N, k)`` float array.

    Columns are found by :data:`COLUMN_ALIASES`; a headerless table takes ``headerless`` (column
    indices) instead.  A missing column, a non-numeric cell, NaN or infinity is an
    :class:`InputError` naming the file, the line and the column.
    """
    path = table.path
    if table.fields is None:
        if headerless is None:
            raise InputError(f"no header row: name the columns {','.join(names)} in the first "
                             "line", path)
        idx = list(headerless)
        labels = [f"column {i + 1}" for i in idx]
        if table.rows and len(table.rows[0]) <= max(idx):
            raise InputError(f"has {len(table.rows[0])} column(s); {max(idx) + 1} are needed"
                             + (f" ({what})" if what else ""), path)
    else:
        idx, missing = [], []
        for n in names:
            j = table.column(n)
            (missing.append(n) if j is None else idx.append(j))
        if missing:
            have = ",".join(table.fields)
            raise InputError(f"missing column(s) {','.join(missing)} (the file has {have})"
                             + (f"; {what}" if what else ""), path)
        labels = [table.fields[j] for j in idx]
    out = np.empty((len(table.rows), len(idx)), dtype=np.float64)
    for r, (row, line) in enumerate(zip(table.rows, table.lines)):
        for c, (j, label) in enumerate(zip(idx, labels)):
            cell = row[j]
            if not _NUMBER.match(cell):
                if cell.lower() in ("nan", "inf", "+inf", "-inf", "infinity"):
                    raise InputError(f"line {line}: {label} is {cell} (NaN or infinite values "
                                     "cannot be used)", path)
                raise InputError(f"line {line}: {label} is {cell!r}, not a number", path)
            out[r, c] = float(cell)
    if not np.all(np.isfinite(out)):
        raise InputError("contains values too large to represent", path)
    return out


def _format(v) -> str:
    if isinstance(v, (float, np.floating)):
        return format(float(v), ".10g")  # 10 significant digits: a round trip loses nothing seen
    return str(v)


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence]) -> None:
    """Write a CSV table atomically: ``header`` a sequence of names, ``rows`` of values."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(list(header))
            for row in rows:
                w.writerow([_format(v) for v in row])


def json_document(data, fmt: str, path: str | Path | None = None) -> dict:
    """The JSON object whose ``"format"`` is ``fmt``, from its text (``str`` or ``bytes``) or
    already parsed; :class:`InputError` naming ``path`` otherwise."""
    if isinstance(data, (str, bytes)):
        try:
            data = json.loads(data)
        except ValueError as exc:  # JSONDecodeError, or bytes that are not UTF-8
            msg = getattr(exc, "msg", str(exc))
            raise InputError(f"not JSON ({msg} at line {getattr(exc, 'lineno', '?')})",
                             path) from None
    if not isinstance(data, dict) or data.get("format") != fmt:
        raise InputError(f"not a {fmt} (no \"format\": \"{fmt}\")", path)
    return data


def read_json_document(path: str | Path, fmt: str) -> dict:
    """The JSON object in the file ``path`` whose ``"format"`` is ``fmt``; :class:`InputError`
    otherwise."""
    path = Path(path)
    return json_document(_text(path), fmt, path)


@contextlib.contextmanager
def document_fields(what: str, path: str | Path | None) -> Iterator[None]:
    """Reading a parsed document's fields (a profile, a camera model, a transform): an
    :class:`InputError` raised inside gains the file's name; a missing key or a value of the
    wrong type or shape becomes one ``malformed WHAT (...)`` line naming the file."""
    try:
        yield
    except InputError as exc:
        raise exc.with_path(path) if path is not None else exc
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise InputError(f"malformed {what} ({exc.__class__.__name__}: {exc})", path) from None


def load_json_document(path: str | Path, fmt: str, what: str, build):
    """``build(data)`` of the document file ``path`` (:func:`read_json_document`), its fields read
    inside :func:`document_fields`: every error names the file, a missing or malformed field
    becomes one ``malformed WHAT (...)`` line."""
    data = read_json_document(path, fmt)
    with document_fields(what, path):
        return build(data)


def write_json_document(path: str | Path, data: dict) -> None:
    """Write a JSON object atomically (NaN and infinity refused: they are not JSON)."""
    text = json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")
