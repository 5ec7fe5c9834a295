"""How a web showroom is set up: :class:`ServerOptions`, one typed value for
:func:`showroom.app.server.app.create_app` (what ``showroom serve`` passes from its flags)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .catalogue import PROJECT_SCENES
from .uploads import GLB_LIMIT, SPD_LIMIT

__all__ = ["ServerOptions"]


@dataclass(frozen=True)
class ServerOptions:
    """The settings of one showroom server.

    Parameters
    ----------
    scenes_dir : path or None
        The scene files offered (default the bundled scenes; None: none).
    gltf_dirs : tuple of paths
        Folders of glTF models (e.g. ``../shared/data``).
    files : tuple of (path, label)
        The operator's own scene and glTF files, listed first.
    max_running, max_queued : int
        Bounds of the render job queue (:class:`~.jobs.JobQueue`).
    warm_workers : bool
        Start the job workers at start-up, before the first request.
    warm_up : bool
        Load the glTF products, find their regions and run the recolour once in the background
        from start-up (:mod:`.warmup`; ``showroom serve`` sets it).
    cancel_grace_s : float
        Seconds a cancelled job's process gets before it is killed.
    mp_context : str
        The multiprocessing start method of the job workers.
    spd_limit, glb_limit : int
        Bytes an uploaded spectrum file or GLB may have.
    preview_max_pending : int
        Distinct previews that may wait before the server answers 429.
    recovery_workers : int
        Processes that recover reflectances from picked colours (0: in a thread).
    node_modules : path, optional
        Where the 3-D viewer was installed (default the repository's).
    """

    scenes_dir: Path | None = PROJECT_SCENES
    gltf_dirs: tuple = ()
    files: tuple = ()
    max_running: int = 2
    max_queued: int = 8
    warm_workers: bool = True
    warm_up: bool = False
    cancel_grace_s: float = 5.0
    mp_context: str = "spawn"
    spd_limit: int = SPD_LIMIT
    glb_limit: int = GLB_LIMIT
    preview_max_pending: int = 64
    recovery_workers: int = 2
    node_modules: Path | None = None
