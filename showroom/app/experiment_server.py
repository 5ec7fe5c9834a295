"""The psychophysics page's server on FastAPI and uvicorn (``showroom experiment serve``).

Serves the experiment folder's page, ``design.json`` and ``images/`` (nothing else), gives each
observer their trial order (``GET /api/session?observer=ID``) and takes answers
(``POST /api/answers``), saved atomically under ``answers/<observer>.json``.  Bad requests get
``{"error": ..., "field": ...}`` with status 400 (404, 411, 413 and 415 where those apply).
Imported only to serve: FastAPI and uvicorn stay out of the CLI's start-up.
"""

import json
import re
import threading
from http import HTTPStatus
from pathlib import Path

import uvicorn
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from ..errors import InputError
from ..io.jsonio import to_jsonable
from ..perception.experiment import WEB_FILES, load_design
from ..perception.experiment_answers import (
    SubmissionError,
    read_answers,
    save_answers,
    trial_order,
    validate_observer,
    validate_submission,
)

__all__ = ["create_experiment_app", "ExperimentServer", "MAX_BODY"]

MAX_BODY = 1 << 20  # bytes of a POST body
_CONTENT_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                  ".css": "text/css; charset=utf-8", ".json": "application/json",
                  ".png": "image/png"}
_IMAGE = re.compile(r"/images/([A-Za-z0-9][A-Za-z0-9_.-]*\.png)")


def _error(status: int, message: str, field: str | None = None):
    return JSONResponse({"error": message, "field": field}, status_code=status)


async def _json_body(request: Request):
    """``(payload, None)`` of a JSON request body of 1 to MAX_BODY bytes, or ``(None, the
    error response)``."""
    ctype = (request.headers.get("content-type") or "").split(";")[0].strip().lower()
    if ctype != "application/json":
        return None, _error(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, "send the answers as "
                            "application/json", "Content-Type")
    try:
        length = int(request.headers.get("content-length") or "")
    except ValueError:
        return None, _error(HTTPStatus.LENGTH_REQUIRED, "a Content-Length is needed",
                            "Content-Length")
    if not 0 < length <= MAX_BODY:
        return None, _error(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                            f"the body must be 1-{MAX_BODY} bytes", "Content-Length")
    try:
        return json.loads((await request.body()).decode("utf-8")), None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        return None, _error(HTTPStatus.BAD_REQUEST, f"not valid JSON ({exc})", "body")


def create_experiment_app(expdir):
    """The FastAPI app of the experiment in ``expdir``: its page, ``design.json``, ``images/``,
    ``GET /api/session?observer=ID`` and ``POST /api/answers`` (module docstring)."""
    folder = Path(expdir)
    design = load_design(folder)
    (folder / "answers").mkdir(exist_ok=True)
    static_files = set(WEB_FILES) | {"design.json"}
    lock = threading.Lock()  # answers files: one writer at a time (handlers run in a pool)
    app = FastAPI(title="showroom experiment", docs_url=None, redoc_url=None, openapi_url=None)
    app.state.folder, app.state.design = folder, design

    @app.middleware("http")
    async def _headers(request: Request, call_next):
        response = await call_next(request)
        response.headers["Cache-Control"] = "no-store"
        response.headers["X-Content-Type-Options"] = "nosniff"
        return response

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException):
        if exc.status_code == HTTPStatus.NOT_FOUND:
            return _error(exc.status_code, f"no such resource {request.url.path!r}")
        if exc.status_code == HTTPStatus.METHOD_NOT_ALLOWED:
            return _error(exc.status_code, f"{request.method} is not served here")
        return _error(exc.status_code, str(exc.detail))

    def _file(path: Path | None, what: str):
        if path is None or not path.is_file():
            return _error(HTTPStatus.NOT_FOUND, f"no such resource {what!r}")
        return Response(path.read_bytes(),
                        media_type=_CONTENT_TYPES.get(path.suffix, "application/octet-stream"))

    @app.get("/api/session")
    def session(observer: str | None = None):
        try:
            observer_id = validate_observer(observer)
            trials = trial_order(design, observer_id)
            with lock:
                answers = read_answers(folder, observer_id)
        except SubmissionError as exc:
            return _error(HTTPStatus.BAD_REQUEST, exc.reason, exc.field)
        except InputError as exc:
            return _error(HTTPStatus.INTERNAL_SERVER_ERROR, str(exc))
        return to_jsonable({"observer": observer, "design_id": design["id"], "trials": trials,
                            "answers": answers})

    @app.post("/api/answers")
    async def answers(request: Request):
        payload, refusal = await _json_body(request)
        if refusal is not None:
            return refusal
        try:
            observer, records = validate_submission(design, payload)
            with lock:
                data = save_answers(folder, design, observer, records)
        except SubmissionError as exc:
            return _error(HTTPStatus.BAD_REQUEST, exc.reason, exc.field)
        except InputError as exc:  # an unreadable answers file on disk
            return _error(HTTPStatus.INTERNAL_SERVER_ERROR, str(exc))
        total = len(design["pairs"]) * int(design["repeats"])
        return {"saved": len(records), "answered": len(data["answers"]), "total": total,
                "complete": data["complete"]}

    @app.api_route("/", methods=["GET", "HEAD"])
    def index():
        return _file(folder / "index.html", "/")

    @app.api_route("/images/{name}", methods=["GET", "HEAD"])
    def image(name: str):
        m = _IMAGE.fullmatch(f"/images/{name}")
        return _file(folder / "images" / m.group(1) if m else None, f"/images/{name}")

    @app.api_route("/{name}", methods=["GET", "HEAD"])
    def static(name: str):
        return _file(folder / name if name in static_files else None, f"/{name}")

    return app


class ExperimentServer:
    """uvicorn serving :func:`create_experiment_app` on a socket bound at construction, so that
    port 0 has its number before serving starts; ``serve_forever`` blocks, ``shutdown`` (from
    another thread) stops it and waits, ``server_close`` frees the socket."""

    def __init__(self, expdir, host: str = "127.0.0.1", port: int = 0):
        import socket

        self.app = create_experiment_app(expdir)
        self.folder, self.design = self.app.state.folder, self.app.state.design
        try:
            family, kind, proto, _, address = socket.getaddrinfo(
                host, int(port), type=socket.SOCK_STREAM)[0]
            self._socket = socket.socket(family, kind, proto)
            self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._socket.bind(address)
            self._socket.listen(128)  # connections queue until uvicorn takes them
        except OSError as exc:
            raise InputError(f"cannot listen on {host}:{port} ({exc.strerror or exc})") from None
        self.server_address = self._socket.getsockname()
        self._server = uvicorn.Server(uvicorn.Config(self.app, log_level="warning",
                                                     lifespan="off"))
        self._done = threading.Event()
        self._started = False

    def serve_forever(self) -> None:
        self._started = True
        try:
            self._server.run(sockets=[self._socket])
        finally:
            self._done.set()

    def shutdown(self, timeout: float = 10.0) -> None:
        self._server.should_exit = True
        if self._started:
            self._done.wait(timeout)

    def server_close(self) -> None:
        self._socket.close()
