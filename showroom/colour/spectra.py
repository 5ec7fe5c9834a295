"""Named spectra and the computations on a sampled spectrum that the scene, the renderers and the
catalogue share: reflectance sets of colour-science, CIE illuminants by name normalised as
lights, a light's luminance-weighted mean, a reflectance's tristimulus values.

A light's spectrum is normalised to a luminance-weighted mean of 1, ``∫S ȳ dλ / ∫ȳ dλ = 1``
(CIE 1931 2° ȳ; the 1 nm sum of :func:`showroom.colour.spectral.luminance_weight`), so lights of
the same intensity under different illuminants are equally bright.  The text forms a scene file
writes (dyes, SPD files): :mod:`showroom.io.spectrum_syntax`.
"""

from __future__ import annotations

import re

import numpy as np

from ..errors import InputError, validate_choice
from ..model.spectrum import Spectrum
from .cie import OBSERVER_2
from .science import colour_science
from .spectral import luminance_weight, reflectance_to_XYZ

__all__ = [
    "REFLECTANCE_SETS",
    "reflectance_names",
    "named_reflectance",
    "illuminant_choices",
    "cie_illuminant",
    "luminance_weighted_mean",
    "normalise_emitter",
    "spectrum_XYZ",
]

# Named reflectance sets of colour-science (ISO 17321-1 chart, two tabulations).
REFLECTANCE_SETS = {
    "colorchecker": "ColorChecker N Ohta",
    "babelcolor": "BabelColor Average",
}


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


def illuminant_choices() -> list[str]:
    """Names of the CIE and other illuminants colour-science tabulates."""
    return list(colour_science().SDS_ILLUMINANTS)


def luminance_weighted_mean(spectrum: Spectrum) -> float:
    """``∫S ȳ dλ / ∫ȳ dλ`` over 360–830 nm (CIE 1931 2° ȳ, the 1 nm sum of
    :func:`showroom.colour.spectral.luminance_weight`; S interpolated linearly and held at its end
    values outside its samples, as the renderer extends it)."""
    return luminance_weight(spectrum, OBSERVER_2, "sum")


def normalise_emitter(spectrum: Spectrum) -> Spectrum:
    """The spectrum scaled to a luminance-weighted mean of 1 (lights of equal intensity under
    different illuminants are then equally bright)."""
    m = luminance_weighted_mean(spectrum)
    if not m > 0:
        raise InputError(f"illuminant {spectrum.name!r} has no power in the visible range")
    return Spectrum(spectrum.wavelengths, spectrum.values / m, spectrum.name, spectrum.source,
                    spectrum.estimated)


def cie_illuminant(name: str) -> Spectrum | None:
    """The normalised spectrum of a colour-science illuminant by name (case-insensitive, a
    leading ``"CIE "`` allowed), trimmed to 360–830 nm; None where there is no such name."""
    colour = colour_science()
    raw = str(name).strip()
    by_lower = {n.lower(): n for n in colour.SDS_ILLUMINANTS}
    found = by_lower.get(raw.lower())
    if found is None and raw.lower().startswith("cie "):
        found = by_lower.get(raw[4:].strip().lower())
    if found is None:
        return None
    sd = colour.SDS_ILLUMINANTS[found]
    return normalise_emitter(Spectrum.from_sd(sd, name=found, source=f"illuminant:{found}"))


def spectrum_XYZ(reflectance: Spectrum, illuminant: str = "D65",
                 observer: str | int = "10") -> np.ndarray:
    """Tristimulus values ``(3,)`` (white Y = 1) of a reflectance under a CIE illuminant."""
    return reflectance_to_XYZ(reflectance.to_sd(), illuminant, observer)
