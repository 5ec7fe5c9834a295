"""Registering the project's Python plugins with Mitsuba 3: owns the once-per-variant registration
that the dye, sheen, glTF and product plugins share (a plugin class is made for the current
variant, since ``mi.Texture`` and ``mi.BSDF`` differ per variant, and registered by name), and
the parameters they show :func:`mitsuba.traverse` (:func:`put_params`).
"""

from __future__ import annotations

from typing import Any, Callable

__all__ = ["put_params", "register_plugin"]

_REGISTERED: set[tuple[str, str]] = set()  # (plugin name, variant)


def register_plugin(kind: str, name: str, make_class: Callable[[Any, Any], type]) -> None:
    """Register ``make_class(mi, dr)`` as Mitsuba plugin ``name`` of ``kind`` (``"texture"`` or
    ``"bsdf"``) for Mitsuba's current variant; a no-op where no variant is set or the plugin is
    registered for it already."""
    import drjit as dr
    import mitsuba as mi

    variant = mi.variant()
    if variant is None or (name, variant) in _REGISTERED:
        return
    register = {"texture": mi.register_texture, "bsdf": mi.register_bsdf}[kind]
    cls = make_class(mi, dr)
    register(name, lambda props: cls(props))
    _REGISTERED.add((name, variant))


def put_params(callback: Any, mi: Any, **params: Any) -> None:
    """A plugin's ``traverse(callback)``: each of ``params`` it has (not ``None``) shown to
    :func:`mitsuba.traverse` by name, non-differentiable (the project renders, it never
    differentiates: a session updates these in place between renders)."""
    for name, value in params.items():
        if value is not None:
            callback.put(name, value, mi.ParamFlags.NonDifferentiable)
