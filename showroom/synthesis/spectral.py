"""Device responses of spectra under CIE illuminants: the spectral side of equation (6.12).

A device's linear response to a surface is ``V_n = k ∫ S(λ) R(λ) s_n(λ) dλ`` (6.1), with ``S`` the
illuminant, ``R`` the reflectance and ``s_n`` the device's sensitivities.  Devices:

* ``xyz`` (alias ``xyz10``): CIE XYZ with the CIE 1964 10° observer, the textile default
  (ISO 105-J01); ``xyz2``: the CIE 1931 2° observer;
* ``srgb``: linear sRGB, i.e. XYZ (2°) through the IEC 61966-2-1 XYZ→RGB matrix with no white
  adaptation: what a camera with a fixed (D65) white balance records, and the space of the image
  pipeline;
* a camera of ``colour.MSDS_CAMERA_SENSITIVITIES`` (``Nikon 5100 (NPL)``, ``Sigma SDMerill (NPL)``;
  names match case-insensitively).

Scale: the tabulated CIE spectra carry relative power only, so illuminants are compared at equal
illuminance: under every illuminant the perfect white gives the device's luminance signal
(Y, or G for a camera) = 1, and ``k`` is exactly colour-science's (``sd_to_XYZ(...) / 100``).
A change of illuminant colour then shows in ``T_L`` (the white under A is not the white under D65);
a change of level is a scalar the caller multiplies in.

All integration is colour-science's ``sd_to_XYZ`` (ASTM E308-15 where the data allow), so the
numbers here are colour-science's.
"""

from __future__ import annotations

import csv
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..colour.cie import OBSERVER_2, OBSERVER_10, observer_name
from ..colour.science import colour_science, range_warnings_quiet
from ..colour.spaces import srgb_matrices
from ..errors import InputError
from ..io.spectra import read_spectrum
from .upsampling import upsample_XYZ

if TYPE_CHECKING:  # colour-science is imported when first used (~0.5 s)
    from colour import MultiSpectralDistributions

__all__ = [
    "DEVICE_ALIASES",
    "TRAINING_SETS",
    "RECOVERY_METHODS",
    "Device",
    "device_names",
    "get_device",
    "illuminant_names",
    "resolve_illuminant",
    "device_responses",
    "illuminant_response",
    "training_spectra",
    "training_pairs",
    "read_training_csv",
    "responses_to_XYZ",
    "reilluminate_reflectance",
    "recover_reflectance",
    "predict_by_recovery",
]

DEVICE_ALIASES = {"xyz": "xyz10", "xyz10": "xyz10", "xyz2": "xyz2", "srgb": "srgb"}
# Training sets of reflectances tabulated by colour-science.
TRAINING_SETS = {
    # X-Rite ColorChecker Classic, N. Ohta's measurements (the chapter's 24 patches).
    "colorchecker": "ColorChecker N Ohta",
    # The 99 colour evaluation samples of CIE 224:2017 (colour fidelity index).
    "cie2017": "CIE 224:2017 99 colour evaluation samples",
}
RECOVERY_METHODS = ("Jakob 2019", "Otsu 2018", "Mallett 2019")


# --- devices -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Device:
    """A device: its sensitivities, and the matrix after them (``srgb``: XYZ → linear sRGB).

    ``kind`` is ``"xyz"``, ``"rgb"`` (linear sRGB) or ``"camera"``; ``observer`` is the CIE
    observer behind an ``xyz`` or ``rgb`` device, ``None`` for a camera.
    """

    name: str
    kind: str
    observer: str | None
    sensitivities: MultiSpectralDistributions
    matrix: np.ndarray | None = None

    @property
    def channels(self) -> tuple[str, str, str]:
        return ("X", "Y", "Z") if self.kind == "xyz" else ("R", "G", "B")


def device_names() -> list[str]:
    """The device names :func:`get_device` accepts."""
    return ["xyz", "xyz2", "srgb", *colour_science().MSDS_CAMERA_SENSITIVITIES]


