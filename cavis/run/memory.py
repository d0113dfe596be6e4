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

from ..automaton import CloudAutomaton
from ..errors import CavisError
from ..limits import check_steps
from .dataset import run_dataset
from .reader import open_run
from .writer import SEEDED, _saved_states, saved_steps, write_run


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
    steps = check_steps(steps, "steps")
    if every is not None and (isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1):
        raise CavisError(f"simulate: every must be an integer >= 1 or None, got {every!r}")
    automaton = CloudAutomaton(scene=scene)
    if out is not None:
        write_run(out, automaton, steps, every=every, progress=progress)
        return open_run(out)
    saved = saved_steps(automaton.t, steps, every)
    states = list(_saved_states(automaton, steps, saved, progress))
    return run_dataset(saved, states, automaton.scene, save_every=every if every is not None else max(steps, 1),
                       initial_state=SEEDED)
