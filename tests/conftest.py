"""Shared fixtures: small synthetic images, the optional real data in ../shared/data, and the
headless Chromium and loopback showroom server of the page tests."""

from __future__ import annotations

import contextlib
import importlib
import os
import socket
import sys
import threading
import time
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"
# Debian's Chromium (scripts/setup.sh installs it), driven through Playwright's Python package;
# Playwright's own browser download is never used.  WebGL runs on the software rasteriser (no
# GPU here): ANGLE's SwiftShader, which Chromium enables for WebGL only when asked.
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]


def shared_file(*parts: str) -> Path:
    """A file of ../shared/data, or a skip with the reason where it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not present: ../shared/data/{'/'.join(parts)}")
    return path


def shoe_colourway_truth(shoe: Path) -> dict[str, np.ndarray]:
    """Which texels of the knit shoe's atlas are knit and which white sole, from the shoe's own
    three colourway textures (read here with Pillow), not from the code under test: the knit
    where they differ by more than 20 codes (``knit_all``; ``knit`` well inside it, 9 × 9
    neighbourhoods), the light sole where they agree within 4 codes and Beach is above 215
    (``sole``, well inside)."""
    from PIL import Image
    from scipy.ndimage import binary_erosion

    tex = [np.asarray(Image.open(shoe.parent / f"diffuse{n}.jpg").convert("RGB"), np.int16)
           for n in ("Midnight", "Beach", "Street")]
    diff = np.zeros(tex[0].shape[:2], np.int16)
    for i in range(3):
        for j in range(i + 1, 3):
            diff = np.maximum(diff, np.abs(tex[i] - tex[j]).max(-1))
    inside = np.ones((9, 9), bool)
    return {"knit_all": diff > 20, "knit": binary_erosion(diff > 20, inside),
            "sole": binary_erosion((diff <= 4) & (tex[1].min(-1) > 215), inside)}


def require_preview() -> None:
    """Skip the calling test unless an off-screen OpenGL context (EGL) for the pyrender preview
    works here."""
    from showroom.render.preview import preview_available

    ok, why = preview_available()
    if not ok:
        pytest.skip(f"no off-screen OpenGL for the preview: {why}")


def benchmark_module(name: str) -> ModuleType:
    """A module of benchmarks/, imported with that folder on the path, as when it runs."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.pop(0)


@pytest.fixture(scope="session")
def _session_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def asset_cache(_session_cache):
    """A fresh cache (``XDG_CACHE_HOME``, never the user's own) for a test module's product runs,
    the one folder of the session: generated textures, spectral tables and the slow steps of
    :mod:`showroom.pipeline.disk_cache` (keyed by content) are made once per session.  Set while
    the module runs only."""
    mp = pytest.MonkeyPatch()
    mp.setenv("XDG_CACHE_HOME", str(_session_cache))
    yield _session_cache
    mp.undo()


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture
def textured(rng):
    """A 48×64 sRGB-encoded float texture around a mid colour, with shading and chroma noise."""
    y = 0.5 + 0.12 * np.sin(np.linspace(0, 12, 64))[None, :] * np.cos(np.linspace(0, 9, 48))[:, None]
    base = np.array([0.62, 0.45, 0.38])
    img = base * (y[..., None] / 0.5) + 0.01 * rng.standard_normal((48, 64, 3))
    return np.clip(img, 0, 1)


@pytest.fixture(scope="session")
def llvm():
    """Mitsuba's ``llvm_ad_spectral`` variant, or a skip where its LLVM back-end does not run here
    (Mitsuba itself is a hard dependency: a broken install fails, it does not skip)."""
    from showroom.errors import InputError
    from showroom.render.mitsuba import variants as setup

    setup.configure_libllvm()  # before anything starts Dr.Jit's LLVM back-end
    import mitsuba  # noqa: F401

    try:
        return setup.select_variant("llvm_ad_spectral")
    except InputError as exc:
        pytest.skip(f"llvm_ad_spectral not available: {exc}")


# --- the page tests: one Chromium, one showroom server ----------------------------------------


class _Chromium:
    """The one headless Chromium of the page tests, launched when a test first asks for it and
    closed after the last of a run of tests that use it: Playwright's sync API keeps an asyncio
    loop running on the main thread while it is open (``asyncio.run`` would fail in any test
    between), so it is not left open under the tests that do not need it."""

    def __init__(self) -> None:
        self._playwright = None
        self.browser = None

    def get(self):
        if self.browser is None:
            if not CHROMIUM.is_file():
                pytest.skip("no system Chromium at /usr/bin/chromium (scripts/setup.sh installs it)")
            from playwright import sync_api

            self._playwright = sync_api.sync_playwright()
            p = self._playwright.__enter__()
            self.browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        return self.browser

    def close(self) -> None:
        if self._playwright is None:
            return
        try:
            if self.browser is not None:
                self.browser.close()
        finally:
            self.browser = None
            playwright, self._playwright = self._playwright, None
            playwright.__exit__(None, None, None)


_CHROMIUM = _Chromium()


@pytest.fixture
def browser():
    """The page tests' headless Chromium (one for each run of consecutive tests that use it);
    each test opens its own pages (each page its own context: no cookies or storage shared)."""
    return _CHROMIUM.get()


def pytest_runtest_teardown(item, nextitem):
    if nextitem is None or "browser" not in getattr(nextitem, "fixturenames", ()):
        _CHROMIUM.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def served(app):
    """``app`` served by uvicorn on a free loopback port in a thread: its URL while in use."""
    import uvicorn

    port = free_port()
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    assert srv.started, "the server did not start"
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        srv.should_exit = True
        thread.join(20)


@pytest.fixture(scope="session")
def showroom_server(tmp_path_factory):
    """One showroom server for the session's page tests, on a loopback port: the bundled scenes
    and, where ../shared/data has them, the knit shoe and the sheen chair (in that order: the
    page opens on the first glTF with colourways of its own, the shoe); one running render job
    and two queued.  Its URL."""
    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    gltf = tuple(d for d in (SHARED_DATA / "materials-variants-shoe", SHARED_DATA / "sheen-chair")
                 if d.is_dir())
    app = create_app(tmp_path_factory.mktemp("showroom-pages"), ServerOptions(
        scenes_dir=ROOT / "showroom" / "scenes", gltf_dirs=gltf, max_running=1, max_queued=2,
        warm_workers=True))
    with served(app) as url:
        yield url
