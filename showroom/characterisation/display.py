"""Display characterisation: the gain-offset-gamma model (CRT) and a LUT + matrix model (LCD).

Both models have the same two stages (Berns 1996; CIE 122-1996):

1. a per-channel transfer curve from drive value ``d`` (0 … 2^N − 1) to a radiometric scalar
   ``L`` in [0, 1]; GOG (Berns, Motta & Gorzynski 1993; Berns 1996 eq. 3)::

       L = (gain·d/(2^N − 1) + offset)^γ   where the base is positive, else 0

   or, for displays whose curve is not a power law (LCDs: Day, Taplin & Berns 2004), a monotone
   1-D look-up table per channel (piecewise-cubic Hermite interpolation of the measured ramp,
   Fritsch & Carlson 1980, scipy's ``PchipInterpolator``);
2. additive mixing of the primaries (CIE 122-1996 eq. 1)::

       XYZ = M·L + XYZ_black,   M's columns = each primary's full-drive XYZ minus the black.

Scalars are measured as ``L = M⁻¹(XYZ − XYZ_black)`` on single-channel ramps (the other channels
at 0), so ``L(0) = 0`` and ``L(2^N − 1) = 1`` by construction.  The GOG parameters are therefore
the *normalised* ones, ``gain + offset = 1`` (Berns 1996 §2): a pair that does not sum to one only
rescales the column of ``M``.  With the black subtracted, ``offset ≤ 0`` (``gain ≥ 1``).

The inverse (XYZ → drive) inverts ``M`` and then each monotone curve; scalars outside [0, 1]
are out of the display's gamut: they are clipped and flagged.

Additivity failure.  A CRT's guns share one high-voltage supply, and many LCDs one backlight
driver: a bright patch loads it and everything on the screen dims a little, so a mixture is
darker than the sum of its primaries (Berns 1996 §2.3, "channel interdependence").  Where the
measurements hold a grey ramp (R = G = B at :data:`GREY_RAMP_LEVELS` or more levels below full
drive) the profile models it by a load term::

    XYZ = (M_u·L)·(1 − a·L) + XYZ_black,   M_u = M / (1 − a)  (column by column)

``a`` (one coefficient per channel) is the share of the light lost per unit scalar of that
channel, ``M_u`` the primaries unloaded (``M``'s columns stay the measured full-drive primaries,
which carry their own load), and ``L`` the unloaded curves: a single-channel ramp then measures
``m = L(1 − a_c L)/(1 − a_c)``, which is inverted before the LUT is built.  The GOG parameters and
``a`` are fitted together by least squares on CIELAB differences (relative to the measured white)
of every training patch, black, ramps and greys: the space the errors are judged in, not the
scalars, whose least squares favour the bright end.  Without a grey ramp ``a = 0`` (plain
additivity) and the note says whether the white patch shows a failure.  The inverse solves the
quadratic in the load exactly.

Colour differences of a profile are CIEDE2000 in CIELAB relative to the display's own white
(the model's XYZ at full drive on all channels), as CIE 122-1996 reports them.

This module reads the measurements and fits; the model itself (curves, profile, its file) is
:mod:`showroom.characterisation.display_profile`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..colour.difference import delta_E
from ..colour.science import colour_science
from ..colour.spaces import paired_colours
from ..errors import InputError
from ..io.profiles import numeric_columns, read_table

# The model (curves, profile, its file) lives in display_profile; its names stay importable here.
from .display_profile import (
    CHANNELS,
    GAMUT_TOLERANCE,  # noqa: F401  (re-exported)
    LOADING_BOUNDS,
    DisplayProfile,
    GOGCurve,
    LUTCurve,
    forward_model,
    pool_adjacent_violators,
    validate_model,
)

__all__ = [
    "MIN_RAMP_LEVELS",
    "MONOTONIC_TOLERANCE",
    "DisplayMeasurements",
    "PatchSets",
    "read_display_measurements",
    "infer_bit_depth",
    "classify_patches",
    "GREY_RAMP_LEVELS",
    "fit_display",
    "evaluate_display",
    "HoldOut",
    "characterise_display",
]

# Ramp levels a channel needs strictly between black and full drive, after any hold-out: the GOG
# curve has two free parameters, and three levels leave one degree of freedom to check it.
MIN_RAMP_LEVELS = 3
# A ramp whose scalar falls by more than this (a fraction of full scale) as the drive rises is
# not monotonic: instrument noise at the dark end is ~0.1 % of full scale, a wrong file far more.
MONOTONIC_TOLERANCE = 0.01
# Greys (R = G = B, more than one channel driven) strictly between black and full drive that make
# a grey ramp: the patches the load term is fitted on (fewer greys are held out as mixtures).
GREY_RAMP_LEVELS = 3
# A white patch off the sum of its primaries by more than this (relative Y) is an additivity
# failure worth a note where no grey ramp lets the fit model it.
ADDITIVITY_NOTE = 0.005
# --- measurements ----------------------------------------------------------------------------


@dataclass(frozen=True)
class DisplayMeasurements:
    """Drive values ``(N, 3)`` and measured XYZ ``(N, 3)`` read from a file."""
    drive: np.ndarray
    xyz: np.ndarray
    path: str = ""
    notes: tuple[str, ...] = ()


def read_display_measurements(path: str | Path, bit_depth: int | None = None
                              ) -> DisplayMeasurements:
    """A measurement file: CSV with columns R,G,B,X,Y,Z (drive values 0–2^N−1, XYZ in any unit,
    e.g. cd/m²) or a CGATS export with RGB_R, RGB_G, RGB_B, XYZ_X, XYZ_Y, XYZ_Z.

    ArgyllCMS ``.ti3`` files (first line ``CTI3``) hold the drive values in percent; they are read
    as such and rescaled to code values of ``bit_depth`` (default 8; a note says so).
    """
    table = read_table(path)
    what = "a display measurement file needs drive values R,G,B and tristimulus values X,Y,Z"
    drive = numeric_columns(table, ("R", "G", "B"), what=what)
    xyz = numeric_columns(table, ("X", "Y", "Z"), what=what)
    notes = []
    if table.kind == "cgats" and table.first_line.upper().startswith("CTI3"):
        if drive.max() <= 100.0 + 1e-9:
            top = 2 ** int(bit_depth or 8) - 1
            drive = drive / 100.0 * top
            notes.append(f"drive values read as percent (ArgyllCMS .ti3) and rescaled to 0-{top}")
    return DisplayMeasurements(drive, xyz, str(path), tuple(notes))


def _check_arrays(drive, xyz, path=None) -> tuple[np.ndarray, np.ndarray]:
    d, x = paired_colours(drive, xyz, ("drive values", "XYZ"), ("patch", "patches"), path)
    if np.any(d < 0):
        raise InputError("drive values must not be negative", path)
    return d, x


def infer_bit_depth(drive: ArrayLike, bit_depth: int | None = None,
                    path: str | Path | None = None) -> int:
    """The bit depth ``N``: as given (checked), else from the full-drive value ``2^N − 1``."""
    top = float(np.max(drive)) if np.size(drive) else 0.0
    if bit_depth is not None:
        n = int(bit_depth)
        if not 1 <= n <= 16:
            raise InputError(f"bit depth must be 1-16, not {bit_depth}", path)
        if top > 2**n - 1 + 1e-9:
            raise InputError(f"drive value {top:g} exceeds {2**n - 1} ({n}-bit)", path)
        return n
    n = max(1, int(np.ceil(np.log2(top + 1.0)))) if top > 0 else 0
    if n == 0 or n > 16 or abs(top - (2**n - 1)) > 1e-9:
        raise InputError(f"cannot infer the bit depth: the largest drive value is {top:g}, not "
                         "2^N - 1 (255, 1023, ...); measure full drive or give --bit-depth", path)
    return n


@dataclass(frozen=True)
class PatchSets:
    """Indices of the measurement rows by role.

    ``black``: drive (0, 0, 0); ``ramps[c]``: only channel ``c`` driven; ``full[c]``: channel
    ``c`` at full drive (a subset of ``ramps[c]``); ``greys``: a grey ramp (R = G = B at
    :data:`GREY_RAMP_LEVELS` or more levels below full drive, with the white), fitted for the
    load term; ``mixtures``: everything else with more than one channel driven (never fitted,
    used to check additivity).
    """
    black: np.ndarray
    ramps: tuple[np.ndarray, np.ndarray, np.ndarray]
    full: tuple[np.ndarray, np.ndarray, np.ndarray]
    mixtures: np.ndarray
    greys: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))

    def intermediate(self, c: int) -> np.ndarray:
        """Ramp rows of channel ``c`` strictly between black and full drive."""
        return np.setdiff1d(self.ramps[c], self.full[c])


def classify_patches(drive: ArrayLike, bit_depth: int) -> PatchSets:
    """The measured patches sorted: black, each channel's ramp and full drive, the mixtures and
    (where there are enough) the grey ramp the load term is fitted on."""
    d = np.asarray(drive, dtype=np.float64)
    top = 2**bit_depth - 1
    on = d > 0
    black = np.flatnonzero(~on.any(axis=1))
    single = on.sum(axis=1) == 1
    r, g, b = (np.flatnonzero(single & on[:, c]) for c in range(3))
    ramps = (r, g, b)
    full_r, full_g, full_b = (x[np.abs(d[x, c] - top) < 1e-9] for c, x in enumerate(ramps))
    full = (full_r, full_g, full_b)
    mixtures = np.flatnonzero(on.sum(axis=1) > 1)
    grey = mixtures[np.ptp(d[mixtures], axis=1) == 0] if mixtures.size else mixtures
    below = np.unique(d[grey, 0][d[grey, 0] < top - 1e-9])
    if below.size >= GREY_RAMP_LEVELS:
        return PatchSets(black, ramps, full, np.setdiff1d(mixtures, grey), grey)
    return PatchSets(black, ramps, full, mixtures)


# --- fitting ----------------------------------------------------------------------------------


def _ramp_levels(drive_c: np.ndarray, scalar_c: np.ndarray):
    """Unique drive levels (ascending) with the mean scalar and the count of each."""
    levels, inv, counts = np.unique(drive_c, return_inverse=True, return_counts=True)
    means = np.bincount(inv, weights=scalar_c) / counts
    return levels, means, counts


def _check_monotonic(levels, means, channel: str, path=None) -> None:
    running = np.maximum.accumulate(means)
    drop = running - means
    k = int(np.argmax(drop))
    if drop[k] > MONOTONIC_TOLERANCE:
        j = int(np.argmax(means[:k + 1]))
        raise InputError(
            f"channel {channel} ramp is not monotonic: drive {levels[k]:g} gives "
            f"{means[k]:.4f} of full scale but drive {levels[j]:g} gave {means[j]:.4f} "
            f"(a fall of {100 * drop[k]:.1f} %, over the {100 * MONOTONIC_TOLERANCE:g} % "
            "allowed for noise)", path)


def _fit_gog_channel(x: np.ndarray, scalar: np.ndarray, channel: str, path=None) -> GOGCurve:
    """Least squares on the normalised scalars (Berns 1996 §2.1): free ``gain`` and ``γ``,
    ``offset = 1 − gain``."""
    from scipy.optimize import least_squares

    def residual(p):
        return GOGCurve(p[0], 1.0 - p[0], p[1])(x) - scalar

    # A start from the power law through the ramp's mid-tones: log L = γ log x.
    mid = (scalar > 0.02) & (scalar < 0.98) & (x > 0)
    g0 = 2.2
    if mid.sum() >= 2:
        g0 = float(np.clip(np.polyfit(np.log(x[mid]), np.log(scalar[mid]), 1)[0], 0.5, 5.0))
    best = None
    for start in ((1.0, g0), (1.1, g0 * 1.1), (1.3, g0 * 1.3)):
        r = least_squares(residual, start, bounds=([1.0, 0.1], [20.0, 10.0]), x_scale="jac",
                          xtol=1e-12, ftol=1e-12, gtol=1e-12)
        if r.success and (best is None or r.cost < best.cost):
            best = r
    if best is None:
        raise InputError(f"the GOG fit of channel {channel} did not converge", path)
    gain, gamma = (float(v) for v in best.x)
    return GOGCurve(gain, 1.0 - gain, gamma)


def _lut_channel(levels_x, means, counts) -> LUTCurve:
    """Nodes: black (0, 0), the measured levels made non-decreasing by isotonic regression (the
    noise the monotonicity check allows), full drive (1, 1)."""
    x = np.concatenate([[0.0], levels_x, [1.0]])
    y = np.concatenate([[0.0], means, [1.0]])
    w = np.concatenate([[1e9], counts.astype(np.float64), [1e9]])  # the end points are exact
    keep = np.concatenate([[True], np.diff(x) > 0])
    x, y, w = x[keep], y[keep], w[keep]
    return LUTCurve(x, np.clip(pool_adjacent_violators(y, w), 0.0, 1.0))


def _unload(m, a):
    """Unloaded scalar ``L`` of a single-channel ramp's measured ``m = L(1 − aL)/(1 − a)``."""
    m = np.asarray(m, dtype=np.float64)
    if abs(a) < 1e-12:
        return m
    disc = np.clip(1.0 - 4.0 * a * m * (1.0 - a), 0.0, None)
    return (1.0 - np.sqrt(disc)) / (2.0 * a)


