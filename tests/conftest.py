"""Shared fixtures: small synthetic images and the optional real data in ../shared/data."""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def shared_file(*parts: str) -> Path:
    """A file of ../shared/data, or a skip with the reason where it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not present: ../shared/data/{'/'.join(parts)}")
    return path


def benchmark_module(name: str) -> ModuleType:
    """A module of benchmarks/, imported with that folder on the path, as when it runs."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.pop(0)


@pytest.fixture(scope="module")
def asset_cache(tmp_path_factory):
    """A fresh cache (``XDG_CACHE_HOME``) shared by one test module's product runs: generated
    textures and spectral tables are made once per module, never in the user's own cache."""
    base = tmp_path_factory.mktemp("cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("XDG_CACHE_HOME", str(base))
    yield base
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
