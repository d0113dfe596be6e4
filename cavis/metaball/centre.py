"""Centre densities q of the metaballs (eq. 7): the local mean of ``cld``.

    q[i,j,k] = (1/n) * sum of cld over the lattice points at distance < D of (i,j,k)

with the radius D in cells and n the number of such points *inside the
lattice* (points outside are not counted, so q stays in [0, 1]).

The sum over a ball is computed exactly in integers and divided once.  Two
methods give identical results:

``"runs"``
    The ball is a union of x-runs, one per (dy, dz) offset with
    dy^2 + dz^2 < D^2, of half-width h = the largest integer with
    h^2 < D^2 - dy^2 - dz^2.  A run sum is a difference of two prefix sums
    along x, so the cost per cell is one subtraction per distinct h plus one
    addition per (dy, dz) pair: O(D^2) instead of the O(D^3) of a direct
    convolution.
``"fft"``
    A zero-padded FFT convolution with the ball, rounded to the nearest
    integer (exact while the sums are far below 2^52): O(log N) per cell,
    the better choice for large radii.

The count n only depends on how far a cell is from each face (up to the
ball's reach), so it is computed on a lattice of at most (2m+1)^3 cells and
gathered back.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from ..errors import CavisError
from ._validate import check_radius

#: (dy, dz) pairs above which ``method="auto"`` switches from runs to FFT.
#: Measured with ``cavis bench metaball`` (crossover near a radius of 6-7 cells).
AUTO_FFT_PAIRS = 120

METHODS = ("auto", "runs", "fft")


def ball_reach(radius):
    """Largest integer offset m with m < radius (the ball's reach in cells)."""
    return max(math.ceil(radius) - 1, 0)


def ball_runs(radius):
    """The ball of lattice offsets at distance < ``radius`` as x-runs.

    Parameters
    ----------
    radius : float
        Radius in cells, > 0.

    Returns
    -------
    list of (int, int, int)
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
    return runs


def ball_kernel(radius):
    """The ball as a dense (2m+1)^3 array of 0/1 (int64), centre at index m."""
    m = ball_reach(radius)
    d = np.arange(-m, m + 1)
    d2 = d[:, None, None] ** 2 + d[None, :, None] ** 2 + d[None, None, :] ** 2
    return (d2 < radius * radius).astype(np.int64)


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
    size = int(ball_kernel(radius).sum())
    return np.uint8 if size <= 0xFF else np.uint16 if size <= 0xFFFF else np.int64


def _ball_sum_runs(values, radius):
    """Exact ball sums by shifted additions: x-runs, then discs, then z.

    The ball is symmetric, so for each |dz| = c its cross-section is a disc
    made of x-runs of half-width h(b, c) at |dy| = b; discs with the same
    profile are built once, and mirrored offsets share one source array.
    """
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
    """Exact ball sums of a 0/1 array by FFT convolution, rounded to integers."""
    sums = signal.fftconvolve(values.astype(np.float64), ball_kernel(radius).astype(np.float64), mode="same")
    return np.rint(sums).astype(np.int64)


def _compressed_axis(n, m):
    """Map each index of an axis of length n to a stand-in in a short axis.

    A cell's count of in-lattice neighbours along this axis only depends on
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
    """Exact integer ball sums of ``values`` by the chosen method."""
    if method == "auto":
        method = "fft" if len(ball_runs(radius)) > AUTO_FFT_PAIRS else "runs"
    return _ball_sum_runs(values, radius) if method == "runs" else _ball_sum_fft(values, radius)


def center_density(cld, radius, *, method="auto"):
    """Centre density q of the metaball at every lattice point (eq. 7).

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
    sums = _ball_sum(bits, radius, method)
    return _divide_by_counts(sums, radius, method)


def _divide_by_counts(sums, radius, method):
    """sums / n with n the in-lattice size of each cell's ball, exactly.

    n only differs from the full ball's size within m cells of a face, so
    everything is divided by the full size first (one contiguous pass) and
    the cells near a face are then redone, plane by plane, with counts
    gathered from the small stand-in lattice of :func:`_compressed_axis`.
    """
    m = ball_reach(radius)
    axes = [_compressed_axis(n, m) for n in sums.shape]
    counts = _ball_sum(np.ones(tuple(n for n, _ in axes), np.uint8), radius, method)
    q = np.empty(sums.shape)
    inner = [slice(m, n - m) if n > 2 * m else slice(0, 0) for n in sums.shape]
    if all(sl.stop > sl.start for sl in inner):
        np.divide(sums, float(counts[m, m, m]), out=q)
    # the rest, disjointly: planes near an x face; else near a y face; else near a z face
    for axis, n in enumerate(sums.shape):
        for i in sorted(set(range(n)) - set(range(n)[inner[axis]])):
            region = inner[:axis] + [slice(i, i + 1)] + [slice(None)] * (2 - axis)
            stand_in = [idx[sl] for (_, idx), sl in zip(axes, region)]
            np.divide(sums[tuple(region)], counts[np.ix_(*stand_in)], out=q[tuple(region)], dtype=np.float64)
    return q


def _compressed_axis(n, m):
    """Map each index of an axis of length n to a stand-in in a short axis.

    A cell's count of in-lattice neighbours along this axis only depends on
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
    """Exact integer ball sums of ``values`` by the chosen method."""
    if method == "auto":
        method = "fft" if len(ball_runs(radius)) > AUTO_FFT_PAIRS else "runs"
    return _ball_sum_runs(values, radius) if method == "runs" else _ball_sum_fft(values, radius)


def center_density(cld, radius, *, method="auto"):
    """Centre density q of the metaball at every lattice point (eq. 7).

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
    sums = _ball_sum(bits, radius, method)
    return _divide_by_counts(sums, radius, method)


def _divide_by_counts(sums, radius, method):
    """sums / n with n the in-lattice size of each cell's ball, exactly.

    n only differs from the full ball's size within m cells of a face, so
    the interior is divided by one number and the boundary slabs by counts
    gathered from the small stand-in lattice of :func:`_compressed_axis`.
    """
    m = ball_reach(radius)
    axes = [_compressed_axis(n, m) for n in sums.shape]
    counts = _ball_sum(np.ones(tuple(n for n, _ in axes), np.uint8), radius, method)
    q = np.empty(sums.shape)
    inner = [np.arange(m, n - m) if n > 2 * m else np.arange(0) for n in sums.shape]
    if all(len(ix) for ix in inner):
        box = tuple(slice(m, n - m) for n in sums.shape)
        np.divide(sums[box], counts[m, m, m], out=q[box], dtype=np.float64)
    # the rest is three disjoint slabs: near an x face; else near a y face; else near a z face
    everything = [np.arange(n) for n in sums.shape]
    for axis in range(3):
        near = np.setdiff1d(everything[axis], inner[axis])
        if len(near) == 0:
            continue
        region = inner[:axis] + [near] + everything[axis + 1 :]
        if not all(len(ix) for ix in region):
            continue
        cells = np.ix_(*region)
        stand_in = np.ix_(*(idx[ix] for (_, idx), ix in zip(axes, region)))
        q[cells] = np.divide(sums[cells], counts[stand_in], dtype=np.float64)
    return q