def _lab_residual_fn(x_fit, white):
    colour = colour_science()
    white_xy = white[:2] / white.sum()
    target = colour.XYZ_to_Lab(x_fit / white[1], white_xy)

    def res(xyz_pred):
        return (colour.XYZ_to_Lab(xyz_pred / white[1], white_xy) - target).ravel()

    return res


@dataclass(frozen=True)
class _Primaries:
    """The linear part of the additive model (CIE 122-1996): full drive ``top``, the primaries'
    ``matrix`` (columns: each channel's XYZ above black), ``black`` and the ``white`` errors are
    judged against."""
    top: int
    matrix: np.ndarray
    black: np.ndarray
    white: np.ndarray


def _fit_in_lab(model, d_fit, x_fit, primaries: _Primaries, curves, ramp_data, fit_load):
    """Refine the curves (GOG) and fit the load ``a`` (where ``fit_load``) by least squares on
    CIELAB differences of the training patches; returns ``(curves, a)``."""
    from scipy.optimize import least_squares

    matrix, black = primaries.matrix, primaries.black
    res_lab = _lab_residual_fn(x_fit, primaries.white)
    xs = d_fit / primaries.top

    def luts(a):
        out = []
        for c, (lv, mn, cnt) in enumerate(ramp_data):
            out.append(_lut_channel(lv, np.clip(_unload(mn, a[c]), 0.0, 1.0), cnt))
        return out

    def predict(curve_list, a):
        L = np.stack([curve_list[c](xs[:, c]) for c in range(3)], axis=-1)
        return forward_model(L, matrix / (1.0 - a), a, black)

    lo, hi = LOADING_BOUNDS
    if model == "gog":
        p0 = np.concatenate([[c.gain for c in curves], [c.gamma for c in curves], np.zeros(3)])
        n_free = 9 if fit_load else 6

        def unpack(p):
            a = p[6:9] if fit_load else np.zeros(3)
            return [GOGCurve(p[c], 1.0 - p[c], p[3 + c]) for c in range(3)], a

        def residual(p):
            full = np.concatenate([p, np.zeros(9 - n_free)])
            cl, a = unpack(full)
            return res_lab(predict(cl, a))

        lb = [1.0] * 3 + [0.1] * 3 + [lo] * 3
        ub = [20.0] * 3 + [10.0] * 3 + [hi] * 3
        r = least_squares(residual, p0[:n_free], bounds=(lb[:n_free], ub[:n_free]),
                          x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12)
        full = np.concatenate([r.x, np.zeros(9 - n_free)])
        cl, a = unpack(full)
        return tuple(cl), a
    if not fit_load:
        return tuple(curves), np.zeros(3)

    def residual_lut(a):
        return res_lab(predict(luts(a), a))

    r = least_squares(residual_lut, np.zeros(3), bounds=([lo] * 3, [hi] * 3), x_scale="jac",
                      diff_step=1e-6, xtol=1e-12, ftol=1e-12)
    return tuple(luts(r.x)), r.x


