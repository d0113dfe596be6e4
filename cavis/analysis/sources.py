"""Where the analysis gets states and geometry from: a run, an automaton or one state.

This module is the one place that tells the kinds of source apart
(:func:`kind_of`, :func:`opened`) and reads them; the statistics
(:func:`resolve`), :func:`cavis.analysis.to_pyvista`, the views
(:func:`one_step`) and the series (:func:`run_series`) all go through it.
Every analysis function that needs the lattice's geometry (spacing, origin,
boundary, metaball radius, steps per second, control points) takes it from
its source (:func:`source_geometry`):

* a run (:func:`cavis.open_run`'s :class:`xarray.Dataset`, or a path to one),
  whose ``scene`` attribute is the scene it was run with; one step of it
  (``run.sel(step=N)``) works too;
* a :class:`cavis.CloudAutomaton`, whose :attr:`~cavis.automaton.CloudAutomaton.scene`
  is its effective scene; it is stepped in place;
* a single state (a mapping of arrays shaped (nx, ny, nz)), which carries no
  geometry: ``scene=`` gives it, else spacing 1 and origin 0.

Keywords ``spacing``, ``origin``, ``radius`` and ``periodic`` override the
source's values; they are never required.

The statistics read *frames*: the step number, the number of cells with
each bit ``hum, act, cld, ext`` set, and ``cld`` as a boolean array shaped
(nz, ny, nx), the memory order of the automaton's bit-planes and of a run's
variables, so neither needs a copy to be read. The views read a
:class:`Step`, a state in the automaton's (nx, ny, nz) layout.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import CavisError
from ..limits import check_steps
from ..metaball._validate import check_radius
from ..metaball.set import LatticeGeometry, MetaballSet
from ..run.schema import seconds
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


def geometry_of(scene, shape=None, *, name="", spacing=None, origin=None, radius=None, periodic=None):
    """Geometry from a scene, with optional overrides.

    Parameters
    ----------
    scene : cavis.Scene or None
        ``None``: spacing 1, origin 0, zero boundary, the default metaball
        radius and animation rate, no control points.
    shape : tuple of int, optional
        (nx, ny, nz); default the scene's lattice shape.
    name : str
    spacing, origin, radius, periodic : optional
        Override the scene's values.

    Returns
    -------
    Geometry
    """
    from ..scene import Animation, Lattice, Metaball

    lattice = scene.lattice if scene is not None else Lattice()
    origin = lattice.origin if origin is None else origin
    where = LatticeGeometry.coerce((
        lattice.shape if shape is None else shape,
        lattice.spacing if spacing is None else spacing,
        np.broadcast_to(origin, (3,)) if np.ndim(origin) == 0 else origin,
    ))
    radius = check_radius((scene.metaball if scene is not None else Metaball()).radius if radius is None else radius)
    if periodic is None:
        periodic = lattice.boundary == "periodic-xy" if scene is not None else False
    rate = (scene.animation if scene is not None else Animation()).steps_per_second
    control = tuple(scene.seeding.control) if scene is not None else ()
    return Geometry(where.shape, where.spacing, where.origin, bool(periodic), radius, float(rate), control, name)


# --------------------------------------------------------------------------
# the kinds of source
# --------------------------------------------------------------------------
#: a run file's path
PATH = "path"
#: an open run (xarray.Dataset)
RUN = "run"
#: a CloudAutomaton
AUTOMATON = "automaton"
#: one state (a mapping of bit arrays)
STATE = "state"


def kind_of(source):
    """Which kind of source ``source`` is.

    Parameters
    ----------
    source : object

    Returns
    -------
    str or None
        :data:`~cavis.analysis.sources.PATH` (a str or os.PathLike: a run file or ``.npz``),
        :data:`~cavis.analysis.sources.RUN` (an :class:`xarray.Dataset`: a run, a selection of one
        or one step of one), :data:`~cavis.analysis.sources.AUTOMATON` (a
        :class:`cavis.CloudAutomaton`), :data:`~cavis.analysis.sources.STATE` (a mapping of arrays),
        or ``None`` for anything else.
    """
    if isinstance(source, (str, os.PathLike)):
        return PATH
    if hasattr(source, "data_vars") and hasattr(source, "sizes"):  # before Mapping: a Dataset is one
        return RUN
    if hasattr(source, "planes") and hasattr(source, "step") and hasattr(source, "scene"):
        return AUTOMATON
    if isinstance(source, Mapping):
        return STATE
    return None


@contextlib.contextmanager
def opened(source, scene=None, *, others=False):
    """The source with a path opened as a run, closed on leaving.

    Parameters
    ----------
    source : xarray.Dataset, str, os.PathLike, cavis.CloudAutomaton or mapping
        See the module docstring.
    scene : cavis.Scene, optional
        The geometry of a state, or of an ``.npz`` path (given to
        :func:`cavis.open_run`); refused for a run or an automaton, which
        carry their own.
    others : bool
        Yield kind ``None`` for what is no source (e.g. a list of step
        numbers) instead of refusing it.

    Yields
    ------
    kind : str or None
        :data:`~cavis.analysis.sources.RUN`, :data:`~cavis.analysis.sources.AUTOMATON`, :data:`~cavis.analysis.sources.STATE` (see :func:`kind_of`;
        a path yields the run it opens) or, given ``others``, ``None``.
    source : object
        The source, or the run a path names.
    scene : cavis.Scene or None
        ``scene``, or ``None`` once spent on opening a path.

    Raises
    ------
    CavisError
        ``scene`` with a run or an automaton; without ``others``, no source.
    """
    kind = kind_of(source)
    if kind == PATH:
        from ..run import open_run

        with open_run(source, scene=scene) as ds:
            yield RUN, ds, None
        return
    if kind is None and not others:
        raise CavisError(f"cannot analyze a {type(source).__name__}: give a run (cavis.open_run or a path), "
                         "one step of a run, a CloudAutomaton or a state")
    if scene is not None and kind in (RUN, AUTOMATON):
        raise CavisError(f"{'a run' if kind == RUN else 'an automaton'} carries its own scene: give overrides "
                         "(spacing=..., ...) instead of scene=")
    yield kind, source, scene


# --------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------
def dataset_geometry(ds, *, name="run", **overrides):
    """The geometry of a run, or of any selection of one, from its coordinates.

    The scene gives the model (radius, rate, control points, boundary); the
    lattice points are where the Dataset's ``x, y, z`` coordinates put them,
    so ``run.isel(z=slice(2, None))`` or ``run.isel(x=slice(None, None, 2))``
    keeps its true world position and spacing. The x and y wrap joins clouds
    only while the selection spans the whole lattice. An ``.npz`` opened
    without a scene has spacing 1, origin 0 and the defaults, as its
    ``geometry`` attribute says.

    Parameters
    ----------
    ds : xarray.Dataset
        A run (:func:`cavis.open_run`) or a selection of one.
    name : str
    **overrides
        ``spacing``, ``origin``, ``radius``, ``periodic``: win over the Dataset's.

    Returns
    -------
    Geometry
    """
    from ..run import scene_of
    from ..run.schema import GEOMETRY_ASSUMED

    overrides = {k: v for k, v in overrides.items() if v is not None}
    missing = [d for d in ("z", "y", "x") if d not in ds.sizes]
    if missing:
        raise CavisError(f"the Dataset is not a run (or a selection of one): no dimension {missing[0]!r}")
    nz, ny, nx = (ds.sizes[d] for d in ("z", "y", "x"))
    if 0 in (nx, ny, nz):
        raise CavisError(f"the selection holds no lattice points ({nx} x {ny} x {nz})")
    scene = None if ds.attrs.get("geometry") == GEOMETRY_ASSUMED else scene_of(ds)
    coords = [np.asarray(ds[a].values, np.float64) for a in "xyz" if a in ds.coords]
    if len(coords) == 3:
        steps = [np.diff(c) for c in coords if c.size > 1]
        spacing = None
        if steps:
            spacing = float(steps[0][0])
            if not all(np.allclose(d, spacing, rtol=1e-9, atol=0) for d in steps):
                raise CavisError("the selection's lattice points are not evenly spaced by one spacing in x, y and z")
        overrides.setdefault("origin", tuple(float(c[0]) for c in coords))
        if spacing is not None:
            overrides.setdefault("spacing", spacing)
    if scene is not None and "periodic" not in overrides:
        full = (nx, ny) == tuple(scene.lattice.shape[:2]) and np.allclose(
            overrides.get("origin", scene.lattice.origin)[:2], scene.lattice.origin[:2])
        overrides["periodic"] = scene.lattice.boundary == "periodic-xy" and full and bool(
            np.isclose(overrides.get("spacing", scene.lattice.spacing), scene.lattice.spacing))
    return geometry_of(scene, (nx, ny, nz), name=name, **overrides)


def _state_shape(state, scene):
    """The (nx, ny, nz) of a state's ``cld``, refused unless 3-d and, given ``scene``, its lattice's."""
    if "cld" not in state:
        raise CavisError("state lacks the array 'cld'")
    shape = tuple(np.shape(state["cld"]))
    if len(shape) != 3:
        raise CavisError(f"state arrays must be 3-d (nx, ny, nz), got shape {shape}")
    if scene is not None and shape != tuple(scene.lattice.shape):
        raise CavisError(f"the state has shape {shape}, its scene's lattice.shape is {tuple(scene.lattice.shape)}")
    return shape


def source_geometry(kind, source, scene=None, *, name=None, **overrides):
    """The geometry of a source, as :func:`opened` yields it.

    Parameters
    ----------
    kind : str
        :data:`~cavis.analysis.sources.RUN`, :data:`~cavis.analysis.sources.AUTOMATON` or :data:`~cavis.analysis.sources.STATE`.
    source : xarray.Dataset, cavis.CloudAutomaton or mapping
    scene : cavis.Scene, optional
        A state's geometry (its lattice shape must be the state's).
    name : str, optional
        What the data came from, for titles; default the run's ``title``
        (else ``"run"``), ``"automaton"`` or ``"state"``.
    **overrides
        ``spacing``, ``origin``, ``radius``, ``periodic`` (see :func:`geometry_of`).

    Returns
    -------
    Geometry
    """
    if kind == RUN:
        return dataset_geometry(source, name=name or source.attrs.get("title", "run"), **overrides)
    if kind == AUTOMATON:
        return geometry_of(source.scene, source.shape, name=name or "automaton", **overrides)
    return geometry_of(scene, _state_shape(source, scene), name=name or "state", **overrides)


# --------------------------------------------------------------------------
# frames, for the statistics
# --------------------------------------------------------------------------
def _frame(step, arrays):
    counts = {n: int(np.count_nonzero(arrays[n])) for n in STATES}
    return int(step), counts, np.asarray(arrays["cld"]).astype(bool, copy=False)


def _dataset_frames(ds):
    from ..run import read_variable

    single = "step" not in ds.dims
    steps = np.atleast_1d(ds["step"].values).astype(np.int64)
    for k, step in enumerate(steps):
        part = ds if single else ds.isel(step=k)
        yield _frame(step, {n: read_variable(part, n) for n in STATES})


def automaton_frame(automaton):
    """The frame of an automaton's current state: bits counted packed, only ``cld`` unpacked."""
    from ..automaton.bitplane import unpack_zyx

    planes = automaton.planes
    counts = {n: int(np.bitwise_count(planes[n]).sum()) for n in STATES}
    return int(automaton.t), counts, unpack_zyx(planes["cld"], automaton.shape[0])


