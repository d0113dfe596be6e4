"""Where the analysis reads a run: its geometry, its frames and its states.

Every analysis entry point takes a run's :class:`xarray.Dataset` or any selection of one, a path
being opened as one (:func:`opened`); the geometry comes from its coordinates, the model
quantities from its ``scene`` attribute (:func:`dataset_geometry`; docs/analysis.md, 'The
Dataset is the one input'). The statistics read frames (:func:`resolve`), the views a
:class:`Step` (:func:`one_step`) or a series (:func:`run_series`), their arrays shaped
(nz, ny, nx); a lattice's ``Geometry.shape`` is its (nx, ny, nz).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Mapping, Sequence

import numpy as np

from ..automaton.io import BITS
from ..errors import CavisError
from ..metaball._validate import check_radius
from ..metaball.set import LatticeGeometry, MetaballSet
from ..run import open_run, read_variable, scene_of, step_index
from ..run.schema import VARIABLES, seconds
from .palette import STATES


@dataclasses.dataclass(frozen=True)
class Geometry(LatticeGeometry):
    """The lattice (where it sits: :class:`~cavis.metaball.LatticeGeometry`) and the model quantities the analysis needs.

    Attributes
    ----------
    shape, spacing, origin
        As in :class:`~cavis.metaball.LatticeGeometry`.
    periodic : bool
        The ``"periodic-xy"`` boundary (clouds join across the x and y wrap).
    radius : float
        Effective metaball radius D in world units.
    steps_per_second : float
        Automaton steps per second of simulated time.
    control : tuple of cavis.scene.ControlPoint
        The seeding's control points.
    name : str
        What the data came from, for titles.
    """

    periodic: bool
    radius: float
    steps_per_second: float
    control: tuple
    name: str

    @property
    def ceiling(self):
        """World z of the top layer of lattice points."""
        return float(self.world_z(self.shape[2] - 1))

    def world_z(self, k):
        """World z of layer index ``k`` (scalar or array, may be fractional): origin z + spacing * k."""
        return self.origin[2] + self.spacing * np.asarray(k, np.float64)

    def time(self, step):
        """Simulated seconds at ``step`` (scalar or array)."""
        return np.asarray(step, np.float64) / self.steps_per_second


def geometry_of(scene, shape=None, *, name="", spacing=None, origin=None, periodic=None):
    """The geometry of a lattice of ``scene``, placed where a run's coordinates put it.

    Parameters
    ----------
    shape : tuple of int, optional
        (nx, ny, nz); default the scene's lattice shape.
    spacing, origin, periodic : optional
        Where the lattice points are and whether clouds join across the x
        and y wrap (:func:`dataset_geometry` reads them from a run's
        coordinates); default the scene's.
    """
    lattice = scene.lattice
    where = LatticeGeometry.coerce((lattice.shape if shape is None else shape,
                                    lattice.spacing if spacing is None else spacing,
                                    lattice.origin if origin is None else origin))
    radius = check_radius(scene.metaball.radius)
    if periodic is None:
        periodic = lattice.boundary == "periodic-xy"
    rate = scene.animation.steps_per_second
    control = tuple(scene.seeding.control)
    return Geometry(where.shape, where.spacing, where.origin, bool(periodic), radius, float(rate), control, name)


@contextlib.contextmanager
def opened(source):
    """The run a source is: a Dataset itself, or the run file a path names, opened and closed on leaving.

    Parameters
    ----------
    source : xarray.Dataset, str or os.PathLike
        A run or a selection of one, or the path of a run file.

    Raises
    ------
    CavisError
        Anything else: an automaton or a state reaches the analysis through
        :func:`cavis.simulate` or :func:`cavis.run.run_dataset`.
    """
    if isinstance(source, (str, os.PathLike)):
        with open_run(source) as ds:
            yield ds
        return
    if not (hasattr(source, "data_vars") and hasattr(source, "sizes")):
        raise CavisError(f"cannot analyze a {type(source).__name__}: give a run's Dataset (cavis.open_run, "
                         "cavis.simulate, cavis.run.run_dataset) or a selection of one, or a run file's path")
    yield source


def dataset_geometry(ds, *, name="run"):
    """The geometry of a run, or of any selection of one, from its coordinates.

    The scene gives the model (radius, rate, control points, boundary); the
    lattice points are where the Dataset's ``x, y, z`` coordinates put them,
    so ``run.isel(z=slice(2, None))`` or ``run.isel(x=slice(None, None, 2))``
    keeps its true world position and spacing. The x and y wrap joins clouds
    only while the selection spans the whole lattice.

    Parameters
    ----------
    ds : xarray.Dataset
        A run (:func:`cavis.open_run`) or a selection of one.
    """
    missing = [d for d in ("z", "y", "x") if d not in ds.sizes]
    if missing:
        raise CavisError(f"the Dataset is not a run (or a selection of one): no dimension {missing[0]!r}")
    nz, ny, nx = (ds.sizes[d] for d in ("z", "y", "x"))
    if 0 in (nx, ny, nz):
        raise CavisError(f"the selection holds no lattice points ({nx} x {ny} x {nz})")
    scene = scene_of(ds)
    place = {}
    coords = [np.asarray(ds[a].values, np.float64) for a in "xyz" if a in ds.coords]
    if len(coords) == 3:
        steps = [np.diff(c) for c in coords if c.size > 1]
        if steps:
            place["spacing"] = float(steps[0][0])
            if not all(np.allclose(d, place["spacing"], rtol=1e-9, atol=0) for d in steps):
                raise CavisError("the selection's lattice points are not evenly spaced by one spacing in x, y and z")
        place["origin"] = tuple(float(c[0]) for c in coords)
    lattice = scene.lattice
    full = (nx, ny) == tuple(lattice.shape[:2]) and np.allclose(
        place.get("origin", lattice.origin)[:2], lattice.origin[:2])
    place["periodic"] = lattice.boundary == "periodic-xy" and full and bool(
        np.isclose(place.get("spacing", lattice.spacing), lattice.spacing))
    return geometry_of(scene, (nx, ny, nz), name=name, **place)


def _name(ds):
    return ds.attrs.get("title", "run")


# frames, for the statistics
def frame(step, arrays):
    """The frame of one state shaped (nz, ny, nx): its step, its bit counts and its ``cld``, boolean."""
    counts = {n: int(np.count_nonzero(arrays[n])) for n in STATES}
    return int(step), counts, np.asarray(arrays["cld"]).astype(bool, copy=False)


def _dataset_frames(ds):
    single = "step" not in ds.dims
    steps = np.atleast_1d(ds["step"].values).astype(np.int64)
    for k, step in enumerate(steps):
        part = ds if single else ds.isel(step=k)
        yield frame(step, {n: read_variable(part, n) for n in STATES})


def _closing(stack, frames):
    """The frames, then what ``stack`` holds open (a run a path named) closed."""
    with stack:
        yield from frames


def resolve(source):
    """Geometry and frames of a run.

    Parameters
    ----------
    source : xarray.Dataset, str or os.PathLike
        A run or a selection of one (pick steps with ``run.sel(step=...)``),
        or a run file's path (:func:`opened`).

    Returns
    -------
    geometry : Geometry
    frames : iterator of (int, dict, numpy.ndarray)
        Step number, bit counts and ``cld`` shaped (nz, ny, nx), one per
        saved step. A run that ``source`` names by its path is closed
        after the last.
    interval : int or None
        Steps between saved states, where the run says (its ``save_every``).
    """
    name = os.path.basename(os.fspath(source)) if isinstance(source, (str, os.PathLike)) else None
    with contextlib.ExitStack() as stack:
        ds = stack.enter_context(opened(source))
        geometry = dataset_geometry(ds, name=name or _name(ds))
        missing = [n for n in STATES if n not in ds.data_vars]
        if missing:
            raise CavisError(f"the Dataset is not a run: no variable {missing[0]!r}")
        every = ds.attrs.get("save_every")
        every = int(every) if isinstance(every, (int, np.integer)) and every > 0 else None
        return geometry, _closing(stack.pop_all(), _dataset_frames(ds)), every


# steps and series, for the views
@dataclasses.dataclass(frozen=True)
class Step:
    """One state with what the views need of it.

    Attributes
    ----------
    state : mapping
        Arrays ``hum, act, cld, ext`` (bool) and ``age`` (uint16, where the
        run has it) shaped (nz, ny, nx), the run's layout.
    geometry : Geometry
        Spacing, origin, metaball radius, ... (:func:`dataset_geometry`).
    step : int or None
        The automaton step, where known.
    time : float or None
        Its model time in seconds, where known.
    """

    state: Mapping
    geometry: Geometry
    step: int | None
    time: float | None


def _dataset_state(part):
    """The state of a Dataset without a ``step`` dimension, in the run's layout (nz, ny, nx)."""
    out = {}
    for name in VARIABLES:
        if name not in part.data_vars:
            if name == "age":
                continue
            raise CavisError(f"the Dataset is not a run: no variable {name!r}")
        zyx = np.ascontiguousarray(read_variable(part, name, dims=("z", "y", "x")))
        out[name] = zyx != 0 if name in BITS else zyx.astype(np.uint16, copy=False)
    return out