def fit_display(drive: ArrayLike, xyz: ArrayLike, model: str = "gog",
                bit_depth: int | None = None, *, train: ArrayLike | None = None,
                source: str = "", path: str | Path | None = None) -> DisplayProfile:
    """Fit a display model to measurements ``drive`` ``(N, 3)`` → ``xyz`` ``(N, 3)``.

    The protocol of CIE 122-1996: black (0, 0, 0), single-channel ramps up to full drive; mixtures
    are never fitted.  ``train`` (boolean ``(N,)``) limits the ramp levels used (held-out patches
    are ``False``); black and full drive are always used.  Raises :class:`InputError` for missing
    black or full-drive patches, too few ramp levels, a ramp that is not monotonic, NaN.
    """
    model = validate_model(model)
    d, x = _check_arrays(drive, xyz, path)
    n = infer_bit_depth(d, bit_depth, path)
    top = 2**n - 1
    sets = classify_patches(d, n)
    if sets.black.size == 0:
        raise InputError("no black patch (drive 0,0,0): it is needed for XYZ_black", path)
    missing = [ch for ch, f in zip(CHANNELS, sets.full) if f.size == 0]
    if missing:
        raise InputError(f"no full-drive patch ({top}) for channel(s) {', '.join(missing)}: the "
                         "primaries' XYZ define the matrix", path)
    use = np.ones(len(d), dtype=bool) if train is None else np.asarray(train, dtype=bool)
    black = x[sets.black].mean(axis=0)
    matrix = np.stack([x[sets.full[c]].mean(axis=0) - black for c in range(3)], axis=1)
    if np.linalg.cond(matrix) > 1e8 or np.any(matrix[1] <= 0):
        raise InputError("the full-drive patches do not give three independent primaries with "
                         "positive luminance above black", path)
    scalars = (x - black) @ np.linalg.inv(matrix).T
    curves, crosstalk = _channel_curves(model, d, scalars, sets, use, top,
                                        held=train is not None, path=path)
    fit_notes = []
    if crosstalk > 0.02:
        fit_notes.append(f"single-channel ramps drive the other channels' scalars up to "
                         f"{crosstalk:.3f}: the primaries' chromaticity is not constant, which "
                         "both models assume")
    greys = sets.greys[use[sets.greys]]
    fit_load = np.unique(d[greys, 0][d[greys, 0] < top - 1e-9]).size >= GREY_RAMP_LEVELS
    train_rows = np.concatenate([sets.black, *sets.full,
                                 *[sets.intermediate(c)[use[sets.intermediate(c)]]
                                   for c in range(3)], greys if fit_load else []]).astype(int)
    # The white the fit judges errors against: the measured one where a white patch exists.
    white_rows = np.flatnonzero(np.all(np.abs(d - top) < 1e-9, axis=1))
    white = x[white_rows].mean(axis=0) if white_rows.size else matrix.sum(axis=1) + black
    primaries = _Primaries(top, matrix, black, white)
    ramp_data = []
    for c in range(3):
        fit_rows = sets.intermediate(c)[use[sets.intermediate(c)]]
        lv, mn, cnt = _ramp_levels(d[fit_rows, c], scalars[fit_rows, c])
        ramp_data.append((lv / top, mn, cnt))
    curves, loading = _fit_in_lab(model, d[train_rows], x[train_rows], primaries, curves,
                                  ramp_data, fit_load)
    fit_notes += _additivity_notes(primaries, loading, greys.size if fit_load else None,
                                   measured_white=bool(white_rows.size))
    profile = DisplayProfile(model=model, bit_depth=n, matrix=matrix, black=black,
                             curves=tuple(curves), source=source, notes=tuple(fit_notes),
                             loading=loading)
    errors = {"training": evaluate_display(profile, d[train_rows], x[train_rows]),
              "ramp_crosstalk": crosstalk}
    return replace(profile, errors=errors)


