"""Spectra for scenes: dye reflectances by name, from files, or recovered from colours, and
illuminant spectra by CIE name or from SPD files, normalised for use as lights.

Dyes (:func:`reflectance_spectrum`), as a scene file writes them:

* ``colorchecker:red`` — a patch of the ColorChecker as tabulated by Ohta (``colour.
  SDS_COLOURCHECKERS['ColorChecker N Ohta']``; names such as ``red``, ``blue sky``,
  ``neutral 5 (.70 D)``, matched ignoring case, ``-``/``_`` for spaces, and the density note);
  ``babelcolor:red`` — the BabelColor average of the same chart;
* ``constant:0.5`` — a flat (neutral) reflectance;
* ``lab:L,a,b[,ILL[,OBS]]``, ``lch:…``, ``#rrggbb``, ``srgb:r,g,b`` — a colour
  (:func:`showroom.io.targets.parse_target`; textile default D65 and the 10° observer) recovered
  to a smooth reflectance by Jakob & Hanika's sigmoid model (2019; a cached coefficient table,
  :mod:`showroom.synthesis.upsampling`, with colour-science's exact fit outside it): ``estimated`` is set and a warning logged, since any of the colour's metamers
  would do;
* ``spectrum:FILE`` or a bare ``FILE`` (CSV, CGATS; ``FILE#NAME`` or ``FILE#3`` picks a sample of a
  CGATS file) — a measured reflectance (:mod:`showroom.io.spectra`).

Illuminants (:func:`illuminant_spectrum`): any name of ``colour.SDS_ILLUMINANTS`` (A, D50, D65,
FL1–FL12, LED-B1…LED-V2, …; case-insensitive) or an SPD file, trimmed to 360–830 nm and
normalised by :func:`normalise_emitter` to a luminance-weighted mean of 1.
"""

from __future__ import annotations

import functools
import logging
import re
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, validate_choice
from .model import VISIBLE_NM, Spectrum
from ..colour.science import colour_science

__all__ = [
    "REFLECTANCE_SETS",
    "DYE_SYNTAX",
    "reflectance_spectrum",
    "named_reflectance",
    "reflectance_names",
    "recover_reflectance",
    "inline_spectrum",
    "illuminant_spectrum",
    "illuminant_choices",
    "normalise_emitter",
    "luminance_weighted_mean",
    "spectrum_XYZ",
]

log = logging.getLogger("showroom")

# Named reflectance sets of colour-science (ISO 17321-1 chart, two tabulations).
REFLECTANCE_SETS = {
    "colorchecker": "ColorChecker N Ohta",
    "babelcolor": "BabelColor Average",
}
DYE_SYNTAX = (
    "colorchecker:NAME | babelcolor:NAME | constant:V | lab:L,a,b[,ILL[,OBS]] | lch:L,C,h | "
    "#rrggbb | srgb:r,g,b | spectrum:FILE[#SAMPLE] | FILE[#SAMPLE] | "
    "{ wavelengths = [...], values = [...] }"
)
# Jakob 2019 is fitted on a 1 nm grid; 5 nm keeps the smooth sigmoid to better than 1e-4.
_RECOVERY_STEP_NM = 5.0
_SPECTRUM_SUFFIXES = {".csv", ".txt", ".cgats", ".cgt", ".it8", ".spd", ".tsv", ".dat"}



def _key(name: str) -> str:
    """Patch names compared ignoring case, '-'/'_' for spaces and a density note '(.70 D)'."""
    s = re.sub(r"\(.*?\)", "", str(name)).lower().replace("-", " ").replace("_", " ")
    return " ".join(s.split())


def reflectance_names(set_name: str = "colorchecker") -> list[str]:
    """The patch names of a named set."""
    table = colour_science().SDS_COLOURCHECKERS[REFLECTANCE_SETS[set_name]]
    return list(table)


def named_reflectance(set_name: str, patch: str) -> Spectrum:
    """A patch of a named set: ``named_reflectance("colorchecker", "red")``."""
    set_name = validate_choice(set_name, REFLECTANCE_SETS, "reflectance set")
    table = colour_science().SDS_COLOURCHECKERS[REFLECTANCE_SETS[set_name]]
    by_key = {_key(n): n for n in table}
    name = by_key.get(_key(patch))
    if name is None:
        raise InputError(f"{set_name} has no patch {patch!r}; patches: {', '.join(table)}")
    return Spectrum.from_sd(table[name], name=name, source=f"{set_name}:{name}")


