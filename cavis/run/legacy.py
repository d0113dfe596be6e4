"""Old ``.npz`` states and series, converted to run files (``cavis convert``).

Analysis reads run files only (:func:`~cavis.run.open_run`); an ``.npz``
stores no scene, so it is converted once, with the scene it was run with,
and the run file then carries that scene.
"""

from __future__ import annotations

import os
import zipfile

import numpy as np

from ..automaton.io import load_series, load_state
from ..errors import CavisError
from ..limits import check_input_file
from ..scene import load_scene
from .writer import RunWriter


def is_npz(path):
    """Whether ``path`` names an ``.npz`` (by its suffix, as the command line tells files apart)."""
    return os.fspath(path).lower().endswith(".npz")


def read_npz(path):
    """``(steps, states)`` of an ``.npz`` series or state file: a state is step 0, in the automaton's layout.

    Raises
    ------
    CavisError
        A file that is not a valid state or series, in one line naming it.
    """
    try:
        with zipfile.ZipFile(path) as zf:
            series = "format.npy" in zf.namelist()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError):
        series = False  # load_state reports the damage in its words
    if series:
        steps, states = load_series(path)
        return np.asarray(steps, np.int64), states
    return np.zeros(1, np.int64), [load_state(path)]


def convert_npz(source, scene, out, *, history=None, initial_state=None):
    """Write an old ``.npz`` state or series as a run file, whole or not at all.

    Parameters
    ----------
    source : str or os.PathLike
        A state (``cavis simulate --out S.npz``) or a series (``S.series.npz``).
    scene : cavis.scene.Scene, str or os.PathLike
        The scene the states were run with, or its TOML file: its lattice
        shape must be the states'.
    out : str or os.PathLike
        The run file to write (``.nc``).
    history : str, optional
        The command line, for the run's ``history`` attribute.
    initial_state : str, optional
        The run's ``initial_state`` attribute (default: ``converted from 'SOURCE'``).

    Returns
    -------
    int
        The number of states written.

    Raises
    ------
    CavisError
        A damaged ``.npz``, a scene that does not parse or does not fit the
        states, an output that cannot be written.
    """
    check_input_file(source, "state or series")
    if isinstance(scene, (str, os.PathLike)):
        scene = load_scene(scene)
    steps, states = read_npz(source)
    shape = tuple(states[0]["hum"].shape)
    if tuple(scene.lattice.shape) != shape:
        raise CavisError(f"{str(source)!r} has states of shape {shape}, the scene's lattice.shape is "
                         f"{list(scene.lattice.shape)}")
    gaps = np.diff(steps)
    # K of steps 0, K, 2K, ... (and a shorter last gap, as saved_steps makes): else none
    every = int(gaps[0]) if len(gaps) and (gaps[:-1] == gaps[0]).all() and gaps[-1] <= gaps[0] else None
    with RunWriter(out, scene, len(steps), save_every=every, history=history,
                   initial_state=initial_state or f"converted from {os.fspath(source)!r}") as writer:
        for state, step in zip(states, steps):
            writer.write(state, int(step))
    return len(steps)
