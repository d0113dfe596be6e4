"""Cloud statistics per automaton step, computed on the bit-planes.

One value per recorded step (the columns of :data:`FIELDS`):

``hum, act, cld, ext``
    Number of cells with that bit set (a popcount of the packed planes).
``cover``
    Cloud cover: the fraction of columns (i, j) holding ``cld`` anywhere in z,
    as seen from the ground (popcount of the per-column OR of the planes).
``volume_fraction``
    ``cld / (nx * ny * nz)``.
``n_metaballs, mean_q``
    Lattice points with center density q > 0 (eq. 7 in docs/method.md,
    'The continuous density'; effective radius D) and the mean q over them
    (NaN when there are none).
``top_mean, top_max``
    Cloud-top height: the world z of the lattice point of the highest ``cld``
    cell of each cloudy column, averaged over the cloudy columns, and its
    maximum (NaN when there is no cloud). Found on the planes by scanning z
    downwards and counting the bits not seen above.
``n_clouds, size_mean, size_max``
    Connected clouds: components of ``cld`` under 6-connectivity (face
    neighbors only; cells touching along an edge or a corner are separate
    clouds), joined across the x and y wrap when the boundary is
    ``"periodic-xy"``; their number, mean and largest size in cells (NaN and 0
    when there is none).

Besides the per-step columns, ``sizes`` holds the size of every cloud of every
recorded step and ``sizes_step`` the step it belongs to: the raw material of
the size distribution (:func:`size_distribution`), the quantity Nagel and
Raschke's model was about.

The bit-plane layout is the automaton's: ``planes[name]`` is a uint64 array
shaped (nz, ny, nw), nw = ceil(nx / 64), cell x = 64 w + b at bit b, pad bits
0. :func:`frame_statistics` computes the same values from unpacked boolean
arrays (shaped (nx, ny, nz)); it serves saved series and is the reference the
bit-plane path is tested against.
"""

from __future__ import annotations

import csv

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..atomic import atomic_path
from ..errors import CavisError
from .palette import STATES

#: per-step columns of a statistics dict, in CSV order
FIELDS = (
    "step",
    "hum",
    "act",
    "cld",
    "ext",
    "cover",
    "volume_fraction",
    "n_metaballs",
    "mean_q",
    "top_mean",
    "top_max",
    "n_clouds",
    "size_mean",
    "size_max",
)

_INT_FIELDS = ("step", "hum", "act", "cld", "ext", "n_metaballs", "n_clouds", "size_max")

#: face neighbors only: the connectivity that defines one cloud
STRUCTURE = ndimage.generate_binary_structure(3, 1)


# --------------------------------------------------------------------------
# connected clouds
# --------------------------------------------------------------------------
def label_clouds(cld, periodic=False):
    """Label the connected clouds of a ``cld`` lattice.

    Parameters
    ----------
    cld : array_like of bool
        Shaped (nx, ny, nz).
    periodic : bool
        Join components that touch across the x and y wrap (the
        ``"periodic-xy"`` boundary); z never wraps.

    Returns
    -------
    labels : numpy.ndarray
        int array shaped like ``cld``: 0 outside clouds, 1..n inside.
    n : int
        Number of clouds.

    Examples
    --------
    >>> import numpy as np
    >>> cld = np.zeros((4, 1, 1), bool); cld[0] = cld[3] = True
    >>> label_clouds(cld)[1], label_clouds(cld, periodic=True)[1]
    (2, 1)
    """
    cld = np.asarray(cld, dtype=bool)
    if cld.ndim != 3:
        raise CavisError(f"cld must be a 3-d array (nx, ny, nz), got shape {cld.shape}")
    labels, n = ndimage.label(cld, structure=STRUCTURE)
    if not periodic or n == 0:
        return labels, int(n)
    heads, tails = [], []
    for axis in (0, 1):
        first = np.take(labels, 0, axis=axis)
        last = np.take(labels, -1, axis=axis)
        both = (first > 0) & (last > 0)
        heads.append(first[both])
        tails.append(last[both])
    heads = np.concatenate(heads) - 1
    tails = np.concatenate(tails) - 1
    graph = coo_matrix((np.ones(heads.size, np.int8), (heads, tails)), shape=(n, n))
    n, component = connected_components(graph, directed=False)
    lut = np.concatenate([[0], component + 1])
    return lut[labels], int(n)


def cloud_sizes(cld, periodic=False):
    """Return the size in cells of every connected cloud, largest first.

    Parameters
    ----------
    cld : array_like of bool
        Shaped (nx, ny, nz).
    periodic : bool
        As in :func:`label_clouds`.

    Returns
    -------
    numpy.ndarray
        int64 array, one entry per cloud.
    """
    labels, n = label_clouds(cld, periodic)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    return np.sort(sizes)[::-1].astype(np.int64)


# --------------------------------------------------------------------------
# one step
# --------------------------------------------------------------------------
def _metaball_stats(cld, radius_cells):
    # imported here: the metaball package is only needed for these two columns
    from ..metaball import center_density

    q = center_density(cld, radius_cells)
    inside = q > 0
    n = int(np.count_nonzero(inside))
    return n, float(q[inside].mean()) if n else float("nan")


