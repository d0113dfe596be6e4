"""``cavis explore`` given a scene: stopped while it starts, simulates the scene into TMPDIR or serves (issue 31).

It writes no output: stopped at any moment it leaves no ``cavis-explore-XXXX``
folder in TMPDIR and exits as any other verb, 128 + the signal's number
with one line (:mod:`stop_signals`). The other case is in
``test_stop_signals_explore_run.py``, a file of its own so that the workers share them.
"""

import pytest

from stop_signals import CHUNKS, explore_case, inputs, run_explore_chunk, run_explore_serving  # noqa: F401

pytestmark = [pytest.mark.slow, pytest.mark.trials]


@pytest.fixture(scope="module")
def case(tmp_path_factory, inputs):
    return explore_case(tmp_path_factory.mktemp("explore"), inputs, "scene")


@pytest.mark.parametrize("chunk", CHUNKS)
def test_explore_stopped_at_a_random_moment(case, chunk):
    run_explore_chunk(case, chunk)


def test_explore_stopped_while_it_serves(case):
    run_explore_serving(case)
