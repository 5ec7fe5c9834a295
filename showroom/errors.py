"""Errors raised for bad user input.

Every error a user can cause is a :class:`ShowroomError`; the CLI prints it as one line naming the
file and the problem and exits with status 2.  Programming errors stay ordinary exceptions.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping

__all__ = ["ShowroomError", "InputError", "OutputError", "printable", "fold_name",
           "validate_choice"]


class ShowroomError(ValueError):
    """A problem with the user's input, printed as one line by the CLI."""

    def __init__(self, message: str, path: str | os.PathLike[str] | None = None):
        super().__init__(message)
        self.path = None if path is None else str(path)
        self.message = message

    def __str__(self) -> str:
        return printable(f"{self.path}: {self.message}" if self.path else self.message)

    def with_path(self, path: object) -> "ShowroomError":
        """The same error attributed to ``path`` unless it already names one."""
        if self.path is None:
            self.path = str(path)
        return self


class InputError(ShowroomError):
    """An input file or argument that cannot be used as given."""


class OutputError(ShowroomError):
    """An output that could not be written (no space left, a file-size limit): one line naming
    the output, after the partial files are removed."""


def printable(text: str) -> str:
    """``text`` with what UTF-8 cannot hold escaped: the bytes of a file name in another encoding
    (PEP 383's surrogateescape, U+DC80–U+DCFF) as ``\\xNN``, any other lone surrogate as
    ``\\uNNNN``; so an error naming such a file prints as one line instead of failing to."""
    if not any("\ud800" <= c <= "\udfff" for c in text):
        return text
    return "".join(f"\\x{ord(c) - 0xDC00:02x}" if "\udc80" <= c <= "\udcff" else
                   f"\\u{ord(c):04x}" if "\ud800" <= c <= "\udfff" else c for c in text)


def fold_name(text: object) -> str:
    """A name as users vary it folded to one key: case, spaces, ``_`` for ``-``, ``×`` for ``x``."""
    return str(text).strip().lower().replace(" ", "").replace("_", "-").replace("×", "x")


def validate_choice(value: object, choices: Iterable[str], what: str, *,
                    aliases: Mapping[str, str] | None = None,
                    fold: Callable[[str], str] = fold_name) -> str:
    """The canonical name of ``value`` among ``choices``: the one choice-validation helper.

    ``value`` matches a choice exactly, or after ``fold`` (default :func:`fold_name`) a folded
    choice or a key of ``aliases`` (folded key → canonical name).  Anything else raises
    :class:`InputError` ``unknown {what} {value!r}; choose one of: …`` listing the choices, as
    every registry of the package reports an unknown name.
    """
    names = list(choices)
    if isinstance(value, str) and value in names:
        return value
    key = fold(str(value))
    if aliases is not None and key in aliases:
        return aliases[key]
    folded = {fold(n): n for n in names}
    if key in folded:
        return folded[key]
    raise InputError(f"unknown {what} {value!r}; choose one of: {', '.join(names)}")
