"""Display characterisation when the channels are not additive: a simulated CRT whose guns load
its supply (a bright patch dims the whole screen a little).

The simulated display: colour-science's "Typical CRT Brainard 1997" primaries (80 cd/m² white),
GOG curves per channel (gain 1.08/1.05/1.12, γ 2.35/2.20/2.50), black 0.35/0.38/0.55 cd/m², and a
supply load: the screen dims by ``k·(0.40 L_R + 0.35 L_G + 0.25 L_B)`` (``k`` = 0.02, 0.04, 0.08:
a full white 2, 4, 8 % darker than the sum of its primaries); measured with 0.1 % + 0.005 cd/m²
noise.  Training: black ×3, an 18-level ramp per channel and an 18-level grey ramp; test: 300
random drive triples, scored against the display's true XYZ (what a perfect model predicts), max
and mean ΔE00 relative to the white.  Rows: a plain least-squares GOG per channel (gain, offset
and γ free on the scalars, additive mixing); the project's GOG and LUT models without the grey
ramp (additive) and with it (the load term, fitted in CIELAB).

Run: .venv/bin/python benchmarks/bench_display_additivity.py   (a few seconds)
"""

from __future__ import annotations

import warnings

import colour
import numpy as np
from common import write_results

from showroom.characterisation.display import HoldOut, characterise_display

GAIN = np.array([1.08, 1.05, 1.12])
GAMMA = np.array([2.35, 2.20, 2.50])
BLACK = np.array([0.35, 0.38, 0.55])
BEAM_SHARE = np.array([0.40, 0.35, 0.25])
TOP = 255


def primaries() -> np.ndarray:
    msds = colour.MSDS_DISPLAY_PRIMARIES["Typical CRT Brainard 1997"]
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cols = [colour.sd_to_XYZ(colour.SpectralDistribution(dict(zip(msds.wavelengths,
                                                                       msds.values[:, i]))),
                                 cmfs, k=683) for i in range(3)]
    p = np.stack(cols, axis=1)
    return p / p[1].sum() * 80.0


def scalars(drive):
    base = GAIN * (np.asarray(drive, dtype=float) / TOP) + (1 - GAIN)
    return np.where(base > 0, np.maximum(base, 0) ** GAMMA, 0.0)


def simulate(drive, k, noise=True, seed=1):
    rng = np.random.default_rng(seed)
    L = scalars(drive)
    xyz = (L @ primaries().T) * (1 - k * (L @ BEAM_SHARE))[:, None] + BLACK
    if noise:
        xyz = xyz * (1 + 0.001 * rng.standard_normal(xyz.shape)) \
            + 0.005 * rng.standard_normal(xyz.shape)
    return xyz


def training_drive(greys=True):
    levels = np.round(np.linspace(0, TOP, 18))[1:]
    rows = [[0, 0, 0]] * 3
    for c in range(3):
        for v in levels:
            r = [0, 0, 0]
            r[c] = v
            rows.append(r)
    rows += [[v, v, v] for v in levels] if greys else [[TOP] * 3]
    return np.asarray(rows, dtype=float)


def _lab(xyz, white):
    return colour.XYZ_to_Lab(xyz / white[1], colour.XYZ_to_xy(white))


def plain_gog(d, xyz, d_test, xyz_test):
    from scipy.optimize import curve_fit

    black = xyz[np.all(d == 0, axis=1)].mean(axis=0)
    M = np.stack([xyz[(d[:, c] == TOP) & (d.sum(axis=1) == TOP)].mean(axis=0) - black
                  for c in range(3)], axis=1)
    s = (xyz - black) @ np.linalg.inv(M).T

    def f(x, g, o, gam):
        b = g * x + o
        return np.where(b > 0, np.abs(b) ** gam, 0.0)

    L = np.zeros_like(d_test)
    for c in range(3):
        rows = (d[:, c] > 0) & (d.sum(axis=1) == d[:, c])
        p, _ = curve_fit(f, np.concatenate([[0.0], d[rows, c] / TOP]),
                         np.concatenate([[0.0], s[rows, c]]), p0=[1.0, 0.0, 2.2], maxfev=20000)
        L[:, c] = f(d_test[:, c] / TOP, *p)
    white = M.sum(axis=1) + black
    dE = colour.delta_E(_lab(xyz_test, white), _lab(L @ M.T + black, white), method="CIE 2000")
    return float(dE.max()), float(dE.mean())


def main() -> int:
    rng = np.random.default_rng(42)
    d_test = rng.integers(0, TOP + 1, (300, 3)).astype(float)
    rows = []
    for k in (0.02, 0.04, 0.08):
        truth = simulate(d_test, k, noise=False)
        row = {"k": k}
        d = training_drive(greys=True)
        x = simulate(d, k)
        row["plain_gog_max"], row["plain_gog_mean"] = plain_gog(d, x, d_test, truth)
        d_add = training_drive(greys=False)
        x_add = simulate(d_add, k)
        for model in ("gog", "lut"):
            for name, (dd, xx) in (("additive", (d_add, x_add)), ("load", (d, x))):
                p = characterise_display(dd, xx, model, holdout=HoldOut(data=(d_test, truth)))
                h = p.errors["held_out"]
                row[f"{model}_{name}_max"], row[f"{model}_{name}_mean"] = h["max"], h["mean"]
                if name == "load":
                    row[f"{model}_loading"] = p.loading.tolist()
        rows.append(row)
    print("white dimmed by   plain LS GOG    GOG additive   GOG + load    LUT additive   "
          "LUT + load    (held-out max / mean ΔE00, 300 random patches)")
    for r in rows:
        cells = [f"{r[f'{m}_max']:.2f} / {r[f'{m}_mean']:.2f}" for m in
                 ("plain_gog", "gog_additive", "gog_load", "lut_additive", "lut_load")]
        print(f"{100 * r['k'] * BEAM_SHARE.sum():>5.0f} %        " + "   ".join(
            f"{c:>12s}" for c in cells))
    r4 = rows[1]
    print(f"at 4 %: GOG with the load term {r4['plain_gog_max'] / r4['gog_load_max']:.1f}x "
          f"lower max than plain least squares; LUT {r4['plain_gog_max'] / r4['lut_load_max']:.1f}x")
    write_results("bench_display_additivity", {"rows": rows, "test_patches": len(d_test)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