def _frame(counts, shape, columns, top_sum, top_max, cld, *, radius, spacing, origin_z, periodic):
    """Assemble one step's values from the parts both paths compute."""
    nx, ny, nz = shape
    sizes = cloud_sizes(cld, periodic)
    n_mb, mean_q = _metaball_stats(cld, radius / spacing)
    row = dict(counts)
    row.update(
        cover=columns / (nx * ny),
        volume_fraction=counts["cld"] / (nx * ny * nz),
        n_metaballs=n_mb,
        mean_q=mean_q,
        top_mean=origin_z + spacing * top_sum / columns if columns else float("nan"),
        top_max=origin_z + spacing * top_max if columns else float("nan"),
        n_clouds=int(sizes.size),
        size_mean=float(sizes.mean()) if sizes.size else float("nan"),
        size_max=int(sizes[0]) if sizes.size else 0,
    )
    return row, sizes


def _check_state(state):
    missing = [name for name in STATES if name not in state]
    if missing:
        raise CavisError(f"state lacks the array {missing[0]!r}")
    shapes = {np.shape(state[name]) for name in STATES}
    if len(shapes) != 1 or len(next(iter(shapes))) != 3:
        raise CavisError(f"state arrays must share one 3-d shape, got {sorted(shapes)}")


def frame_statistics(state, *, radius=2.0, spacing=1.0, origin=(0.0, 0.0, 0.0), periodic=False):
    """Statistics of one state given as unpacked boolean arrays.

    Parameters
    ----------
    state : mapping
        Boolean arrays ``hum, act, cld, ext`` shaped (nx, ny, nz).
    radius : float
        Effective metaball radius D in world units.
    spacing : float
        Cell spacing h.
    origin : sequence of float
        World position of lattice point (0, 0, 0) (only z is used).
    periodic : bool
        ``True`` for the ``"periodic-xy"`` boundary (clouds join across the wrap).

    Returns
    -------
    row : dict
        The per-step quantities of :data:`FIELDS` except ``step``.
    sizes : numpy.ndarray
        Size of every cloud, largest first.
    """
    _check_state(state)
    bits = {name: np.asarray(state[name], dtype=bool) for name in STATES}
    cld = bits["cld"]
    counts = {name: int(np.count_nonzero(b)) for name, b in bits.items()}
    column = cld.any(axis=2)
    nz = cld.shape[2]
    top = nz - 1 - np.argmax(cld[:, :, ::-1], axis=2)
    top_sum = int(top[column].sum())
    top_max = int(top[column].max()) if column.any() else -1
    return _frame(
        counts, cld.shape, int(np.count_nonzero(column)), top_sum, top_max, cld,
        radius=radius, spacing=spacing, origin_z=float(origin[2]), periodic=periodic,
    )


def column_tops(cld_planes):
    """Cloudy columns and cloud tops from packed ``cld`` planes, without unpacking.

    Scans z from the top down; the bits of plane k not set in any plane above
    are the columns whose top is k.

    Parameters
    ----------
    cld_planes : numpy.ndarray
        uint64 array shaped (nz, ny, nw), pad bits 0.

    Returns
    -------
    columns : int
        Number of columns holding cloud (popcount of the OR over z).
    top_sum : int
        Sum over those columns of the top index k.
    top_max : int
        Highest k holding cloud, -1 when there is none.
    """
    seen = np.zeros(cld_planes.shape[1:], dtype=np.uint64)
    top_sum, top_max = 0, -1
    for k in range(cld_planes.shape[0] - 1, -1, -1):
        new = cld_planes[k] & ~seen
        count = int(np.bitwise_count(new).sum())
        if count:
            top_sum += k * count
            top_max = max(top_max, k)
            seen |= new
    return int(np.bitwise_count(seen).sum()), top_sum, top_max


def plane_statistics(planes, nx, *, radius=2.0, spacing=1.0, origin=(0.0, 0.0, 0.0), periodic=False):
    """Statistics of one state given as packed bit-planes.

    Counts, cover and tops come from popcounts and per-column ORs of the
    planes; only ``cld`` is unpacked, for the connected clouds and q.

    Parameters
    ----------
    planes : mapping
        uint64 arrays ``hum, act, cld, ext`` shaped (nz, ny, nw).
    nx : int
        Lattice size along x (the planes hold ``64 * nw >= nx`` bits a row).
    radius, spacing, origin, periodic
        As in :func:`frame_statistics`.

    Returns
    -------
    row : dict
    sizes : numpy.ndarray
        As in :func:`frame_statistics`.
    """
    from ..automaton.bitplane import unpack

    nz, ny, _ = planes["cld"].shape
    counts = {name: int(np.bitwise_count(planes[name]).sum()) for name in STATES}
    columns, top_sum, top_max = column_tops(planes["cld"])
    cld = unpack(planes["cld"], nx)
    return _frame(
        counts, (nx, ny, nz), columns, top_sum, top_max, cld,
        radius=radius, spacing=spacing, origin_z=float(origin[2]), periodic=periodic,
    )