@functools.lru_cache(maxsize=256)
def _jakob(XYZ: tuple[float, float, float], illuminant: str, observer: str):
    colour = colour_science()
    cmfs = colour.MSDS_CMFS[observer]
    ill = colour.SDS_ILLUMINANTS[illuminant]
    # The cached coefficient table, polished to the colour (the exact fit where it lies outside).
    from ..synthesis.upsampling import upsample_XYZ

    with colour.utilities.suppress_warnings(colour_runtime_warnings=True,
                                            colour_usage_warnings=True):
        fit_wl, values, _ = upsample_XYZ(np.asarray(XYZ), cmfs, ill)
    wl = np.arange(VISIBLE_NM[0], VISIBLE_NM[1] + 0.5 * _RECOVERY_STEP_NM, _RECOVERY_STEP_NM)
    return wl, np.interp(wl, fit_wl, values[0])


def recover_reflectance(XYZ: ArrayLike, illuminant: str = "D65", observer: str | int = "10",
                        name: str = "", source: str = "", warn: bool = True) -> Spectrum:
    """A smooth reflectance with tristimulus values ``XYZ`` (white Y = 1) under ``illuminant``
    and ``observer``: Jakob & Hanika 2019 (:func:`.upsampling.upsample_XYZ`), sampled every 5 nm over
    360–830 nm, marked ``estimated`` (and, with ``warn``, a warning logged once: it is one
    metamer among many; without, the note goes to the info log)."""
    from ..colour.cie import observer_name, whitepoint_xy
    from ..colour.spectral import reflectance_to_Lab
    from ..colour.spaces import XYZ_to_Lab

    colour = colour_science()
    obs = observer_name(observer)
    illuminant = validate_choice(illuminant, illuminant_choices(), "illuminant")
    xyz = np.asarray(XYZ, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(xyz)) or np.any(xyz < 0) or xyz[1] > 1.0:
        raise InputError(f"colour {source or name}: XYZ {xyz.round(4).tolist()} is not a "
                         "reflecting surface colour (need 0 <= Y <= 1)")
    wl, values = _jakob(tuple(float(v) for v in xyz), illuminant, obs)
    spec = Spectrum(wl, values, name=name or source, source=source or "XYZ", estimated=True)
    # How near the recovery came (out-of-gamut colours cannot be reached by a reflectance).
    lab_target = XYZ_to_Lab(xyz, whitepoint_xy(illuminant, obs))
    lab_got = reflectance_to_Lab(spec.to_sd(), illuminant, obs)
    de = float(colour.delta_E(lab_target, lab_got, method="CIE 2000"))
    if de > 0.5:
        log.warning("%s: the recovered reflectance misses the colour by ΔE00 %.2f (a colour "
                    "outside what a reflecting surface can show)", source or name, de)
    _note_estimated(source or name, warn)
    return spec


@functools.lru_cache(maxsize=1024)
def _note_estimated(what: str, warn: bool) -> None:  # once per colour and process
    (log.warning if warn else log.info)(
        "%s: reflectance recovered from a colour (Jakob 2019): a plausible spectrum, not a "
        "measurement; renders under other illuminants are estimates", what)


def inline_spectrum(wavelengths: ArrayLike, values: ArrayLike, name: str = "inline",
                    source: str = "inline", estimated: bool = False) -> Spectrum:
    """A spectrum given as two lists (a scene file's ``{ wavelengths = …, values = … }``)."""
    try:
        wl = np.asarray(wavelengths, dtype=np.float64)
        v = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError("wavelengths and values must be lists of numbers") from None
    if wl.ndim != 1 or v.ndim != 1:
        raise InputError("wavelengths and values must be flat lists of numbers")
    return Spectrum(wl, v, name=name, source=source, estimated=estimated)


def _file_spectrum(text: str, base_dir) -> Spectrum:
    from ..io.spectra import read_spectra

    file_part, _, sample = text.partition("#")
    path = Path(file_part)
    if base_dir is not None and not path.is_absolute():
        path = Path(base_dir) / path
    spectra = read_spectra(path)
    if sample:
        if sample.isdigit():
            k = int(sample) - 1
            if not 0 <= k < len(spectra):
                raise InputError(f"has {len(spectra)} spectra; sample {sample} asked for", path)
        else:
            names = [n for n, _ in spectra]
            if sample not in names:
                raise InputError(f"has no sample {sample!r}; samples: {', '.join(names)}", path)
            k = names.index(sample)
    else:
        k = 0
    name, sd = spectra[k]
    return Spectrum.from_sd(sd, name=name, source=f"file:{text}")


