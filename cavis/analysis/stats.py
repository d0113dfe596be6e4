"""Cloud statistics per recorded step, as pandas tables.

:func:`~cavis.analysis.run_statistics` reads a run (its Dataset, a selection of one or a run file's path: see
:mod:`cavis.analysis.sources`) once and returns its tables; its per-step
table alone is :func:`~cavis.analysis.statistics`. The per-step columns (:data:`~cavis.analysis.stats.COLUMNS`),
indexed by ``step``:

``time``
    Simulated seconds: step / the scene's steps per second.
``hum, act, cld, ext``
    Number of cells with that bit set.
``cover``
    Cloud cover: the fraction of columns (i, j) holding ``cld`` anywhere in
    z, as seen from the ground.
``volume_fraction``
    ``cld / (nx * ny * nz)``.
``n_metaballs, mean_q``
    Lattice points with center density q > 0 (eq. 7 in docs/method.md, 'The
    continuous density'; effective radius D) and the mean q over them (NaN
    when there are none).
``top_mean, top_max``
    Cloud-top height: the world z of the lattice point of the highest
    ``cld`` cell of each cloudy column, averaged over the cloudy columns, and
    its maximum (NaN when there is no cloud).
``at_ceiling``
    Whether some cloud reaches the lattice's top layer, where the lattice
    (not the physics) stops its growth.
``n_clouds, size_mean, size_max``
    Connected clouds (:mod:`cavis.analysis.components`, 6- or
    26-connected: ``connectivity``) of at least ``min_size`` cells: their
    number, mean and largest size in cells (NaN and 0 when there is none).
``n_specks, speck_cells``
    The smaller components, counted apart: their number and cells.

The other tables (docs/analysis.md, 'Statistics as tables'): ``clouds`` (:data:`CLOUD_COLUMNS`,
clouds numbered 1, 2, ... by decreasing size, ``track`` of :mod:`cavis.analysis.tracking`),
``lifetimes`` (:meth:`cavis.analysis.tracking.Tracker.lifetimes`), ``regions`` (per step and
control point: :data:`REGION_COLUMNS`), ``profiles`` (:data:`PROFILE_COLUMNS`) and ``heights``
(:data:`HEIGHT_COLUMNS`). World z is the geometry's: origin z + spacing * k for layer index k.
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np

from ..automaton.control import controls_at, region_cells
from ..errors import CavisError, CavisWarning
from ..metaball.center import ball_reach, density_summary
from .components import check_connectivity, label_zyx
from .sources import resolve
from .tracking import Tracker

#: the per-step columns of :func:`~cavis.analysis.statistics`, in order
COLUMNS = ("time", "hum", "act", "cld", "ext", "cover", "volume_fraction", "n_metaballs", "mean_q", "top_mean",
           "top_max", "at_ceiling", "n_clouds", "size_mean", "size_max", "n_specks", "speck_cells")

#: columns of the ``regions`` table after ``step`` and ``control``
REGION_COLUMNS = ("cells", "cld", "volume_fraction")
#: columns of the ``clouds`` table
CLOUD_COLUMNS = ("step", "cloud", "size", "track", "base", "top")
#: columns of the ``profiles`` table
PROFILE_COLUMNS = ("step", "z", "cells", "cloud_fraction")
#: columns of the ``heights`` table
HEIGHT_COLUMNS = ("z", "cloud_fraction", "bases", "tops", "base_fraction", "top_fraction")


#: fewer recorded states than this make a time series and tracks say little (:func:`~cavis.analysis.stats.sparse_run_notes`)
MIN_STATES = 3
#: how the note on steps more than one apart begins (it concerns the tracks only)
GAP_NOTE = "saved states are up to"


def sparse_run_notes(steps, steps_per_second):
    """What the recorded ``steps`` (increasing) of a run limit in its statistics, one line each (empty when nothing).

    Returns
    -------
    list of str
        Fewer than :data:`~cavis.analysis.stats.MIN_STATES` states: the time series is a line
        between them. Steps more than one apart: clouds are tracked across
        the gap (a cloud that appears and vanishes inside it is missed, two
        clouds may be taken for one) and lifetimes come in multiples of the
        gap's time.
    """
    steps = np.asarray(steps, np.int64)
    notes = []
    if len(steps) < MIN_STATES:
        notes.append(f"only {len(steps)} saved state{'s' if len(steps) != 1 else ''}: time series and tracks need "
                     f"at least {MIN_STATES} (save more, e.g. cavis simulate --save-every 1)")
    gaps = np.diff(steps)
    if gaps.size and gaps.max() > 1:
        gap = int(gaps.max())
        notes.append(f"{GAP_NOTE} {gap} steps apart: clouds are tracked across the gap and lifetimes "
                     f"come in steps of {gap / steps_per_second:g} s (save every step to track them)")
    return notes


class RunStatistics(NamedTuple):
    """The tables of :func:`~cavis.analysis.run_statistics`, each a :class:`pandas.DataFrame`.

    Attributes
    ----------
    steps : pandas.DataFrame
        One row per recorded step (:data:`~cavis.analysis.stats.COLUMNS`), indexed by ``step``;
        ``steps.attrs`` holds ``name``, ``shape``, ``ceiling`` (world z of
        the top layer), ``spacing``, ``min_size``, ``connectivity`` and
        ``steps_per_second``, and so do the attrs of ``profiles`` and ``heights``.
    clouds : pandas.DataFrame
        :data:`~cavis.analysis.stats.CLOUD_COLUMNS`: one row per cloud of every step.
    lifetimes : pandas.DataFrame
        One row per track, indexed by ``track``.
    regions : pandas.DataFrame
        ``step, control`` and :data:`~cavis.analysis.stats.REGION_COLUMNS`; empty without control points.
    profiles : pandas.DataFrame
        :data:`~cavis.analysis.stats.PROFILE_COLUMNS`: one row per step and lattice layer.
    heights : pandas.DataFrame
        :data:`~cavis.analysis.stats.HEIGHT_COLUMNS`: one row per lattice layer.
    """

    steps: object
    clouds: object
    lifetimes: object
    regions: object
    profiles: object
    heights: object


def column_tops(cld):
    """Cloudy columns and cloud tops of a (nz, ny, nx) lattice.

    Scans z from the top down: the columns first seen in layer k have their
    top there. Returns the number of columns holding cloud, the sum over them
    of their top layer index k, and the highest k holding cloud (-1: none).
    """
    seen = np.zeros(cld.shape[1:], bool)
    columns = top_sum = 0
    top_max = -1
    for k in range(cld.shape[0] - 1, -1, -1):
        new = cld[k] & ~seen
        count = int(np.count_nonzero(new))
        if count:
            columns += count
            top_sum += k * count
            top_max = max(top_max, k)
            seen |= new
    return columns, top_sum, top_max


def _metaballs(cld, radius_cells, z0, z1):
    """Metaball count and mean q; only layers z0 - reach .. z1 + reach can hold q > 0."""
    m = ball_reach(radius_cells)
    lo, hi = max(z0 - m, 0), min(z1 + m, cld.shape[0])
    n, total = density_summary(cld, radius_cells, planes=(lo, hi))  # a ball is symmetric: any axis order
    return n, total / n if n else float("nan")


class _Pass:
    """The state carried from one recorded step to the next."""

    def __init__(self, geometry, min_size, regions, interval=None, *, connectivity=6):
        self.geometry = geometry
        self.min_size = min_size
        self.connectivity = connectivity
        nz = geometry.shape[2]
        self.bases = np.zeros(nz, np.int64)  # clouds of every step by the layer of their lowest cells
        self.tops = np.zeros(nz, np.int64)
        self.tracker = Tracker(interval)
        self.prev = None  # the last step's (first cloudy layer, labels of its cloudy layers, label -> cloud)
        self.regions = regions
        self._boxes = {}

    def measure(self, step, counts, cld):
        g = self.geometry
        nx, ny, nz = g.shape
        # the labeling and the scans only need the layers that hold cloud
        layers = np.flatnonzero(cld.reshape(nz, -1).any(axis=1))
        z0, z1 = (int(layers[0]), int(layers[-1]) + 1) if layers.size else (0, 0)
        part = cld[z0:z1]
        columns, top_sum, top_max = column_tops(part)
        top_max = top_max + z0 if columns else -1
        top_sum += z0 * columns
        labels, lut, n = label_zyx(part, g.periodic, self.connectivity)
        flat = np.flatnonzero(part)
        layer = flat // (nx * ny)  # in part: the layer index less z0
        profile = np.zeros(nz, np.int64)
        profile[z0:z1] = np.bincount(layer, minlength=z1 - z0)
        cells = labels.ravel()[flat]
        raw_sizes = np.bincount(cells, minlength=lut.size)
        sizes = np.bincount(lut, weights=raw_sizes, minlength=n + 1).astype(np.int64)[1:]
        # clouds numbered 1.. by decreasing size (ties: in labeling order), specks 0
        order = np.argsort(-sizes, kind="stable")
        n_clouds = int(np.count_nonzero(sizes >= self.min_size))
        number = np.zeros(n + 1, np.int64)
        number[order[:n_clouds] + 1] = np.arange(1, n_clouds + 1)
        cloud_lut = number[lut]  # cc3d label -> cloud number
        after = cloud_lut[cells]
        cloud_sizes = np.concatenate([[0], sizes[order[:n_clouds]]])
        tracks = self.tracker.update(step, self._before(flat, z0), after, cloud_sizes)
        base, top = self._extents(after, layer + z0, n_clouds)
        self.prev = (z0, labels, cloud_lut)
        n_mb, mean_q = _metaballs(cld, g.radius / g.spacing, z0, z1)
        kept = cloud_sizes[1:]
        row = dict(
            time=float(g.time(step)),
            **counts,
            cover=columns / (nx * ny),
            volume_fraction=counts["cld"] / (nx * ny * nz),
            n_metaballs=n_mb,
            mean_q=mean_q,
            top_mean=float(g.world_z(top_sum / columns)) if columns else float("nan"),
            top_max=float(g.world_z(top_max)) if columns else float("nan"),
            at_ceiling=top_max == nz - 1,
            n_clouds=n_clouds,
            size_mean=float(kept.mean()) if n_clouds else float("nan"),
            size_max=int(kept[0]) if n_clouds else 0,
            n_specks=n - n_clouds,
            speck_cells=counts["cld"] - int(kept.sum()),
        )
        clouds = (np.full(n_clouds, step), np.arange(1, n_clouds + 1), kept, tracks[1:], g.world_z(base),
                  g.world_z(top))
        return row, clouds, profile, self._regions(step, cld) if self.regions else []

    def _extents(self, number, k, n_clouds):
        """Lowest and highest layer index of each cloud 1..n (``number`` and ``k``: per cell), counted in ``bases``, ``tops``."""
        base = np.full(n_clouds + 1, self.geometry.shape[2], np.int64)
        top = np.full(n_clouds + 1, -1, np.int64)
        np.minimum.at(base, number, k)
        np.maximum.at(top, number, k)
        base, top = base[1:], top[1:]
        self.bases += np.bincount(base, minlength=self.bases.size)
        self.tops += np.bincount(top, minlength=self.tops.size)
        return base, top

    def _before(self, flat, z0):
        """The last step's cloud number at this step's cloud cells (flat in layers z0..)."""
        if self.prev is None:
            return np.zeros(flat.size, np.int64)
        prev_z0, labels, cloud_lut = self.prev
        if z0 == prev_z0 and flat.size and flat[-1] < labels.size:  # the usual case: all inside
            return cloud_lut[labels.ravel()[flat]]
        index = flat + (z0 - prev_z0) * labels[0].size if labels.size else flat
        inside = (index >= 0) & (index < labels.size)
        before = np.zeros(flat.size, np.int64)
        before[inside] = cloud_lut[labels.ravel()[index[inside]]]
        return before

    def _box(self, c, center, radius):
        """A control point's region as a box of (z, y, x) slices and the mask of its cells in it."""
        g = self.geometry
        key = (c, *center.tolist(), float(radius))
        if key not in self._boxes:
            self._boxes = {k: v for k, v in self._boxes.items() if k[0] != c}
            nx, ny, _ = g.shape
            cells = region_cells(center, radius, g.shape, g.spacing, g.origin)
            zyx = np.array(np.divmod(cells, nx * ny)[0]), *np.divmod(cells % (nx * ny), nx)
            box = tuple(slice(int(v.min()), int(v.max()) + 1) for v in zyx) if cells.size else (slice(0, 0),) * 3
            mask = np.zeros(tuple(s.stop - s.start for s in box), bool)
            if cells.size:
                mask[tuple(v - s.start for v, s in zip(zyx, box))] = True
            self._boxes[key] = box, mask
        return self._boxes[key]

    def _regions(self, step, cld):
        controls = controls_at(self.geometry.control, step)
        rows = []
        for c, (center, radius) in enumerate(zip(controls.position, controls.radius)):
            box, mask = self._box(c, center, radius)
            cells = int(np.count_nonzero(mask))
            inside = int(np.count_nonzero(cld[box] & mask))
            rows.append((step, c, cells, inside, inside / cells if cells else np.nan))
        return rows


