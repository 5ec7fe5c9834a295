"""Files of a dichromatic separation: the α and β maps (the chapter's Fig. 6.13) and the ``R_B``
scatter with its fitted line (Fig. 6.12).

* ``alpha.exr``, ``beta.exr``: the coefficients as float32, one channel each (0 outside the
  regions), for further processing;
* ``alpha.png``, ``beta.png``: 8-bit grey previews, proportional to ``α`` and ``β``, white at
  the 99.9th percentile of each (the exact values are in the EXR files);
* ``body_scatter.png``: G against R and B against R of the ``R_B`` pixels, with the lines of
  slope ``η21`` and ``η31`` through the origin.

matplotlib is used through its object-oriented API with the Agg canvas (no pyplot state).  All
files are written to temporary names in the folder and renamed into place only once every one has
been written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.atomic import staged_files
from ..io.images import write_planes

__all__ = ["OUTPUT_NAMES", "write_separation_files", "alpha_preview", "beta_preview"]

OUTPUT_NAMES = ("alpha.exr", "beta.exr", "alpha.png", "beta.png", "body_scatter.png")
PREVIEW_PERCENTILE = 99.9  # the previews' white point: robust to a few extreme pixels
_REGION_COLOURS = ("#c0392b", "#2e6fd8", "#27ae60", "#8e44ad", "#d35400", "#16a085")


def _scaled(values: np.ndarray, inside: np.ndarray) -> np.ndarray:
    v = values[inside]
    top = float(np.percentile(v, PREVIEW_PERCENTILE)) if v.size else 0.0
    return np.clip(values / top, 0.0, 1.0) if top > 0 else np.zeros_like(values)


def alpha_preview(sep) -> np.ndarray:
    """``α`` in [0, 1] as ``(H, W)``: white at the 99.9th percentile of the regions' α."""
    return _scaled(sep.alpha_map(), sep.region_map() > 0)


def beta_preview(sep) -> np.ndarray:
    """``β`` in [0, 1] as ``(H, W)``: white at the 99.9th percentile of the non-zero β (so that a
    few clipped pixels do not darken the rest); black where there is no highlight."""
    b = sep.beta_map()
    return _scaled(b, b > 0)


def _grey8(values: np.ndarray) -> np.ndarray:
    g = np.rint(np.clip(values, 0, 1) * 255).astype(np.uint8)
    return np.repeat(g[..., None], 3, axis=-1)


def _scatter(sep):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.6), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    for ax, n, name, eta_name in ((axes[0], 1, "G", "η21"), (axes[1], 2, "B", "η31")):
        xtop = ytop = 0.0
        for j, r in enumerate(sep.regions):
            b = r.body
            col = _REGION_COLOURS[j % len(_REGION_COLOURS)]
            x, y = b.samples[:, 0], b.samples[:, n]
            xtop = max(xtop, float(x.max(initial=0)))
            ytop = max(ytop, float(y.max(initial=0)))
            label = f"region {j + 1}: " if len(sep.regions) > 1 else ""
            ax.scatter(x, y, s=3, alpha=0.35, color=col, lw=0,
                       label=f"{label}R_B, {b.pixels} px ({100 * b.fraction:g} %)")
            eta = b.eta[n - 1]
            xs = np.array([0.0, float(x.max(initial=0))])
            if np.isfinite(eta):
                ax.plot(xs, eta * xs, color=col, lw=1.4, label=f"{eta_name} = {eta:.4f}")
            ax.scatter([b.V_BR[0]], [b.V_BR[n]], marker="x", s=60, color="black",
                       label="V_BR" if j == 0 else None)
        ax.set_xlim(0, xtop * 1.05 or 1)
        ax.set_ylim(0, ytop * 1.1 or 1)  # its own scale: a saturated colour has a small slope
        ax.set_xlabel("R (linear)")
        ax.set_ylabel(f"{name} (linear)")
        ax.set_title(f"{name} against R of the body pixels R_B")
        ax.legend(fontsize=8, loc="upper left")
    v = sep.regions[0].body.V_B
    which = f" for region 1 of {len(sep.regions)}" if len(sep.regions) > 1 else ""
    fig.suptitle(f"Body colour line fits (Fig. 6.12); V_B = ({v[0]:.4f}, {v[1]:.4f}, {v[2]:.4f}) "
                 f"(6.11){which}")
    return fig


def write_separation_files(sep, folder) -> list[Path]:
    """Write :data:`OUTPUT_NAMES` into ``folder`` (created if missing), all or nothing."""
    with staged_files(folder, "plots folder") as files:
        for name, values in (("alpha", sep.alpha_map()), ("beta", sep.beta_map())):
            write_planes(files.path(f"{name}.exr"), values.astype(np.float32)[..., None],
                         [name], "float", {"showroom:content": f"dichromatic {name} (6.10)"})
        for name, values in (("alpha", alpha_preview(sep)), ("beta", beta_preview(sep))):
            write_planes(files.path(f"{name}.png"), _grey8(values), ["R", "G", "B"], "uint8",
                         {"showroom:content": f"{name} preview (Fig. 6.13)"})
        _scatter(sep).savefig(files.path("body_scatter.png"), format="png")
    return files.destinations
