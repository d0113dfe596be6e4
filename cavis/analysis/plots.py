"""Matplotlib plots of cloud statistics.

Each function draws on the Axes it is given (``ax=``), or on a new Figure
on the Agg canvas (no pyplot, no global backend switch, so it works without
a display and beside any other matplotlib use), and returns what it drew on;
``out=`` also writes that figure, atomically, in the format its extension
names (:data:`~cavis.analysis.plots.FORMATS`: PNG, or PDF and SVG as vector figures for papers).
"""

from __future__ import annotations

import numpy as np

from ..atomic import atomic_path
from ..errors import CavisError
from . import palette
from .compare import LEVEL, summarize
from .stats import mean_profile, size_distribution

#: the panels of :func:`~cavis.analysis.plot_timeseries`: name -> (title, y label, columns)
PANELS = {
    "cells": ("cells with each bit set", "cells", palette.STATES),
    "cover": ("cover and volume", "fraction", ("cover", "volume_fraction")),
    "tops": ("cloud-top height", "z (world units)", ("top_mean", "top_max")),
    "clouds": ("connected clouds", "count", ("n_clouds", "n_specks")),
    "sizes": ("cloud size", "cells", ("size_mean", "size_max")),
    "metaballs": ("metaballs and mean q", "metaballs (q > 0)", ("n_metaballs", "mean_q")),
}

#: legend label of each plotted column
LABELS = {
    **{name: name for name in palette.STATES},
    "cover": "cloud cover (columns)",
    "volume_fraction": "volume fraction",
    "top_mean": "mean",
    "top_max": "max",
    "n_clouds": "clouds",
    "n_specks": "specks",
    "size_mean": "mean",
    "size_max": "largest",
    "n_metaballs": "metaballs",
    "mean_q": "mean q",
}


#: file extension -> (matplotlib format, metadata that would change the bytes on every save, left out)
FORMATS = {".png": ("png", {}), ".pdf": ("pdf", {"CreationDate": None}), ".svg": ("svg", {"Date": None})}


