"""Lattice states and metaball densities as PyVista objects.

The lattice becomes a :class:`pyvista.ImageData` whose *cells* are the
automaton's cells: lattice point ``[i, j, k]`` (world position
``origin + spacing * (i, j, k)``, as in :mod:`cavis.scene`) is the center of
cell ``(i, j, k)``, so the grid's own origin sits half a cell below
``origin``. The sampled metaball density is a second, finer ImageData with
the density as *point* data. Both save to ``.vti`` for ParaView.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv

from ..errors import CavisError
from .palette import STATES


def _triple(value, name):
    out = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,))
    if not np.all(np.isfinite(out)):
        raise CavisError(f"{name} must be finite, got {value!r}")
    return out


def lattice_grid(state, *, spacing=1.0, origin=(0.0, 0.0, 0.0), metaballs=None):
    """Return the lattice as an ImageData with one cell per automaton cell.

    Parameters
    ----------
    state : mapping
        Boolean arrays ``hum, act, cld, ext`` shaped (nx, ny, nz) and
        optionally an integer ``age`` (0 where absent).
    spacing : float
        Cell spacing h in world units (> 0).
    origin : sequence of float
        World position of lattice point (0, 0, 0).
    metaballs : cavis.MetaballSet, optional
        Adds cell data ``q``, each metaball's center density at its lattice
        point (0 where no metaball sits).

    Returns
    -------
    pyvista.ImageData
        Dimensions (nx + 1, ny + 1, nz + 1), cell data ``hum, act, cld, ext``
        (uint8, 0 or 1), ``age`` (int32) and, given metaballs, ``q`` (float64).

    Examples
    --------
    >>> import numpy as np
    >>> state = {n: np.zeros((4, 3, 2), bool) for n in ("hum", "act", "cld", "ext")}
    >>> grid = lattice_grid(state, spacing=2.0)
    >>> grid.n_cells, grid.cell_centers().points[0].tolist()
    (24, [0.0, 0.0, 0.0])
    """
    missing = [name for name in STATES if name not in state]
    if missing:
        raise CavisError(f"state lacks the array {missing[0]!r}")
    shape = np.shape(state["hum"])
    if len(shape) != 3 or any(np.shape(state[n]) != shape for n in STATES):
        raise CavisError(f"state arrays must share one 3-d shape, got {[np.shape(state[n]) for n in STATES]}")
    if not spacing > 0:
        raise CavisError(f"spacing must be > 0, got {spacing!r}")
    origin = _triple(origin, "origin")
    grid = pv.ImageData(
        dimensions=tuple(n + 1 for n in shape),
        spacing=(spacing,) * 3,
        origin=tuple(origin - spacing / 2),
    )
    for name in STATES:
        grid.cell_data[name] = np.asarray(state[name], dtype=np.uint8).ravel(order="F")
    age = state.get("age")
    age = np.zeros(shape, np.int32) if age is None else np.asarray(age, dtype=np.int32)
    if age.shape != shape:
        raise CavisError(f"age has shape {age.shape}, the bits {shape}")
    grid.cell_data["age"] = age.ravel(order="F")
    if metaballs is not None:
        grid.cell_data["q"] = lattice_q(metaballs, shape, spacing=spacing, origin=origin).ravel(order="F")
    return grid


def lattice_q(metaballs, shape, *, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """Scatter metaball center densities back onto the lattice.

    Parameters
    ----------
    metaballs : cavis.MetaballSet
        Centers on lattice points of this lattice.
    shape : tuple of int
        (nx, ny, nz).
    spacing, origin
        The lattice's geometry.

    Returns
    -------
    numpy.ndarray
        float64 array shaped ``shape``: q at each metaball's point, 0 elsewhere.
    """
    origin = _triple(origin, "origin")
    q = np.zeros(shape, dtype=np.float64)
    if len(metaballs.q) == 0:
        return q
    index = np.rint((np.asarray(metaballs.centers) - origin) / spacing).astype(np.int64)
    if index.min() < 0 or np.any(index.max(axis=0) >= shape):
        raise CavisError("metaball centers lie outside the lattice given by shape, spacing and origin")
    q[tuple(index.T)] = metaballs.q
    return q


def density_image(metaballs, samples_per_cell=2):
    """Sample the metaball density (docs/method.md, 'The continuous density', eq. 6) on a regular grid.

    Parameters
    ----------
    metaballs : cavis.MetaballSet
    samples_per_cell : int
        Samples per lattice cell along each axis.

    Returns
    -------
    pyvista.ImageData
        Point data ``density`` at the grid's points, in world coordinates
        (the grid of :meth:`MetaballSet.density_grid`).
    """
    values, origin, spacing = metaballs.density_grid(samples_per_cell)
    values = np.asarray(values, dtype=np.float64)
    image = pv.ImageData(
        dimensions=values.shape,
        spacing=tuple(np.broadcast_to(np.asarray(spacing, dtype=np.float64), (3,))),
        origin=tuple(np.asarray(origin, dtype=np.float64)),
    )
    image.point_data["density"] = values.ravel(order="F")
    return image


def to_pyvista(state, metaballs=None, *, spacing=None, origin=None, samples_per_cell=2):
    """Return a state (and its density) as PyVista data, ready for ``.vti``.

    Parameters
    ----------
    state : mapping
        Boolean arrays ``hum, act, cld, ext`` (and integer ``age``) shaped
        (nx, ny, nz).
    metaballs : cavis.MetaballSet, optional
        When given, the lattice also carries ``q`` and the sampled density is
        returned beside it.
    spacing, origin
        The lattice's geometry (``scene.lattice.spacing`` and ``.origin``);
        by default the metaballs' lattice, else 1 and (0, 0, 0).
    samples_per_cell : int
        Density samples per lattice cell along each axis.

    Returns
    -------
    pyvista.ImageData or pyvista.MultiBlock
        Without metaballs the lattice grid of :func:`lattice_grid` (save as
        ``.vti``); with them a MultiBlock of blocks ``"lattice"`` and
        ``"density"`` (:func:`density_image`), two grids because the density is
        sampled finer than the lattice (save as ``.vtm``, or each block as
        ``.vti``).
    """
    if metaballs is not None and getattr(metaballs, "lattice", None) is not None:
        spacing = metaballs.lattice.spacing if spacing is None else spacing
        origin = metaballs.lattice.origin if origin is None else origin
    spacing = 1.0 if spacing is None else spacing
    origin = (0.0, 0.0, 0.0) if origin is None else origin
    grid = lattice_grid(state, spacing=spacing, origin=origin, metaballs=metaballs)
    if metaballs is None:
        return grid
    return pv.MultiBlock({"lattice": grid, "density": density_image(metaballs, samples_per_cell)})
