"""S-CIELAB: CIELAB colour difference after the eye's spatial blurring.

Zhang & Wandell, "A spatial extension of CIELAB for digital color image reproduction",
SID Symposium Digest 27 (1996) 731-734; J. Soc. Inf. Display 5 (1997) 61-63.

Pipeline (both images alike, then a per-pixel ΔE):

1. encoded sRGB → linear sRGB → CIE XYZ (D65, white Y = 1; IEC 61966-2-1);
2. XYZ → the opponent space O1 (luminance), O2 (red-green), O3 (blue-yellow) of
   Poirson & Wandell (1993), matrix :data:`XYZ_TO_OPPONENT`;
3. each opponent plane is convolved with its own point spread, a weighted sum of 2-D Gaussians
   whose widths are in degrees of visual angle, scaled to pixels by the samples per degree of
   the viewing geometry (:func:`samples_per_degree`); each channel's kernel sums to one, so a
   uniform area keeps its colour and S-CIELAB equals plain CIELAB there;
4. back to XYZ, CIELAB relative to D65 (2°), and ΔE*ab or CIEDE2000 via colour-science.

Constants (:data:`SCIELAB_FILTER_SETS`):

* ``"toolbox"`` (default): the S-CIELAB distribution of Zhang & Wandell (1998),
  ``separableFilters.m`` (the same numbers as ISET's ``scGaussianParameters.m``
  ``'distribution'`` and Johnson & Fairchild's re-publication): widths are the full width at
  half maximum in degrees, and each 1-D Gaussian is built as the toolbox's ``gauss.m`` builds it,
  ``exp(-(a x)^2)`` with ``a = 2 sqrt(ln 2) / (w - 1)``, ``w`` the width in samples;
* ``"paper"``: the table of the 1996 paper, ``E = k exp(-(x^2 + y^2) / s^2)`` with the spread
  ``s`` in degrees, weights normalised to unit sum per channel.

Kernel support is one degree (the toolbox's ``width = ceil(spd / 2) * 2 - 1`` samples, odd so
the kernel is centred); the 7° luminance surround is therefore truncated, as in the toolbox.
Borders are extended by half-sample symmetric reflection (``d c b a | a b c d``), as the
toolbox's ``pad4conv.m`` does, repeated where the kernel is wider than the image.  The 2-D
kernel ``sum_i w_i g_i(x) g_i(y)`` is applied by FFT convolution of the padded plane.
"""

from __future__ import annotations

import math

import numpy as np

from ..colour.difference import delta_E
from ..colour.encoding import srgb_decode
from ..colour.spaces import XYZ_to_Lab, linear_srgb_to_XYZ
from ..errors import InputError, validate_choice

__all__ = [
    "XYZ_TO_OPPONENT",
    "OPPONENT_TO_XYZ",
    "SCIELAB_FILTER_SETS",
    "DEFAULT_FILTER_SET",
    "samples_per_degree",
    "scielab_kernels",
    "scielab_filter_XYZ",
    "scielab_Lab",
    "scielab_delta_e",
]

# XYZ (CIE 1931 2°) → opponent O1, O2, O3 (Poirson & Wandell 1993), as in the S-CIELAB
# toolbox's cmatrix('xyz2opp') (Zhang & Wandell 1998; ISET colorTransformMatrix('xyz2opp', 2)).
XYZ_TO_OPPONENT = np.array(
    [
        [0.2787336, 0.7218031, -0.1065520],
        [-0.4487736, 0.2898056, 0.0771569],
        [0.0859513, -0.5899859, 0.5011089],
    ]
)
OPPONENT_TO_XYZ = np.linalg.inv(XYZ_TO_OPPONENT)

# Per opponent channel: ((width in degrees, weight), ...).  See the module docstring for what
# "width" means in each set.
SCIELAB_FILTER_SETS = {
    # separableFilters.m (Zhang & Wandell 1998): FWHM in degrees; weights already sum to one.
    "toolbox": {
        "form": "gauss.m",
        "channels": (
            ((0.05, 1.00327), (0.225, 0.114416), (7.0, -0.117686)),  # O1 luminance
            ((0.0685, 0.616725), (0.826, 0.383275)),  # O2 red-green
            ((0.0920, 0.567885), (0.6451, 0.432115)),  # O3 blue-yellow
        ),
        "source": "Zhang & Wandell S-CIELAB toolbox (1998), separableFilters.m and gauss.m",
    },
    # Zhang & Wandell (1996), table of filter parameters: spread s of exp(-(x^2+y^2)/s^2).
    "paper": {
        "form": "spread",
        "channels": (
            ((0.0283, 0.921), (0.133, 0.105), (4.336, -0.108)),
            ((0.0392, 0.531), (0.494, 0.330)),
            ((0.0536, 0.488), (0.386, 0.371)),
        ),
        "source": "Zhang & Wandell (1996), SID Digest 27, table of weights and spreads",
    },
}
DEFAULT_FILTER_SET = "toolbox"
_TWO_SQRT_LN2 = 2.0 * math.sqrt(math.log(2.0))
_MM_PER_INCH = 25.4


def samples_per_degree(viewing_distance_mm: float, dpi: float) -> float:
    """Image samples in one degree of visual angle seen from ``viewing_distance_mm``.

    One degree centred on the line of sight spans ``2 d tan(0.5°)`` on the image plane; at
    ``dpi`` samples per inch that is ``2 d tan(0.5°) dpi / 25.4`` samples.
    """
    d = float(viewing_distance_mm)
    r = float(dpi)
    if not (math.isfinite(d) and d > 0):
        raise InputError(
            f"viewing distance must be a positive number of mm, not {viewing_distance_mm!r}"
        )
    if not (math.isfinite(r) and r > 0):
        raise InputError(f"resolution must be a positive number of dots per inch, not {dpi!r}")
    return 2.0 * d * math.tan(math.radians(0.5)) * r / _MM_PER_INCH