def _automaton_frames(automaton, steps, every):
    done = 0
    while True:
        yield automaton_frame(automaton)
        if done >= steps:
            return
        n = min(every, steps - done)
        automaton.step(n)
        done += n


def _state_frames(state):
    missing = [n for n in STATES if n not in state]
    if missing:
        raise CavisError(f"state lacks the array {missing[0]!r}")
    shapes = {np.shape(state[n]) for n in STATES}
    if len(shapes) != 1 or len(next(iter(shapes))) != 3:
        raise CavisError(f"state arrays must share one 3-d shape, got {sorted(shapes)}")
    yield _frame(0, {n: np.asarray(state[n]).transpose(2, 1, 0) for n in STATES})


def _closing(stack, frames):
    """The frames, then what ``stack`` holds open (a run a path named) closed."""
    with stack:
        yield from frames


def _check_run_options(steps, every):
    if steps is None:
        raise CavisError("statistics of an automaton need the number of steps to run")
    check_steps(steps, "steps")
    if check_steps(every, "every") < 1:
        raise CavisError(f"every: must be >= 1, got {every!r}")


def _no_run_options(steps, every, what):
    if steps is not None or every != 1:
        raise CavisError(f"steps and every are for running an automaton; {what} has its steps already "
                         "(select them with run.sel(step=...))")


