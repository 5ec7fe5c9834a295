"""Mitsuba 3 set-up: which spectral variant, and which libLLVM its LLVM back-end loads.

Order of preference (docs/architecture.md §Rendering): ``cuda_ad_spectral`` where a GPU works, ``llvm_ad_spectral``
where a libLLVM ≥ 16 is found, else ``scalar_spectral`` with a logged warning saying why.

Dr.Jit's LLVM back-end crashes with libLLVM 15 (Debian 12's default) and works with ≥ 16, and it
reads ``DRJIT_LIBLLVM_PATH`` once, when the back-end starts: :func:`configure_libllvm` therefore
sets it to the newest libLLVM ≥ 16 in the usual Debian/Ubuntu library folders before Mitsuba is
imported, unless the user has set it, and the LLVM variant is only taken when the libLLVM the
process has actually loaded is ≥ 16.  Mitsuba is imported here lazily: importing :mod:`showroom` or
:mod:`showroom.render` does not import it.
"""

from __future__ import annotations

import glob
import logging
import os
import re
import sys
import threading
from pathlib import Path

from ...errors import InputError
from .dye import register_plugins

__all__ = [
    "SPECTRAL_VARIANTS",
    "LLVM_MIN_VERSION",
    "LLVM_SEARCH_DIRS",
    "find_libllvm",
    "libllvm_version",
    "configure_libllvm",
    "loaded_libllvm",
    "choose_variant",
    "select_variant",
    "current_variant",
    "ensure_variant",
    "available_variants",
    "import_mitsuba",
]

log = logging.getLogger("showroom.render")

# Preference order of the automatic choice.
SPECTRAL_VARIANTS = ("cuda_ad_spectral", "llvm_ad_spectral", "scalar_spectral")
# Oldest libLLVM that Dr.Jit's LLVM back-end runs on here (15 crashes it: docs/architecture.md §Rendering).
LLVM_MIN_VERSION = 16
# Where Debian and Ubuntu install libLLVM (multiarch folders first, then per-version folders).
LLVM_SEARCH_DIRS = (
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/usr/lib/llvm-*/lib",
    "/usr/lib64",
    "/usr/lib",
    "/usr/local/lib",
)
_ENV = "DRJIT_LIBLLVM_PATH"
# libLLVM-19.so, libLLVM-19.so.1, libLLVM-14.0.6.so.1 (up to Debian 12) and libLLVM.so.19.1
# (Debian's libllvm19 and later).
_NAME_PATTERNS = (
    re.compile(r"^libLLVM-(\d+)(?:\.\d+)*\.so(?:\.\d+)*$"),
    re.compile(r"^libLLVM\.so\.(\d+)(?:\.\d+)*$"),
)

_chosen: dict[str | None, str] = {}  # requested → variant, so repeated calls are free


def libllvm_version(path: str | Path) -> int | None:
    """The major version of a libLLVM shared library from its file name (or the folder
    ``/usr/lib/llvm-N/lib`` it lies in); ``None`` when the name says nothing."""
    p = Path(path)
    for pattern in _NAME_PATTERNS:
        m = pattern.match(p.name)
        if m:
            return int(m.group(1))
    m = re.search(r"/llvm-(\d+)/lib/libLLVM\.so$", str(p))
    return int(m.group(1)) if m else None


def find_libllvm(min_version: int = LLVM_MIN_VERSION, dirs=LLVM_SEARCH_DIRS) -> Path | None:
    """The newest libLLVM with major version ≥ ``min_version`` in ``dirs`` (globs allowed)."""
    best: tuple[int, Path] | None = None
    for pattern in dirs:
        for folder in sorted(glob.glob(pattern)):
            for path in sorted(Path(folder).glob("libLLVM*.so*")):
                version = libllvm_version(path)
                if version is None or version < min_version or not path.exists():
                    continue
                if best is None or version > best[0]:
                    best = (version, path)
    return None if best is None else best[1]


def configure_libllvm() -> str | None:
    """Point Dr.Jit at a libLLVM ≥ 16 unless the user already has; returns the path in effect.

    Dr.Jit reads the variable when its LLVM back-end starts (the first LLVM array or
    ``has_backend`` call, not ``import drjit``), so this must run before that.
    """
    if os.environ.get(_ENV):
        return os.environ[_ENV]
    path = find_libllvm()
    if path is None:
        return None
    os.environ[_ENV] = str(path)
    log.debug("%s=%s", _ENV, path)
    return str(path)


def loaded_libllvm() -> str | None:
    """The libLLVM this process has mapped (Linux ``/proc/self/maps``), or ``None``: the one
    ``DRJIT_LIBLLVM_PATH`` names where that is mapped (Mesa's EGL, used by the preview, maps its
    own libLLVM beside it, and the maps list by address, not by who loaded what)."""
    found: list[str] = []
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                if "libLLVM" in line:
                    found.append(line.split()[-1])
    except OSError:
        pass
    wanted = os.environ.get(_ENV)
    if wanted:
        target = str(Path(wanted).resolve())
        for path in found:
            if path == wanted or str(Path(path).resolve()) == target:
                return path
    return found[0] if found else None


# Mitsuba's package replaces its own entry in sys.modules while it initialises, so a second
# thread's ``import mitsuba`` can be handed the half-made module (no ``variant`` yet) instead of
# waiting for it: the first import is made under this lock (a server traces and renders from
# several threads).
_IMPORT_LOCK = threading.Lock()


