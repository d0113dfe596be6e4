"""Matplotlib plots of cloud statistics, written as PNG.

Figures are drawn on the Agg canvas directly (no pyplot, no global backend
switch), so they work without a display and beside any other matplotlib use.
"""

from __future__ import annotations

import numpy as np

from ..atomic import atomic_path
from . import palette
from .stats import size_distribution


def _figure(width, height):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100, layout="tight")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, out):
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png")


def _rgb(name):
    return tuple(c / 255 for c in palette.COLOURS[name])


def plot_timeseries(stats, out, *, title=None):
    """Plot every per-step quantity against the step and write a PNG.

    Panels: cell counts of hum, act, cld, ext; cloud cover and volume
    fraction; mean and maximum cloud-top height; number of clouds with their
    mean and largest size; number of metaballs with their mean q.

    Parameters
    ----------
    stats : dict of numpy.ndarray
        From :func:`cavis.analysis.statistics`.
    out : str or os.PathLike
        PNG to write.
    title : str, optional
    """
    step = stats["step"]
    fig = _figure(12, 7)
    axes = fig.subplots(2, 3, sharex=True)
    ax = axes[0, 0]
    for name in palette.STATES:
        ax.plot(step, stats[name], color=_rgb(name), label=name)
    ax.set(ylabel="cells", title="cells with each bit set")
    ax.legend(fontsize="small")
    ax = axes[0, 1]
    ax.plot(step, stats["cover"], color="k", label="cloud cover (columns)")
    ax.plot(step, stats["volume_fraction"], color=_rgb("cld"), label="volume fraction")
    ax.set(ylabel="fraction", title="cover and volume", ylim=(0, max(1e-3, 1.05 * np.nanmax(stats["cover"], initial=0))))
    ax.legend(fontsize="small")
    ax = axes[0, 2]
    ax.plot(step, stats["top_mean"], color=_rgb("cld"), label="mean")
    ax.plot(step, stats["top_max"], color="k", ls="--", label="max")
    ax.set(ylabel="z (world units)", title="cloud-top height")
    ax.legend(fontsize="small")
    ax = axes[1, 0]
    ax.plot(step, stats["n_clouds"], color="k")
    ax.set(ylabel="clouds", title="connected clouds (6-connected)")
    ax = axes[1, 1]
    ax.plot(step, stats["size_mean"], color=_rgb("cld"), label="mean")
    ax.plot(step, stats["size_max"], color="k", ls="--", label="largest")
    ax.set(ylabel="cells", title="cloud size", yscale="log" if np.nanmax(stats["size_max"], initial=0) > 0 else "linear")
    ax.legend(fontsize="small")
    ax = axes[1, 2]
    ax.plot(step, stats["n_metaballs"], color="k", label="metaballs")
    ax.set(ylabel="metaballs (q > 0)", title="metaballs and mean q")
    twin = ax.twinx()
    twin.plot(step, stats["mean_q"], color=_rgb("act"), label="mean q")
    twin.set(ylabel="mean q", ylim=(0, 1.05))
    ax.legend(handles=ax.lines + twin.lines, fontsize="small")
    for ax in axes[1]:
        ax.set_xlabel("step")
    if title:
        fig.suptitle(title)
    _save(fig, out)


def fit_power_law(lo, hi, density):
    """Least-squares slope of log density against log bin center.

    Returns
    -------
    tau : float
        Exponent of N(s) ~ s^-tau (NaN with fewer than three bins).
    amplitude : float
        N at s = 1 of the fitted line.
    """
    if len(density) < 3:
        return float("nan"), float("nan")
    x = np.log(np.sqrt(lo * hi))
    slope, intercept = np.polyfit(x, np.log(density), 1)
    return float(-slope), float(np.exp(intercept))


def plot_size_distribution(stats, out, *, title=None):
    """Plot the cloud-size distribution on log-log axes and write a PNG.

    Sizes of all recorded steps are pooled in logarithmic bins
    (:func:`~cavis.analysis.stats.size_distribution`); with three or more
    bins a power law N(s) ~ s^-tau is fitted and drawn.

    Parameters
    ----------
    stats : dict of numpy.ndarray
        From :func:`cavis.analysis.statistics`.
    out : str or os.PathLike
    title : str, optional
    """
    lo, hi, density = size_distribution(stats["sizes"], max(1, len(stats["step"])))
    fig = _figure(6, 4.5)
    ax = fig.subplots()
    if density.size:
        center = np.sqrt(lo * hi)
        ax.loglog(center, density, "o", color=_rgb("cld"), label=f"{stats['sizes'].size} clouds")
        tau, amplitude = fit_power_law(lo, hi, density)
        if np.isfinite(tau):
            ax.loglog(center, amplitude * center**-tau, "k--", label=f"fit: N(s) ~ s^-{tau:.2f}")
        ax.legend()
    else:
        ax.set(xscale="log", yscale="log", xlim=(1, 10), ylim=(1e-3, 1))
        ax.text(0.5, 0.5, "no clouds", transform=ax.transAxes, ha="center")
    ax.set(xlabel="cloud size s (cells)", ylabel="clouds per step per unit size",
           title=title or "cloud-size distribution")
    ax.grid(True, which="both", alpha=0.3)
    _save(fig, out)
