"""The dye texture: a Mitsuba 3 Python texture plugin returning ``α(uv)·R(λ)``.

An RGB bitmap in a spectral variant is upsampled to a smooth spectrum and so cannot show
metamerism (docs/architecture.md §Rendering); a fabric is instead its dye's measured reflectance ``R(λ)`` times the
shading coefficient ``α(p)`` of the dichromatic model (6.9, with β = 0 for a matte fabric),
evaluated at the ray's own wavelengths.

Plugin ``showroom_dye`` parameters:

* ``wavelength_min``, ``wavelength_max`` (float, nm) and ``values`` (comma-separated string): the
  reflectance on a uniform grid, as Mitsuba's ``regular`` spectrum takes it; interpolated linearly
  and held at its end values outside the grid (CIE 15:2004 §7.2.2.1);
* ``alpha`` (a nested texture, usually a one-channel ``bitmap`` with ``raw`` true, or a float;
  default 1.0): the shading coefficient, evaluated with ``eval_1``.

Use :func:`dye_texture_dict` to build the dictionary; :func:`register_plugins` registers the plugin
for Mitsuba's current variant (once per variant).  In ``llvm_ad_spectral`` the Python ``eval`` is
traced once into the render kernel, so the dye costs about what a native texture does.
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from .register import put_params, register_plugin
from .spectra import MITSUBA_RANGE, extend_to_range, validate_spectrum

__all__ = ["DYE_PLUGIN", "register_plugins", "dye_texture_dict", "alpha_texture_dict"]

DYE_PLUGIN = "showroom_dye"


def _uniform_samples(props) -> tuple[float, float, np.ndarray]:
    """``(wavelength_min, wavelength_max, values)`` of a ``showroom_dye``'s properties, checked."""
    lo = float(props.get("wavelength_min", MITSUBA_RANGE[0]))
    hi = float(props.get("wavelength_max", MITSUBA_RANGE[1]))
    values = np.array([float(s) for s in str(props["values"]).replace(",", " ").split()],
                      dtype=np.float64)
    if values.size < 2 or not hi > lo or not np.all(np.isfinite(values)):
        raise ValueError("showroom_dye: 'values' needs two or more finite numbers over "
                         "wavelength_min < wavelength_max")
    return lo, hi, values


def _interp_uniform(mi, dr, values, lo: float, inv_step: float, n: int, wavelengths, active):
    """``values`` (a JIT array on a uniform grid from ``lo``, ``inv_step`` samples a nanometre)
    interpolated linearly at each of a ray's wavelengths, vectorised over the lanes; clamped to
    the end values (CIE 15:2004 §7.2.2.1)."""
    t = dr.clip((wavelengths - lo) * inv_step, 0.0, n - 1.0)
    i0 = dr.minimum(dr.uint32_array_t(type(t))(t), n - 2)
    w1 = t - type(t)(i0)
    out = mi.UnpolarizedSpectrum(0.0)
    for k in range(len(wavelengths)):
        v0 = dr.gather(mi.Float, values, i0[k], active)
        v1 = dr.gather(mi.Float, values, i0[k] + 1, active)
        out[k] = dr.fma(w1[k], v1 - v0, v0)
    return out


