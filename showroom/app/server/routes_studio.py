"""The 3-D view's light: ``GET /api/studio-environment.hdr``, the physical studio's emitters as
the viewer's environment picture (:func:`~showroom.pipeline.environment.studio_environment`), so
that the page is lit as the physical render is, white at display white."""

from __future__ import annotations

import functools

from fastapi import FastAPI
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from ...pipeline.environment import studio_environment_hdr

__all__ = ["register", "ENVIRONMENT_URL"]

ENVIRONMENT_URL = "/api/studio-environment.hdr"


@functools.lru_cache(maxsize=1)
def _environment() -> bytes:
    return studio_environment_hdr(256)


def register(app: FastAPI) -> None:
    """The environment picture's route on ``app``."""

    @app.get(ENVIRONMENT_URL, responses={200: {"content": {"image/vnd.radiance": {}}}})
    async def studio_environment():
        data = await run_in_threadpool(_environment)
        return Response(data, media_type="image/vnd.radiance",
                        headers={"Cache-Control": "public, max-age=86400"})
