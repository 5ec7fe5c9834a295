"""A plausible reflectance for a colour: Jakob & Hanika's sigmoid model (2019) through the cached
coefficient table of :mod:`showroom.synthesis.upsampling`, with colour-science's exact fit where a
colour lies outside it.  The result is marked ``estimated``: any of the colour's metamers would do,
so renders under other illuminants are estimates too.
"""

from __future__ import annotations

import functools
import logging

import numpy as np
from numpy.typing import ArrayLike

from ..colour.cie import observer_name, whitepoint_xy
from ..colour.science import colour_science
from ..colour.spaces import XYZ_to_Lab
from ..colour.spectra import illuminant_choices
from ..colour.spectral import reflectance_to_Lab
from ..errors import InputError, validate_choice
from ..model.spectrum import VISIBLE_NM, Spectrum
from .upsampling import upsample_XYZ

__all__ = ["recover_reflectance"]

log = logging.getLogger("showroom")

# Jakob 2019 is fitted on a 1 nm grid; 5 nm keeps the smooth sigmoid to better than 1e-4.
_RECOVERY_STEP_NM = 5.0


@functools.lru_cache(maxsize=256)
def _jakob(XYZ: tuple[float, float, float], illuminant: str, observer: str):
    colour = colour_science()
    cmfs = colour.MSDS_CMFS[observer]
    ill = colour.SDS_ILLUMINANTS[illuminant]
    # The cached coefficient table, polished to the colour (the exact fit where it lies outside).
    with colour.utilities.suppress_warnings(colour_runtime_warnings=True,
                                            colour_usage_warnings=True):
        fit_wl, values, _ = upsample_XYZ(np.asarray(XYZ), cmfs, ill)
    wl = np.arange(VISIBLE_NM[0], VISIBLE_NM[1] + 0.5 * _RECOVERY_STEP_NM, _RECOVERY_STEP_NM)
    return wl, np.interp(wl, fit_wl, values[0])


def recover_reflectance(XYZ: ArrayLike, illuminant: str = "D65", observer: str | int = "10",
                        name: str = "", source: str = "", warn: bool = True) -> Spectrum:
    """A smooth reflectance with tristimulus values ``XYZ`` (white Y = 1) under ``illuminant``
    and ``observer``: Jakob & Hanika 2019 (:func:`showroom.synthesis.upsampling.upsample_XYZ`), sampled every 5 nm over
    360–830 nm, marked ``estimated`` (and, with ``warn``, a warning logged once: it is one
    metamer among many; without, the note goes to the info log)."""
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