def _looks_like_file(text: str) -> bool:
    file_part = text.partition("#")[0]
    return ("/" in file_part or "\\" in file_part
            or Path(file_part).suffix.lower() in _SPECTRUM_SUFFIXES)


def reflectance_spectrum(text: str, base_dir: str | Path | None = None) -> Spectrum:
    """A dye reflectance from its text form (module docstring); relative files resolve against
    ``base_dir`` (the scene file's folder)."""
    from ..colour.cie import OBSERVER_2
    from ..io.targets import parse_target

    raw = str(text).strip()
    scheme, sep, body = raw.partition(":")
    low = scheme.lower()
    if sep and low in REFLECTANCE_SETS:
        return named_reflectance(low, body.strip())
    if sep and low == "constant":
        try:
            v = float(body)
        except ValueError:
            raise InputError(f"dye {raw!r}: constant takes one number in 0-1") from None
        if not 0 <= v <= 1:
            raise InputError(f"dye {raw!r}: a constant reflectance lies in 0-1")
        return Spectrum.constant(v, name=f"constant {v:g}", source=raw)
    if sep and low == "spectrum":
        return _file_spectrum(body.strip(), base_dir)
    if raw.startswith("#") or (sep and low in ("lab", "lch", "srgb")):
        target = parse_target(raw)
        if target.srgb_given is not None:  # sRGB: D65 and the 2° observer (IEC 61966-2-1)
            return recover_reflectance(target.XYZ(), "D65", OBSERVER_2, name=raw, source=raw)
        return recover_reflectance(target.XYZ(), target.illuminant, target.observer,
                                   name=raw, source=raw)
    if _looks_like_file(raw):
        return _file_spectrum(raw, base_dir)
    raise InputError(f"unknown dye {raw!r}; syntax: {DYE_SYNTAX}")


# --- illuminants ---------------------------------------------------------------------------------


def illuminant_choices() -> list[str]:
    """Names of the CIE and other illuminants colour-science tabulates."""
    return list(colour_science().SDS_ILLUMINANTS)


def luminance_weighted_mean(spectrum: Spectrum) -> float:
    """``∫S ȳ dλ / ∫ȳ dλ`` over 360–830 nm (CIE 1931 2° ȳ, the 1 nm sum of
    :func:`showroom.colour.spectral.luminance_weight`; S interpolated linearly and held at its end
    values outside its samples, as the renderer extends it)."""
    from ..colour.cie import OBSERVER_2
    from ..colour.spectral import luminance_weight

    return luminance_weight(spectrum, OBSERVER_2, "sum")


def normalise_emitter(spectrum: Spectrum) -> Spectrum:
    """The spectrum scaled to a luminance-weighted mean of 1 (lights of equal intensity under
    different illuminants are then equally bright)."""
    m = luminance_weighted_mean(spectrum)
    if not m > 0:
        raise InputError(f"illuminant {spectrum.name!r} has no power in the visible range")
    return Spectrum(spectrum.wavelengths, spectrum.values / m, spectrum.name, spectrum.source,
                    spectrum.estimated)


def illuminant_spectrum(text: str, base_dir: str | Path | None = None) -> Spectrum:
    """A light's relative spectral power from a CIE name or an SPD file, normalised
    (:func:`normalise_emitter`)."""
    colour = colour_science()
    raw = str(text).strip()
    by_lower = {n.lower(): n for n in colour.SDS_ILLUMINANTS}
    name = by_lower.get(raw.lower())
    if name is None and raw.lower().startswith("cie "):
        name = by_lower.get(raw[4:].strip().lower())
    if name is not None:
        sd = colour.SDS_ILLUMINANTS[name]
        return normalise_emitter(Spectrum.from_sd(sd, name=name, source=f"illuminant:{name}"))
    if raw.lower().startswith("spectrum:"):
        raw = raw.partition(":")[2].strip()
    if _looks_like_file(raw):
        spec = _file_spectrum(raw, base_dir)
        return normalise_emitter(Spectrum(spec.wavelengths, spec.values, spec.name,
                                          f"file:{raw}"))
    raise InputError(
        f"unknown illuminant {text!r}; choose one of: {', '.join(illuminant_choices())}, "
        "or an SPD file (CSV/CGATS)"
    )


def spectrum_XYZ(reflectance: Spectrum, illuminant: str = "D65",
                 observer: str | int = "10") -> np.ndarray:
    """Tristimulus values ``(3,)`` (white Y = 1) of a reflectance under a CIE illuminant."""
    from ..colour.spectral import reflectance_to_XYZ

    return reflectance_to_XYZ(reflectance.to_sd(), illuminant, observer)