# --------------------------------------------------------------------------
# over time
# --------------------------------------------------------------------------
def _collect(steps, frames):
    rows, sizes, sizes_step = [], [], []
    for step, (row, s) in zip(steps, frames):
        rows.append(row)
        sizes.append(s)
        sizes_step.append(np.full(s.size, step, dtype=np.int64))
    out = {"step": np.asarray(list(steps), dtype=np.int64)}
    for name in FIELDS[1:]:
        dtype = np.int64 if name in _INT_FIELDS else np.float64
        out[name] = np.array([r[name] for r in rows], dtype=dtype)
    out["sizes"] = np.concatenate(sizes) if sizes else np.zeros(0, np.int64)
    out["sizes_step"] = np.concatenate(sizes_step) if sizes_step else np.zeros(0, np.int64)
    return out


def statistics(automaton, steps, *, every=1, radius=2.0, spacing=1.0, origin=(0.0, 0.0, 0.0), callback=None):
    """Run an automaton and record its statistics every ``every`` steps.

    The current state is recorded first (step 0 of this run), then the state
    after each ``every`` steps, up to ``steps`` steps in all.

    Parameters
    ----------
    automaton : cavis.CloudAutomaton
        Stepped in place.
    steps : int
        Number of steps to run (>= 0).
    every : int
        Record every this many steps (>= 1).
    radius, spacing, origin
        As in :func:`frame_statistics`; the boundary is the automaton's.
    callback : callable, optional
        Called as ``callback(step, automaton)`` after each recording (to
        keep states for views, or to move a progress bar).

    Returns
    -------
    dict of numpy.ndarray
        One array per name of :data:`FIELDS`, one entry per recorded step,
        plus ``sizes`` and ``sizes_step`` (every cloud of every recorded step).

    Examples
    --------
    >>> from cavis import CloudAutomaton                    # doctest: +SKIP
    >>> stats = statistics(CloudAutomaton((16, 16, 4), seed=1), 10)  # doctest: +SKIP
    >>> stats["cover"].shape                                # doctest: +SKIP
    (11,)
    """
    if steps < 0 or every < 1:
        raise CavisError(f"need steps >= 0 and every >= 1, got steps={steps}, every={every}")
    nx = automaton.shape[0]
    periodic = automaton.boundary == "periodic-xy"
    kwargs = dict(radius=radius, spacing=spacing, origin=origin, periodic=periodic)
    recorded, frames, done = [], [], 0
    while True:
        recorded.append(done)
        frames.append(plane_statistics(automaton.planes, nx, **kwargs))
        if callback is not None:
            callback(done, automaton)
        if done >= steps:
            break
        n = min(every, steps - done)
        automaton.step(n)
        done += n
    return _collect(recorded, frames)


def series_statistics(steps, states, *, radius=2.0, spacing=1.0, origin=(0.0, 0.0, 0.0), periodic=False):
    """Statistics of a saved series of states (e.g. ``load_series``'s output).

    Parameters
    ----------
    steps : sequence of int
        The step number of each state.
    states : sequence of mapping
        Unpacked states (boolean arrays ``hum, act, cld, ext``).
    radius, spacing, origin, periodic
        As in :func:`frame_statistics`.

    Returns
    -------
    dict of numpy.ndarray
        As :func:`statistics`.
    """
    steps = list(steps)
    if len(steps) != len(states):
        raise CavisError(f"{len(steps)} step numbers for {len(states)} states")
    kwargs = dict(radius=radius, spacing=spacing, origin=origin, periodic=periodic)
    return _collect(steps, (frame_statistics(s, **kwargs) for s in states))


# --------------------------------------------------------------------------
# size distribution and files
# --------------------------------------------------------------------------
def size_distribution(sizes, n_steps=1):
    """Histogram of cloud sizes in logarithmic bins [2^m, 2^(m+1)).

    Parameters
    ----------
    sizes : array_like of int
        Cloud sizes in cells (>= 1), e.g. ``stats["sizes"]``.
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


def write_csv(stats, path):
    """Write the per-step columns of a statistics dict as CSV (atomically).

    Parameters
    ----------
    stats : dict of numpy.ndarray
        As returned by :func:`statistics`.
    path : str or os.PathLike
    """
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(FIELDS)
        for i in range(len(stats["step"])):
            writer.writerow(_cell(stats[name][i]) for name in FIELDS)


def write_sizes_csv(stats, path):
    """Write every cloud's size with its step as CSV (``step,size``), atomically."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(("step", "size"))
        writer.writerows(zip(stats["sizes_step"].tolist(), stats["sizes"].tolist()))


def read_csv(path):
    """Read a file written by :func:`write_csv` back into a dict of arrays."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return {
        name: np.array([r[name] for r in rows], dtype=np.int64 if name in _INT_FIELDS else np.float64)
        for name in FIELDS
    }


def _cell(value):
    if isinstance(value, (np.integer, int)):
        return str(int(value))
    return repr(float(value))
