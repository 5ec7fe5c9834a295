"""What a showroom visitor can pick: a colour (CIELAB, hex, a dye of the library, the product's own
variants) and an illuminant (CIE and LED illuminants, or an uploaded SPD).

Every choice arrives as text from a client and is checked here against a closed syntax: a colour
never names a file (``spectrum:FILE`` and bare paths of :func:`~showroom.io.spectrum_syntax.
reflectance_spectrum` are refused), and an uploaded SPD is referred to by the identifier the
upload returned (``upload:`` and 32 hex digits), which maps to a file name the server made.
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...colour.difference import delta_E
from ...colour.encoding import srgb_encode
from ...colour.science import colour_science
from ...colour.spaces import XYZ_to_Lab, XYZ_to_linear_srgb
from ...colour.spectra import REFLECTANCE_SETS
from ...colour.spectral import reflectance_to_Lab, reflectance_to_XYZ
from ...colour.whatif import predict_colour, reflectance_operator
from ...errors import InputError
from ...io.spectrum_syntax import illuminant_spectrum, reflectance_spectrum, whatif_source
from ...io.targets import parse_target
from ...model.spectrum import Spectrum
from .processes import stop_executor

if TYPE_CHECKING:
    from concurrent.futures import Future

__all__ = [
    "COLOUR_SYNTAX",
    "ILLUMINANT_MENU",
    "ColourChoice",
    "Illuminant",
    "parse_colour",
    "canonical_colour",
    "recover_dye",
    "needs_recovery",
    "DyeRecovery",
    "resolve_illuminant",
    "dye_library",
    "illuminant_menu",
    "colour_whatif",
    "UPLOAD_ID",
]

COLOUR_SYNTAX = ("original | variant:NAME | #rrggbb | lab:L,a,b | lch:L,C,h | "
                 "colorchecker:PATCH | babelcolor:PATCH | constant:V")
# Schemes of showroom.io.spectrum_syntax.reflectance_spectrum that name no file.
_DYE_SCHEMES = ("lab", "lch", "srgb", "colorchecker", "babelcolor", "constant")
_HEX = re.compile(r"#[0-9a-fA-F]{6}")
_MAX_TEXT = 200
UPLOAD_ID = re.compile(r"upload:([0-9a-f]{32})")

# The picker's lights: name → label, with the correlated colour temperatures CIE 15:2004 (A, D,
# FL) and CIE 15:2018 (LEDs) tabulate (Ohno 2013 on colour-science's spectra agrees within 6 K).
ILLUMINANT_MENU = {
    "D65": "D65 daylight (6504 K)",
    "D50": "D50 daylight (5003 K)",
    "A": "A incandescent (2856 K)",
    "FL2": "FL2 cool-white fluorescent (4230 K)",
    "FL11": "FL11 tri-band fluorescent, TL84-like (4000 K)",
    "LED-B3": "LED-B3 phosphor-converted blue (4103 K)",
    "LED-B5": "LED-B5 phosphor-converted blue (6598 K)",
    "LED-V1": "LED-V1 violet-pumped phosphor (2724 K)",
    "LED-RGB1": "LED-RGB1 red-green-blue mix (2840 K)",
}



# --- colours -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ColourChoice:
    """A picked colour: ``kind`` ``"original"`` (the product as it is), ``"variant"`` (one of its
    own colourways / glTF variants: ``variant``) or ``"dye"`` (a reflectance ``dye`` put on the
    chosen part).  ``key`` is the canonical text (cache keys, reports)."""
    key: str
    kind: str
    variant: str | None = None
    dye: Spectrum | None = None

    def describe(self) -> dict:
        d: dict[str, object] = {"colour": self.key, "kind": self.kind}
        if self.variant is not None:
            d["variant"] = self.variant
        if self.dye is not None:
            d["dye"] = {"name": self.dye.name, "source": self.dye.source,
                        "estimated": self.dye.estimated}
        return d


@functools.lru_cache(maxsize=512)
def _dye(text: str) -> Spectrum:

    return reflectance_spectrum(text)


def recover_dye(key: str) -> Spectrum:
    """The reflectance of a canonical colour text (:attr:`ColourChoice.key`), cached; a colour
    (lab, lch, hex, srgb) is recovered by Jakob & Hanika 2019 (a tenth to half a second here):
    the call :class:`DyeRecovery` runs in its worker processes."""
    return _dye(key)


def needs_recovery(key: str) -> bool:
    """Whether the text is a colour to recover (costly), not a tabulated or flat reflectance."""
    return key.partition(":")[0] not in ("colorchecker", "babelcolor", "constant")


def canonical_colour(text: str, variants=()) -> ColourChoice:
    """A client's colour text checked and made canonical (syntax :data:`COLOUR_SYNTAX`), the
    dye not yet recovered (``dye`` None for ``"dye"`` choices): cheap, and an
    :class:`InputError` says what is wrong."""
    raw = str(text).strip()
    if len(raw) > _MAX_TEXT:
        raise InputError(f"a colour is at most {_MAX_TEXT} characters")
    low = raw.lower()
    if low in ("", "original"):
        return ColourChoice("original", "original")
    if low.startswith("variant:"):
        name = raw.partition(":")[2].strip()
        if name not in variants:
            raise InputError(f"the product has no variant {name!r}; variants: "
                             f"{', '.join(variants) or '(none)'}")
        return ColourChoice(f"variant:{name}", "variant", variant=name)
    if _HEX.fullmatch(raw):
        return ColourChoice(low, "dye")
    scheme, sep, _ = low.partition(":")
    if not sep or scheme not in _DYE_SCHEMES:
        raise InputError(f"unknown colour {raw!r}; syntax: {COLOUR_SYNTAX}")
    if scheme in ("colorchecker", "babelcolor", "constant"):
        key = re.sub(r"\s+", " ", low) if scheme != "constant" else low.replace(" ", "")
        return ColourChoice(key, "dye", dye=_dye(key))  # a table look-up: cheap
    key = low.replace(" ", "")
    target = parse_target(key)  # numbers, ranges, illuminant and observer names checked
    xyz = target.XYZ()
    if not (np.all(np.isfinite(xyz)) and np.all(xyz >= 0) and xyz[1] <= 1.0):
        raise InputError(f"colour {raw!r} is no surface colour (XYZ "
                         f"{np.round(xyz, 4).tolist()}): no reflectance has it")
    return ColourChoice(key, "dye")


def parse_colour(text: str, variants=()) -> ColourChoice:
    """A client's colour text → :class:`ColourChoice` with its dye (syntax
    :data:`COLOUR_SYNTAX`); an :class:`InputError` says what is wrong.  ``variants`` are the
    product's own."""
    from dataclasses import replace

    choice = canonical_colour(text, variants)
    if choice.kind == "dye" and choice.dye is None:
        choice = replace(choice, dye=recover_dye(choice.key))
    return choice


