"""Write a run step by step into a netCDF-4 file (layout: :mod:`cavis.run.schema`).

:class:`RunWriter` writes each saved state as it comes, one chunk per
variable and step, compressed as it comes: memory holds the compressed
file, not the states. HDF5 builds the file in memory (its
``core`` driver, no backing store) and Python writes the finished bytes, so a
full disk is a plain :class:`OSError` (HDF5 itself, writing to a full disk,
left its objects half-closed and crashed the interpreter). The bytes go under
a temporary name, are read back (the layout checked) and only then renamed
onto the destination (:func:`cavis.atomic.atomic_path`): a run that fails or
is killed leaves no file at the destination and an old file there untouched.
Compression: zlib with shuffle, level :data:`~cavis.run.schema.COMPRESSION_LEVEL`
(1, the fastest: BENCHMARKS.md, 'Cloud statistics', has levels 0, 1, 4 and 9 for
ten 256 x 256 x 64 states; level 2 took 0.93 s for 6.7 MB, level 6 2.2 s for
4.6 MB; the paper scene's 81 states take 0.3 s and 1.5 MB).
"""

from __future__ import annotations

import contextlib
import os

import numpy as np

from .. import interrupt
from ..atomic import atomic_path
from ..errors import CavisError
from ..limits import check_steps
from ..scene import Scene
from . import schema
from .reader import check_file

#: ``initial_state`` of a run whose step 0 the automaton seeded itself
SEEDED = "seeded from the scene"


def saved_steps(start, steps, every=None):
    """The steps a run of ``steps`` steps from step ``start`` saves.

    ``start, start + K, start + 2K, ...`` and always the last, ``start +
    steps``; without ``every`` only the first and the last.

    Examples
    --------
    >>> saved_steps(0, 12, 5)
    [0, 5, 10, 12]
    >>> saved_steps(0, 7)
    [0, 7]
    """
    every = steps if every is None else every
    out = list(range(start, start + steps + 1, max(every, 1)))
    if out[-1] != start + steps:
        out.append(start + steps)
    return out


class RunWriter:
    """Write the saved states of a run, step by step, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination (``.nc``); a new path or a regular file.
    source : CloudAutomaton or cavis.scene.Scene
        The run's effective scene, or the automaton whose
        :attr:`~cavis.automaton.CloudAutomaton.scene` it is (read now).
    n_saved : int
        How many states will be written (>= 1): the ``step`` dimension's size.
    save_every : int, optional
        K of a run that saves every K-th step (the ``save_every`` attribute).
    history : str, optional
        The command line (the ``history`` attribute).
    initial_state : str, optional
        Where the first state came from (default :data:`SEEDED`).
    level : int
        zlib level 0-9 of the data variables.
    density : bool
        Also store each state's metaball density at the lattice points
        (variable ``density``, :data:`cavis.run.schema.DENSITY`;
        :func:`cavis.run.density.lattice_density`).

    Raises
    ------
    CavisError
        A bad destination (before anything is written), a bad ``n_saved``;
        at the end of the ``with`` block, fewer states written than
        ``n_saved`` (and nothing is left at ``path``).

    Examples
    --------
    >>> with RunWriter("run.nc", ca, 2) as out:          # doctest: +SKIP
    ...     out.write(ca.state(), ca.t)
    ...     ca.step(10)
    ...     out.write(ca.state(), ca.t)
    """

    def __init__(self, path, source, n_saved, *, save_every=None, history=None, initial_state=SEEDED,
                 level=schema.COMPRESSION_LEVEL, density=False):
        if isinstance(n_saved, bool) or not isinstance(n_saved, (int, np.integer)) or n_saved < 1:
            raise CavisError(f"run: n_saved must be an integer >= 1, got {n_saved!r}")
        if isinstance(level, bool) or not isinstance(level, (int, np.integer)) or not 0 <= level <= 9:
            raise CavisError(f"run: level must be a zlib level 0-9, got {level!r}")
        self.path = path
        self.scene = source if isinstance(source, Scene) else source.scene
        self.n_saved = int(n_saved)
        self.written = 0
        self._attrs = schema.global_attrs(self.scene, save_every=save_every, history=history,
                                          initial_state=initial_state)
        self._level = int(level)
        self._density = bool(density)
        self._steps = []  # the steps written (n_saved ints at most)
        self._vars = {}
        self._file = None
        self._session = None

    # ------------------------------------------------------------------
    def __enter__(self):
        self._session = self._open()
        self._session.__enter__()
        return self

    def __exit__(self, *exc):
        session, self._session = self._session, None
        return session.__exit__(*exc)

    @contextlib.contextmanager
    def _open(self):
        import h5netcdf
        import h5py

        self.written, self._steps, self._vars = 0, [], {}
        with atomic_path(self.path) as tmp:
            h5 = h5py.File(f"{tmp.name}.in-memory", "w", driver="core", backing_store=False)
            try:
                with h5netcdf.File(h5, "w") as f:  # h5netcdf leaves a File it was given open
                    self._file = f
                    try:
                        self._create(f)
                        yield
                        if self.written != self.n_saved:
                            raise CavisError(f"run {str(self.path)!r}: {self.written} of {self.n_saved} "
                                             "states written; nothing was saved")
                        # the coordinates of the steps at the end: one write each, not one a step
                        f.variables["step"][:] = self._steps
                        f.variables["time"][:] = schema.times(self._steps, self.scene)
                    finally:
                        self._file = None
                h5.flush()
                image = h5.id.get_file_image()
            finally:
                h5.close()
            _write_bytes(tmp, image)
            check_file(tmp, what=f"run {str(self.path)!r} as written")

    def _create(self, f):
        lat = self.scene.lattice
        shape = tuple(lat.shape)
        nx, ny, nz = shape
        f.attrs.update(self._attrs)
        f.dimensions = {"step": self.n_saved, "z": nz, "y": ny, "x": nx}
        for name, (dims, dtype, _) in schema.COORDS.items():
            var = f.create_variable(name, dims, dtype)
            var.attrs.update(schema.coord_attrs(name, lat))
            if name in schema.AXES:
                var[:] = schema.axis_values(lat, name)
        data = {**schema.VARIABLES, **({"density": schema.DENSITY} if self._density else {})}
        for name, (dtype, attrs) in data.items():
            var = f.create_variable(name, schema.DIMS, dtype, chunks=schema.chunk_shape(shape),
                                    compression="gzip", compression_opts=self._level, shuffle=True)
            var.attrs.update(attrs)
            var.attrs["coordinates"] = schema.AUX_COORDS
            self._vars[name] = var

    # ------------------------------------------------------------------
    def write(self, state, step, *, layout="xyz"):
        """Write the next saved state.

        Parameters
        ----------
        state : dict
            Bool ``hum, act, cld, ext`` and integer ``age`` shaped (nx, ny, nz)
            (as :meth:`~cavis.automaton.CloudAutomaton.state` returns).
        step : int
            Its automaton step; greater than the last one written.
        layout : {"xyz", "zyx"}
            ``"zyx"``: the arrays are shaped (nz, ny, nx), as stored
            (``CloudAutomaton.state(layout="zyx")``; no transpose).

        Raises
        ------
        CavisError
            Outside the ``with`` block, more states than ``n_saved``, a step
            that does not increase, arrays of another shape or dtype, ages
            outside [0, 65535].
        """
        if self._file is None:
            raise CavisError("run: write() outside the RunWriter's with block")
        if self.written >= self.n_saved:
            raise CavisError(f"run {str(self.path)!r}: all {self.n_saved} states are written already")
        step = int(step)
        if self._steps and step <= self._steps[-1]:
            raise CavisError(f"run {str(self.path)!r}: step {step} after step {self._steps[-1]}; steps must increase")
        if layout not in ("xyz", "zyx"):
            raise CavisError(f"run: layout must be 'xyz' or 'zyx', got {layout!r}")
        shape = tuple(self.scene.lattice.shape)
        if layout == "zyx":
            shape = shape[::-1]
        arrays = {}
        for name, (dtype, _) in schema.VARIABLES.items():  # all checked before any is written
            value = np.asarray(state[name])
            if value.shape != shape:
                raise CavisError(f"run: state {name!r} has shape {value.shape}, expected {shape} ({layout})")
            if name == "age":
                if value.dtype.kind not in "iu":
                    raise CavisError(f"run: state 'age' must be an integer array, got dtype {value.dtype}")
                if value.size and (value.min() < 0 or value.max() > np.iinfo(dtype).max):
                    raise CavisError("run: state 'age' must be in [0, 65535]")
            elif value.dtype != bool:
                raise CavisError(f"run: state {name!r} must be a boolean array, got dtype {value.dtype}")
            arrays[name] = value
        for name, value in arrays.items():
            zyx = np.ascontiguousarray(value.transpose(2, 1, 0) if layout == "xyz" else value)
            dtype = schema.VARIABLES[name][0]
            self._vars[name][self.written] = zyx.view(np.uint8) if value.dtype == bool else zyx.astype(dtype, copy=False)
            if name == "cld" and self._density:
                from .density import lattice_density  # light: the metaballs import scipy (0.3 s), only for a run that stores density

                self._vars["density"][self.written] = lattice_density(zyx, self.scene)
        self._steps.append(step)
        self.written += 1


