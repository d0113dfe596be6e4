"""Lattice states and metaball densities as PyVista objects.

The lattice becomes a :class:`pyvista.ImageData` whose *cells* are the automaton's cells:
lattice point ``(i, j, k)`` (world ``origin + spacing * (i, j, k)``) is the center of cell
``(i, j, k)``, so the grid's own origin sits half a cell below ``origin``; the (nz, ny, nx)
arrays fill it as they are (docs/analysis.md, 'The Dataset is the one input'). The sampled
metaball density is a second, finer ImageData with *point* data. Both save to ``.vti``.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv

from ..errors import CavisError
from .palette import STATES
from .sources import lattice_metaballs, one_step


def lattice_grid(state, *, spacing=1.0, origin=(0.0, 0.0, 0.0), metaballs=None):
    """Return the lattice as an ImageData with one cell per automaton cell.

    Parameters
    ----------
    state : mapping
        Boolean arrays ``hum, act, cld, ext`` shaped (nz, ny, nx) and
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
    >>> state = {n: np.zeros((2, 3, 4), bool) for n in ("hum", "act", "cld", "ext")}
    >>> grid = lattice_grid(state, spacing=2.0)
    >>> grid.dimensions, grid.cell_centers().points[0].tolist()
    ((5, 4, 3), [0.0, 0.0, 0.0])
    """
    missing = [name for name in STATES if name not in state]
    if missing:
        raise CavisError(f"state lacks the array {missing[0]!r}")
    shape = np.shape(state["hum"])
    if len(shape) != 3 or any(np.shape(state[n]) != shape for n in STATES):
        raise CavisError(f"state arrays must share one 3-d shape, got {[np.shape(state[n]) for n in STATES]}")
    if not spacing > 0:
        raise CavisError(f"spacing must be > 0, got {spacing!r}")
    where = np.broadcast_to(np.asarray(origin, dtype=np.float64), (3,))
    if not np.all(np.isfinite(where)):
        raise CavisError(f"origin must be finite, got {origin!r}")
    nz, ny, nx = shape
    grid = pv.ImageData(
        dimensions=(nx + 1, ny + 1, nz + 1),
        spacing=(spacing,) * 3,
        origin=tuple(where - spacing / 2),
    )
    for name in STATES:
        grid.cell_data[name] = np.asarray(state[name], dtype=np.uint8).ravel()
    age = state.get("age")
    age = np.zeros(shape, np.int32) if age is None else np.asarray(age, dtype=np.int32)
    if age.shape != shape:
        raise CavisError(f"age has shape {age.shape}, the bits {shape}")
    grid.cell_data["age"] = age.ravel()
    if metaballs is not None:  # each metaball's center density scattered back onto its lattice point
        q = np.zeros(shape, dtype=np.float64)
        if len(metaballs.q):
            i, j, k = np.rint((np.asarray(metaballs.centers) - where) / spacing).astype(np.int64).T
            if min(i.min(), j.min(), k.min()) < 0 or i.max() >= nx or j.max() >= ny or k.max() >= nz:
                raise CavisError("metaball centers lie outside the lattice given by shape, spacing and origin")
            q[k, j, i] = metaballs.q
        grid.cell_data["q"] = q.ravel()
    return grid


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
        (the grid of :meth:`~cavis.metaball.MetaballSet.density_grid`).
    """
    values, origin, spacing = metaballs.density_grid(samples_per_cell)
    values = np.asarray(values, dtype=np.float64)
    image = pv.ImageData(
        dimensions=values.shape,
        spacing=tuple(np.broadcast_to(np.asarray(spacing, dtype=np.float64), (3,))),
        origin=tuple(np.asarray(origin, dtype=np.float64)),
    )
    # density_grid's values are (Px, Py, Pz), the metaballs' layout: their F order runs x fastest, as VTK's points
    image.point_data["density"] = values.ravel(order="F")
    return image


def to_pyvista(source, metaballs=None, *, step=None, samples_per_cell=2):
    """Return a state (and its density) as PyVista data, ready for ``.vti``.

    Parameters
    ----------
    source : xarray.Dataset, str or os.PathLike
        A run or any selection of one (it keeps its world place; ``step`` picks one saved
        step, default the last), or a run file's path.
    metaballs : bool or cavis.MetaballSet, optional
        ``True``: the metaballs of the state's ``cld`` with the run's metaball radius, where
        its coordinates put them; or a MetaballSet on the same lattice. Then the lattice also
        carries ``q`` and the sampled density is returned beside it.
    step : int, optional
        The saved step (stored as field data with its time).
    samples_per_cell : int
        Density samples per lattice cell along each axis.

    Returns
    -------
    pyvista.ImageData or pyvista.MultiBlock
        Without metaballs the grid of :func:`lattice_grid` (save as ``.vti``); with them a
        MultiBlock of ``"lattice"`` and ``"density"`` (:func:`density_image`, sampled finer:
        save as ``.vtm``, or each block as ``.vti``). Both in world coordinates, the lattice's
        cell centers at the lattice points (a run's ``x, y, z``), where the metaballs sit;
        ``step`` and ``time``, where known, as field data.

    Examples
    --------
    >>> with cavis.open_run("run.nc") as run:                      # doctest: +SKIP
    ...     blocks = to_pyvista(run, metaballs=True, step=40)
    """
    given = None if metaballs is False else metaballs
    if not (given is None or given is True or hasattr(given, "density_grid")):
        raise CavisError(f"metaballs must be True or a MetaballSet, got {type(metaballs).__name__}")
    picked = one_step(source, step=step)
    geometry = picked.geometry
    if given is True:
        given = lattice_metaballs(picked.state["cld"], geometry)
    grid = lattice_grid(picked.state, spacing=geometry.spacing, origin=geometry.origin, metaballs=given)
    blocks = [grid]
    if given is not None:
        blocks.append(density_image(given, samples_per_cell))
    for block in blocks:
        if picked.step is not None:
            block.field_data["step"] = np.array([picked.step], np.int64)
        if picked.time is not None:
            block.field_data["time"] = np.array([picked.time], np.float64)
    if given is None:
        return grid
    return pv.MultiBlock({"lattice": grid, "density": blocks[1]})
