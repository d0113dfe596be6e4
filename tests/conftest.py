"""Fixtures shared across the test folders."""

import pytest


def _states_at(scene, steps):
    """The states at ``steps`` of a fresh automaton of ``scene``, stepped here one step at a time."""
    from cavis.automaton import CloudAutomaton

    ca, out = CloudAutomaton(scene=scene), {}
    for t in range(max(steps) + 1):
        if t:
            ca.step()
        if t in steps:
            out[t] = ca.state()
    return out


@pytest.fixture(scope="session")
def states_at():
    """``states_at(scene, steps)``: an independent run of the scene, for checking what a file holds."""
    return _states_at