def run_statistics(source, *, min_size=2, connectivity=6, regions=None, callback=None):
    """Read a run once and return its statistics tables.

    Parameters
    ----------
    source : xarray.Dataset, str or os.PathLike
        A run (:func:`cavis.open_run`, :func:`cavis.simulate`) or a selection of one
        (``run.sel(step=slice(a, b))``, ``run.isel(z=slice(2, None))``: a selection keeps its
        world place), or a run file's path, opened and closed here (:mod:`cavis.analysis.sources`).
    min_size : int
        Smallest component counted as a cloud (>= 1); smaller ones are
        specks, counted apart and not tracked.
    connectivity : int
        Which cells are neighbors in a cloud: 6 (faces, the default) or 26
        (faces, edges and corners); the clouds, their sizes and tracks, and
        the cloud bases and tops follow it.
    regions : bool, optional
        Per-control-point table (default: when the scene has control points).
    callback : callable, optional
        Called as ``callback(step)`` after each recorded step.

    Returns
    -------
    RunStatistics
        ``steps``, ``clouds``, ``lifetimes``, ``regions``, ``profiles``, ``heights`` DataFrames.

    Warns
    -----
    CavisWarning
        The recorded steps limit what the tables say: fewer than
        :data:`~cavis.analysis.stats.MIN_STATES`, or steps more than one apart (:func:`~cavis.analysis.stats.sparse_run_notes`).

    Examples
    --------
    >>> import cavis
    >>> from cavis import analysis
    >>> run = cavis.simulate(cavis.default_scene(), 20)
    >>> tables = analysis.run_statistics(run)
    >>> tables.steps[["cover", "n_clouds"]].shape
    (21, 2)
    """
    import pandas as pd

    if isinstance(min_size, bool) or not isinstance(min_size, (int, np.integer)) or min_size < 1:
        raise CavisError(f"min_size must be an integer >= 1, got {min_size!r}")
    connectivity = check_connectivity(connectivity)
    geometry, frames, interval = resolve(source)
    if regions is None:
        regions = bool(geometry.control)
    work = _Pass(geometry, int(min_size), regions, interval, connectivity=connectivity)
    index, rows, clouds, profiles, region_rows = [], [], [], [], []
    for step, counts, cld in frames:
        row, cloud_rows, profile, reg = work.measure(step, counts, cld)
        index.append(step)
        rows.append(row)
        clouds.append(cloud_rows)
        profiles.append(profile)
        region_rows.extend(reg)
        if callback is not None:
            callback(step)
    attrs = dict(name=geometry.name, shape=geometry.shape, ceiling=geometry.ceiling, spacing=geometry.spacing,
                 min_size=int(min_size), connectivity=connectivity, steps_per_second=geometry.steps_per_second)
    table = pd.DataFrame(rows, index=pd.Index(np.asarray(index, np.int64), name="step"), columns=list(COLUMNS))
    parts = [np.concatenate([c[i] for c in clouds]) for i in range(len(CLOUD_COLUMNS))]
    cloud_table = pd.DataFrame(dict(zip(CLOUD_COLUMNS, parts)))
    region_table = pd.DataFrame(region_rows, columns=["step", "control", *REGION_COLUMNS])
    profile_table, height_table = _layer_tables(geometry, index, np.array(profiles), work.bases, work.tops)
    for part in (table, profile_table, height_table):
        part.attrs.update(attrs)
    for note in sparse_run_notes(index, geometry.steps_per_second):
        warnings.warn(note, CavisWarning, stacklevel=2)
    return RunStatistics(table, cloud_table, work.tracker.lifetimes(geometry.steps_per_second), region_table,
                         profile_table, height_table)