@functools.lru_cache(maxsize=16)
def _device(key: str) -> Device:
    colour = colour_science()
    if key == "xyz10":
        return Device("xyz", "xyz", OBSERVER_10, colour.MSDS_CMFS[OBSERVER_10])
    if key == "xyz2":
        return Device("xyz2", "xyz", OBSERVER_2, colour.MSDS_CMFS[OBSERVER_2])
    if key == "srgb":
        m = srgb_matrices()[1]  # the exact inverse of the primaries' matrix, as colorimetry
        m.setflags(write=False)
        return Device("srgb", "rgb", OBSERVER_2, colour.MSDS_CMFS[OBSERVER_2], m)
    cams = colour.MSDS_CAMERA_SENSITIVITIES
    return Device(key, "camera", None, cams[key])


def get_device(name) -> Device:
    """A :class:`Device` by name (``xyz``, ``xyz2``, ``srgb`` or a camera), or the device given."""
    if isinstance(name, Device):
        return name
    text = str(name).strip()
    key = DEVICE_ALIASES.get(text.lower())
    if key is None:
        cams = {c.lower(): c for c in colour_science().MSDS_CAMERA_SENSITIVITIES}
        key = cams.get(text.lower())
    if key is None:
        raise InputError(f"unknown device {text!r}; choose one of: {', '.join(device_names())}")
    return _device(key)


# --- illuminants -------------------------------------------------------------------------------


def illuminant_names() -> list[str]:
    """The CIE illuminants colour-science tabulates (A, D50, D65, FL1–FL12, LED-*, …)."""
    return list(colour_science().SDS_ILLUMINANTS)


def resolve_illuminant(illuminant) -> tuple[str, object]:
    """``(name, SpectralDistribution)`` of a CIE illuminant name (any case) or an SPD file.

    A file is CSV ``wavelength,power`` (or CGATS) read as :mod:`showroom.io.spectra` reads
    reflectances; only the shape of the power matters (see the module note on scale).
    """
    colour = colour_science()
    if hasattr(illuminant, "wavelengths") and hasattr(illuminant, "values"):
        return str(getattr(illuminant, "name", "illuminant")), illuminant
    text = str(illuminant).strip()
    table = colour.SDS_ILLUMINANTS  # a case-insensitive mapping: return its own spelling
    key = {k.lower(): k for k in table}.get(text.lower())
    if key is not None:
        return key, table[key]
    path = Path(text)
    if path.suffix.lower() in (".csv", ".txt", ".cgats", ".cxf", ".ti3") or path.exists():
        sd = read_spectrum(path)
        if not np.any(sd.values > 0):
            raise InputError("illuminant spectrum has no power", path)
        return str(path), sd
    raise InputError(
        f"unknown illuminant {text!r}; choose one of: {', '.join(illuminant_names())}, "
        "or give a CSV file of wavelength,power"
    )


# --- responses ---------------------------------------------------------------------------------


def _as_sd_list(sds):
    colour = colour_science()
    if isinstance(sds, colour.MultiSpectralDistributions):
        return colour.colorimetry.sds_and_msds_to_sds(sds), False
    if isinstance(sds, colour.SpectralDistribution):
        return [sds], True
    items = list(sds)
    if not all(isinstance(s, colour.SpectralDistribution) for s in items):
        raise TypeError("sds must be SpectralDistribution(s) or a MultiSpectralDistributions!")
    return items, False


def _responses(sd_list, ill_sd, device: Device) -> np.ndarray:
    colour = colour_science()
    with range_warnings_quiet():
        v = np.array(
            [colour.sd_to_XYZ(s, device.sensitivities, ill_sd) for s in sd_list], dtype=np.float64
        ).reshape(-1, 3) / 100.0  # colour-science's k: the white's Y (G) = 100
    return v @ device.matrix.T if device.matrix is not None else v


def device_responses(sds, illuminant="D65", device="xyz") -> np.ndarray:
    """Linear responses of reflectances under an illuminant (6.1): ``(N, 3)``, or ``(3,)`` for one.

    ``sds`` is a ``SpectralDistribution``, a sequence of them or a ``MultiSpectralDistributions``;
    the perfect white gives Y (G) = 1 under every illuminant (equal illuminance; module note).
    """
    sd_list, single = _as_sd_list(sds)
    _, ill = resolve_illuminant(illuminant)
    v = _responses(sd_list, ill, get_device(device))
    return v[0] if single else v