def _channel_curves(model, d, scalars, sets: PatchSets, use, top, *, held: bool, path):
    """Each channel's first curve from its single-channel ramp (the training rows ``use``) and
    the largest scalar a ramp drives in the other channels (the crosstalk)."""
    curves: list[GOGCurve | LUTCurve] = []
    crosstalk = 0.0
    for c, ch in enumerate(CHANNELS):
        ramp = sets.intermediate(c)
        if ramp.size:
            others = [k for k in range(3) if k != c]
            crosstalk = max(crosstalk, float(np.abs(scalars[np.ix_(ramp, np.array(others))]).max()))
        levels, means, _ = _ramp_levels(d[ramp, c], scalars[ramp, c])
        _check_monotonic(np.concatenate([[0.0], levels, [top]]),
                         np.concatenate([[0.0], means, [1.0]]), ch, path)
        fit_rows = ramp[use[ramp]]
        n_levels = np.unique(d[fit_rows, c]).size
        if n_levels < MIN_RAMP_LEVELS:
            after = " after the hold-out" if held else ""
            raise InputError(f"too few patches: channel {ch} has {n_levels} ramp level(s) between "
                             f"black and full drive{after}; at least {MIN_RAMP_LEVELS} are needed",
                             path)
        if model == "gog":
            xs = np.concatenate([[0.0], d[fit_rows, c] / top, [1.0]])
            curves.append(_fit_gog_channel(xs, np.concatenate([[0.0], scalars[fit_rows, c],
                                                               [1.0]]), ch, path))
        else:
            lv, mn, cnt = _ramp_levels(d[fit_rows, c], scalars[fit_rows, c])
            curves.append(_lut_channel(lv / top, mn, cnt))
    return curves, crosstalk


