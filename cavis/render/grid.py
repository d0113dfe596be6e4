"""The grid of a light volume: its points, the density on it and the sun's optical depth at them.

The primitives that :mod:`cavis.render.lightvolume` (the volume the ray
marchers sample) and :mod:`cavis.render.multiple` (the diffuse light's
coarser fields) both build on, in one module below both, so neither imports
the other's. A grid covers the metaballs' spheres with a margin: for a set on
a lattice it is the lattice grown by ``ceil(D / h)`` cells on each side at
:func:`samples_per_cell` points per cell
(:meth:`cavis.metaball.MetaballSet.density_grid`), otherwise a grid of
spacing ``D / samples_per_radius``. The sun's optical depth at its points is
exact (:mod:`cavis.render.lightvolume` says how).
"""

from __future__ import annotations

import math

import numpy as np

from ..limits import check_memory
from .sunpass import LATTICE_MARGIN, SunColumns, lattice_depth, stencil_sum, sun_stencil


def samples_per_cell(samples_per_radius, radius, spacing):
    """Grid points per lattice cell giving at least ``samples_per_radius`` per D: ``ceil(n h / D)``, >= 1."""
    return max(1, math.ceil(samples_per_radius * spacing / radius - 1e-9))


def lattice_grid_shape(shape, spacing, radius, samples_per_radius):
    """Grid points per axis of the light volume of metaballs on a lattice of ``shape`` (at most: every cell cloudy)."""
    s = samples_per_cell(samples_per_radius, radius, spacing)
    reach = math.ceil(radius / spacing)
    return tuple((n - 1 + 2 * reach) * s + 1 for n in shape)


def grid_points(metaballs, spacing):
    """The points of a regular grid of ``spacing`` covering the metaballs' spheres with a margin.

    Returns
    -------
    points : numpy.ndarray
        (Px * Py * Pz, 3) world positions, C order.
    counts : tuple of int
        (Px, Py, Pz).
    lo : numpy.ndarray
        (3,) the grid's first point.
    """
    lo, hi = metaballs.bounds()  # of the spheres
    lo = np.asarray(lo) - spacing
    counts = np.ceil((np.asarray(hi) + spacing - lo) / spacing).astype(np.int64) + 1
    check_memory(24 * int(np.prod(counts)), f"a density grid of {'x'.join(map(str, counts))} points")
    axes = [lo[k] + spacing * np.arange(counts[k]) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3), tuple(int(c) for c in counts), lo


def density_grid(metaballs, samples_per_radius):
    """rho (eq. 6) at the points of the grid of a light volume with ``samples_per_radius`` points per D.

    The grid of the module docstring; its outer points are farther than D
    from every center: the density there is 0.

    Returns
    -------
    density : numpy.ndarray
        (Px, Py, Pz) float64.
    origin : numpy.ndarray
        (3,) world position of grid point [0, 0, 0].
    spacing : float
    """
    radius = float(metaballs.radius)
    if metaballs.lattice is not None:
        s = samples_per_cell(int(samples_per_radius), radius, metaballs.lattice.spacing)
        density, origin, spacing = metaballs.density_grid(s)
        return density, np.asarray(origin, dtype=np.float64), float(spacing)
    spacing = radius / int(samples_per_radius)
    points, counts, lo = grid_points(metaballs, spacing)
    return metaballs.density(points).reshape(counts), lo, spacing


def depth_grid(metaballs, direction, samples_per_radius, density, origin, spacing):
    """The optical depth per unit kappa toward ``-direction`` at the points of :func:`density_grid`'s grid.

    ``direction`` is the light's direction of travel (unit); ``density``,
    ``origin``, ``spacing`` the grid :func:`density_grid` gave for
    ``samples_per_radius``.
    """
    if metaballs.lattice is not None:
        s = samples_per_cell(samples_per_radius, float(metaballs.radius), metaballs.lattice.spacing)
        return _lattice_sun_depth(metaballs, direction, s, origin, density.shape)
    return _free_sun_depth(metaballs, direction, density, origin, spacing)


def _lattice_sun_depth(metaballs, d, s, origin, shape):
    """Sun optical depth on the grid of ``density_grid(s)`` (its origin, shape): one convolution per residue.

    The residue 0, the lattice's own points, is read from the sun pass's
    cached convolution (:func:`cavis.render.sunpass.lattice_depth`) where it covers them.
    """
    lat = metaballs.lattice
    n = np.asarray(lat.shape)
    # grid point a is lattice coordinate (a - margin) / s
    margin = np.rint((np.asarray(lat.origin) - origin) * s / lat.spacing).astype(np.int64)
    q = metaballs.q_lattice()
    tau = np.empty(shape)
    for r in np.ndindex(s, s, s):
        r = np.asarray(r)
        # grid points a = margin + r + s i, 0 <= a < P: lattice index i from first to first + count - 1
        first = -((margin + r) // s)  # ceil(-(margin + r) / s)
        count = (np.asarray(shape) - 1 - margin - r) // s - first + 1
        start = margin + r + s * first
        lo, hi = first + LATTICE_MARGIN, first + count + LATTICE_MARGIN  # in lattice_depth's widened box
        if not r.any() and lo.min() >= 0 and np.all(hi <= n + 2 * LATTICE_MARGIN):
            part = lattice_depth(metaballs, d)[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        else:
            extent = np.maximum(n - 1 - first, first + count - 1)  # largest |i - j|, j in [0, n)
            delta, p = sun_stencil(lat.spacing, metaballs.radius, d, extent, r / s)
            part = stencil_sum(q, delta, p, first, count)
        tau[start[0] :: s, start[1] :: s, start[2] :: s] = part
    return tau


def _free_sun_depth(metaballs, d, density, origin, spacing):
    """Sun optical depth of a set not on a lattice at the grid points near some density."""
    # the sun depth is read only by voxels with some density: their corners
    near = density > 0
    for axis in range(3):
        near = near | np.roll(near, 1, axis) | np.roll(near, -1, axis)
    points = np.asarray(origin, dtype=np.float64) + spacing * np.argwhere(near)  # C order, as near's True cells
    tau = np.zeros(density.shape)
    tau[near] = SunColumns(metaballs.centers, metaballs.q, float(metaballs.radius), d).optical_depth(points)
    return tau


def resample(values, origin, spacing, new_origin, new_spacing, new_shape):
    """``values`` on one regular grid, interpolated linearly (clamped to its edge) onto another, axis by axis (float32)."""
    out = np.asarray(values, dtype=np.float32)
    for axis in range(3):
        u = (new_origin[axis] + new_spacing * np.arange(new_shape[axis]) - origin[axis]) / spacing
        n = out.shape[axis]
        u = np.clip(u, 0.0, n - 1)
        i0 = np.clip(np.floor(u).astype(np.int64), 0, max(n - 2, 0))
        f = (u - i0).astype(np.float32).reshape([-1 if k == axis else 1 for k in range(3)])
        a, b = np.take(out, i0, axis=axis), np.take(out, np.minimum(i0 + 1, n - 1), axis=axis)
        out = a + f * (b - a)
    return out