def illuminant_response(illuminant="D65", device="xyz") -> np.ndarray:
    """The illuminant's own colour seen by the device: the perfect white's response ``(3,)``.

    This is ``V_S`` of (6.10) for a neutral interface reflection; its ratio between two
    illuminants re-illuminates a highlight.
    """
    dev = get_device(device)
    white = colour_science().sd_ones(dev.sensitivities.shape)
    return device_responses(white, illuminant, dev)


@functools.lru_cache(maxsize=4)
def _training_sds(name: str) -> tuple:
    colour = colour_science()
    if name == "colorchecker":
        return tuple(colour.SDS_COLOURCHECKERS[TRAINING_SETS[name]].values())
    from colour.quality.cfi2017 import load_TCS_CIE2017

    msds = load_TCS_CIE2017(colour.SpectralShape(380, 780, 5))
    return tuple(colour.colorimetry.sds_and_msds_to_sds(msds))


def training_spectra(name: str) -> list:
    """The reflectances of a named training set (:data:`TRAINING_SETS`)."""
    key = str(name).strip().lower()
    if key not in TRAINING_SETS:
        raise InputError(
            f"unknown training set {name!r}; choose one of: {', '.join(TRAINING_SETS)}, "
            "or a CSV of pairs (columns R,G,B,R2,G2,B2 or X,Y,Z,X2,Y2,Z2)"
        )
    return list(_training_sds(key))


@functools.lru_cache(maxsize=64)
def _training_responses(name: str, illuminant: str, device: str) -> np.ndarray:
    v = device_responses(list(_training_sds(name)), illuminant, device)
    v.setflags(write=False)
    return v


def training_pairs(name_or_path, source="D65", target="A", device="xyz"):
    """``(V, V2)``, both ``(N, 3)``: responses of training colours under ``source`` and ``target``.

    ``name_or_path`` is a training set (``colorchecker``, 24; ``cie2017``, 99) computed from its
    reflectances, or a CSV file of measured pairs (:func:`read_training_csv`; ``source`` and
    ``target`` then only label it).
    """
    key = str(name_or_path).strip().lower()
    if key in TRAINING_SETS:
        dev = get_device(device)
        src, tgt = resolve_illuminant(source)[0], resolve_illuminant(target)[0]
        if src in colour_science().SDS_ILLUMINANTS and tgt in colour_science().SDS_ILLUMINANTS:
            return (np.array(_training_responses(key, src, dev.name)),
                    np.array(_training_responses(key, tgt, dev.name)))
        sds = training_spectra(key)
        return device_responses(sds, source, dev), device_responses(sds, target, dev)
    path = Path(str(name_or_path))
    if path.suffix.lower() == ".csv" or path.exists():
        return read_training_csv(path, device)
    training_spectra(key)  # raises the error listing the choices
    raise AssertionError("unreachable")


_CSV_COLUMNS = {"rgb": ("R", "G", "B", "R2", "G2", "B2"), "xyz": ("X", "Y", "Z", "X2", "Y2", "Z2")}