class DyeRecovery:
    """Colour → reflectance recoveries off the server's interpreter: ``workers`` spawned
    processes (0: in the calling thread), an LRU of ``cache`` results, identical requests in
    flight shared.  A recovery is pure Python numerics (an optimisation per colour), so in
    threads it would hold the interpreter lock against the web server and the previews."""
    def __init__(self, workers: int = 2, cache: int = 1024):
        import collections
        import threading

        self.workers = int(workers)
        self._cache: collections.OrderedDict[str, Spectrum] = collections.OrderedDict()
        self._size = int(cache)
        self._pending: dict[str, Future[Spectrum]] = {}
        self._lock = threading.Lock()
        self._pool = None

    def _executor(self):
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(self.workers,
                                             mp_context=multiprocessing.get_context("spawn"))
        return self._pool

    def _store(self, key: str, fut: Future[Spectrum]) -> None:
        with self._lock:
            self._pending.pop(key, None)
            if not fut.cancelled() and fut.exception() is None:
                self._cache[key] = fut.result()
                while len(self._cache) > self._size:
                    self._cache.popitem(last=False)

    def submit(self, key: str) -> Future[Spectrum]:
        """A ``concurrent.futures.Future`` of the reflectance of ``key``."""
        from concurrent.futures import Future
        from concurrent.futures.process import BrokenProcessPool

        with self._lock:
            hit = self._cache.get(key)
            if hit is not None:
                self._cache.move_to_end(key)
                done: Future[Spectrum] = Future()
                done.set_result(hit)
                return done
            if key in self._pending:
                return self._pending[key]
            fut: Future[Spectrum]
            if self.workers <= 0:
                fut = Future()
                try:
                    fut.set_result(recover_dye(key))
                except Exception as exc:  # noqa: BLE001 - handed to the caller
                    fut.set_exception(exc)
            else:
                try:
                    fut = self._executor().submit(recover_dye, key)
                except BrokenProcessPool:  # a worker died: a new pool for this and later ones
                    self._pool = None
                    fut = self._executor().submit(recover_dye, key)
            self._pending[key] = fut
        fut.add_done_callback(functools.partial(self._store, key))
        return fut

    async def complete(self, choice: ColourChoice) -> ColourChoice:
        """``choice`` with its dye (awaitable; recovered in a worker where needed)."""
        import asyncio
        from dataclasses import replace

        if choice.kind != "dye" or choice.dye is not None:
            return choice
        return replace(choice, dye=await asyncio.wrap_future(self.submit(choice.key)))

    def close(self, grace_s: float = 1.0) -> None:
        """End the recovery processes (a busy one too) within about ``grace_s``."""
        pool, self._pool = self._pool, None
        stop_executor(pool, grace_s)