def import_mitsuba():
    """``import mitsuba`` after :func:`configure_libllvm` (the only way this package imports it),
    one thread at a time."""
    configure_libllvm()
    try:
        with _IMPORT_LOCK:
            import mitsuba
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise InputError(
            f"Mitsuba 3 is not installed ({exc}); install it with: pip install mitsuba"
        ) from None
    return mitsuba


def _compiled_variants() -> list[str]:
    return list(import_mitsuba().variants())


def _too_old(path: str) -> int | None:
    version = libllvm_version(Path(path).resolve()) or libllvm_version(path)
    return version if version is not None and version < LLVM_MIN_VERSION else None


def _llvm_usable() -> tuple[bool, str]:
    """Whether the LLVM back-end can run, and why not."""
    path = os.environ.get(_ENV)
    if path:
        if not Path(path).exists():
            return False, f"{_ENV}={path} does not exist"
        old = _too_old(path)
        if old is not None:
            return False, (
                f"{_ENV}={path} is libLLVM {old}; Dr.Jit needs libLLVM >= "
                f"{LLVM_MIN_VERSION} (libLLVM 15 crashes it)"
            )
    import drjit as dr

    if not dr.has_backend(dr.JitBackend.LLVM):
        return False, (
            f"Dr.Jit found no usable libLLVM (Debian: apt-get install libllvm19, or set {_ENV})"
        )
    # What Dr.Jit really loaded (it searches by itself where the variable is unset).
    loaded = loaded_libllvm()
    old = None if loaded is None else _too_old(loaded)
    if old is not None:
        return False, (
            f"Dr.Jit loaded libLLVM {old} ({loaded}), which crashes it; install libLLVM >= "
            f"{LLVM_MIN_VERSION} (Debian: apt-get install libllvm19) or set {_ENV}"
        )
    return True, ""


def _cuda_usable() -> tuple[bool, str]:
    import drjit as dr

    if dr.has_backend(dr.JitBackend.CUDA):
        return True, ""
    return False, "no CUDA device"


_BACKEND_CHECKS = {"cuda": _cuda_usable, "llvm": _llvm_usable}


def _backend_usable(variant: str) -> tuple[bool, str]:
    backend = variant.split("_", 1)[0]
    check = _BACKEND_CHECKS.get(backend)
    return (True, "") if check is None else check()


def available_variants() -> list[str]:
    """Compiled Mitsuba variants whose back-end works on this machine."""
    configure_libllvm()
    return [v for v in _compiled_variants() if _backend_usable(v)[0]]


def choose_variant(requested: str | None = None) -> tuple[str, str]:
    """The variant to use and, for the scalar fallback, why nothing faster was taken.

    ``requested`` must be one of :data:`SPECTRAL_VARIANTS` and available here (compiled, its
    back-end working), else an :class:`InputError` lists the spectral variants that are.
    """
    configure_libllvm()
    compiled = _compiled_variants()
    if requested is not None:
        ok, why = (requested in compiled), "not compiled into this Mitsuba"
        if ok and requested not in SPECTRAL_VARIANTS:
            ok, why = False, "showroom renders spectrally (dyes, CIE illuminants)"
        if ok:
            ok, why = _backend_usable(requested)
        if not ok:
            usable = [v for v in SPECTRAL_VARIANTS if v in compiled and _backend_usable(v)[0]]
            raise InputError(
                f"Mitsuba variant {requested!r} is not available ({why}); available: "
                f"{', '.join(usable) or '(none)'}"
            )
        return requested, ""
    reasons = []
    for variant in SPECTRAL_VARIANTS:
        if variant not in compiled:
            reasons.append(f"{variant}: not compiled")
            continue
        ok, why = _backend_usable(variant)
        if ok:
            return variant, "; ".join(reasons)
        reasons.append(f"{variant}: {why}")
    raise InputError(
        "no spectral Mitsuba variant is available ("
        + "; ".join(reasons)
        + "); reinstall mitsuba"
    )


def select_variant(requested: str | None = None) -> str:
    """Choose a spectral variant (see :func:`choose_variant`), make it Mitsuba's current one and
    register the project's plugins for it; repeated calls cost a dictionary look-up."""
    mi = import_mitsuba()
    variant = _chosen.get(requested)
    if variant is None:
        variant, why = choose_variant(requested)
        if variant == "scalar_spectral" and requested is None:
            log.warning(
                "rendering with scalar_spectral (slow, about 3x slower than LLVM): %s", why
            )
        _chosen[requested] = variant
    if mi.variant() != variant:
        mi.set_variant(variant)
    register_plugins()
    return variant


def ensure_variant(requested: str | None = None) -> str:
    """``requested`` if given; else Mitsuba's current variant where it is a spectral one (chosen
    earlier by :func:`select_variant` or by the caller); else the automatic choice."""
    if requested is None:
        current = current_variant()
        if current is not None and "spectral" in current and "polarized" not in current:
            register_plugins()
            return current
    return select_variant(requested)


def current_variant() -> str | None:
    """Mitsuba's current variant, or ``None`` where Mitsuba has not been imported or set."""
    mi = sys.modules.get("mitsuba")
    return None if mi is None else mi.variant()
