"""What every route group of the showroom shares: the server's folders and limits
(:class:`ServerContext`), errors that name the client's field (422, FastAPI's
``{"detail": [{"loc": [...], "msg": ...}]}``), and client text resolved to a product, part,
colour and lights."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from ...errors import InputError
from .catalogue import Catalogue
from .choices import canonical_colour, resolve_illuminant

__all__ = ["STATIC_DIR", "NOTE_HEADER", "ServerContext", "NotFound", "invalid", "json_safe",
           "error", "catalogue", "check", "with_dye", "check_base", "shown_product"]

STATIC_DIR = Path(__file__).resolve().parent / "static"
NOTE_HEADER = "preview (pyrender, OpenGL): for looking, not colorimetric"


class NotFound(Exception):
    """Answered 404 with its text (the application's exception handler)."""


def invalid(loc: tuple, msg: str, value=None) -> RequestValidationError:
    return RequestValidationError([{"type": "value_error", "loc": loc, "msg": msg,
                                    "input": value}])


def json_safe(value):
    """``value`` with every non-finite float as its text (JSON has no NaN or Infinity) and every
    text that UTF-8 cannot hold (a lone surrogate: JSON's ``"\\ud800"`` reads as one) with
    ``\\ud800`` escapes: a validation error echoing either must still be answered, not fail as
    a 500."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, str):
        return value.encode("utf-8", "backslashreplace").decode("utf-8")
    if isinstance(value, dict):
        return {json_safe(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def error(status: int, msg: str, headers: dict | None = None) -> JSONResponse:
    return JSONResponse({"detail": msg}, status_code=status, headers=headers)


def catalogue(request: Request) -> Catalogue:
    return request.app.state.catalogue


def check(loc: tuple, fn, *args):
    """``fn(*args)``, an :class:`~showroom.errors.InputError` from it answered 422 at ``loc``."""
    try:
        return fn(*args)
    except InputError as exc:
        raise invalid(loc, exc.message, args[0] if args else None) from None


async def with_dye(request: Request, where: str, choice):
    """``choice`` with its dye recovered (:class:`~.choices.DyeRecovery`)."""
    try:
        return await request.app.state.dyes.complete(choice)
    except InputError as exc:
        raise invalid((where, "colour"), exc.message, choice.key) from None


@dataclass(frozen=True)
class ServerContext:
    """One application's folders (``dirs``: ``spd``, ``photos``, ``masks``, ``products``,
    ``gltf``, ``jobs``, ``cache``), its 3-D viewer's ``node_modules`` and its upload limits
    (bytes), given to each route group as it is registered."""

    dirs: dict[str, Path]
    node_modules: Path
    spd_limit: int
    glb_limit: int

    def resolve(self, cat: Catalogue, where: str, product_id, colour, part_id, illuminants):
        """Client text → (product, part, colour choice, illuminants), each checked with its
        field named on failure (runs in a worker thread: scenes load); the colour's dye is
        recovered afterwards (:func:`with_dye`)."""
        product = check((where, "product"), cat.get, product_id)
        check((where, "product"), cat.scene, product.id)  # a product that fails to load
        try:
            part = cat.part(product.id, part_id)
        except InputError as exc:
            raise invalid((where, "part"), exc.message, part_id) from None
        choice = check((where, "colour"), canonical_colour, colour, product.variants)
        lights = []
        for i, text in enumerate(illuminants):
            loc = (where, "illuminants", i) if where == "body" else (where, "illuminant")
            lights.append(check(loc, resolve_illuminant, text, self.dirs["spd"]))
        return product, part, choice, lights


def check_base(product, base: str | None, where: str = "query") -> None:
    """``base`` (a colourway a picked colour goes over) one of the product's variants, or None;
    else answered 422 at ``base`` of ``where`` (``"query"`` or ``"body"``)."""
    if base is not None and base not in product.variants:
        raise invalid((where, "base"), f"the product has no variant {base!r}; variants: "
                      f"{', '.join(product.variants) or '(none)'}", base)


def shown_product(cat: Catalogue, product_id: str, base: str | None):
    """The catalogue's product ``product_id`` (else :class:`NotFound`: 404 with
    the catalogue's one line) with ``base`` checked (:func:`check_base`)."""
    try:
        product = cat.get(product_id)
    except InputError as exc:
        raise NotFound(exc.message) from None
    check_base(product, base)
    return product