def read_training_csv(path, device="srgb"):
    """Measured pairs from a CSV file: ``(V, V2)`` under the source and the target illuminant.

    A header row names the columns ``R,G,B,R2,G2,B2`` (linear RGB of an ``srgb`` or camera
    device) or ``X,Y,Z,X2,Y2,Z2`` (an ``xyz`` device), in any order and any case; other columns
    (a patch name) are ignored.  Values are linear with the white at 1 under the source (values
    above 1.5 anywhere are read as percent, 0–100).  Lines starting with ``#`` are comments.
    """
    path = Path(path)
    dev = get_device(device)
    want = "xyz" if dev.kind == "xyz" else "rgb"
    if not path.is_file():
        raise InputError("no such training file", path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    except UnicodeDecodeError:
        raise InputError("not a text CSV file of training pairs", path) from None
    if not rows:
        raise InputError("empty training file", path)
    header = [c.strip().upper() for c in rows[0]]
    other = "rgb" if want == "xyz" else "xyz"
    if all(c in header for c in _CSV_COLUMNS[other]) and not all(
        c in header for c in _CSV_COLUMNS[want]
    ):
        hint = "--device srgb or a camera" if other == "rgb" else "--device xyz or xyz2"
        raise InputError(
            f"columns {','.join(_CSV_COLUMNS[other])} do not fit device {dev.name}; use {hint}",
            path,
        )
    missing = [c for c in _CSV_COLUMNS[want] if c not in header]
    if missing:
        raise InputError(
            f"header lacks column(s) {','.join(missing)}; expected {','.join(_CSV_COLUMNS[want])} "
            f"for device {dev.name}",
            path,
        )
    idx = [header.index(c) for c in _CSV_COLUMNS[want]]
    data = []
    for line_no, row in enumerate(rows[1:], start=2):
        try:
            data.append([float(row[i]) for i in idx])
        except (ValueError, IndexError):
            raise InputError(f"row {line_no}: expected six numbers", path) from None
    if not data:
        raise InputError("no training pairs after the header", path)
    arr = np.array(data, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise InputError("training pairs contain NaN or infinite values", path)
    if np.abs(arr).max() > 1.5:
        arr = arr / 100.0
    return arr[:, :3], arr[:, 3:]


# --- CIELAB of responses -----------------------------------------------------------------------


@functools.lru_cache(maxsize=32)
def _camera_to_XYZ(device: str, illuminant: str) -> np.ndarray:
    # A 3×3 camera characterisation (least squares, ColorChecker under the illuminant, XYZ 10°),
    # the same for prediction and truth, so a ΔE measures the transform, weighted as an eye would.
    cam = training_pairs("colorchecker", illuminant, illuminant, device)[0]
    xyz = training_pairs("colorchecker", illuminant, illuminant, "xyz")[0]
    m = np.linalg.lstsq(cam, xyz, rcond=None)[0].T
    m.setflags(write=False)
    return m


def responses_to_XYZ(v, device="xyz", illuminant="D65"):
    """``(xyz, white_xyz)``: device responses ``(..., 3)`` as XYZ, and the illuminant's white.

    ``xyz``: the values themselves; ``srgb``: the IEC 61966-2-1 RGB→XYZ matrix (2°); a camera:
    a 3×3 characterisation fitted on the ColorChecker under ``illuminant`` (XYZ 10°).
    """
    dev = get_device(device)
    v = np.asarray(v, dtype=np.float64)
    white = illuminant_response(illuminant, dev)
    if dev.kind == "xyz":
        return v.copy(), white
    if dev.kind == "rgb":
        m = np.linalg.inv(dev.matrix)
    else:
        name = resolve_illuminant(illuminant)[0]
        if name not in colour_science().SDS_ILLUMINANTS:
            raise InputError(f"a camera is evaluated under a CIE illuminant, not {name!r}")
        m = _camera_to_XYZ(dev.name, name)
    return v @ m.T, m @ white


# --- the spectral route ------------------------------------------------------------------------


def reilluminate_reflectance(sd, source="D65", target="A", device="srgb"):
    """Exact responses ``(V_source, V_target)`` of a known reflectance under two illuminants.

    Each is ``(3,)`` for one spectrum, ``(N, 3)`` for several.  The ratio ``V_target/V_source``
    per channel re-illuminates a body colour of that reflectance exactly (6.1).
    """
    dev = get_device(device)
    return device_responses(sd, source, dev), device_responses(sd, target, dev)


def _recovery_method(method: str) -> str:
    lower = {m.lower().replace(" ", ""): m for m in RECOVERY_METHODS}
    key = lower.get(str(method).lower().replace(" ", "").replace("-", ""))
    if key is None:
        raise InputError(
            f"unknown reflectance recovery method {method!r}; choose one of: "
            f"{', '.join(RECOVERY_METHODS)}"
        )
    return key


def _recover_XYZ(xyz, ill_sd, cmfs, method: str):
    return _recover_many(np.reshape(xyz, (1, 3)), ill_sd, cmfs, method)[0]


def _recover_many(xyz, ill_sd, cmfs, method: str) -> list:
    colour = colour_science()
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    with range_warnings_quiet():
        if method == "Jakob 2019":
            # The cached coefficient table polished to each colour, all at once; colour-science's
            # exact fit where a colour lies outside it (showroom.synthesis.upsampling).
            wl, values, _ = upsample_XYZ(xyz, cmfs, ill_sd)
            return [colour.SpectralDistribution(v, wl) for v in values]
        if method == "Mallett 2019":  # works in sRGB: D65, 2°, reflectances within its gamut
            return [colour.XYZ_to_sd(x, method=method) for x in xyz]
        return [colour.XYZ_to_sd(x, method=method, cmfs=cmfs, illuminant=ill_sd) for x in xyz]


def recover_reflectance(value, illuminant="D65", observer=10, method="Jakob 2019", space="Lab"):
    """A reflectance that has the given colour: ``(SpectralDistribution, warning)``.

    ``value`` is CIELAB (``space="Lab"``, relative to ``illuminant`` and ``observer``) or XYZ
    (``space="XYZ"``, the white at Y = 1).  Methods: Jakob & Hanika 2019 (smooth sigmoid spectra),
    Otsu et al. 2018 (a clustered PCA basis), Mallett & Yuksel 2019 (sRGB primaries' spectra).
    The warning says the spectrum is a guess (any metamer fits) and how far it misses the colour
    where it does (colours beyond the object-colour solid or, for Mallett, the sRGB gamut).
    """
    colour = colour_science()
    method = _recovery_method(method)
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(
            f"a colour to recover a reflectance from is three finite numbers, not {value!r}")
    obs = observer_name(observer)
    if obs not in (OBSERVER_2, OBSERVER_10):
        raise InputError(f"recovery takes the 2° or 10° observer, not {observer!r}")
    xyz_dev = get_device("xyz10" if obs == OBSERVER_10 else "xyz2")
    name, ill = resolve_illuminant(illuminant)
    white = illuminant_response(ill, xyz_dev)
    space_key = str(space).strip().lower()
    if space_key == "lab":
        if not 0 <= v[0] <= 100:
            raise InputError(f"L* must lie in 0-100, not {v[0]:g}")
        xyz = colour.Lab_to_XYZ(v, colour.XYZ_to_xy(white))
    elif space_key == "xyz":
        xyz = v
    else:
        raise InputError(f"space must be 'Lab' or 'XYZ', not {space!r}")
    if xyz[1] <= 0 or xyz[1] > 1.0 + 1e-6:
        raise InputError(
            f"a reflectance has 0 < Y <= 1; Y = {xyz[1]:.4g} cannot be a surface colour")
    sd = _recover_XYZ(xyz, ill, xyz_dev.sensitivities, method)
    sd.name = f"{method} recovery of XYZ {np.round(xyz, 4).tolist()} under {name}"
    back = device_responses(sd, ill, xyz_dev)
    wxy = colour.XYZ_to_xy(white)
    miss = float(colour.delta_E(colour.XYZ_to_Lab(back, wxy), colour.XYZ_to_Lab(xyz, wxy),
                                method="CIE 2000"))
    warning = (
        f"the reflectance was recovered from a colour by {method} and is a guess: every metamer "
        f"of that colour under {name} fits it equally, and metamers differ under other illuminants"
    )
    if miss > 0.5:
        warning += f"; it also misses the colour itself by ΔE00 {miss:.2f} (out of its gamut)"
    return sd, warning


def predict_by_recovery(v_source, source="D65", target="A", device="srgb", method="Jakob 2019"):
    """The spectral route without a measured reflectance: ``(V_target, sds)``.

    Each response ``(N, 3)`` under ``source`` becomes XYZ, a reflectance is recovered from it
    (:func:`recover_reflectance`) and re-illuminated under ``target``.  Needs an ``xyz`` or
    ``srgb`` device: camera responses have no XYZ without a characterisation.
    """
    dev = get_device(device)
    if dev.kind == "camera":
        raise InputError(f"reflectance recovery needs XYZ; device {dev.name} is a camera")
    method = _recovery_method(method)
    v = np.asarray(v_source, dtype=np.float64).reshape(-1, 3)
    xyz = v @ np.linalg.inv(dev.matrix).T if dev.matrix is not None else v
    _, ill = resolve_illuminant(source)
    sds = _recover_many(xyz, ill, dev.sensitivities, method)
    return device_responses(sds, target, dev), sds
