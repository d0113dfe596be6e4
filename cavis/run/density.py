"""The metaball density of a state at its lattice points, as ``cavis simulate --density`` stores it."""

from __future__ import annotations

import numpy as np

from ..metaball import MetaballSet


def lattice_density(cld_zyx, scene):
    """The density rho (docs/method.md, eq. 6) of a state's metaballs at its lattice points.

    Parameters
    ----------
    cld_zyx : numpy.ndarray of bool, shape (nz, ny, nx)
        The state's ``cld``, in a run file's layout.
    scene : cavis.scene.Scene
        Its lattice and ``metaball.radius``.

    Returns
    -------
    numpy.ndarray of float32, shape (nz, ny, nx)
        The density at lattice point [i, j, k], stored at [k, j, i]: the
        metaballs' sum at ``origin + spacing * (i, j, k)``, on the grid of
        :meth:`~cavis.metaball.MetaballSet.density_grid` with one sample a cell.
    """
    lat = scene.lattice
    balls = MetaballSet.from_lattice(np.asarray(cld_zyx, bool).transpose(2, 1, 0), scene.metaball.radius,
                                     spacing=lat.spacing, origin=lat.origin)
    values, origin, spacing = balls.density_grid(1)
    start = np.rint((np.asarray(lat.origin) - origin) / spacing).astype(int)  # the lattice inside the grid's margin
    nx, ny, nz = lat.shape
    inside = values[start[0]:start[0] + nx, start[1]:start[1] + ny, start[2]:start[2] + nz]
    return np.ascontiguousarray(inside.transpose(2, 1, 0), dtype=np.float32)