def _scalar(part, name):
    if name not in part.coords or part[name].ndim:
        return None
    if name == "step":
        return int(part[name].values.item())
    return float(seconds(part[name].values))


def one_step(source, *, step=None):
    """One saved state of a run, with its geometry, step and time.

    Parameters
    ----------
    source : xarray.Dataset, str or os.PathLike
        A run or any selection of one (``run.isel(step=2, z=slice(2, None))``
        keeps its world place: the geometry comes from its coordinates), or
        a run file's path (:func:`opened`).
    step : int, optional
        The saved step to take (default the last); a Dataset of one step
        (``run.sel(step=N)``) is that step.
    """
    with opened(source) as ds:
        geometry = dataset_geometry(ds, name=_name(ds))
        if "step" not in ds.dims:  # one step of a run, as run.sel(step=N) gives it
            have = _scalar(ds, "step")
            if step is not None and have is not None and step != have:
                raise CavisError(f"step {step!r} was not saved: this Dataset holds only step {have}")
            return Step(_dataset_state(ds), geometry, have if have is not None else step, _scalar(ds, "time"))
        part = ds.isel(step=step_index(ds, step))  # refuses an unsaved step, listing the saved ones
        return Step(_dataset_state(part), geometry, _scalar(part, "step"), _scalar(part, "time"))