def _layer_tables(geometry, steps, cells, bases, tops):
    """The ``profiles`` and ``heights`` tables from the cld cells of each step and layer, (steps, nz)."""
    import pandas as pd

    nx, ny, nz = geometry.shape
    z = geometry.world_z(np.arange(nz))
    fraction = cells / (nx * ny)
    profiles = pd.DataFrame(dict(zip(PROFILE_COLUMNS, (np.repeat(np.asarray(steps, np.int64), nz),
                                                       np.tile(z, len(steps)), cells.ravel(), fraction.ravel()))))
    n_clouds = bases.sum()
    with np.errstate(invalid="ignore", divide="ignore"):
        shares = (bases / n_clouds, tops / n_clouds)
    heights = pd.DataFrame(dict(zip(HEIGHT_COLUMNS, (z, mean_profile(profiles).to_numpy(), bases, tops, *shares))))
    return profiles, heights


def mean_profile(profiles):
    """The cloud fraction of each layer averaged over the recorded steps.

    Parameters
    ----------
    profiles : pandas.DataFrame
        The ``profiles`` table of :func:`~cavis.analysis.run_statistics`.

    Returns
    -------
    pandas.Series
        ``cloud_fraction`` indexed by ``z``, from the bottom up.
    """
    return profiles.groupby("z", sort=True)["cloud_fraction"].mean()