def _make_dye_class(mi, dr):
    """The plugin class for Mitsuba's current variant (``mi.Texture`` differs per variant)."""

    class DyeTexture(mi.Texture):
        """α(uv)·R(λ) with R tabulated on a uniform grid (see the module docstring)."""

        def __init__(self, props):
            super().__init__(props)
            lo, hi, values = _uniform_samples(props)
            self.m_lo, self.m_hi = lo, hi
            self.m_n = int(values.size)
            self.m_inv_step = (self.m_n - 1) / (hi - lo)
            self.m_mean_r = float(np.mean(values))  # of the grid: set once, used by mean()
            self.m_max_r = float(values.max())
            self.m_jit = bool(dr.is_jit_v(mi.Float))
            self.m_values_np = values
            self.m_grid = np.linspace(lo, hi, values.size)
            self.m_values = mi.Float(values) if self.m_jit else None
            self.m_alpha = props.get_texture("alpha", 1.0) if "alpha" in props else None

        def _reflectance(self, wavelengths, active):
            if not self.m_jit:  # scalar variants: one ray at a time, plain arithmetic
                lam = np.array([float(x) for x in wavelengths])
                return mi.UnpolarizedSpectrum(
                    *np.interp(lam, self.m_grid, self.m_values_np).tolist()
                )
            return _interp_uniform(mi, dr, self.m_values, self.m_lo, self.m_inv_step, self.m_n,
                                   wavelengths, active)

        def _alpha(self, si, active):
            return 1.0 if self.m_alpha is None else self.m_alpha.eval_1(si, active)

        def eval(self, si, active=True):
            return self._reflectance(si.wavelengths, active) * self._alpha(si, active)

        def eval_1(self, si, active=True):
            # One value: the mean over the ray's wavelengths (used where a scalar is wanted).
            return dr.mean(self._reflectance(si.wavelengths, active)) * self._alpha(si, active)

        def mean(self):
            a = 1.0 if self.m_alpha is None else self.m_alpha.mean()
            return mi.Float(self.m_mean_r) * a

        def max(self):
            a = 1.0 if self.m_alpha is None else float(dr.max(self.m_alpha.max()))
            return self.m_max_r * a

        def is_spatially_varying(self):
            return self.m_alpha is not None and bool(self.m_alpha.is_spatially_varying())

        def spectral_resolution(self):
            return 1.0 / self.m_inv_step

        def wavelength_range(self):
            return mi.ScalarVector2f(self.m_lo, self.m_hi)

        def traverse(self, callback):
            # values: a new dye without reloading the scene (mi.traverse), where it is a JIT array
            put_params(callback, mi, values=self.m_values if self.m_jit else None,
                       alpha=self.m_alpha)

        def parameters_changed(self, keys):
            if "values" in keys and self.m_jit:
                v = np.array(self.m_values, dtype=np.float64)
                if v.size != self.m_n:
                    raise ValueError(f"showroom_dye: 'values' must keep its {self.m_n} samples")
                self.m_values_np = v
                self.m_mean_r, self.m_max_r = float(v.mean()), float(v.max())

        def to_string(self):
            return (
                f"DyeTexture[range=[{self.m_lo:g}, {self.m_hi:g}] nm, n={self.m_n}, "
                f"alpha={'1' if self.m_alpha is None else self.m_alpha}]"
            )

    return DyeTexture


def register_plugins() -> None:
    """Register ``showroom_dye`` for Mitsuba's current variant (a no-op when done already)."""
    register_plugin("texture", DYE_PLUGIN, _make_dye_class)


def alpha_texture_dict(alpha) -> dict | float | None:
    """The ``alpha`` entry of a dye texture: ``None`` (1.0), a float, a nested texture dict, or an
    ``(H, W)`` / ``(H, W, 1)`` array in 0–1 (row 0 at the top, as images are stored).

    An array becomes a one-channel ``raw`` ``bitmap`` texture holding the array itself;
    :func:`showroom.render.mitsuba.render.load_scene` turns it into a fresh ``mi.Bitmap`` at each
    load (a spectral variant rewrites a ``mi.Bitmap`` passed in a dict: docs/architecture.md §Rendering).
    """
    if alpha is None:
        return None
    if isinstance(alpha, dict):
        return alpha
    if np.isscalar(alpha):
        a = float(np.asarray(alpha))
        if not np.isfinite(a) or a < 0:
            raise InputError(f"alpha must be finite and non-negative, got {alpha!r}")
        return a
    arr = np.asarray(alpha)
    if arr.ndim == 3 and arr.shape[-1] == 1:
        arr = arr[..., 0]
    if arr.ndim != 2:
        raise InputError(f"an alpha map must be (H, W) or (H, W, 1), got shape {arr.shape}")
    arr = arr.astype(np.float32)  # a copy: the caller's array is never touched
    if not np.all(np.isfinite(arr)) or arr.min() < 0:
        raise InputError("an alpha map must be finite and non-negative")
    return {
        "type": "bitmap",
        "bitmap": arr[..., None],
        "raw": True,
        "filter_type": "bilinear",
        "wrap_mode": "repeat",
    }


def dye_texture_dict(wavelengths, values, alpha=None, *, what: str = "dye reflectance") -> dict:
    """A ``showroom_dye`` texture dict for a reflectance (0–1) and an optional α (see
    :func:`alpha_texture_dict`).

    A uniformly sampled reflectance keeps its own grid; an irregular one is resampled on a 1 nm
    grid (exact for samples at whole nanometres, since Mitsuba interpolates linearly anyway).
    """
    w, v = validate_spectrum(wavelengths, values, what, bounded=True)
    w, v = extend_to_range(w, v)
    d = np.diff(w)
    if not np.allclose(d, d[0], rtol=0, atol=1e-6):
        grid = np.arange(MITSUBA_RANGE[0], MITSUBA_RANGE[1] + 0.5, 1.0)
        w, v = grid, np.interp(grid, w, v)
    out = {
        "type": DYE_PLUGIN,
        "wavelength_min": float(w[0]),
        "wavelength_max": float(w[-1]),
        "values": ", ".join(f"{x:.9g}" for x in v),
    }
    a = alpha_texture_dict(alpha)
    if a is not None:
        out["alpha"] = a
    return out