def resolve(source, steps=None, *, every=1, scene=None, **overrides):
    """Geometry and frames of a source.

    Parameters
    ----------
    source : xarray.Dataset, str, os.PathLike, cavis.CloudAutomaton or mapping
        See the module docstring.
    steps : int, optional
        For an automaton: steps to run (the current state is the first frame).
    every : int
        For an automaton: record every this many steps.
    scene : cavis.Scene, optional
        Geometry for a source that carries none (a single state, an old
        ``.npz`` file); refused for a source that carries its own.
    **overrides
        ``spacing``, ``origin``, ``radius``, ``periodic`` (see :func:`geometry_of`).

    Returns
    -------
    geometry : Geometry
    frames : iterator of (int, dict, numpy.ndarray)
        Step number, bit counts and ``cld`` shaped (nz, ny, nx), one per
        recorded step. A run that ``source`` names by its path is closed
        after the last.
    interval : int or None
        Steps between records where the source says (a run's ``save_every``,
        an automaton's ``every``).
    """
    name = os.path.basename(os.fspath(source)) if kind_of(source) == PATH else None
    with contextlib.ExitStack() as stack:
        kind, source, scene = stack.enter_context(opened(source, scene))
        if kind == AUTOMATON:
            _check_run_options(steps, every)
        else:
            _no_run_options(steps, every, f"a {kind}")
        geometry = source_geometry(kind, source, scene, name=name, **overrides)
        if kind == RUN:
            every = source.attrs.get("save_every")
            every = int(every) if isinstance(every, (int, np.integer)) and every > 0 else None
            frames = _dataset_frames(source)
        elif kind == AUTOMATON:
            frames = _automaton_frames(source, steps, every)
        else:
            frames, every = _state_frames(source), None
        return geometry, _closing(stack.pop_all(), frames), every


