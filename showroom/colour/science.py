"""The one deferred import of colour-science, the reference colorimetry of the package.

colour-science takes about half a second to import, so the package imports it on first use
instead of at ``import showroom`` (``showroom --help`` stays fast); every module that needs it
calls :func:`colour_science` rather than keeping a helper of its own.
"""

from __future__ import annotations

import functools
from types import ModuleType

__all__ = ["colour_science"]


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