def _support(spd: float) -> int:
    # One degree, an odd number of samples (separableFilters.m: ceil(spd/2)*2 - 1).
    return max(1, int(math.ceil(spd / 2.0)) * 2 - 1)


def _gauss_1d(width_deg: float, spd: float, support: int, form: str) -> np.ndarray:
    """One unit-sum 1-D Gaussian on ``support`` samples centred on the middle one."""
    x = np.arange(support, dtype=np.float64) - support // 2
    if form == "gauss.m":
        # gauss.m: exp(-(a x)^2), a = 2 sqrt(ln 2) / (halfWidth - 1), halfWidth in samples.
        scale = (width_deg * spd - 1.0) / _TWO_SQRT_LN2
    else:
        scale = width_deg * spd  # the paper's exp(-x^2 / s^2): a = 1 / s
    if scale <= 1e-9:
        # Narrower than a sample: the Gaussian has collapsed to the identity (a → ∞).
        g = (x == 0).astype(np.float64)
    else:
        g = np.exp(-((x / scale) ** 2))
    return g / g.sum()


def _filter_set(name: str) -> dict:
    return SCIELAB_FILTER_SETS[validate_choice(name, SCIELAB_FILTER_SETS, "S-CIELAB filter set",
                                               fold=str)]


def scielab_kernels(spd: float, filter_set: str = DEFAULT_FILTER_SET) -> list[np.ndarray]:
    """The three 2-D point spreads ``(n, n)`` (O1, O2, O3), each summing to one."""
    if not (math.isfinite(spd) and spd > 0):
        raise InputError(f"samples per degree must be positive, not {spd!r}")
    spec = _filter_set(filter_set)
    n = _support(spd)
    kernels = []
    for terms in spec["channels"]:
        k = np.zeros((n, n))
        total = 0.0
        for width, weight in terms:
            g = _gauss_1d(width, spd, n, spec["form"])
            k += weight * np.outer(g, g)
            total += weight
        kernels.append(k / total)  # unit sum per channel (Zhang & Wandell 1996)
    return kernels


def _convolve_plane(plane: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    from scipy.signal import fftconvolve

    if kernel.shape[0] == 1:
        return plane * kernel[0, 0]
    r = kernel.shape[0] // 2
    padded = np.pad(plane, r, mode="symmetric")  # pad4conv.m's reflection (edge sample repeated)
    return fftconvolve(padded, kernel, mode="valid")


def scielab_filter_XYZ(xyz, spd: float, filter_set: str = DEFAULT_FILTER_SET) -> np.ndarray:
    """XYZ image ``(H, W, 3)`` → the spatially filtered XYZ image S-CIELAB compares."""
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.ndim != 3 or xyz.shape[-1] != 3:
        raise InputError(f"S-CIELAB needs an (H, W, 3) image, not shape {xyz.shape}")
    opp = xyz @ XYZ_TO_OPPONENT.T
    filtered = np.empty_like(opp)
    for c, kernel in enumerate(scielab_kernels(spd, filter_set)):
        filtered[..., c] = _convolve_plane(opp[..., c], kernel)
    return filtered @ OPPONENT_TO_XYZ.T


def _resolve_spd(samples_per_degree_, viewing_distance_mm, dpi) -> float:
    if samples_per_degree_ is not None:
        spd = float(samples_per_degree_)
        if not (math.isfinite(spd) and spd > 0):
            raise InputError(f"samples per degree must be positive, not {samples_per_degree_!r}")
        return spd
    return samples_per_degree(viewing_distance_mm, dpi)


def scielab_Lab(
    encoded,
    samples_per_degree: float | None = None,
    viewing_distance_mm: float = 500.0,
    dpi: float = 300.0,
    filter_set: str = DEFAULT_FILTER_SET,
) -> np.ndarray:
    """CIELAB (D65, 2°) of an sRGB-encoded image ``(H, W, 3)`` after S-CIELAB filtering."""
    spd = _resolve_spd(samples_per_degree, viewing_distance_mm, dpi)
    xyz = linear_srgb_to_XYZ(srgb_decode(np.asarray(encoded)))
    return XYZ_to_Lab(scielab_filter_XYZ(xyz, spd, filter_set))


def scielab_delta_e(
    encoded_a,
    encoded_b,
    samples_per_degree: float | None = None,
    viewing_distance_mm: float = 500.0,
    dpi: float = 300.0,
    method: str = "CIE 2000",
    filter_set: str = DEFAULT_FILTER_SET,
) -> np.ndarray:
    """Per-pixel S-CIELAB colour difference ``(H, W)`` between two sRGB-encoded images.

    ``samples_per_degree`` overrides the value derived from ``viewing_distance_mm`` and ``dpi``;
    ``method`` is any :func:`showroom.colour.difference.delta_E` method (``"CIE 1976"``,
    ``"CIE 2000"``, ...); ``encoded_a`` is the reference for the asymmetric formulas.
    """
    a = np.asarray(encoded_a)
    b = np.asarray(encoded_b)
    if a.shape != b.shape:
        raise InputError(f"images differ in shape: {a.shape} vs {b.shape}")
    spd = _resolve_spd(samples_per_degree, viewing_distance_mm, dpi)
    lab_a = scielab_Lab(a, spd, filter_set=filter_set)
    lab_b = scielab_Lab(b, spd, filter_set=filter_set)
    return delta_E(lab_a, lab_b, method)
