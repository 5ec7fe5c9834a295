"""PNG plots of a :class:`~showroom.texture.analysis.TextureAnalysis` (the chapter's Figs 6.3, 6.4).

matplotlib is imported here only, through its object-oriented API with the Agg canvas (no pyplot
state, so it is safe in a threaded server).  Every file is rendered to a temporary file in the
destination folder and renamed into place only when all plots have rendered.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.atomic import staged_files

__all__ = ["PLOT_NAMES", "write_texture_plots"]

PLOT_NAMES = ("histograms.png", "correlation.png")
_COLOURS = {"R": "#c0392b", "G": "#27ae60", "B": "#2e6fd8", "Y": "#404040"}


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _histograms(analysis):
    """Fig. 6.3: R, G, B and Y histograms; on Y the smoothed curve, half maximum, Y_L and Y_R."""
    fig = _figure(10, 7)
    axes = fig.subplots(2, 2).ravel()
    ts = analysis.texture_strength
    for ax, name in zip(axes, ("R", "G", "B", "Y")):
        h = analysis.histograms[name]
        ax.stairs(h.counts, h.edges, fill=True, color=_COLOURS[name], alpha=0.45, label="counts")
        ax.set_title(f"{name}: mean {analysis.mean[name]:.1f}, σ {analysis.std[name]:.2f}")
        ax.set_xlim(-0.5, 255.5)
        ax.set_xlabel("code value (8-bit)")
        ax.set_ylabel("pixels per bin")
        if name == "Y":
            ax.plot(h.centres, ts.smoothed, color="black", lw=1.2,
                    label=f"smoothed (Gaussian σ = {ts.smoothing_sigma_bins:g} bins)")
            ax.axhline(ts.half_maximum, color="tab:orange", lw=1, ls="--", label="half maximum")
            for x, lab in ((ts.y_left, "Y_L"), (ts.y_right, "Y_R")):
                ax.axvline(x, color="tab:orange", lw=1)
                ax.annotate(f"{lab} = {x:.1f}", (x, ts.half_maximum), rotation=90, fontsize=8,
                            xytext=(3, 4), textcoords="offset points", va="bottom")
            ax.set_title(f"Y (6.2): W_Y = {ts.width:.2f} (6.5), σ_Y {analysis.std['Y']:.2f}")
            ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Histograms of {analysis.pixels} pixels (Fig. 6.3)")
    return fig


def _correlation(analysis):
    """Fig. 6.4: density of channel deviation against luminance deviation, with r and the fit."""
    from matplotlib.colors import LogNorm

    fig = _figure(12, 4.4)
    axes = fig.subplots(1, 3)
    for ax, name in zip(axes, ("R", "G", "B")):
        ax.set_xlabel("ΔY (code values)")
        ax.set_ylabel(f"Δ{name} (code values)")
        ax.set_aspect("equal")
        dens = analysis.density.get(name)
        if dens is None:
            ax.set_title(f"Δ{name}: undefined (constant region)")
            continue
        extent = dens["extent"]
        lim = max(abs(e) for e in extent)
        counts = np.ma.masked_equal(dens["counts"], 0)
        ax.imshow(counts, origin="lower", extent=extent, aspect="equal", cmap="viridis",
                  norm=LogNorm(vmin=1, vmax=max(int(counts.max()), 2)), interpolation="nearest")
        b = analysis.slope[name]
        ax.plot([-lim, lim], [-lim * b, lim * b], color=_COLOURS[name], lw=1.2,
                label=f"ΔV = {b:.3f}·ΔY")
        ax.plot([-lim, lim], [-lim, lim], color="0.5", lw=0.8, ls=":", label="ΔV = ΔY (6.3)")
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_title(f"Δ{name} vs ΔY: r = {analysis.correlation[name]:.3f}")
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle("Channel deviation against luminance deviation (Fig. 6.4)")
    return fig


def write_texture_plots(analysis, folder) -> list[Path]:
    """Write ``histograms.png`` and ``correlation.png`` into ``folder`` (created if missing).

    All-or-nothing (:func:`showroom.io.atomic.staged_files`): the plots are rendered to
    temporary files beside their destinations and renamed into place only once every one has
    been written.
    """
    with staged_files(folder, "plots folder") as files:
        for name, make in zip(PLOT_NAMES, (_histograms, _correlation)):
            make(analysis).savefig(files.path(name), format="png")
    return files.destinations