# --- illuminants ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Illuminant:
    """A resolved light: ``key`` as the client gives it (``"D65"``, ``"upload:…"``), ``label``
    for people, ``spectrum`` normalised (:func:`~showroom.colour.spectra.normalise_emitter`)."""
    key: str
    label: str
    spectrum: Spectrum

    def describe(self) -> dict:
        return {"key": self.key, "label": self.label, "source": self.spectrum.source}


@functools.lru_cache(maxsize=64)
def _named_illuminant(name: str) -> Spectrum:

    return illuminant_spectrum(name)


def _upload_meta(spd_dir: Path, hexid: str) -> dict:
    try:
        return json.loads((spd_dir / f"{hexid}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def resolve_illuminant(text: str, spd_dir: Path | None = None) -> Illuminant:
    """A client's illuminant text → :class:`Illuminant`: a name of colour-science's
    ``SDS_ILLUMINANTS`` (case-insensitive) or ``upload:ID`` of an uploaded SPD in ``spd_dir``."""
    raw = str(text).strip()
    if len(raw) > _MAX_TEXT:
        raise InputError(f"an illuminant is at most {_MAX_TEXT} characters")
    m = UPLOAD_ID.fullmatch(raw.lower())
    if m:
        path = None if spd_dir is None else Path(spd_dir) / f"{m.group(1)}.csv"
        if path is None or not path.is_file():
            raise InputError(f"no uploaded SPD {raw!r}; upload one first")
        return _uploaded(str(path), m.group(1), path.stat().st_mtime_ns)
    by_lower = {n.lower(): n for n in colour_science().SDS_ILLUMINANTS}
    name = by_lower.get(raw.lower())
    if name is None:
        raise InputError(f"unknown illuminant {raw!r}; choose one of: "
                         f"{', '.join(ILLUMINANT_MENU)} (or any CIE name colour-science "
                         "tabulates), or upload an SPD")
    return Illuminant(name, ILLUMINANT_MENU.get(name, name), _named_illuminant(name))


@functools.lru_cache(maxsize=64)
def _uploaded(path: str, hexid: str, _mtime_ns: int) -> Illuminant:

    meta = _upload_meta(Path(path).parent, hexid)
    spec = illuminant_spectrum(path)
    label = f"uploaded SPD: {meta.get('name') or hexid[:8]}"
    return Illuminant(f"upload:{hexid}", label,
                      Spectrum(spec.wavelengths, spec.values, label, f"upload:{hexid}"))


def illuminant_menu(spd_dir: Path | None = None) -> list[dict]:
    """The picker's lights: the menu, then uploaded SPDs (newest first)."""
    out = [{"key": k, "label": v, "uploaded": False} for k, v in ILLUMINANT_MENU.items()]
    if spd_dir is not None and Path(spd_dir).is_dir():
        files = sorted(Path(spd_dir).glob("*.csv"), key=lambda p: -p.stat().st_mtime_ns)
        for p in files:
            if re.fullmatch(r"[0-9a-f]{32}", p.stem):
                meta = _upload_meta(p.parent, p.stem)
                out.append({"key": f"upload:{p.stem}",
                            "label": f"uploaded SPD: {meta.get('name') or p.stem[:8]}",
                            "uploaded": True})
    return out


# --- the what-if beside the light switcher ------------------------------------------------------


def colour_whatif(choice: ColourChoice, light: Illuminant) -> dict:
    """What the light switcher says beside a light (docs/whatif.md): the picked colour's most
    likely CIELAB under ``light`` from its coordinates alone and the CIEDE2000 radius that holds
    a real fabric of that colour with 95 % probability
    (:func:`showroom.colour.whatif.predict_colour`); where the dye is a tabulated reflectance,
    also its own colour there.  The product's own colours (its texture, its variants) have no
    one colour to predict from: ``available`` False and why."""
    out: dict = {"colour": choice.key, "illuminant": light.key, "available": False}
    if choice.kind != "dye":
        out["note"] = ("the product's own colour is a texture, not one colour: no what-if; "
                       "pick a colour or a dye")
        return out
    source, observer = "D65", "10"  # a colour as the picker gives it: D65, 10° (ISO 105-J01)
    xyz, r = whatif_source(choice.key, source, observer)
    target = light.key if light.key in colour_science().SDS_ILLUMINANTS else \
        light.spectrum.to_sd()
    p = predict_colour(xyz, source, target, observer)
    radius = float(p.radius)
    out.update(available=True, source=source, observer=p.observer,
               Lab=[round(float(v), 2) for v in p.lab], radius_dE00=round(radius, 2))
    if light.key == source:
        out["text"] = f"under {light.key}: the colour as given"
    else:
        out["text"] = f"under {light.key}: likely within ±{radius:.1f} ΔE00"
    if r is not None:  # the tabulated reflectance's own colour under the light
        A2 = reflectance_operator(target, observer)
        white = A2.sum(axis=1)
        lab = XYZ_to_Lab(A2 @ r, white[:2] / white.sum())
        out["reflectance_Lab"] = [round(float(v), 2) for v in lab]
        out["reflectance_dE00"] = round(float(delta_E(lab, p.lab, "CIE 2000")), 2)
    return out


# --- the dye library -----------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def dye_library() -> list[dict]:
    """The ColorChecker's 24 reflectances (Ohta's tabulation, as colour-science ships them):
    ``id`` (a colour text for :func:`parse_colour`), ``name``, ``hex`` (sRGB under D65, CIE 1931
    2°, IEC 61966-2-1, clipped), ``Lab`` (D65, CIE 1964 10°: the textile default) and the
    spectrum (``wavelengths`` nm, ``values``)."""
    table = colour_science().SDS_COLOURCHECKERS[REFLECTANCE_SETS["colorchecker"]]
    out = []
    for name, sd in table.items():
        rgb = srgb_encode(np.clip(XYZ_to_linear_srgb(reflectance_to_XYZ(sd, "D65", 2)), 0, 1))
        out.append({
            "id": f"colorchecker:{name.lower()}",
            "name": name,
            "hex": "#" + "".join(f"{int(round(v * 255)):02x}" for v in rgb),
            "Lab": [round(float(v), 2) for v in reflectance_to_Lab(sd, "D65", 10)],
            "wavelengths": [float(w) for w in sd.wavelengths],
            "values": [round(float(v), 5) for v in sd.values],
        })
    return out
