"""Lattice states and metaball densities as PyVista objects.

The lattice becomes a :class:`pyvista.ImageData` whose *cells* are the
automaton's cells: lattice point ``[i, j, k]`` (world position
``origin + spacing * (i, j, k)``, as in :mod:`cavis.scene`) is the center of
cell ``(i, j, k)``, so the grid's own origin sits half a cell below
``origin``. The sampled metaball density is a second, finer ImageData with
the density as *point* data. Both save to ``.vti`` for ParaView.

:func:`to_pyvista` takes a state, an automaton or a run (one of its saved
steps) with the geometry it carries; the view functions
(:mod:`cavis.analysis.panels`, :mod:`cavis.analysis.series`) read their
sources through the same helpers, :func:`one_step` and :func:`run_series`.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence

import numpy as np
import pyvista as pv

from ..errors import CavisError
from .palette import STATES
from .sources import check_state_shape, dataset_geometry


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


# --------------------------------------------------------------------------
# sources: a run (or one step of it), an automaton, a state
# --------------------------------------------------------------------------
def is_run(source):
    """Whether ``source`` is an :class:`xarray.Dataset` (a run, or one step of a run)."""
    return hasattr(source, "data_vars") and hasattr(source, "sizes")


def _is_automaton(source):
    return hasattr(source, "planes") and hasattr(source, "state") and hasattr(source, "scene")


def _is_path(source):
    return isinstance(source, (str, os.PathLike))


@dataclasses.dataclass(frozen=True)
class Step:
    """One state with what the views need of it.

    Attributes
    ----------
    state : mapping
        Arrays ``hum, act, cld, ext`` (and ``age``) shaped (nx, ny, nz).
    geometry : cavis.analysis.sources.Geometry
        Spacing, origin, metaball radius, ... (overrides applied).
    step : int or None
        The automaton step, where known.
    time : float or None
        Its model time in seconds, where known.
    """

    state: Mapping
    geometry: object
    step: int | None
    time: float | None


def _dataset_state(part):
    """The state of a Dataset without a ``step`` dimension, in the automaton's layout."""
    from ..automaton.io import BITS
    from ..run.schema import VARIABLES

    out = {}
    for name in VARIABLES:
        if name not in part.data_vars:
            if name == "age":
                continue
            raise CavisError(f"the Dataset is not a run: no variable {name!r}")
        var = part[name]
        zyx = np.asarray(var.transpose("z", "y", "x").values)
        xyz = np.ascontiguousarray(zyx.transpose(2, 1, 0))
        out[name] = xyz != 0 if name in BITS else xyz.astype(np.uint16, copy=False)
    return out


def _scalar(part, name):
    if name not in part.coords or part[name].ndim:
        return None
    value = part[name].values.item()
    return int(value) if name == "step" else float(value)


def _from_run(ds, step, overrides, scene):
    from ..run import state_at

    if scene is not None:
        raise CavisError("a run carries its own scene: give overrides (spacing=..., ...) instead of scene=")
    geometry = dataset_geometry(ds, **overrides)
    if "step" not in ds.dims:  # one step of a run, as run.sel(step=N) gives it
        have = _scalar(ds, "step")
        if step is not None and have is not None and step != have:
            raise CavisError(f"step {step!r} was not saved: this Dataset holds only step {have}")
        return Step(_dataset_state(ds), geometry, have if have is not None else step, _scalar(ds, "time"))
    state = state_at(ds, step)  # refuses an unsaved step, listing the saved ones
    steps = ds["step"].values
    i = len(steps) - 1 if step is None else int(np.flatnonzero(steps == step)[0])
    time = float(ds["time"].values[i]) if "time" in ds.coords else None
    return Step(state, geometry, int(steps[i]), time)


def one_step(source, *, step=None, scene=None, spacing=None, origin=None, radius=None, time=None):
    """One state of a source, with its geometry, step and time.

    Parameters
    ----------
    source : xarray.Dataset, str, os.PathLike, cavis.CloudAutomaton or mapping
        A run (:func:`cavis.open_run`, or the path of one; an ``.npz`` state
        or series too), one step of a run (``run.sel(step=N)``), an
        automaton (its current state) or a state.
    step : int, optional
        Of a run: the saved step to take (default the last). Of a state:
        the step it is, for titles. Of an automaton: its current step
        (another is refused).
    scene : cavis.Scene, optional
        The geometry of a state, or of an ``.npz`` path; refused for a run
        or an automaton, which carry their own.
    spacing, origin, radius : optional
        Override the source's values (see
        :func:`cavis.analysis.sources.geometry_of`).
    time : float, optional
        Model time in seconds, overriding the source's (a run's ``time``
        coordinate; ``step / steps_per_second`` of an automaton, or of a
        state given ``scene`` and ``step``).

    Returns
    -------
    Step
    """
    from .sources import geometry_of

    overrides = dict(spacing=spacing, origin=origin, radius=radius)
    if _is_path(source):
        from ..run import open_run

        with open_run(source, scene=scene) as ds:
            out = _from_run(ds, step, overrides, None)
    elif is_run(source):
        out = _from_run(source, step, overrides, scene)
    elif _is_automaton(source):
        if scene is not None:
            raise CavisError("an automaton carries its own scene: give overrides (spacing=..., ...) "
                             "instead of scene=")
        if step is not None and step != source.t:
            raise CavisError(f"the automaton is at step {source.t}, not {step!r}: step it first")
        geometry = geometry_of(source.scene, source.shape, name="automaton", **overrides)
        out = Step(source.state(), geometry, int(source.t), float(geometry.time(source.t)))
    elif isinstance(source, Mapping):
        if "cld" not in source:
            raise CavisError("state lacks the array 'cld'")
        shape = np.shape(source["cld"])
        if len(shape) != 3:
            raise CavisError(f"state arrays must be 3-d (nx, ny, nz), got shape {shape}")
        check_state_shape(scene, shape)
        geometry = geometry_of(scene, shape, name="state", **overrides)
        derived = float(geometry.time(step)) if scene is not None and step is not None else None
        out = Step(source, geometry, step, derived)
    else:
        raise CavisError(f"cannot show a {type(source).__name__}: give a run (cavis.open_run or a path), "
                         "one step of a run, a CloudAutomaton or a state")
    if time is not None:
        out = dataclasses.replace(out, time=float(time))
    return out


