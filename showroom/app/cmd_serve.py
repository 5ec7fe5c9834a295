"""``showroom serve [--host 127.0.0.1] [--port 8000] [--data DIR] [--gltf FILE|DIR]
[--scene FILE] [--catalogue FILE]``: the web showroom."""

from __future__ import annotations

import ipaddress
import logging
from pathlib import Path

from ..errors import InputError
from ..io.gltf.read import load_gltf
from ..io.scene_toml import load_scene
from .common import add_server_arguments
from .server.catalogue import catalogue_files
from .server.processes import stop_resource_tracker

log = logging.getLogger("showroom")

# ../shared/data beside the repository: the real glTF products, where present.
_SHARED_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"


DESCRIPTION = """
Start the web showroom (FastAPI on uvicorn): a catalogue of products (the project's scenes, glTF
models), a colour and light picker, instant pyrender previews, Mitsuba render jobs under two
lights with a ΔE00 map and a metamerism warning, and uploads of SPDs and GLB products. Binds the
loopback address unless told otherwise.
"""


def add_arguments(p) -> None:
    add_server_arguments(p, 8000)
    p.add_argument("--data", default="showroom-data", metavar="DIR",
                   help="data directory: uploads, render jobs, caches (default ./showroom-data)")
    p.add_argument("--gltf", action="append", default=None, metavar="PATH",
                   help="a glTF product (.glb or .gltf) or a folder of them to list "
                   "(repeatable; default ../shared/data where present)")
    p.add_argument("--scene", action="append", default=[], metavar="FILE",
                   help="a scene file of yours to list (a product, and a room for the room "
                   "view; repeatable)")
    p.add_argument("--catalogue", action="append", default=[], metavar="FILE",
                   help="a catalogue file (showroom batch's format) whose products to list "
                   "(repeatable)")
    p.add_argument("--workers", type=int, default=2, help="render jobs run at once (default 2)")
    p.add_argument("--queue", type=int, default=8, help="render jobs that may wait (default 8)")


def run(args) -> int:
    try:
        import uvicorn

        from .server import create_app
        from .server.options import ServerOptions
    except ImportError as exc:
        raise InputError(f"the showroom server needs FastAPI and uvicorn ({exc}); "
                         "pip install fastapi uvicorn python-multipart") from None
    if not 0 <= args.port <= 65535:
        raise InputError(f"--port {args.port}: expected 0-65535")
    if args.workers < 1 or args.queue < 0:
        raise InputError("--workers must be at least 1 and --queue at least 0")
    try:
        loopback = ipaddress.ip_address(args.host).is_loopback
    except ValueError:
        loopback = args.host == "localhost"
    if not loopback:
        log.warning("binding %s: the showroom is reachable from other machines; it has no "
                    "authentication", args.host)
    gltf = [Path(d) for d in args.gltf] if args.gltf else (
        [_SHARED_DATA] if _SHARED_DATA.is_dir() else [])
    gltf_files = [(d.resolve(), "your glTF") for d in gltf if _gltf_file(d)]
    gltf = [d for d in gltf if d.is_dir()]
    data = Path(args.data)
    if data.exists() and not data.is_dir():
        raise InputError("the data directory is a file", data)
    files = gltf_files + _user_files(args.scene, args.catalogue)
    app = create_app(data, ServerOptions(
        gltf_dirs=tuple(gltf), max_running=args.workers, max_queued=args.queue,
        files=tuple(files), warm_up=True))
    print(f"showroom: http://{args.host}:{args.port}/ (data in {data}; Ctrl-C stops)")
    uvicorn.run(app, host=args.host, port=args.port,
                log_level="info" if args.verbose else "warning")

    stop_resource_tracker()  # the workers have ended with the app: nothing is left to track
    return 0


def _gltf_file(path: Path) -> bool:
    """Whether a ``--gltf`` path is one glTF file (checked: it must read as glTF 2.0) rather
    than a folder; neither is an :class:`InputError` naming it."""
    if path.is_dir():
        return False
    if not path.is_file():
        raise InputError("no such glTF file or folder", path)
    if path.suffix.lower() not in (".glb", ".gltf"):
        raise InputError("not a glTF file (.glb or .gltf) nor a folder", path)
    load_gltf(path)  # a file that does not read as glTF fails here, naming it
    return True


def _user_files(scenes, catalogues) -> list[tuple[Path, str]]:
    """The user's own products: ``--scene`` files (checked: they must load) and the products
    of ``--catalogue`` files, each with the label the page shows."""
    out = []
    for text in scenes:
        path = Path(text)
        if not path.is_file():
            raise InputError("no such scene file", path)
        if path.suffix.lower() != ".toml":
            raise InputError("a scene file is TOML (.toml)", path)
        load_scene(path)  # a scene that does not load fails here, naming its file and line
        out.append((path.resolve(), "your scene"))
    for text in catalogues:
        path = Path(text)
        if not path.is_file():
            raise InputError("no such catalogue file", path)
        out.extend((f, f"catalogue {path.stem}") for f in catalogue_files(path))
    return out