def statistics(source, **options):
    """Per-step cloud statistics of a run, as a DataFrame indexed by step.

    Parameters
    ----------
    source, **options
        As in :func:`~cavis.analysis.run_statistics`.

    Returns
    -------
    pandas.DataFrame
        The ``steps`` table of :func:`~cavis.analysis.run_statistics` (columns :data:`~cavis.analysis.stats.COLUMNS`).

    Examples
    --------
    >>> import cavis
    >>> from cavis.analysis import statistics
    >>> table = statistics(cavis.simulate(cavis.default_scene(), 10))
    >>> list(table.index[:3]), "time" in table
    ([0, 1, 2], True)
    """
    with warnings.catch_warnings():  # the table has no tracks: only the note on too few states concerns it
        warnings.filterwarnings("ignore", message=GAP_NOTE, category=CavisWarning)
        return run_statistics(source, **options).steps


def size_distribution(sizes, n_steps=1):
    """Histogram of cloud sizes in logarithmic bins [2^m, 2^(m+1)).

    Parameters
    ----------
    sizes : array_like of int
        Cloud sizes in cells (>= 1), e.g. ``tables.clouds["size"]``.
    n_steps : int
        Number of steps the sizes were pooled from.

    Returns
    -------
    lo, hi : numpy.ndarray
        Bin edges (sizes lo <= s < hi), for the bins that hold a cloud.
    density : numpy.ndarray
        Clouds per step per unit size in each bin: count / (hi - lo) / n_steps,
        so a power law N(s) ~ s^-tau is a straight line on log-log axes.
    """
    sizes = np.asarray(sizes, dtype=np.int64)
    if sizes.size and sizes.min() < 1:
        raise CavisError(f"cloud sizes must be >= 1, got {sizes.min()}")
    if n_steps < 1:
        raise CavisError(f"n_steps must be >= 1, got {n_steps}")
    if sizes.size == 0:
        empty = np.zeros(0)
        return empty, empty, empty
    m = np.frexp(sizes.astype(np.float64))[1] - 1  # exact floor(log2 s)
    counts = np.bincount(m)
    keep = np.flatnonzero(counts)
    lo = np.left_shift(1, keep).astype(np.float64)
    return lo, 2 * lo, counts[keep] / lo / n_steps