def new_figure(width=6.0, height=4.5):
    """A Figure on the Agg canvas (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100, layout="tight")  # constrained: twice the time
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, out):
    """Write ``fig`` to ``out``, atomically, as PNG, PDF or SVG by its extension.

    The same figure gives the same bytes: the formats' dates are left out
    and SVG's element ids are salted with a fixed text. An extension other
    than those of :data:`~cavis.analysis.plots.FORMATS` raises CavisError.
    """
    import os

    import matplotlib

    ext = os.path.splitext(os.fspath(out))[1].lower()
    if ext not in FORMATS:
        raise CavisError(f"{os.fspath(out)!r}: a plot is written as {', '.join(FORMATS)}, by its extension; "
                         f"got {ext or 'none'!r}")
    fmt, metadata = FORMATS[ext][0], dict(FORMATS[ext][1])
    with matplotlib.rc_context({"svg.hashsalt": "cavis"}), atomic_path(out) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format=fmt, metadata=metadata)


def _rgb(name):
    return tuple(c / 255 for c in palette.COLORS[name])


def _color(column):
    if column in palette.COLORS:
        return _rgb(column)
    return {"cover": "k", "top_max": "k", "size_max": "k", "n_clouds": "k", "n_metaballs": "k",
            "mean_q": _rgb("act"), "n_specks": "0.55"}.get(column, _rgb("cld"))


def _time_axis(ax, table):
    """A second x axis on top in simulated seconds (the ``time`` column is step / steps per second)."""
    rate = table.attrs.get("steps_per_second")
    if rate:
        ax.secondary_xaxis("top", functions=(lambda s: s / rate, lambda t: t * rate)).set_xlabel("time (s)")


def _edges(centers, width=None):
    """Edges of the cells around increasing ``centers``: halfway between neighbors, the ends ``width`` / 2 out.

    ``width`` defaults to the smallest gap between centers (1 for a single center).
    """
    centers = np.asarray(centers, np.float64)
    if width is None:
        width = np.diff(centers).min() if centers.size > 1 else 1.0
    return np.concatenate([[centers[0] - width / 2], (centers[1:] + centers[:-1]) / 2, [centers[-1] + width / 2]])


def shade_steps(ax, steps, flags, label):
    """Shade the runs of recorded steps where ``flags`` holds, each from halfway to its neighbors.

    A single flagged step gets a band as wide as its interval, not a line of width 0.
    """
    flags = np.asarray(flags, bool)
    if not flags.any():
        return
    edges = _edges(steps)
    change = np.flatnonzero(np.diff(np.concatenate([[0], flags.astype(np.int8), [0]])))
    for n, (a, b) in enumerate(zip(change[::2], change[1::2])):
        ax.axvspan(edges[a], edges[b], color="tab:red", alpha=0.15, lw=0, label=label if n == 0 else None)


def _panel_axes(ax, n, what, *, columns, size):
    """The figure and ``n`` Axes to draw on: the given ones (as many as needed), or a new grid.

    ``what`` names the panels in the message when the count is wrong; a new
    figure has at most ``columns`` panels a row, each ``size`` inches.
    """
    if ax is not None:
        axes = list(np.ravel([ax]))
        if len(axes) != n:
            raise CavisError(f"{n} {what} need as many Axes, got {len(axes)}")
        return axes[0].figure, axes
    columns = min(columns, n)
    rows = -(-n // columns)
    fig = new_figure(size[0] * columns, size[1] * rows)
    axes = list(np.ravel(fig.subplots(rows, columns, squeeze=False)))
    for extra in axes[n:]:
        extra.remove()
    return fig, axes[:n]


def _panel(ax, table, name):
    title, ylabel, columns = PANELS[name]
    step = np.asarray(table.index)
    if name == "metaballs":
        ax.plot(step, table["n_metaballs"], color="k", label=LABELS["n_metaballs"])
        twin = ax.twinx()
        twin.plot(step, table["mean_q"], color=_rgb("act"), label=LABELS["mean_q"])
        twin.set(ylabel="mean q", ylim=(0, 1.05))
        ax.legend(handles=ax.lines + twin.lines, fontsize="small")
    else:
        for column in columns:
            ax.plot(step, table[column], color=_color(column), ls="--" if column in ("top_max", "size_max") else "-",
                    label=LABELS[column])
        if name == "tops":  # the lattice ceiling, and the steps where cloud tops touch it
            if table.attrs.get("ceiling") is not None:
                ax.axhline(table.attrs["ceiling"], color="0.5", lw=0.8, ls=":", label="lattice ceiling")
            shade_steps(ax, table.index, table["at_ceiling"], "tops at the ceiling")
        if name == "sizes" and np.nanmax(table["size_max"], initial=0) > 0:
            ax.set_yscale("log")
        if name == "cover":
            ax.set_ylim(0, max(1e-3, 1.05 * np.nanmax(table["cover"], initial=0)))
        ax.legend(fontsize="small")
    connectivity = table.attrs.get("connectivity")
    if name == "clouds" and connectivity:
        title = f"{title} ({connectivity}-connected)"
    ax.set(title=title, ylabel=ylabel, xlabel="step")


def plot_timeseries(table, panels=tuple(PANELS), *, ax=None, title=None, out=None):
    """Plot the per-step quantities against the step.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`cavis.analysis.statistics` (indexed by step).
    panels : sequence of str
        Names of :data:`~cavis.analysis.plots.PANELS`, in order.
    ax : matplotlib.axes.Axes or sequence of Axes, optional
        One Axes per panel; default a new Figure with the panels in rows of three.
    title : str, optional
    out : str or os.PathLike, optional
        File to write: .png, .pdf or .svg (:data:`~cavis.analysis.plots.FORMATS`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Examples
    --------
    >>> fig = plot_timeseries(table, ["cover", "tops"])          # doctest: +SKIP
    >>> plot_timeseries(table, ["cover"], ax=my_axes)            # doctest: +SKIP
    """
    panels = list(panels)
    unknown = [p for p in panels if p not in PANELS]
    if unknown or not panels:
        raise CavisError(f"unknown panel {unknown[0] if unknown else None!r} (known: {', '.join(PANELS)})")
    fig, axes = _panel_axes(ax, len(panels), "panels", columns=3, size=(4, 3.5))
    for a, name in zip(axes, panels):
        _panel(a, table, name)
    _time_axis(axes[0], table)
    if title:
        fig.suptitle(title)
    if out is not None:
        save_figure(fig, out)
    return fig


def fit_power_law(lo, hi, density):
    """Least-squares slope of log density against log bin center.

    Returns ``tau``, the exponent of N(s) ~ s^-tau (NaN with fewer than three
    bins), and the ``amplitude``, N at s = 1 of the fitted line.
    """
    if len(density) < 3:
        return float("nan"), float("nan")
    x = np.log(np.sqrt(lo * hi))
    slope, intercept = np.polyfit(x, np.log(density), 1)
    return float(-slope), float(np.exp(intercept))


def _axes(ax, width=6.0, height=4.5):
    return new_figure(width, height).subplots() if ax is None else ax


#: the end of the docstring of a plot on one Axes, ``{axes}`` there (:func:`_one_axes`)
_AXES_DOC = """ax : matplotlib.axes.Axes, optional
    title : str, optional
    out : str or os.PathLike, optional
        File to write, .png, .pdf or .svg (of the Axes' figure).

    Returns
    -------
    matplotlib.axes.Axes"""


def _one_axes(plot):
    """``plot``, its docstring's ``{axes}`` spelled out as :data:`_AXES_DOC`: the parameters every plot on one Axes takes."""
    if plot.__doc__:  # None under python -OO
        plot.__doc__ = plot.__doc__.replace("{axes}", _AXES_DOC)
    return plot


@_one_axes
def plot_size_distribution(clouds, n_steps, *, ax=None, title=None, out=None):
    """Plot the cloud-size distribution on log-log axes.

    Sizes of all recorded steps are pooled in logarithmic bins
    (:func:`~cavis.analysis.size_distribution`); with three or more
    bins a power law N(s) ~ s^-tau is fitted and drawn.

    Parameters
    ----------
    clouds : pandas.DataFrame
        The ``clouds`` table of :func:`cavis.analysis.run_statistics`.
    n_steps : int
        Number of recorded steps the clouds come from.
    {axes}
    """
    ax = _axes(ax)
    sizes = np.asarray(clouds["size"], np.int64)
    lo, hi, density = size_distribution(sizes, max(1, int(n_steps)))
    if density.size:
        center = np.sqrt(lo * hi)
        ax.loglog(center, density, "o", color=_rgb("cld"), label=f"{sizes.size} clouds")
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
    if out is not None:
        save_figure(ax.figure, out)
    return ax


@_one_axes
def plot_lifetimes(lifetimes, *, ax=None, seconds=True, title=None, out=None):
    """Plot the distribution of cloud lifetimes (:mod:`cavis.analysis.tracking`) on log-log axes.

    Lifetimes (whole steps) are counted in the logarithmic bins of
    :func:`~cavis.analysis.size_distribution`, as tracks per unit
    lifetime, so a power law is a straight line. Each kind of track
    (:data:`~cavis.analysis.tracking.KINDS`) is drawn apart: whole clouds
    (appeared to vanished), fragments (born by a split or ended by a merge:
    pieces of a cloud system, whose lifetime is between two of its changes)
    and censored tracks (open markers: lower bounds), so neither of the
    last two biases the lifetimes of clouds.

    Parameters
    ----------
    lifetimes : pandas.DataFrame
        The ``lifetimes`` table of :func:`cavis.analysis.run_statistics`.
    seconds : bool
        Lifetimes in simulated seconds (needs ``lifetime_s``), else in steps.
    {axes}
    """
    ax = _axes(ax)
    steps = np.asarray(lifetimes["lifetime"], np.int64)
    kinds = np.asarray(lifetimes["kind"].astype(str))
    scale, unit = 1.0, "steps"
    if seconds and "lifetime_s" in lifetimes and steps.size:
        scale, unit = float(np.asarray(lifetimes["lifetime_s"])[0] / steps[0]), "s"
    drawn = False
    for kind, style, label in (("whole", dict(color=_rgb("cld")), "whole clouds (appeared to vanished)"),
                               ("fragment", dict(marker="s", color=_rgb("act")), "fragments (split or merged)"),
                               ("censored", dict(mfc="none", color="k"), "censored (lower bounds)")):
        chosen = kinds == kind
        lo, hi, density = size_distribution(steps[chosen])
        if density.size:
            style.setdefault("marker", "o")
            ax.loglog(np.sqrt(lo * hi) * scale, density / scale, ls="none", label=f"{int(chosen.sum())} {label}",
                      **style)
            drawn = True
    if drawn:
        ax.legend()
    else:
        ax.set(xscale="log", yscale="log", xlim=(1, 10), ylim=(1e-3, 1))
        ax.text(0.5, 0.5, "no tracks", transform=ax.transAxes, ha="center")
    ax.set(xlabel=f"lifetime ({unit})", ylabel=f"tracks per unit lifetime (1/{unit})",
           title=title or "cloud lifetimes (overlap tracking)")
    ax.grid(True, which="both", alpha=0.3)
    if out is not None:
        save_figure(ax.figure, out)
    return ax


def _layer_width(table):
    """The lattice spacing in z: the table's ``spacing`` attribute, else the gap between its layers."""
    spacing = table.attrs.get("spacing")
    if spacing:
        return float(spacing)
    z = np.unique(np.asarray(table["z"], np.float64))
    return float(np.diff(z).min()) if z.size > 1 else 1.0


@_one_axes
def plot_profiles(profiles, *, ax=None, title=None, out=None):
    """Plot the cloud fraction against height: its mean over the recorded steps and their range.

    Parameters
    ----------
    profiles : pandas.DataFrame
        The ``profiles`` table of :func:`cavis.analysis.run_statistics`.
    {axes}
    """
    ax = _axes(ax, 4.5, 4.5)
    by_layer = profiles.groupby("z", sort=True)["cloud_fraction"]
    z = by_layer.min().index.to_numpy()
    n_steps = profiles["step"].nunique()
    ax.fill_betweenx(z, by_layer.min(), by_layer.max(), color=_rgb("cld"), alpha=0.25, lw=0,
                     label=f"range over {n_steps} recorded step{'s' if n_steps != 1 else ''}")
    ax.plot(mean_profile(profiles), z, color=_rgb("cld"), lw=2, marker="o", ms=3, label="mean")
    ax.set(xlabel="cloud fraction of the layer (cld cells / nx ny)", ylabel="z (world units)",
           title=title or "cloud-fraction profile")
    ax.set_xlim(0, max(1e-3, 1.05 * by_layer.max().max()))
    ax.set_ylim(z[0] - _layer_width(profiles) / 2, z[-1] + _layer_width(profiles) / 2)
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    if out is not None:
        save_figure(ax.figure, out)
    return ax


@_one_axes
def plot_time_height(profiles, *, ax=None, title=None, out=None):
    """Draw the cloud fraction of each layer over time as an image: step across, height up.

    Each recorded step spans from halfway to its neighbors, each layer one
    lattice spacing around its world z.

    Parameters
    ----------
    profiles : pandas.DataFrame
        The ``profiles`` table of :func:`cavis.analysis.run_statistics`.
    {axes}
    """
    ax = _axes(ax, 8.0, 4.0)
    image = profiles.pivot(index="z", columns="step", values="cloud_fraction").sort_index()
    steps, z = image.columns.to_numpy(), image.index.to_numpy()
    mesh = ax.pcolormesh(_edges(steps), _edges(z, _layer_width(profiles)), image.to_numpy(), cmap="viridis",
                         vmin=0, vmax=max(1e-3, float(np.nanmax(image.to_numpy(), initial=0))), rasterized=True)
    ax.figure.colorbar(mesh, ax=ax, label="cloud fraction of the layer")
    ax.set(xlabel="step", ylabel="z (world units)", title=title or "cloud fraction against time and height")
    _time_axis(ax, profiles)
    if out is not None:
        save_figure(ax.figure, out)
    return ax


@_one_axes
def plot_cloud_heights(heights, *, ax=None, title=None, out=None):
    """Plot the distributions of cloud bases and cloud tops over the lattice's layers.

    Parameters
    ----------
    heights : pandas.DataFrame
        The ``heights`` table of :func:`cavis.analysis.run_statistics`:
        each layer's share of the clouds based (``base_fraction``) and
        topped (``top_fraction``) there.
    {axes}
    """
    ax = _axes(ax, 4.5, 4.5)
    z = np.asarray(heights["z"], np.float64)
    width = _layer_width(heights)
    n_clouds = int(heights["bases"].sum())
    if n_clouds:
        ax.barh(z - width / 5, heights["base_fraction"], height=0.4 * width, color=_rgb("cld"), label="cloud bases")
        ax.barh(z + width / 5, heights["top_fraction"], height=0.4 * width, color="0.3", label="cloud tops")
        ax.legend(title=f"{n_clouds} clouds, all steps", fontsize="small")
    else:
        ax.text(0.5, 0.5, "no clouds", transform=ax.transAxes, ha="center")
    ax.set(xlabel="share of the clouds", ylabel="z (world units)", title=title or "cloud bases and tops",
           ylim=(z[0] - width / 2, z[-1] + width / 2))
    ax.grid(True, axis="x", alpha=0.3)
    if out is not None:
        save_figure(ax.figure, out)
    return ax


#: quantities of :func:`~cavis.analysis.plot_comparison` by default, with their titles and y labels
COMPARED = {
    "cover": ("cloud cover", "fraction of columns"),
    "volume_fraction": ("volume fraction", "fraction of cells"),
    "n_clouds": ("connected clouds", "count"),
    "top_mean": ("mean cloud-top height", "z (world units)"),
}


def plot_comparison(long, columns=tuple(COMPARED), *, ax=None, title=None, out=None):
    """Overlay the time series of several runs; for the seeds of one scene, their mean and its confidence interval.

    The band is :func:`~cavis.analysis.summarize`'s ``ci_low`` to
    ``ci_high``: the :data:`~cavis.analysis.compare.LEVEL` (95 %) confidence
    interval of the mean over the group's runs, by Student's t.

    Parameters
    ----------
    long : pandas.DataFrame
        From :func:`~cavis.analysis.combine` (columns ``run``, ``group``, ``step``, ...).
    columns : sequence of str
        Quantities, one panel each.
    ax : sequence of matplotlib.axes.Axes, optional
        One per quantity; default a new Figure.
    title : str, optional
    out : str or os.PathLike, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    columns = list(columns)
    missing = [c for c in columns if c not in long]
    if missing or not columns:
        raise CavisError(f"no column {missing[0] if missing else None!r} to compare")
    fig, axes = _panel_axes(ax, len(columns), "quantities", columns=2, size=(4.5, 3.5))
    summary = summarize(long, columns)
    colors = [f"C{n % 10}" for n in range(long["group"].nunique())]
    for n, (a, column) in enumerate(zip(axes, columns)):
        spread = False
        for color, (group, runs) in zip(colors, long.groupby("group", sort=False)):
            labels = runs["run"].unique()
            if len(labels) == 1:
                a.plot(runs["step"], runs[column], color=color, label=group)
                continue
            for _, one in runs.groupby("run", sort=False):
                a.plot(one["step"], one[column], color=color, lw=0.5, alpha=0.4)
            stats = summary.loc[group, column]
            steps = stats.index.to_numpy()
            a.plot(steps, stats["mean"], color=color, lw=2, label=f"{group}: mean")
            a.fill_between(steps, stats["ci_low"], stats["ci_high"], color=color, alpha=0.2, lw=0,
                           label=None if spread else f"{LEVEL:.0%} confidence interval of the mean")
            spread = True
        if column == "top_mean" and "at_ceiling" in long:
            touching = long.groupby("step")["at_ceiling"].any()
            shade_steps(a, touching.index, touching.to_numpy(), "a run's tops at the ceiling")
        name, ylabel = COMPARED.get(column, (column, column))
        a.set(title=name, xlabel="step", ylabel=ylabel)
        if n == 0:
            a.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    if out is not None:
        save_figure(fig, out)
    return fig