def _additivity_notes(primaries: _Primaries, loading, greys: int | None, *,
                      measured_white: bool) -> list[str]:
    """What the fit says about additivity: the load fitted from ``greys`` grey-ramp patches
    (``None``: no load fitted), else how far a measured white is from the primaries' sum."""
    white, black, matrix = primaries.white, primaries.black, primaries.matrix
    gap = 1.0 - (white[1] - black[1]) / matrix[1].sum()
    if greys is not None:
        return [f"additivity failure modelled from the grey ramp ({greys} patches): the channels "
                f"load each other (a = {np.round(loading, 4).tolist()}); the measured white is "
                f"{100 * gap:.2f} % darker than the sum of its primaries"]
    if measured_white and abs(gap) > ADDITIVITY_NOTE:
        return [f"the white patch is {100 * abs(gap):.2f} % {'darker' if gap > 0 else 'brighter'}"
                " than the sum of its primaries: the channels are not additive; measure a grey "
                "ramp (R = G = B, at least "
                f"{GREY_RAMP_LEVELS} levels) so that the fit can model the interaction"]
    return []


def evaluate_display(profile: DisplayProfile, drive: ArrayLike, xyz: ArrayLike) -> dict:
    """CIEDE2000 between measured and predicted XYZ in CIELAB relative to the display's white:
    ``{"patches", "mean", "median", "max"}`` (empty patches give ``{"patches": 0}``)."""
    d = np.asarray(drive, dtype=np.float64).reshape(-1, 3)
    x = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if len(d) == 0:
        return {"patches": 0}
    dE = delta_E(profile.XYZ_to_Lab(x), profile.XYZ_to_Lab(profile.forward(d)), "CIE 2000")
    return {"patches": int(len(d)), "mean": float(dE.mean()), "median": float(np.median(dE)),
            "max": float(dE.max())}


