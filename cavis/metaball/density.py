"""The density rho (eq. 6; docs/method.md, 'The continuous density') at points and on a grid.

At arbitrary points the metaballs near each point come from the lattice
itself (direct lookup, for sets on a lattice) or from k-d trees (any set). On a grid whose spacing divides
the lattice spacing every metaball sees the same pattern of sample offsets,
so the grid is a sum of shifted copies of the lattice's q times one weight
each; it is done in two passes (along z, then over the (x, y) offsets that
share a weight pattern), every term the same product ``q_i f`` the direct
sum uses, so the result equals direct evaluation to rounding.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from .wyvill import rim_fraction

#: Points per chunk in the point evaluators (bounds their temporary arrays).
CHUNK = 1 << 16


def _wyvill(u):
    """f from u = 1 - r^2/D^2 (see :mod:`cavis.metaball.wyvill`)."""
    return u * u * (5.0 + 4.0 * u) / 9.0


class LatticeEvaluator:
    """rho at points for metaballs on lattice points, by direct lattice lookup.

    A point x (in cells) can only see lattice points i with
    ``floor(x) - ceil(D) < i <= floor(x) + ceil(D)`` along each axis: at
    most (2 ceil(D))^3 candidates, looked up in a zero-padded dense copy of
    q without any search.

    Parameters
    ----------
    q : numpy.ndarray, shape (nx, ny, nz)
        Center densities on the lattice (0 where no metaball).
    radius_cells : float
        D / spacing.
    origin : numpy.ndarray, shape (3,)
    spacing : float
    """

    def __init__(self, q, radius_cells, origin, spacing):
        self.reach = math.ceil(radius_cells)
        self.pad = 2 * self.reach
        self.q = np.pad(q, self.pad).ravel()
        self.padded_shape = np.array(q.shape) + 2 * self.pad
        self.strides = np.array([self.padded_shape[1] * self.padded_shape[2], self.padded_shape[2], 1])
        self.shape = np.array(q.shape)
        self.radius_sq = radius_cells * radius_cells
        self.origin = origin
        self.spacing = spacing

    def __call__(self, points):
        rho = np.zeros(len(points))
        for start in range(0, len(points), CHUNK):
            rho[start : start + CHUNK] = self._chunk(points[start : start + CHUNK])
        return rho

    def _chunk(self, points):
        rho = np.zeros(len(points))
        x = (points - self.origin) / self.spacing
        base = np.floor(x)
        # a point whose base lies beyond ceil(D) of the lattice along some axis sees nothing
        near = np.all((base >= -self.reach) & (base <= self.shape - 1 + self.reach), axis=1)
        idx = np.flatnonzero(near)
        if len(idx) == 0:
            return rho
        frac = x[idx] - base[idx]
        flat = (base[idx].astype(np.int64) + self.pad) @ self.strides
        acc = np.zeros(len(idx))
        offsets = range(1 - self.reach, self.reach + 1)
        for a in offsets:
            dx2 = (frac[:, 0] - a) ** 2
            for b in offsets:
                dxy2 = dx2 + (frac[:, 1] - b) ** 2
                for c in offsets:
                    r2 = dxy2 + (frac[:, 2] - c) ** 2
                    hit = np.flatnonzero(r2 < self.radius_sq)
                    if len(hit) == 0:
                        continue
                    qq = self.q[flat[hit] + (a * self.strides[0] + b * self.strides[1] + c)]
                    acc[hit] += qq * _wyvill((self.radius_sq - r2[hit]) / self.radius_sq)
        rho[idx] = acc
        return rho


class TreeEvaluator:
    """rho at points for metaballs anywhere, pairs within D found by k-d trees.

    Parameters
    ----------
    centers : numpy.ndarray, shape (N, 3)
    q : numpy.ndarray, shape (N,)
    radius : float
    """

    def __init__(self, centers, q, radius):
        from scipy.spatial import cKDTree  # imported on first use: not needed for lattice sets

        self.tree = cKDTree(centers)
        self.tree_type = cKDTree
        self.q = q
        self.radius = radius

    def __call__(self, points):
        rho = np.zeros(len(points))
        if self.tree.n == 0:
            return rho
        for start in range(0, len(points), CHUNK):
            chunk = self.tree_type(points[start : start + CHUNK])
            pairs = chunk.sparse_distance_matrix(self.tree, self.radius, output_type="ndarray")
            u = rim_fraction(pairs["v"], self.radius)
            rho[start : start + chunk.n] = np.bincount(pairs["i"], weights=self.q[pairs["j"]] * _wyvill(u), minlength=chunk.n)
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
        Center densities on the lattice (0 where no metaball).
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
    # (a, b) offsets in x and y grouped by a^2 + b^2, which fixes the z weights
    groups = defaultdict(list)
    for a in range(-reach, reach + 1):
        for b in range(-reach, reach + 1):
            if a * a + b * b < reach_sq:
                groups[a * a + b * b].append((a, b))
    pz = s * (nz - 1) + 1 + 2 * g
    column = np.empty((nx, ny, pz))
    scaled = np.empty_like(q)
    z0 = s * lo[2]
    for rho2, pairs in groups.items():
        column.fill(0.0)
        for c in range(-reach, reach + 1):
            if rho2 + c * c < reach_sq:
                np.multiply(q, _wyvill((reach_sq - (rho2 + c * c)) / reach_sq), out=scaled)
                column[:, :, g + c : g + c + s * (nz - 1) + 1 : s] += scaled
        for a, b in pairs:
            xa = s * lo[0] + g + a
            yb = s * lo[1] + g + b
            out[xa : xa + s * (nx - 1) + 1 : s, yb : yb + s * (ny - 1) + 1 : s, z0 : z0 + pz] += column
    return out, g