# --------------------------------------------------------------------------
# steps and series, for the views
# --------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Step:
    """One state with what the views need of it.

    Attributes
    ----------
    state : mapping
        Arrays ``hum, act, cld, ext`` (and ``age``) shaped (nx, ny, nz).
    geometry : Geometry
        Spacing, origin, metaball radius, ... (overrides applied).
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
    """The state of a Dataset without a ``step`` dimension, in the automaton's layout."""
    from ..automaton.io import BITS
    from ..run import read_variable
    from ..run.schema import VARIABLES

    out = {}
    for name in VARIABLES:
        if name not in part.data_vars:
            if name == "age":
                continue
            raise CavisError(f"the Dataset is not a run: no variable {name!r}")
        xyz = np.ascontiguousarray(read_variable(part, name, dims=("x", "y", "z")))
        out[name] = xyz != 0 if name in BITS else xyz.astype(np.uint16, copy=False)
    return out


def _scalar(part, name):
    if name not in part.coords or part[name].ndim:
        return None
    if name == "step":
        return int(part[name].values.item())
    return float(seconds(part[name].values))


def _run_step(ds, step, geometry):
    from ..run import state_at

    if "step" not in ds.dims:  # one step of a run, as run.sel(step=N) gives it
        have = _scalar(ds, "step")
        if step is not None and have is not None and step != have:
            raise CavisError(f"step {step!r} was not saved: this Dataset holds only step {have}")
        return Step(_dataset_state(ds), geometry, have if have is not None else step, _scalar(ds, "time"))
    state = state_at(ds, step)  # refuses an unsaved step, listing the saved ones
    steps = ds["step"].values
    i = len(steps) - 1 if step is None else int(np.flatnonzero(steps == step)[0])
    time = float(seconds(ds["time"].values[i])) if "time" in ds.coords else None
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
        Override the source's values (see :func:`geometry_of`).
    time : float, optional
        Model time in seconds, overriding the source's (a run's ``time``
        coordinate; ``step / steps_per_second`` of an automaton, or of a
        state given ``scene`` and ``step``).

    Returns
    -------
    Step
    """
    with opened(source, scene) as (kind, source, scene):
        if kind == AUTOMATON and step is not None and step != source.t:
            raise CavisError(f"the automaton is at step {source.t}, not {step!r}: step it first")
        geometry = source_geometry(kind, source, scene, spacing=spacing, origin=origin, radius=radius)
        if kind == RUN:
            out = _run_step(source, step, geometry)
        elif kind == AUTOMATON:
            out = Step(source.state(), geometry, int(source.t), float(geometry.time(source.t)))
        else:
            derived = float(geometry.time(step)) if scene is not None and step is not None else None
            out = Step(source, geometry, step, derived)
    if time is not None:
        out = dataclasses.replace(out, time=float(time))
    return out


def drawn_state(source, *, spacing=None, origin=None, step=None, time=None):
    """The state a drawing function draws, in world coordinates that come from the source where it has them.

    Parameters
    ----------
    source : xarray.Dataset, str, os.PathLike, cavis.CloudAutomaton or mapping
        A run or any selection of one (``run.isel(step=2, z=slice(2, None))``
        keeps its world place: the geometry comes from its coordinates), a
        run's path, an automaton (its current state), or a state: a
        mapping of arrays shaped (nx, ny, nz).
    spacing, origin : optional
        The geometry of a state, which carries none (default spacing 1,
        origin 0); refused with any other source, whose own geometry wins.
    step, time : optional
        Of a run: ``step`` picks a saved step (default the last). Of a
        state: its step and time, for titles.

    Returns
    -------
    state : mapping
        Arrays shaped (nx, ny, nz).
    spacing : float
    origin : tuple of float
    step, time : int or None, float or None

    Raises
    ------
    CavisError
        ``spacing`` or ``origin`` given with a source that has its own.
    """
    if kind_of(source) == STATE:
        return (source, 1.0 if spacing is None else spacing, (0.0, 0.0, 0.0) if origin is None else origin,
                step, time)
    given = [name for name, value in (("spacing", spacing), ("origin", origin)) if value is not None]
    if given:
        raise CavisError(f"{given[0]} is given by the {'run' if kind_of(source) != AUTOMATON else 'automaton'} "
                         f"itself (its coordinates): give {given[0]}= only with a state")
    picked = one_step(source, step=step, time=time)
    geometry = picked.geometry
    return picked.state, geometry.spacing, tuple(geometry.origin), picked.step, picked.time


def step_metaballs(source, *, step=None):
    """The metaballs of one state of a run, a selection of one or an automaton, where its geometry puts them.

    Parameters
    ----------
    source : xarray.Dataset, str, os.PathLike or cavis.CloudAutomaton
        As :func:`one_step` takes it; a selection keeps its world place.
    step : int, optional
        Of a run: the saved step (default the last).

    Returns
    -------
    metaballs : cavis.MetaballSet
        One metaball per ``cld`` cell, of the scene's radius, on the lattice
        of ``source`` (its ``lattice`` attribute).
    picked : Step
    """
    picked = one_step(source, step=step)
    geometry = picked.geometry
    metaballs = MetaballSet.from_lattice(np.asarray(picked.state["cld"], bool), geometry.radius,
                                         spacing=geometry.spacing, origin=geometry.origin)
    return metaballs, picked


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
    geometry : Geometry
    steps : list of int
    times : list of float or None
    states : sequence of dict
        Read from the run when indexed, one at a time.
    """
    geometry = source_geometry(RUN, ds, spacing=spacing, origin=origin, radius=radius)
    if "step" in ds.dims:
        steps = [int(s) for s in ds["step"].values] if "step" in ds.coords else list(range(ds.sizes["step"]))
        times = seconds(ds["time"].values).tolist() if "time" in ds.coords else None
    else:
        steps, times = [_scalar(ds, "step")], [_scalar(ds, "time")]
        times = None if times == [None] else times
    if not steps:
        raise CavisError("the run holds no states (an empty selection of steps?)")
    return geometry, steps, times, _RunStates(ds)
