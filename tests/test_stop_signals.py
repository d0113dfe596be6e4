"""Ctrl-C, SIGTERM and SIGHUP at random moments never change an earlier run file or statistics folder (issue 31).

``simulate --out RUN.nc`` over an older run and ``stats --out DIR`` over an
earlier folder, each first made whole, then run again with other inputs
while a stop signal arrives at a random moment (:mod:`stop_signals` says
what a trial must leave). The GL verbs are in ``test_stop_signals_gl.py``,
``cavis explore`` in ``test_stop_signals_explore.py``.
"""

import shutil

import numpy as np
import pytest

from faults import snapshot
from stop_signals import CHUNKS, Case, inputs, made, run_chunk, same  # noqa: F401 (inputs: a fixture)

pytestmark = [pytest.mark.slow, pytest.mark.trials]


@pytest.fixture(scope="module")
def simulate_case(tmp_path_factory, inputs):
    from cavis.run import open_run

    where = tmp_path_factory.mktemp("simulate")
    args = ["simulate", "--scene", inputs["scenes"]["A"], "--steps", 8, "--save-every", 1, "--out", "run.nc"]
    earlier = where / "earlier"
    earlier.mkdir()
    shutil.copy(inputs["runs"]["B"], earlier / "run.nc")  # an older run of another scene, 4 states
    reference, duration = made(where, "reference", args)
    with open_run(reference / "run.nc") as ref:
        ref = ref.load()

    def check(folder, before, interrupted):
        if interrupted:
            same(snapshot(folder), before)
            return
        assert sorted(p.name for p in folder.iterdir()) == ["run.nc"]
        with open_run(folder / "run.nc") as ds:
            assert list(ds.step.values) == list(ref.step.values)
            for name in ref.data_vars:
                np.testing.assert_array_equal(ds[name].values, ref[name].values)

    return Case(earlier, args, duration, seed=1, check=check)


@pytest.mark.parametrize("chunk", CHUNKS)
def test_simulate_over_an_older_run(tmp_path, simulate_case, chunk):
    run_chunk(tmp_path, simulate_case, chunk)


@pytest.fixture(scope="module")
def stats_case(tmp_path_factory, inputs):
    where, runs = tmp_path_factory.mktemp("stats"), inputs["runs"]
    earlier, _ = made(where, "earlier", ["stats", runs["A"], "--out", "D", "--no-progress"])
    args = ["stats", runs["B"], "--out", "D", "--no-progress"]
    reference, duration = made(where, "reference", args)
    new = snapshot(reference)
    assert new != snapshot(earlier)

    def check(folder, before, interrupted):
        same(snapshot(folder), before if interrupted else new)

    return Case(earlier, args, duration, seed=2, check=check)


@pytest.mark.parametrize("chunk", CHUNKS)
def test_stats_over_an_earlier_stats_folder(tmp_path, stats_case, chunk):
    run_chunk(tmp_path, stats_case, chunk)
