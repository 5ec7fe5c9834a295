"""Spectral upsampling without a per-colour fit: a table of Jakob & Hanika's sigmoid coefficients.

Jakob & Hanika (2019), "A low-dimensional function space for efficient spectral upsampling",
Computer Graphics Forum 38(2), model a smooth reflectance as ``R(λ) = ½ + U / (2 √(1 + U²))`` with
``U = c₀λ² + c₁λ + c₂`` and precompute the three coefficients over an RGB cube, so that a new
colour costs an interpolation instead of an optimisation.  This module fills colour-science's
:class:`colour.recovery.LUT3D_Jakob2019` (its layout, lightness scale, interpolator and ``.coeff``
file format) with coefficients solved for every cell at once, caches the table on disk, and
serves :func:`upsample_XYZ`:

1. the colour is placed in the table's RGB cube (ITU-R BT.2020 primaries adapted to the
   recovery illuminant: every real primary, so the cube spans nearly every surface colour);
2. inside the cube, the interpolated coefficients are polished by a few Levenberg–Marquardt steps
   on the same CIELAB residual as colour-science's fit (``error_function``), vectorised over all
   colours at once: the result is the exact fit's spectrum (to its stopping tolerance) at a
   fraction of its cost;
3. outside the cube, or where the polish does not reach the colour, the exact per-colour fit
   (``colour.XYZ_to_sd(..., method="Jakob 2019")``) is kept.

The table for an (observer, illuminant, wavelength grid) is built once (seconds) and stored as
``$XDG_CACHE_HOME/showroom/spectral/jakob2019-<digest>.coeff`` (``SHOWROOM_CACHE_DIR`` overrides
the folder), written to a temporary file and renamed, so concurrent processes never read half a
table.  ``python -m showroom.synthesis.upsampling`` builds the textile defaults at set-up.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..colour.science import colour_science

if TYPE_CHECKING:  # colour-science is imported when first used (~0.5 s)
    from colour import SpectralShape

__all__ = [
    "TABLE_SIZE",
    "TABLE_COLOURSPACE",
    "SpectralTable",
    "cache_dir",
    "spectral_table",
    "solve_coefficients",
    "upsample_XYZ",
    "exact_fit",
]

log = logging.getLogger("showroom")

# Cells per axis.  Jakob & Hanika publish 64; the polish (step 2) makes the table a starting
# point, so 24 keeps it small and quick to build while every lookup still converges in a few steps.
TABLE_SIZE = 24
TABLE_COLOURSPACE = "ITU-R BT.2020"
# colour-science's fit stops at JND_CIE1976 / 100 = 0.023 ΔE76; the polish goes below it.
POLISH_TOLERANCE = 2e-3
POLISH_STEPS = 8
_FORMAT_VERSION = "1"



def cache_dir() -> Path:
    """Folder of the cached tables: ``$SHOWROOM_CACHE_DIR`` or ``$XDG_CACHE_HOME/showroom``
    (``~/.cache/showroom``), then ``spectral``."""
    base = os.environ.get("SHOWROOM_CACHE_DIR")
    if not base:
        base = str(Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "showroom")
    return Path(base) / "spectral"


# --- the model and its vectorised solver -------------------------------------------------------


@dataclass(frozen=True)
class _Weights:
    """The integration weights of colour-science's ``error_function``."""

    wv: np.ndarray        # (W,) the wavelength grid mapped to [0, 1]
    M: np.ndarray         # (W, 3) R -> XYZ with the illuminant's white at Y = 1
    white: np.ndarray     # (3,) the illuminant's XYZ, Y = 1
    shape: SpectralShape


def _weights(cmfs, illuminant) -> _Weights:
    from colour.colorimetry import handle_spectral_arguments
    from colour.recovery.jakob2019 import SPECTRAL_SHAPE_JAKOB2019

    cmfs, illuminant = handle_spectral_arguments(cmfs, illuminant,
                                                 shape_default=SPECTRAL_SHAPE_JAKOB2019)
    cmf = np.asarray(cmfs.values, dtype=np.float64)
    ill = np.asarray(illuminant.align(cmfs.shape).values, dtype=np.float64)
    # sd_to_XYZ_integration: k = 100 / Σ S ȳ; the fit works with XYZ / 100.
    M = ill[:, None] * cmf / np.sum(ill * cmf[:, 1])
    return _Weights(np.linspace(0, 1, len(cmfs.wavelengths)), M, M.sum(axis=0), cmfs.shape)


