"""Random automaton states for the tests."""

from __future__ import annotations

import numpy as np

BITS = ("hum", "act", "cld", "ext")


def random_state(rng, shape, t_ext, *, reachable=False):
    """A random state: each bit with its own random density, ages in [0, t_ext + 2].

    With ``reachable`` the state obeys what the rules and seeding preserve: a
    locked cell (``cld`` and ``age < t_ext``) holds no ``hum``, ``act``, ``ext``.
    """
    state = {name: rng.random(shape) < rng.uniform(0.05, 0.7) for name in BITS}
    state["age"] = rng.integers(0, t_ext + 3, shape)
    if reachable:
        locked = state["cld"] & (state["age"] < t_ext)
        for name in ("hum", "act", "ext"):
            state[name] &= ~locked
    return state


def clamped(state, t_ext):
    """The state as the automaton holds it: ages above T_ext held at T_ext."""
    out = dict(state)
    out["age"] = np.minimum(state["age"], t_ext)
    return out
