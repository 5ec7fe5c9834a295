"""The text forms of spectra that scene files, catalogues and requests write: a dye reflectance by
name, from a file or recovered from a colour, and an illuminant by CIE name or from an SPD file,
normalised for use as a light.

Dyes (:func:`reflectance_spectrum`), as a scene file writes them:

* ``colorchecker:red`` — a patch of the ColorChecker as tabulated by Ohta (``colour.
  SDS_COLOURCHECKERS['ColorChecker N Ohta']``; names such as ``red``, ``blue sky``,
  ``neutral 5 (.70 D)``, matched ignoring case, ``-``/``_`` for spaces, and the density note);
  ``babelcolor:red`` — the BabelColor average of the same chart;
* ``constant:0.5`` — a flat (neutral) reflectance;
* ``lab:L,a,b[,ILL[,OBS]]``, ``lch:…``, ``#rrggbb``, ``srgb:r,g,b`` — a colour
  (:func:`showroom.io.targets.parse_target`; textile default D65 and the 10° observer) recovered
  to a smooth reflectance by Jakob & Hanika's sigmoid model (2019; a cached coefficient table,
  :mod:`showroom.synthesis.reflectance`): ``estimated`` is set and a warning logged, since any
  of the colour's metamers would do;
* ``spectrum:FILE`` or a bare ``FILE`` (CSV, CGATS; ``FILE#NAME`` or ``FILE#3`` picks a sample of a
  CGATS file) — a measured reflectance (:mod:`showroom.io.spectra`).

Illuminants (:func:`illuminant_spectrum`): any name of ``colour.SDS_ILLUMINANTS`` (A, D50, D65,
FL1–FL12, LED-B1…LED-V2, …; case-insensitive) or an SPD file, trimmed to 360–830 nm and
normalised by :func:`showroom.colour.spectra.normalise_emitter` to a luminance-weighted mean of 1;
:func:`scene_under` lights a whole scene so.  Files are read through :mod:`showroom.io.spectra`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..colour.cie import OBSERVER_2
from ..colour.spaces import Lab_to_XYZ
from ..colour.spectra import (
    REFLECTANCE_SETS,
    cie_illuminant,
    illuminant_choices,
    named_reflectance,
    normalise_emitter,
)
from ..colour.whatif import WAVELENGTHS, reflectance_operator
from ..errors import InputError
from ..model.scene import Scene
from ..model.spectrum import Spectrum
from ..synthesis.reflectance import recover_reflectance
from .spectra import read_spectra
from .targets import parse_target

__all__ = ["DYE_SYNTAX", "reflectance_spectrum", "whatif_source", "inline_spectrum", "illuminant_spectrum",
           "scene_under"]

DYE_SYNTAX = (
    "colorchecker:NAME | babelcolor:NAME | constant:V | lab:L,a,b[,ILL[,OBS]] | lch:L,C,h | "
    "#rrggbb | srgb:r,g,b | spectrum:FILE[#SAMPLE] | FILE[#SAMPLE] | "
    "{ wavelengths = [...], values = [...] }"
)
_SPECTRUM_SUFFIXES = {".csv", ".txt", ".cgats", ".cgt", ".it8", ".spd", ".tsv", ".dat"}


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


def whatif_source(text: str, source: object = "D65", observer: str | int = "10",
                  base_dir: str | Path | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """A dye text as the illuminant what-if takes it (docs/whatif.md): its XYZ under ``source``
    for ``observer`` (white Y = 1), and its reflectance on the what-if's grid where the text
    names one (a tabulated or measured spectrum), else None.  A colour (``lab:``, ``lch:``,
    ``#rrggbb``, ``srgb:``) is its coordinates alone, CIELAB read against the source light's
    white: nothing is recovered."""
    raw = str(text).strip()
    scheme, sep, _ = raw.partition(":")
    A1 = reflectance_operator(source, observer)
    if raw.lower() == "mean":
        raise InputError(f"{raw!r}: give a colour (lab:, lch:, #rrggbb, srgb:) or a dye")
    if raw.startswith("#") or (sep and scheme.lower() in ("lab", "lch", "srgb", "srgb255")):
        target = parse_target(raw)
        if target.srgb_given is not None or target.Lab is None:
            return np.asarray(target.XYZ(), dtype=np.float64), None
        white = A1.sum(axis=1)
        return np.asarray(Lab_to_XYZ(target.Lab, white[:2] / white.sum())), None
    sd = reflectance_spectrum(raw, base_dir)
    r = np.interp(WAVELENGTHS, sd.wavelengths, sd.values)
    return A1 @ r, r


# --- illuminants ---------------------------------------------------------------------------------


def illuminant_spectrum(text: str, base_dir: str | Path | None = None) -> Spectrum:
    """A light's relative spectral power from a CIE name or an SPD file, normalised
    (:func:`normalise_emitter`)."""
    raw = str(text).strip()
    named = cie_illuminant(raw)
    if named is not None:
        return named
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


def scene_under(scene: Scene, illuminant: str | Spectrum, base_dir=None) -> Scene:
    """``scene`` with every light's spectrum replaced by ``illuminant`` (a CIE name, an SPD file,
    relative to ``base_dir`` or else the scene file's folder, or a :class:`Spectrum`, normalised
    here), intensities kept: the illuminant what-if."""
    if isinstance(illuminant, Spectrum):
        return scene.with_illuminant(normalise_emitter(illuminant), illuminant.name)
    base = base_dir if base_dir is not None else (
        scene.path.parent if scene.path is not None else None)
    return scene.with_illuminant(illuminant_spectrum(str(illuminant), base), str(illuminant))