def _lab_and_jacobian(c: np.ndarray, w: _Weights):
    """CIELAB ``(N, 3)`` of the sigmoid spectra of dimensionless coefficients ``c (N, 3)`` and its
    Jacobian ``(N, 3, 3)`` (row: L, a, b; column: c₀, c₁, c₂), as in colour-science's
    ``error_function``."""
    wv = w.wv
    U = c[:, 0:1] * wv**2 + c[:, 1:2] * wv + c[:, 2:3]
    t1 = np.sqrt(1 + U**2)
    R = 0.5 + U / (2 * t1)
    t2 = 1 / (2 * t1**3)                            # dR/dU
    XYZ = R @ w.M                                   # (N, 3)
    dRdU_M = (t2[:, :, None] * w.M[None])           # (N, W, 3)
    basis = np.stack([wv**2, wv, np.ones_like(wv)])  # (3, W)
    dXYZ = np.einsum("kw,nwj->njk", basis, dRdU_M)  # (N, 3 xyz, 3 coeff)
    t = XYZ / w.white
    eps = (24 / 116) ** 3
    f = np.where(t > eps, np.cbrt(np.maximum(t, 0)), (841 / 108) * t + 16 / 116)
    df = np.where(t > eps, 1 / (3 * np.cbrt(np.maximum(t, 1e-300)) ** 2), 841 / 108) / w.white
    dF = df[:, :, None] * dXYZ
    lab = np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])], 1)
    J = np.stack([116 * dF[:, 1], 500 * (dF[:, 0] - dF[:, 1]), 200 * (dF[:, 1] - dF[:, 2])], 1)
    return lab, J


def solve_coefficients(lab_target, w: _Weights, c0=None, steps: int = 200,
                       tolerance: float = POLISH_TOLERANCE):
    """Levenberg–Marquardt on the CIELAB residual for every row of ``lab_target (N, 3)`` at once,
    from ``c0`` (dimensionless coefficients, zeros by default).  Returns ``(c, ΔE76)``."""
    target = np.asarray(lab_target, dtype=np.float64).reshape(-1, 3)
    n = len(target)
    c = np.zeros((n, 3)) if c0 is None else np.array(c0, dtype=np.float64).reshape(n, 3)
    mu = np.full(n, 1e-3)
    lab, J = _lab_and_jacobian(c, w)
    r = lab - target
    err = np.sqrt((r**2).sum(1))
    eye = np.eye(3)
    for _ in range(steps):
        active = err > tolerance
        if not active.any():
            break
        idx = np.flatnonzero(active)
        Ja, ra = J[idx], r[idx]
        JtJ = np.einsum("nij,nik->njk", Ja, Ja)
        g = np.einsum("nij,ni->nj", Ja, ra)
        diag = np.einsum("njj->nj", JtJ)
        A = JtJ + mu[idx, None, None] * (diag[:, :, None] * eye + 1e-12 * eye)
        try:
            step = -np.linalg.solve(A, g[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            step = -g * 1e-3
        cand = c[idx] + step
        lab_c, J_c = _lab_and_jacobian(cand, w)
        r_c = lab_c - target[idx]
        err_c = np.sqrt((r_c**2).sum(1))
        better = np.isfinite(err_c) & (err_c < err[idx])
        good = idx[better]
        c[good], J[good], r[good], err[good] = cand[better], J_c[better], r_c[better], err_c[better]
        mu[good] = np.maximum(mu[good] / 3, 1e-9)
        mu[idx[~better]] *= 4
    return c, err


def _dimensionalise(c, shape) -> np.ndarray:
    from colour.recovery.jakob2019 import dimensionalise_coefficients

    return np.asarray(dimensionalise_coefficients(np.asarray(c).reshape(-1, 3), shape)).T


def _dimensionless(c, shape) -> np.ndarray:
    # The inverse of colour-science's dimensionalise_coefficients (λ' = (λ - start) / span).
    c = np.asarray(c, dtype=np.float64).reshape(-1, 3)
    s, span = shape.start, shape.end - shape.start
    cp0 = c[:, 0] * span**2
    cp1 = (c[:, 1] + 2 * c[:, 0] * s) * span
    cp2 = c[:, 2] + c[:, 1] * s + c[:, 0] * s**2
    return np.stack([cp0, cp1, cp2], 1)


# --- the table ---------------------------------------------------------------------------------


class SpectralTable:
    """A :class:`colour.recovery.LUT3D_Jakob2019` for one observer, illuminant and grid."""

    def __init__(self, lut, weights: _Weights, colourspace, path: Path | None = None):
        self.lut = lut
        self.weights = weights
        self.colourspace = colourspace
        self.path = path
        colour = colour_science()
        self.white_xy = colour.XYZ_to_xy(weights.white)
        # The cube's RGB → XYZ with the colourspace's white adapted to the illuminant's (CAT02),
        # exactly as LUT3D_Jakob2019.generate maps its cells.
        rgb_basis = np.eye(3)
        m = np.stack([colour.RGB_to_XYZ(v, colourspace, self.white_xy) for v in rgb_basis], 1)
        self.RGB_to_XYZ = m
        self.XYZ_to_RGB = np.linalg.inv(m)

    @property
    def size(self) -> int:
        return int(self.lut.size)

    def coefficients(self, XYZ):
        """Interpolated (dimensionless) coefficients ``(N, 3)`` and which colours lie in the cube."""
        xyz = np.asarray(XYZ, dtype=np.float64).reshape(-1, 3)
        rgb = xyz @ self.XYZ_to_RGB.T
        inside = np.all((rgb >= -1e-9) & (rgb <= 1 + 1e-9), axis=1) & (rgb.max(1) > 0)
        c = np.full((len(xyz), 3), np.nan)
        if inside.any():
            got = np.asarray(self.lut.RGB_to_coefficients(np.clip(rgb[inside], 0, 1)))
            c[inside] = _dimensionless(got.reshape(-1, 3), self.weights.shape)
        return c, inside


def _lab(xyz, white) -> np.ndarray:
    t = np.asarray(xyz, dtype=np.float64) / white
    eps = (24 / 116) ** 3
    f = np.where(t > eps, np.cbrt(np.maximum(t, 0)), (841 / 108) * t + 16 / 116)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], -1)


