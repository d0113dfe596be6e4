"""Statistics of runs too sparse for what they are asked: a warning in one line, from the library and the CLI."""

from __future__ import annotations

import warnings

import pytest

import cavis
from cavis.analysis import run_statistics, statistics
from cavis.errors import CavisWarning
from cavis.run import saved_steps, write_run

from faults import cavis as run_cavis
from faults import snapshot


def notes_of(call):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        call()
    return [str(w.message) for w in caught if issubclass(w.category, CavisWarning)]


@pytest.fixture(scope="module")
def scene():
    return cavis.default_scene()


@pytest.mark.parametrize("steps, every, few, gap", [(1, 1, True, None), (2, 1, False, None), (0, 1, True, None), (12, 1, False, None),
                                                    (12, 4, False, 4), (10, 10, True, 10), (11, 5, False, 5)])
def test_a_note_for_too_few_states_and_one_for_steps_apart(scene, steps, every, few, gap):
    notes = notes_of(lambda: run_statistics(cavis.simulate(scene, steps, every=every)))
    recorded = len(saved_steps(0, steps, every))  # 0, K, 2K, ... and the last
    assert any(n.startswith(f"only {recorded} saved state") for n in notes) == few == (recorded < 3)
    gapped = [n for n in notes if n.startswith(f"saved states are up to {gap} steps apart")]
    assert len(gapped) == (gap is not None)
    if gap is not None:
        assert f"lifetimes come in steps of {gap / scene.animation.steps_per_second:g} s" in gapped[0]
    assert len(notes) == few + (gap is not None)


def test_the_per_step_table_has_no_tracks_to_warn_about(scene):
    assert notes_of(lambda: statistics(cavis.simulate(scene, 12, every=4))) == []
    assert len(notes_of(lambda: statistics(cavis.simulate(scene, 1)))) == 1


@pytest.mark.slow
def test_a_run_file_saved_every_k_steps_is_noted_by_cavis_stats(tmp_path, scene):
    write_run(tmp_path / "r.nc", cavis.CloudAutomaton(scene=scene), 12, every=4)
    run = run_cavis("stats", tmp_path / "r.nc", "--out", tmp_path / "out", "--no-progress")
    assert run.returncode == 0, run.stderr
    lines = run.stderr.strip().splitlines()
    seconds = 4 / scene.animation.steps_per_second
    assert lines == ["cavis: warning: saved states are up to 4 steps apart: clouds are tracked across the gap and "
                     f"lifetimes come in steps of {seconds:g} s (save every step to track them)"], run.stderr
    assert "lifetimes" in run.stdout


@pytest.mark.slow
def test_a_run_of_every_step_says_nothing(tmp_path, scene):
    write_run(tmp_path / "r.nc", cavis.CloudAutomaton(scene=scene), 6, every=1)
    before = snapshot(tmp_path)
    run = run_cavis("stats", tmp_path / "r.nc", "--out", tmp_path / "out", "--no-progress")
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert set(snapshot(tmp_path)) > set(before)
