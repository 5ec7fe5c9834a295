"""The one deferred import of colour-science, the reference colorimetry of the package.

colour-science takes about half a second to import, so the package imports it on first use
instead of at ``import showroom`` (``showroom --help`` stays fast); every module that needs it
calls :func:`colour_science` rather than keeping a helper of its own.
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from collections.abc import Iterator
from types import ModuleType

__all__ = ["colour_science", "range_warnings_quiet"]


@functools.cache
def colour_science() -> ModuleType:
    """The ``colour`` module of colour-science, imported once.

    Examples
    --------
    >>> colour_science().__name__
    'colour'
    """
    import colour  # deferred: ~0.5 s, paid only by the functions that need it

    return colour


@contextlib.contextmanager
def range_warnings_quiet() -> Iterator[None]:
    """colour-science's warnings that it extended or trimmed a spectrum to the observer's range,
    silenced while the block runs: the ASTM E308 treatment it then applies is the intended one.
    (Its own ``suppress_warnings`` restores the filter list it mutated in place, so it would leave
    the filters changed.)"""
    utilities = colour_science().utilities
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", utilities.ColourRuntimeWarning)
        warnings.simplefilter("ignore", utilities.ColourUsageWarning)
        yield