class _RunStates(Sequence):
    """The saved states of a run, read one at a time as they are drawn."""

    def __init__(self, ds):
        self._ds = ds
        self._n = ds.sizes["step"] if "step" in ds.dims else 1

    def __len__(self):
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(self._n))]
        if not -self._n <= i < self._n:
            raise IndexError(i)
        if "step" not in self._ds.dims:
            return _dataset_state(self._ds)
        return _dataset_state(self._ds.isel(step=int(i) % self._n))


def run_series(ds, *, spacing=None, origin=None, radius=None):
    """Geometry, steps, times and (lazily read) states of a run's saved steps.

    Parameters
    ----------
    ds : xarray.Dataset
        A run (pick steps with ``run.sel(step=slice(a, b))`` first), or one
        step of one (a series of one state).
    spacing, origin, radius : optional
        Override the run's values.

    Returns
    -------
    geometry : cavis.analysis.sources.Geometry
    steps : list of int
    times : list of float or None
    states : sequence of dict
        Read from the run when indexed, one at a time.
    """
    geometry = dataset_geometry(ds, spacing=spacing, origin=origin, radius=radius)
    if "step" in ds.dims:
        steps = [int(s) for s in ds["step"].values] if "step" in ds.coords else list(range(ds.sizes["step"]))
        times = [float(t) for t in ds["time"].values] if "time" in ds.coords else None
    else:
        steps, times = [_scalar(ds, "step")], [_scalar(ds, "time")]
        times = None if times == [None] else times
    if not steps:
        raise CavisError("the run holds no states (an empty selection of steps?)")
    return geometry, steps, times, _RunStates(ds)


# --------------------------------------------------------------------------
def to_pyvista(source, metaballs=None, *, step=None, scene=None, spacing=None, origin=None, radius=None,
               samples_per_cell=2):
    """Return a state (and its density) as PyVista data, ready for ``.vti``.

    Parameters
    ----------
    source : xarray.Dataset, str, os.PathLike, cavis.CloudAutomaton or mapping
        A run (:func:`cavis.open_run`, or its path; ``step`` picks one saved
        step, default the last), one step of a run (``run.sel(step=N)``),
        an automaton (its current state) or a state: boolean arrays
        ``hum, act, cld, ext`` (and integer ``age``) shaped (nx, ny, nz).
    metaballs : bool or cavis.MetaballSet, optional
        ``True``: the metaballs of the state's ``cld`` with the source's
        metaball radius (the scene's ``metaball.radius``, or ``radius``);
        or a MetaballSet. Then the lattice also carries ``q`` and the
        sampled density is returned beside it.
    step : int, optional
        See ``source``; of a state, the step it is (stored as field data).
    scene : cavis.Scene, optional
        Geometry of a state or of an ``.npz`` path (which store none).
    spacing, origin, radius : optional
        Override the source's geometry (a run's or an automaton's scene, or
        ``scene``). A state without any: the MetaballSet's lattice, else
        spacing 1, origin (0, 0, 0) and the default radius.
    samples_per_cell : int
        Density samples per lattice cell along each axis.

    Returns
    -------
    pyvista.ImageData or pyvista.MultiBlock
        Without metaballs the lattice grid of :func:`lattice_grid` (save as
        ``.vti``); with them a MultiBlock of blocks ``"lattice"`` and
        ``"density"`` (:func:`density_image`), two grids because the density is
        sampled finer than the lattice (save as ``.vtm``, or each block as
        ``.vti``). Both are in world coordinates: the cell centers of the
        lattice are the lattice points (a run's ``x, y, z``), where the
        metaballs sit. Where known, ``step`` and ``time`` are field data.

    Examples
    --------
    >>> with cavis.open_run("run.nc") as run:                      # doctest: +SKIP
    ...     blocks = to_pyvista(run, metaballs=True, step=40)
    """
    if metaballs is None or metaballs is False:
        given = None
    elif metaballs is True:
        given = True
    elif hasattr(metaballs, "density_grid"):
        given = metaballs
    else:
        raise CavisError(f"metaballs must be True or a MetaballSet, got {type(metaballs).__name__}")
    lattice = getattr(given, "lattice", None) if given is not True else None
    if lattice is not None and scene is None and not is_run(source) and isinstance(source, Mapping):
        # a state carries no geometry: the metaballs' lattice gives it
        spacing = lattice.spacing if spacing is None else spacing
        origin = lattice.origin if origin is None else origin
    picked = one_step(source, step=step, scene=scene, spacing=spacing, origin=origin, radius=radius)
    geometry = picked.geometry
    if given is True:
        from ..metaball import MetaballSet

        given = MetaballSet.from_lattice(np.asarray(picked.state["cld"], bool), geometry.radius,
                                         spacing=geometry.spacing, origin=geometry.origin)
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
