"""Center densities q of the metaballs (eq. 7, docs/method.md, 'The continuous density').

The sum of ``cld`` over the ball of radius D is computed exactly in integers and divided once
by the in-lattice count n. Two methods give identical sums:

``"runs"``
    Shifted additions of small unsigned integers, in blocks of x-planes that stay in cache.
    The ball is a union of x-runs, one per (dy, dz) with dy^2 + dz^2 < D^2, of half-width
    ``h(|dy|, |dz|)``, the largest integer with h^2 < D^2 - dy^2 - dz^2. Run sums for
    h = 0..m (m the ball's reach) cost two additions each; the disc at each ``|dz|`` sums
    the runs over dy (discs of one profile built once); the ball sums the discs over dz.
    About pi D^2 / 2 additions per cell, against 4/3 pi D^3 for a direct convolution.
``"fft"``
    A zero-padded FFT convolution with the ball, rounded to integers (exact while the sums
    are far below 2^52): O(log N) per cell, the better choice for large radii.

The count n only depends on how far a cell is from each face (up to m), so it is computed on
a stand-in lattice of at most (2m+1)^3 cells and gathered back, broadcast along z.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import fft

from ..errors import CavisError
from ._validate import check_radius

#: (dy, dz) pairs above which ``method="auto"`` switches from runs to FFT.
#: Measured with ``cavis bench metaball`` (crossover near a radius of 13 cells).
AUTO_FFT_PAIRS = 500

#: Cells per block of x-planes for the run method (its temporaries stay in cache).
BLOCK_CELLS = 1 << 18

METHODS = ("auto", "runs", "fft")


def ball_reach(radius):
    """Largest integer offset m with m < radius (the ball's reach in cells)."""
    return max(math.ceil(radius) - 1, 0)


@functools.lru_cache(maxsize=32)
def ball_runs(radius):
    """The ball of lattice offsets at distance < ``radius`` as x-runs.

    Parameters
    ----------
    radius : float
        Radius in cells, > 0.

    Returns
    -------
    tuple of (int, int, int)
        ``(dy, dz, h)``: the offsets ``(dx, dy, dz)`` with ``|dx| <= h``
        belong to the ball; every (dy, dz) with a non-empty run appears once.
    """
    r2 = radius * radius
    m = ball_reach(radius)
    runs = []
    for dz in range(-m, m + 1):
        for dy in range(-m, m + 1):
            rest = r2 - dy * dy - dz * dz
            if rest <= 0:
                continue
            h = math.ceil(math.sqrt(rest)) - 1
            while (h + 1) ** 2 < rest:  # guard the square root's rounding
                h += 1
            while h * h >= rest:
                h -= 1
            runs.append((dy, dz, h))
    return tuple(runs)


def ball_kernel(radius, limit=None):
    """The ball as a dense 0/1 float64 array, center in the middle.

    Parameters
    ----------
    radius : float
        Radius in cells.
    limit : sequence of 3 int, optional
        Largest offset worth keeping per axis (a lattice of n cells needs no
        offset beyond n - 1); the array has ``2 min(m, limit) + 1`` cells per axis.

    Returns
    -------
    numpy.ndarray of float64
    """
    m = ball_reach(radius)
    reach = [m] * 3 if limit is None else [min(m, n) for n in limit]
    d = [np.arange(-r, r + 1) ** 2 for r in reach]
    d2 = d[0][:, None, None] + d[1][None, :, None] + d[2][None, None, :]
    return (d2 < radius * radius).astype(np.float64)


def _add_shifted(out, src, d, axis):
    """``out[i] += src[i + d]`` along ``axis`` wherever both indices are inside."""
    n = out.shape[axis]
    if abs(d) >= n:
        return
    dst = [slice(None)] * out.ndim
    srcs = [slice(None)] * out.ndim
    dst[axis], srcs[axis] = (slice(0, n - d), slice(d, n)) if d >= 0 else (slice(-d, n), slice(0, n + d))
    out[tuple(dst)] += src[tuple(srcs)]


def _sum_dtype(radius):
    """Smallest unsigned dtype holding every ball sum (at most the ball's size)."""
    size = sum(2 * h + 1 for _, _, h in ball_runs(radius))
    return np.uint8 if size <= 0xFF else np.uint16 if size <= 0xFFFF else np.int64


def _ball_sum_runs(values, radius):
    """Exact ball sums by the module's ``"runs"``; mirrored offsets share one source array."""
    m = ball_reach(radius)
    dtype = _sum_dtype(radius)
    v = values.astype(dtype, copy=False)
    half = {(abs(dy), abs(dz)): h for dy, dz, h in ball_runs(radius)}
    # x-runs: run[h][i] = sum of v over [i - h, i + h]
    run = [v]
    for h in range(1, max(half.values()) + 1):
        nxt = run[-1].copy()
        _add_shifted(nxt, v, h, 0)
        _add_shifted(nxt, v, -h, 0)
        run.append(nxt)
    discs = {}
    ball = None
    for c in range(m + 1):
        profile = tuple(half[b, c] for b in range(m + 1) if (b, c) in half)
        if not profile:
            continue
        if profile not in discs:
            disc = run[profile[0]].copy()
            for b, h in enumerate(profile[1:], start=1):
                _add_shifted(disc, run[h], b, 1)
                _add_shifted(disc, run[h], -b, 1)
            discs[profile] = disc
        disc = discs[profile]
        if c == 0:
            ball = disc.copy()
        else:
            _add_shifted(ball, disc, c, 2)
            _add_shifted(ball, disc, -c, 2)
    return ball


def _ball_sum_fft(values, radius):
    """Exact ball sums of a 0/1 array by zero-padded FFT convolution, rounded to integers."""
    kernel = ball_kernel(radius, limit=[n - 1 for n in values.shape])
    reach = [(k - 1) // 2 for k in kernel.shape]
    shape = [fft.next_fast_len(n + 2 * r, real=True) for n, r in zip(values.shape, reach)]
    spectrum = fft.rfftn(values.astype(np.float64), shape) * fft.rfftn(kernel, shape)
    full = fft.irfftn(spectrum, shape)
    window = tuple(slice(r, r + n) for n, r in zip(values.shape, reach))
    return np.rint(full[window]).astype(np.int64)


def _divide_block(sums, x0, counts, stand_ins, m, q):
    """Write ``sums / n`` into ``q`` for the block of x-planes starting at x0.

    n only depends on a cell's distance to each face, up to m, so it is
    gathered from the small stand-in lattice of :func:`_compressed_axis`:
    per x-plane near an x face a (ny, nz) table, and elsewhere a z-row per
    y-row class (the y-rows near a face, the rest), broadcast along the
    contiguous z axis so each division is one pass.

    Parameters
    ----------
    sums : numpy.ndarray
        Exact ball sums of x-planes ``x0 .. x0 + len(sums) - 1``.
    x0 : int
        First x-plane of the block in the lattice.
    counts : numpy.ndarray
        In-lattice ball sizes on the stand-in lattice.
    stand_ins : list of numpy.ndarray
        Per axis, the stand-in index of each lattice index.
    m : int
        The ball's reach.
    q : numpy.ndarray
        The block's part of the output (same shape as ``sums``).
    """
    sx, sy, sz = stand_ins
    nx, ny = len(sx), len(sy)
    x_inner = range(max(m, x0), min(nx - m, x0 + len(sums)))
    for x in range(x0, x0 + len(sums)):
        if x not in x_inner:  # an x-plane near a face: its own (ny, nz) table
            n = counts[sx[x]][np.ix_(sy, sz)]
            np.divide(sums[x - x0], n, out=q[x - x0], dtype=np.float64)
    if not len(x_inner):
        return
    rows = slice(x_inner.start - x0, x_inner.stop - x0)
    y_inner = range(m, ny - m)
    if len(y_inner):
        ys = slice(m, ny - m)
        np.divide(sums[rows, ys], counts[m, m, sz].astype(np.float64), out=q[rows, ys])
    for y in sorted(set(range(ny)) - set(y_inner)):
        np.divide(sums[rows, y], counts[m, sy[y], sz].astype(np.float64), out=q[rows, y])


def _compressed_axis(n, m):
    """Map each index of an axis of length n to a stand-in in a short axis.

    A cell's count of in-lattice neighbors along this axis only depends on
    min(i, m) and min(n - 1 - i, m); an axis of length 2m+1 has every such
    pair, so indices far from both ends all map to its middle.
    """
    if n <= 2 * m + 1:
        return n, np.arange(n)
    i = np.arange(n)
    short = 2 * m + 1
    stand_in = np.where(i < m, i, np.where(n - 1 - i < m, short - (n - i), m))
    return short, stand_in


def _ball_sum(values, radius, method):
    """Exact integer ball sums of ``values`` by ``method`` ("runs" or "fft")."""
    return _ball_sum_runs(values, radius) if method == "runs" else _ball_sum_fft(values, radius)


def center_density(cld, radius, *, method="auto"):
    """Center density q of the metaball at every lattice point (eq. 7).

    Parameters
    ----------
    cld : array_like, shape (nx, ny, nz)
        The automaton's cloud bit: bool, or numbers that are all 0 or 1.
    radius : float
        Effective radius D in cells (world radius / spacing), > 0. Only
        points at distance strictly less than D count; D <= 1 gives q = cld.
    method : {"auto", "runs", "fft"}
        How the ball sums are computed (see the module docstring); the
        results are identical, ``"auto"`` picks the faster for ``radius``.

    Returns
    -------
    numpy.ndarray of float64, shape (nx, ny, nz)
        q in [0, 1]: the exact integer ball sum divided by the in-lattice
        count n.

    Raises
    ------
    CavisError
        If ``cld`` is not a 3-D array of 0/1, ``radius`` is not a finite
        number > 0, or ``method`` is unknown.

    Examples
    --------
    >>> cld = np.zeros((5, 5, 5), bool); cld[2, 2, 2] = True
    >>> float(center_density(cld, 1.5)[2, 2, 1])  # 1 of the 19 points within 1.5
    0.05263157894736842
    """
    radius = check_radius(radius)
    if method not in METHODS:
        raise CavisError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    arr = np.asarray(cld)
    if arr.ndim != 3 or 0 in arr.shape:
        raise CavisError(f"cld must be a non-empty 3-D array, got shape {arr.shape}")
    if arr.dtype.kind not in "biuf":
        raise CavisError(f"cld must be bool or numbers, got dtype {arr.dtype}")
    if arr.dtype.kind != "b":
        if not np.all((arr == 0) | (arr == 1)):
            raise CavisError("cld must hold only 0 and 1")
    bits = arr.view(np.uint8) if arr.dtype == np.bool_ else arr.astype(np.uint8)
    method = _pick(method, radius)
    m = ball_reach(radius)
    compressed = [_compressed_axis(n, m) for n in bits.shape]
    counts = _ball_sum(np.ones(tuple(n for n, _ in compressed), np.uint8), radius, method)
    stand_ins = [idx for _, idx in compressed]
    q = np.empty(bits.shape)
    for x0, x1, sums in _block_sums(bits, radius, method):
        _divide_block(sums, x0, counts, stand_ins, m, q[x0:x1])
    return q


def _pick(method, radius):
    if method == "auto":
        return "fft" if len(ball_runs(radius)) > AUTO_FFT_PAIRS else "runs"
    return method


def _block_sums(bits, radius, method):
    """Exact ball sums of a 0/1 uint8 lattice, block of planes along axis 0 by block.

    Yields
    ------
    (x0, x1, sums)
        The sums of planes x0 .. x1 - 1 (runs: blocks small enough to stay
        in cache; FFT: one block).
    """
    m = ball_reach(radius)
    nx, ny, nz = bits.shape
    step = max(1, BLOCK_CELLS // (ny * nz)) if method == "runs" else nx
    for x0 in range(0, nx, step):
        x1 = min(x0 + step, nx)
        lo, hi = max(x0 - m, 0), min(x1 + m, nx)  # the block and its halo
        yield x0, x1, _ball_sum(bits[lo:hi], radius, method)[x0 - lo : x1 - lo]


@functools.lru_cache(maxsize=4)
def _edge_counts(shape, radius, method):
    """The in-lattice ball size of the interior, and the cells near a face with their own.

    Returns
    -------
    full : int
        The ball's size (n of every cell at least the reach from each face).
    edge : numpy.ndarray of int64
        Sorted flat indices of the cells with a smaller n.
    n : numpy.ndarray of int64
        n at those cells.
    """
    m = ball_reach(radius)
    compressed = [_compressed_axis(n, m) for n in shape]
    counts = _ball_sum(np.ones(tuple(n for n, _ in compressed), np.uint8), radius, method)
    n = counts[np.ix_(*[idx for _, idx in compressed])].ravel()
    full = sum(2 * h + 1 for _, _, h in ball_runs(radius))
    edge = np.flatnonzero(n != full)
    return full, edge, n[edge].astype(np.int64)


def density_summary(cld, radius, *, method="auto", planes=None):
    """The number of metaballs (q > 0) and the sum of their q, without q itself.

    With S the exact integer ball sums and n the in-lattice ball sizes,
    q = S / n (eq. 7). Far from the faces n is the ball's size N, so the sum
    of q is ``(sum(S) - sum of S near the faces) / N`` plus ``S / n`` cell
    by cell near them; and since the ball is symmetric, ``sum(S)`` is the sum
    of n over the ``cld`` cells. The statistics' two figures for a fraction
    of :func:`~cavis.metaball.center_density`'s time and memory.

    Parameters
    ----------
    cld : numpy.ndarray of bool, 3-D
        Any axis order (the ball is symmetric).
    radius : float
        Effective radius D in cells, > 0.
    method : {"auto", "runs", "fft"}
    planes : (int, int), optional
        Planes ``lo .. hi - 1`` along axis 0 outside which no point has
        q > 0 (every cell set lies at least the ball's reach inside them,
        or at a face): only they are summed. Refused if a cell outside them
        is set.

    Returns
    -------
    count : int
        Lattice points with q > 0.
    total : float
        Sum of q over them (equal to ``center_density(cld, radius).sum()``
        up to rounding).
    """
    radius = check_radius(radius)
    bits = np.ascontiguousarray(cld, dtype=bool).view(np.uint8)
    method = _pick(method, radius)
    full, edge, n_edge = _edge_counts(bits.shape, radius, method)
    plane = bits.shape[1] * bits.shape[2]
    first, last = (0, bits.shape[0]) if planes is None else (int(planes[0]), int(planes[1]))
    if not 0 <= first <= last <= bits.shape[0]:
        raise CavisError(f"planes must satisfy 0 <= lo <= hi <= {bits.shape[0]}, got {planes!r}")
    if planes is not None and (bits[:first].any() or bits[last:].any()):
        raise CavisError(f"planes {planes!r} leave out cells that are set")
    lo, hi = np.searchsorted(edge, (first * plane, last * plane))
    count, s_edge = 0, []
    for x0, x1, sums in _block_sums(bits[first:last], radius, method):
        count += int(np.count_nonzero(sums))
        start, stop = np.searchsorted(edge, ((x0 + first) * plane, (x1 + first) * plane))
        s_edge.append(sums.ravel()[edge[start:stop] - (x0 + first) * plane])
    s_edge = np.concatenate(s_edge).astype(np.int64) if s_edge else np.zeros(0, np.int64)
    n_cld = int(np.count_nonzero(bits))
    total_s = full * n_cld - int(((full - n_edge) * bits.ravel()[edge]).sum())
    inner = total_s - int(s_edge.sum())
    return count, inner / full + float((s_edge / n_edge[lo:hi]).sum())