def _holdout_mask(d, sets: PatchSets, fraction: float, seed: int):
    """Training mask: ``fraction`` of each channel's intermediate ramp levels held out at random
    (seeded), keeping at least :data:`MIN_RAMP_LEVELS`; mixtures are always held out."""
    rng = np.random.default_rng(seed)
    train = np.ones(len(d), dtype=bool)
    train[sets.mixtures] = False
    capped = []
    for c, ch in enumerate(CHANNELS):
        ramp = sets.intermediate(c)
        levels = np.unique(d[ramp, c])
        k = int(round(fraction * levels.size))
        k_max = max(0, levels.size - MIN_RAMP_LEVELS)
        if k > k_max:
            capped.append(ch)
            k = k_max
        out = rng.choice(levels, size=k, replace=False) if k else np.empty(0)
        train[ramp[np.isin(d[ramp, c], out)]] = False
    return train, capped


@dataclass(frozen=True)
class HoldOut:
    """Which patches :func:`characterise_display` keeps out of the fit to measure it: every
    mixture and ``fraction`` (0 ≤ f < 1) of each channel's ramp levels, chosen at random with
    ``seed``; or, with ``data`` (a pair of drive and XYZ arrays, e.g. a second measurement file,
    read from ``path``), that whole set, the first file then being fitted entirely."""
    fraction: float = 0.25
    seed: int = 0
    data: tuple[ArrayLike, ArrayLike] | None = None
    path: str | Path | None = None