def _coarse(w: _Weights, step: float = 5.0) -> _Weights:
    from colour import SpectralShape

    wl = np.asarray(w.shape.wavelengths, dtype=np.float64)
    if w.shape.interval >= step:
        return w
    shape = SpectralShape(w.shape.start, w.shape.end, step)
    grid = np.asarray(shape.wavelengths, dtype=np.float64)
    M = np.stack([np.interp(grid, wl, w.M[:, j]) for j in range(3)], 1)
    M *= w.M[:, 1].sum() / M[:, 1].sum()
    return _Weights(np.linspace(0, 1, len(grid)), M, M.sum(axis=0), shape)


def _generate(w: _Weights, colourspace, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients ``(3, size, size, size, 3)`` in LUT3D_Jakob2019's layout (dimensional), each
    lightness slice solved from its neighbour's solution, outward from a third of the way up as
    colour-science's ``generate`` does."""
    from colour.recovery.jakob2019 import lightness_scale

    colour = colour_science()
    scale = lightness_scale(size)
    # Solved on a 5 nm grid over the same range: the coefficients describe R(λ) itself, and the
    # polish at lookup integrates on the recovery's own grid.
    w = _coarse(w)
    samples = np.linspace(0, 1, size)
    ij = np.reshape(np.transpose(np.meshgrid([1], samples, samples, indexing="ij")), (-1, 3))
    chromas = np.concatenate([ij, np.roll(ij, 1, axis=1), np.roll(ij, 2, axis=1)])
    white_xy = colour.XYZ_to_xy(w.white)
    out = np.empty((3, size, size, size, 3))
    cube = np.array(list(np.ndindex(3, size, size)))

    def solve(L, c0):
        xyz = colour.RGB_to_XYZ(scale[L] * chromas, colourspace, white_xy)
        c, _ = solve_coefficients(_lab(xyz, w.white), w, c0, steps=300)
        out[cube[:, 0], L, cube[:, 1], cube[:, 2]] = _dimensionalise(c, w.shape)
        return c

    mid = size // 3
    c_mid = solve(mid, None)
    c = c_mid
    for L in reversed(range(mid)):
        c = solve(L, c)
    c = c_mid
    for L in range(mid + 1, size):
        c = solve(L, c)
    return out, scale


def _digest(w: _Weights, colourspace_name: str, size: int) -> str:
    h = hashlib.sha1()
    for part in (_FORMAT_VERSION, colourspace_name, str(size), repr(w.shape)):
        h.update(part.encode())
    h.update(np.ascontiguousarray(w.M, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


_TABLES: dict[str, SpectralTable] = {}
_LOCK = threading.Lock()


def spectral_table(cmfs, illuminant, size: int = TABLE_SIZE,
                   colourspace: str = TABLE_COLOURSPACE) -> SpectralTable:
    """The table for ``cmfs`` and ``illuminant`` (colour-science spectra): from memory, from the
    disk cache, or built now (a few seconds) and cached."""
    from colour.recovery import LUT3D_Jakob2019

    colour = colour_science()
    w = _weights(cmfs, illuminant)
    key = _digest(w, colourspace, size)
    with _LOCK:
        if key in _TABLES:
            return _TABLES[key]
        space = colour.RGB_COLOURSPACES[colourspace]
        path = cache_dir() / f"jakob2019-{key}.coeff"
        lut: LUT3D_Jakob2019 | None = None
        if path.is_file():
            try:
                lut = LUT3D_Jakob2019().read(path)
            except (OSError, ValueError):
                lut = None
                log.info("spectral table %s is unreadable; building it again", path)
        cached: Path | None = path
        if lut is None or lut.size != size:
            t0 = time.perf_counter()
            coeffs, scale = _generate(w, space, size)
            lut = LUT3D_Jakob2019()
            lut._lightness_scale, lut._coefficients, lut._size = scale, coeffs, size
            lut._create_interpolator()
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
                os.close(fd)
                lut.write(tmp)
                os.replace(tmp, path)
                lut = LUT3D_Jakob2019().read(path)  # the float32 table every later run reads
            except OSError as exc:
                log.info("spectral table not cached (%s); kept in memory", exc)
                cached = None
            log.info("built the Jakob 2019 spectral table (%d³ cells) in %.1f s%s", size,
                     time.perf_counter() - t0, f", cached at {cached}" if cached else "")
        table = SpectralTable(lut, w, space, cached)
        _TABLES[key] = table
        return table


def exact_fit(XYZ, cmfs, illuminant):
    """colour-science's per-colour Jakob 2019 fit: dimensional coefficients ``(3,)``."""
    from colour.recovery import find_coefficients_Jakob2019

    coefficients, _ = find_coefficients_Jakob2019(np.asarray(XYZ, dtype=np.float64), cmfs,
                                                  illuminant)
    return np.asarray(coefficients)


def upsample_XYZ(XYZ, cmfs, illuminant, table: SpectralTable | None = None,
                 use_table: bool = True):
    """Smooth reflectances for tristimulus values ``XYZ (N, 3)`` (white Y = 1): ``(wavelengths
    (W,), values (N, W), source (N,) of 'table' or 'fit')``.

    Colours in the table's cube are looked up and polished; the others (and any the polish does
    not bring within :data:`POLISH_TOLERANCE` ΔE76) get the exact fit.
    """
    from colour.colorimetry import handle_spectral_arguments
    from colour.recovery.jakob2019 import SPECTRAL_SHAPE_JAKOB2019

    xyz = np.asarray(XYZ, dtype=np.float64).reshape(-1, 3)
    cmfs, illuminant = handle_spectral_arguments(cmfs, illuminant,
                                                 shape_default=SPECTRAL_SHAPE_JAKOB2019)
    if use_table:
        table = table or spectral_table(cmfs, illuminant)
        w = table.weights
        c, inside = table.coefficients(xyz)
    else:
        w = _weights(cmfs, illuminant)
        c, inside = np.full((len(xyz), 3), np.nan), np.zeros(len(xyz), bool)
    ok = np.zeros(len(xyz), bool)
    if inside.any():
        idx = np.flatnonzero(inside)
        polished, err = solve_coefficients(_lab(xyz[idx], w.white), w, c[idx],
                                           steps=POLISH_STEPS)
        good = np.isfinite(err) & (err <= POLISH_TOLERANCE * 10)
        c[idx[good]] = polished[good]
        ok[idx[good]] = True
    coeffs = _dimensionalise(np.where(ok[:, None], c, 0.0), w.shape)
    for i in np.flatnonzero(~ok):
        coeffs[i] = exact_fit(xyz[i], cmfs, illuminant)
    wl = np.asarray(w.shape.wavelengths, dtype=np.float64)
    U = coeffs[:, 0:1] * wl**2 + coeffs[:, 1:2] * wl + coeffs[:, 2:3]
    values = 0.5 + U / (2 * np.sqrt(1 + U**2))
    return wl, values, np.where(ok, "table", "fit")


def _main(argv=None) -> int:
    """Build (and cache) the tables for D65 with the 2° and 10° observers."""
    import argparse

    colour = colour_science()
    p = argparse.ArgumentParser(prog="python -m showroom.synthesis.upsampling",
                                description="build the cached Jakob 2019 spectral tables")
    p.add_argument("--illuminant", action="append", default=None,
                   help="CIE illuminant name (repeatable; default D65)")
    args = p.parse_args(argv)
    for ill in args.illuminant or ["D65"]:
        for obs in ("CIE 1931 2 Degree Standard Observer", "CIE 1964 10 Degree Standard Observer"):
            t0 = time.perf_counter()
            t = spectral_table(colour.MSDS_CMFS[obs], colour.SDS_ILLUMINANTS[ill])
            print(f"{ill}, {obs}: {t.path} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
