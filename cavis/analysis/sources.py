"""Where the analysis gets states and geometry from: a run, an automaton or one state.

Every analysis function that needs the lattice's geometry (spacing, origin,
boundary, metaball radius, steps per second, control points) takes it from
its source:

* a run (:func:`cavis.open_run`'s :class:`xarray.Dataset`, or a path to one),
  whose ``scene`` attribute is the scene it was run with; one step of it
  (``run.sel(step=N)``) works too;
* a :class:`cavis.CloudAutomaton`, whose :attr:`~cavis.CloudAutomaton.scene`
  is its effective scene; it is stepped in place;
* a single state (a mapping of arrays shaped (nx, ny, nz)), which carries no
  geometry: ``scene=`` gives it, else spacing 1 and origin 0.

Keywords ``spacing``, ``origin``, ``radius`` and ``periodic`` override the
source's values; they are never required.

A *frame* is what the statistics read: the step number, the number of
cells with each bit ``hum, act, cld, ext`` set, and ``cld`` as a boolean
array shaped (nz, ny, nx), the memory order of the automaton's bit-planes
and of a run's variables, so neither needs a copy to be read.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping

import numpy as np

from ..errors import CavisError
from .palette import STATES


@dataclasses.dataclass(frozen=True)
class Geometry:
    """The lattice and model quantities the analysis needs.

    Attributes
    ----------
    shape : tuple of int
        (nx, ny, nz).
    spacing : float
        Cell spacing h in world units.
    origin : tuple of float
        World position of lattice point (0, 0, 0).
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

    shape: tuple
    spacing: float
    origin: tuple
    periodic: bool
    radius: float
    steps_per_second: float
    control: tuple
    name: str

    @property
    def ceiling(self):
        """World z of the top layer of lattice points."""
        return self.origin[2] + self.spacing * (self.shape[2] - 1)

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
    shape = tuple(int(n) for n in (lattice.shape if shape is None else shape))
    spacing = float(lattice.spacing if spacing is None else spacing)
    if not (np.isfinite(spacing) and spacing > 0):
        raise CavisError(f"spacing must be a finite number > 0, got {spacing!r}")
    origin = tuple(float(v) for v in np.broadcast_to(lattice.origin if origin is None else origin, (3,)))
    if not all(np.isfinite(origin)):
        raise CavisError(f"origin must be finite, got {origin!r}")
    radius = float((scene.metaball if scene is not None else Metaball()).radius if radius is None else radius)
    if not (np.isfinite(radius) and radius > 0):
        raise CavisError(f"radius must be a finite number > 0, got {radius!r}")
    if periodic is None:
        periodic = lattice.boundary == "periodic-xy" if scene is not None else False
    rate = (scene.animation if scene is not None else Animation()).steps_per_second
    control = tuple(scene.seeding.control) if scene is not None else ()
    return Geometry(shape, spacing, origin, bool(periodic), radius, float(rate), control, name)


def _frame(step, arrays):
    counts = {n: int(np.count_nonzero(arrays[n])) for n in STATES}
    return int(step), counts, np.asarray(arrays["cld"]).astype(bool, copy=False)


def _dataset_frames(ds):
    single = "step" not in ds.dims
    steps = np.atleast_1d(ds["step"].values).astype(np.int64)
    for k, step in enumerate(steps):
        part = ds if single else ds.isel(step=k)
        yield _frame(step, {n: part[n].values for n in STATES})


def automaton_frame(automaton):
    """The frame of an automaton's current state: bits counted packed, only ``cld`` unpacked."""
    from ..automaton.bitplane import unpack_zyx

    planes = automaton.planes
    counts = {n: int(np.bitwise_count(planes[n]).sum()) for n in STATES}
    return int(automaton.t), counts, unpack_zyx(planes["cld"], automaton.shape[0])


def _is_int(value):
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _check_run_options(steps, every):
    if steps is None:
        raise CavisError("statistics of an automaton need the number of steps to run")
    if not (_is_int(steps) and steps >= 0 and _is_int(every) and every >= 1):
        raise CavisError(f"need integers steps >= 0 and every >= 1, got steps={steps!r}, every={every!r}")


def _no_run_options(steps, every, what):
    if steps is not None or every != 1:
        raise CavisError(f"steps and every are for running an automaton; {what} has its steps already "
                         "(select them with run.sel(step=...))")


def check_state_shape(scene, shape):
    """Refuse a state whose shape is not its scene's lattice (the geometry would not be its own)."""
    if scene is not None and tuple(shape) != tuple(scene.lattice.shape):
        raise CavisError(f"the state has shape {tuple(shape)}, its scene's lattice.shape is "
                         f"{tuple(scene.lattice.shape)}")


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
        recorded step.
    interval : int or None
        Steps between records where the source says (a run's ``save_every``,
        an automaton's ``every``).
    """
    if isinstance(source, (str, os.PathLike)):
        from ..run import open_run

        name = os.path.basename(os.fspath(source))
        source = open_run(source, scene=scene)
        scene = None
    else:
        name = None
    if hasattr(source, "data_vars"):  # an xarray Dataset
        if scene is not None:
            raise CavisError("a run carries its own scene: give overrides (spacing=..., ...) instead of scene=")
        _no_run_options(steps, every, "a run")
        geometry = dataset_geometry(source, name=name or source.attrs.get("title", "run"), **overrides)
        every = source.attrs.get("save_every")
        every = int(every) if isinstance(every, (int, np.integer)) and every > 0 else None
        return geometry, _dataset_frames(source), every
    if hasattr(source, "planes") and hasattr(source, "step"):  # a CloudAutomaton
        if scene is not None:
            raise CavisError("an automaton carries its own scene: give overrides (spacing=..., ...) instead of scene=")
        _check_run_options(steps, every)
        geometry = geometry_of(source.scene, source.shape, name="automaton", **overrides)
        return geometry, _automaton_frames(source, steps, every), every
    if isinstance(source, Mapping):
        shape = np.shape(source.get("cld", np.zeros((0, 0, 0))))
        if len(shape) != 3:
            raise CavisError(f"state arrays must be 3-d (nx, ny, nz), got shape {shape}")
        _no_run_options(steps, every, "a state")
        check_state_shape(scene, shape)
        geometry = geometry_of(scene, shape, name="state", **overrides)
        return geometry, _state_frames(source), None
    raise CavisError(
        f"cannot analyze a {type(source).__name__}: give a run (cavis.open_run or a path), "
        "a CloudAutomaton or a state"
    )