def characterise_display(drive: ArrayLike, xyz: ArrayLike, model: str = "gog",
                         bit_depth: int | None = None, *, holdout: HoldOut = HoldOut(),
                         source: str = "", path: str | Path | None = None) -> DisplayProfile:
    """Fit a display model and measure its errors on patches held out of the fit (``holdout``,
    a :class:`HoldOut`).  ``errors["held_out"]`` holds the ΔE00 statistics, split into
    ``ramps`` and ``mixtures``.
    """
    holdout_data, holdout_path, seed = holdout.data, holdout.path, holdout.seed
    fraction = holdout.fraction
    d, x = _check_arrays(drive, xyz, path)
    if not (0.0 <= float(fraction) < 1.0):
        raise InputError(f"--holdout must be a fraction in [0, 1), not {fraction}")
    n = infer_bit_depth(d, bit_depth, path)
    sets = classify_patches(d, n)
    notes = []
    if holdout_data is not None:
        train = np.ones(len(d), dtype=bool)
        train[sets.mixtures] = False
        hd, hx = _check_arrays(*holdout_data, holdout_path)
        if hd.max() > 2**n - 1 + 1e-9:
            raise InputError(f"held-out drive values reach {hd.max():g}, beyond the fitted "
                             f"{n}-bit range 0-{2**n - 1}", holdout_path)
        profile = fit_display(d, x, model, n, train=train, source=source, path=path)
        hsets = classify_patches(hd, n)
        hd_ramps = np.setdiff1d(np.arange(len(hd)), hsets.mixtures)
        groups = {"ramps": (hd[hd_ramps], hx[hd_ramps]),
                  "mixtures": (hd[hsets.mixtures], hx[hsets.mixtures])}
        held = (hd, hx)
        how = "a separate measurement file"
    else:
        train, capped = _holdout_mask(d, sets, float(fraction), seed)
        if capped:
            notes.append(f"hold-out reduced for channel(s) {', '.join(capped)} to keep "
                         f"{MIN_RAMP_LEVELS} ramp levels in the fit")
        profile = fit_display(d, x, model, n, train=train, source=source, path=path)
        out_ramps = np.flatnonzero(~train & ~np.isin(np.arange(len(d)), sets.mixtures))
        groups = {"ramps": (d[out_ramps], x[out_ramps]),
                  "mixtures": (d[sets.mixtures], x[sets.mixtures])}
        held = (d[~train], x[~train])
        how = (f"{100 * float(fraction):g} % of the ramp levels (seed {seed}) and all mixtures")
    held_out = evaluate_display(profile, *held)
    held_out["selection"] = how
    for key, (gd, gx) in groups.items():
        held_out[key] = evaluate_display(profile, gd, gx)
    if held_out["patches"] == 0:
        notes.append("no patches held out: give mixtures, --holdout > 0 or --holdout-file to "
                     "measure the model's error on patches it was not fitted to")
    errors = dict(profile.errors)
    errors["held_out"] = held_out
    return replace(profile, errors=errors, notes=profile.notes + tuple(notes))
