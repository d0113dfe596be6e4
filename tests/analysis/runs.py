"""Runs of the states the tests build: the one input of the analysis is a run's Dataset."""

from __future__ import annotations

import numpy as np

from cavis.run import run_dataset
from cavis.scene import Lattice, Metaball, Scene

BITS = ("hum", "act", "cld", "ext")


def run_of(states, scene=None, *, steps=None, save_every=None, spacing=1.0, origin=(0.0, 0.0, 0.0), radius=2.0):
    """A run's Dataset of states shaped (nx, ny, nz), saved at ``steps`` (default 0, 1, ...).

    ``states`` is one state (a mapping) or a sequence of them; a state
    without ``age`` has age 0. Without ``scene``: the default scene on the
    states' lattice, placed by ``spacing`` and ``origin``, of metaball
    radius ``radius``.
    """
    states = [states] if hasattr(states, "keys") else list(states)
    shape = tuple(np.shape(states[0]["cld"]))
    if scene is None:
        scene = Scene(lattice=Lattice(shape=shape, spacing=spacing, origin=origin), metaball=Metaball(radius=radius))
    zyx = [{**{n: np.asarray(s[n]).transpose(2, 1, 0) for n in BITS},
            "age": np.asarray(s.get("age", np.zeros(shape, np.uint16))).transpose(2, 1, 0)} for s in states]
    return run_dataset(range(len(states)) if steps is None else steps, zyx, scene, save_every=save_every)


def automaton_run(automaton):
    """A run's Dataset of an automaton's current state, at its step."""
    return run_dataset([automaton.t], [automaton.state(layout="zyx")], automaton.scene)
