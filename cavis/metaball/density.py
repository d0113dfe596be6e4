"""Evaluating the density rho (eq. 6) at points and on a regular grid.

Eq. 6: ``rho(x) = sum over metaballs with |x - c_i| < D of q_i f(|x - c_i|, D)``.

At arbitrary points the metaballs near each point come from a uniform grid
of cells of side D (the caller's hash grid). On a grid whose spacing divides
the lattice spacing every metaball sees the same pattern of sample offsets,
so the grid is a sum of shifted copies of the lattice's q times one weight
each; it is done in two passes (along z, then over the (x, y) offsets that
share a weight pattern), every term the same product ``q_i f`` the direct sum
uses, so the result equals direct evaluation to rounding.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from .wyvill import rim_fraction

#: Points per chunk in :func:`density_at_points` (bounds the candidate-pair arrays).
CHUNK = 32768


def density_at_points(hash_grid, q, radius, points):
    """rho at (M, 3) points from the metaballs the hash grid finds near each.

    Parameters
    ----------
    hash_grid : object
        Has ``candidates(points) -> (point index, metaball index)`` covering
        every metaball within ``radius`` of each point, and ``centers``.
    q : numpy.ndarray, shape (N,)
    radius : float
    points : numpy.ndarray, shape (M, 3), float64

    Returns
    -------
    numpy.ndarray of float64, shape (M,)
    """
    rho = np.zeros(len(points))
    for start in range(0, len(points), CHUNK):
        chunk = points[start : start + CHUNK]
        p, m = hash_grid.candidates(chunk)
        if len(p) == 0:
            continue
        r = np.sqrt(np.sum((chunk[p] - hash_grid.centers[m]) ** 2, axis=1))
        u = rim_fraction(r, radius)
        rho[start : start + len(chunk)] = np.bincount(p, weights=q[m] * (u * u * (5.0 + 4.0 * u) / 9.0), minlength=len(chunk))
    return rho


def _strict_reach(limit_sq):
    """Largest integer a >= 0 with a^2 < limit_sq (limit_sq > 0)."""
    a = max(math.ceil(math.sqrt(limit_sq)) - 1, 0)
    while (a + 1) ** 2 < limit_sq:
        a += 1
    while a > 0 and a * a >= limit_sq:
        a -= 1
    return a


def density_on_lattice_grid(q, radius_cells, samples_per_cell):
    """rho on the grid of ``samples_per_cell`` samples per cell around a lattice of q.

    Parameters
    ----------
    q : numpy.ndarray, shape (nx, ny, nz), float64
        Centre densities on the lattice (0 where no metaball).
    radius_cells : float
        D / spacing.
    samples_per_cell : int
        s >= 1.

    Returns
    -------
    values : numpy.ndarray, shape (s (nx - 1) + 1 + 2 g, ...)
        Grid sample [a, b, c] sits at lattice coordinates ``((a, b, c) - g) / s``.
    g : int
        Margin in samples, ``ceil(D s / spacing)``: the grid covers the
        lattice grown by at least D.
    """
    s = samples_per_cell
    reach_sq = (radius_cells * s) ** 2  # D^2 in units of the grid spacing
    g = math.ceil(radius_cells * s)
    shape_out = tuple(s * (n - 1) + 1 + 2 * g for n in q.shape)
    out = np.zeros(shape_out)
    nonzero = np.nonzero(q)
    if len(nonzero[0]) == 0:
        return out, g
    lo = [int(ix.min()) for ix in nonzero]
    hi = [int(ix.max()) + 1 for ix in nonzero]
    q = q[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]  # only the occupied box
    nx, ny, nz = q.shape
    reach = _strict_reach(reach_sq)

    def weight(n2):
        u = (reach_sq - n2) / reach_sq
        return u * u * (5.0 + 4.0 * u) / 9.0

    # (a, b) offsets in x and y grouped by a^2 + b^2, which fixes the z weights
    groups = defaultdict(list)
    for a in range(-reach, reach + 1):
        for b in range(-reach, reach + 1):
            if a * a + b * b < reach_sq:
                groups[a * a + b * b].append((a, b))
    pz = s * (nz - 1) + 1 + 2 * g
    column = np.empty((nx, ny, pz))
    z0 = s * lo[2]
    for rho2, pairs in groups.items():
        column.fill(0.0)
        for c in range(-reach, reach + 1):
            if rho2 + c * c < reach_sq:
                column[:, :, g + c : g + c + s * (nz - 1) + 1 : s] += weight(rho2 + c * c) * q
        for a, b in pairs:
            xa = s * lo[0] + g + a
            yb = s * lo[1] + g + b
            out[xa : xa + s * (nx - 1) + 1 : s, yb : yb + s * (ny - 1) + 1 : s, z0 : z0 + pz] += column
    return out, g