def _write_bytes(path, data):
    """Write ``data`` to ``path`` and to the disk (``fsync``: a full disk fails here, not later)."""
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def write_run(path, automaton, steps, *, every=None, progress=None, history=None, initial_state=SEEDED,
              level=schema.COMPRESSION_LEVEL, density=False):
    """Run ``automaton`` ``steps`` steps and write its states into the run file ``path``.

    Saved are the steps of :func:`saved_steps` (from the automaton's current
    step ``t``): every ``every``-th and always the first and the last.

    Parameters
    ----------
    path : str or os.PathLike
    automaton : CloudAutomaton
    steps : int
        Steps to run (>= 0).
    every : int, optional
        Save every K-th step (>= 1); default only the first and the last.
    progress : callable, optional
        Called as ``progress(done, steps)`` after each step.
    history, initial_state, level, density
        As :class:`RunWriter`.

    Returns
    -------
    dict
        The last state, shaped (nz, ny, nx): ``automaton.state(layout="zyx")``.
    """
    steps = check_steps(steps, "steps")
    if every is not None and (isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1):
        raise CavisError(f"run: every must be an integer >= 1, got {every!r}")
    saved = saved_steps(automaton.t, steps, every)
    with RunWriter(path, automaton, len(saved), save_every=every if every is not None else max(steps, 1),
                   history=history, initial_state=initial_state, level=level, density=density) as out:
        for state in _saved_states(automaton, steps, saved, progress):
            out.write(state, automaton.t, layout="zyx")
    return state


def _saved_states(automaton, steps, saved, progress=None):
    """Run ``automaton`` ``steps`` steps, yielding its state (``layout="zyx"``) now and at each step of ``saved``.

    The automaton is at the state's step while the caller holds it; ``progress(done, steps)`` is called after
    each step, once its state is taken.
    """
    todo = set(saved)
    yield automaton.state(layout="zyx")
    for done in range(1, steps + 1):
        interrupt.check()  # a stop signal whose exception a finalizer swallowed stops here, not at the end
        automaton.step()
        if automaton.t in todo:
            yield automaton.state(layout="zyx")
        if progress is not None:
            progress(done, steps)
