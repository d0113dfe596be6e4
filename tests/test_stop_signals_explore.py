"""``cavis explore`` stopped while it starts, simulates a scene into TMPDIR or reads a run, or serves (issue 31).

It writes no output: stopped at any moment it leaves no ``cavis-explore-XXXX``
folder in TMPDIR and exits as any other verb, 128 + the signal's number
with one line (:mod:`stop_signals`). Given a scene it simulates first;
given a run file it reads it.
"""

import pytest

from stop_signals import CHUNKS, explore_case, inputs, run_explore_chunk, run_explore_serving  # noqa: F401

pytestmark = [pytest.mark.slow, pytest.mark.trials]


@pytest.fixture(scope="module", params=["scene", "run"])
def case(request, tmp_path_factory, inputs):
    return explore_case(tmp_path_factory.mktemp("explore"), inputs, request.param)


@pytest.mark.parametrize("chunk", CHUNKS)
def test_explore_stopped_at_a_random_moment(case, chunk):
    run_explore_chunk(case, chunk)


def test_explore_stopped_while_it_serves(case):
    run_explore_serving(case)