def step_metaballs(source, *, step=None):
    """The metaballs of one saved state of a run or a selection of one, where its coordinates put them.

    Parameters
    ----------
    source, step
        As :func:`one_step` takes them.

    Returns
    -------
    metaballs : cavis.MetaballSet
        One metaball per ``cld`` cell, of the scene's radius, on the lattice
        of ``source`` (its ``lattice`` attribute).
    picked : Step
    """
    picked = one_step(source, step=step)
    return lattice_metaballs(picked.state["cld"], picked.geometry), picked


def lattice_metaballs(cld, geometry):
    """The metaballs of a ``cld`` array shaped (nz, ny, nx): a :class:`cavis.MetaballSet`.

    One metaball per ``cld`` cell with a center density, of the geometry's
    radius, on the lattice of ``geometry`` (its ``lattice`` attribute).
    """
    # the analysis's one change of layout, at its boundary: MetaballSet.from_lattice takes the
    # automaton's (nx, ny, nz)
    xyz = np.ascontiguousarray(np.asarray(cld, bool).transpose())
    return MetaballSet.from_lattice(xyz, geometry.radius, spacing=geometry.spacing, origin=geometry.origin)


class _RunStates(Sequence):
    """The saved states of a run, read one at a time as they are drawn."""

    def __init__(self, ds):
        self._ds = ds
        self._n = ds.sizes["step"] if "step" in ds.dims else 1

    def __len__(self):
        return self._n

    def __getitem__(self, i):
        if not -self._n <= i < self._n:
            raise IndexError(i)
        if "step" not in self._ds.dims:
            return _dataset_state(self._ds)
        return _dataset_state(self._ds.isel(step=int(i) % self._n))


def run_series(ds):
    """Geometry, steps, times and (lazily read) states of a run's saved steps.

    Parameters
    ----------
    ds : xarray.Dataset
        A run or a selection of one (pick steps with
        ``run.sel(step=slice(a, b))`` first), or one step of one (a series
        of one state).

    Returns
    -------
    geometry : Geometry
    steps : list of int
    times : list of float or None
    states : sequence of dict
        Read from the run when indexed, one at a time.
    """
    geometry = dataset_geometry(ds, name=_name(ds))
    if "step" in ds.dims:
        steps = [int(s) for s in ds["step"].values] if "step" in ds.coords else list(range(ds.sizes["step"]))
        times = seconds(ds["time"].values).tolist() if "time" in ds.coords else None
    else:
        steps, times = [_scalar(ds, "step")], [_scalar(ds, "time")]
        times = None if times == [None] else times
    if not steps:
        raise CavisError("the run holds no states (an empty selection of steps?)")
    return geometry, steps, times, _RunStates(ds)
