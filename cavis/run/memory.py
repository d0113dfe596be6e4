"""Runs held in memory: the same :class:`xarray.Dataset` as a run file, without the file.

:func:`~cavis.run.simulate` runs a scene and returns its saved states as a run's
Dataset (or writes them as a run file and opens it); :func:`~cavis.run.run_dataset` is
the one place that builds such a Dataset from states, which
:func:`cavis.open_run` also uses for an old ``.npz``. A Dataset in memory
and the file :func:`cavis.run.write_run` writes of the same run hold the
same values, coordinates and attributes (:mod:`cavis.run.schema`).
"""

from __future__ import annotations

import numpy as np

from .. import interrupt
from ..errors import CavisError
from ..limits import check_steps
from . import schema
from .writer import SEEDED, saved_steps, write_run


def run_dataset(steps, states, scene, *, save_every=None, history=None, initial_state=None, assumed=False):
    """A run's Dataset from its saved states.

    Parameters
    ----------
    steps : sequence of int
        The saved steps, increasing.
    states : sequence of dict
        One per step: ``hum, act, cld, ext`` and ``age`` shaped (nz, ny, nx),
        the file's layout (``CloudAutomaton.state(layout="zyx")``).
    scene : cavis.scene.Scene
        The effective scene (its lattice gives the coordinates).
    save_every, history, initial_state, assumed
        As :func:`cavis.run.schema.global_attrs`.

    Returns
    -------
    xarray.Dataset
        Dimensions ``step, z, y, x``; encoded as a run file's variables are
        (one step a chunk, zlib), so ``to_netcdf`` writes a run file's layout.
    """
    import xarray as xr

    shape = tuple(scene.lattice.shape)
    steps = np.asarray(steps, np.int64)
    data = {}
    for name, (dtype, attrs) in schema.VARIABLES.items():
        data[name] = (schema.DIMS, np.stack([np.asarray(s[name]) for s in states]).astype(dtype, copy=False),
                      dict(attrs))
    coords = {}
    for name, (dims, dtype, _) in schema.COORDS.items():
        if name == "step":
            values = steps
        elif name == "time":
            values = schema.times(steps, scene)
        else:
            values = schema.axis_values(scene.lattice, name)
        coords[name] = (dims, np.asarray(values, dtype), schema.coord_attrs(name, scene.lattice))
    attrs = schema.global_attrs(scene, save_every=save_every, history=history, initial_state=initial_state,
                                assumed=assumed)
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    for name in schema.VARIABLES:
        ds[name].encoding.update(chunksizes=schema.chunk_shape(shape), zlib=True,
                                 complevel=schema.COMPRESSION_LEVEL, shuffle=True, coordinates=schema.AUX_COORDS)
    return ds


def simulate(scene, steps, *, every=1, out=None, progress=None):
    """Run ``scene`` for ``steps`` steps and return its saved states as a run's Dataset.

    Parameters
    ----------
    scene : cavis.scene.Scene
    steps : int
        Steps to run (>= 0).
    every : int or None
        Save every ``every``-th step (and always the first and the last);
        ``None``: only those two. The default, every step, is what tracking
        clouds needs (:func:`cavis.analysis.run_statistics`).
    out : str or os.PathLike, optional
        Write the run file there (:func:`cavis.run.write_run`) and return it
        opened (:func:`cavis.open_run`; close it when done). Without it the
        Dataset is held in memory.
    progress : callable, optional
        Called as ``progress(done, steps)`` after each step.

    Returns
    -------
    xarray.Dataset

    Examples
    --------
    >>> import cavis
    >>> from cavis.run import simulate
    >>> ds = simulate(cavis.default_scene(), 4)
    >>> ds["cld"].dims, ds["step"].values.tolist()
    (('step', 'z', 'y', 'x'), [0, 1, 2, 3, 4])
    """
    from ..automaton import CloudAutomaton

    steps = check_steps(steps, "steps")
    if every is not None and (isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1):
        raise CavisError(f"simulate: every must be an integer >= 1 or None, got {every!r}")
    automaton = CloudAutomaton(scene=scene)
    if out is not None:
        from .reader import open_run

        write_run(out, automaton, steps, every=every, progress=progress)
        return open_run(out)
    saved = saved_steps(automaton.t, steps, every)
    todo = set(saved)
    states = [automaton.state(layout="zyx")]
    for done in range(1, steps + 1):
        interrupt.check()
        automaton.step()
        if automaton.t in todo:
            states.append(automaton.state(layout="zyx"))
        if progress is not None:
            progress(done, steps)
    return run_dataset(saved, states, automaton.scene, save_every=every if every is not None else max(steps, 1),
                       initial_state=SEEDED)
