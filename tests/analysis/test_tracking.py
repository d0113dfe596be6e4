"""Cloud tracks by overlap on hand-made series: a cloud that splits, merges, vanishes, appears."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cavis.analysis import run_statistics
from cavis.analysis.tracking import BIRTHS, ENDS, KINDS, Tracker, overlaps, track_kinds
from cavis.scene import Lattice, Scene

from .runs import run_of

STATES = ("hum", "act", "cld", "ext")


def series(tmp_path, clouds, shape=(12, 3, 1)):
    """A run whose cld cells are given as lists of (x, y) per step."""
    states = []
    for cells in clouds:
        state = {n: np.zeros(shape, bool) for n in STATES}
        for x, y in cells:
            state["cld"][x, y, 0] = True
        state["age"] = np.zeros(shape, np.uint16)
        states.append(state)
    return run_of(states)


def row(x0, x1, y):
    return [(x, y) for x in range(x0, x1 + 1)]


def test_split_merge_vanish_appear(tmp_path):
    a, b, c = row(0, 5, 0), row(6, 9, 2), row(0, 4, 2)
    run = series(tmp_path, [
        a + b,                                # step 0: A (6 cells), B (4)
        row(0, 2, 0) + row(4, 5, 0) + b + c,  # step 1: A splits into 3 + 2 cells, C (5) appears
        row(0, 6, 0) + c,                     # step 2: the parts merge again (7), B vanished
        row(0, 6, 0) + c,                     # step 3
    ])
    tables = run_statistics(run)
    life, clouds = tables.lifetimes, tables.clouds

    def track_of(step, size):  # sizes are unique within each step here
        (t,) = clouds[(clouds.step == step) & (clouds["size"] == size)]["track"]
        return t

    A, B, S, C = track_of(0, 6), track_of(0, 4), track_of(1, 2), track_of(1, 5)
    assert track_of(1, 3) == A and track_of(2, 7) == A and track_of(3, 7) == A
    assert track_of(1, 4) == B and track_of(2, 5) == C and track_of(3, 5) == C
    assert len({A, B, S, C}) == 4 and len(life) == 4
    expect = {
        A: (0, 3, 4, "start", "end", True),
        B: (0, 1, 2, "start", "vanished", True),
        S: (1, 1, 1, "split", "merged", False),
        C: (1, 3, 3, "appeared", "end", True),
    }
    for t, (first, last, lifetime, birth, end, censored) in expect.items():
        got = life.loc[t]
        assert (got.first_step, got.last_step, got.lifetime) == (first, last, lifetime), t
        assert (got.birth, got.end, bool(got.censored)) == (birth, end, censored), t
        assert got.kind == ("censored" if censored else "fragment"), t  # S: born by a split
    assert life.loc[S, "lifetime_s"] == pytest.approx(1 / float(run.attrs["steps_per_second"]))
    assert life.loc[A, "max_size"] == 7


def test_specks_take_no_part_and_a_gap_ends_a_track(tmp_path):
    run = series(tmp_path, [row(0, 3, 0), [(0, 0)], row(0, 3, 0)])
    tables = run_statistics(run, min_size=2)
    assert tables.steps["n_specks"].tolist() == [0, 1, 0]
    life = tables.lifetimes.sort_values("first_step")
    assert life["end"].tolist() == ["vanished", "end"] and life["birth"].tolist() == ["start", "appeared"]


def test_periodic_wrap_keeps_a_cloud_one_track(tmp_path):
    """A cloud across the x wrap is one cloud, and moving across it keeps its track."""
    shape = (8, 1, 1)
    scene = Scene(lattice=Lattice(shape=shape, boundary="periodic-xy"))
    states = []
    for cells in ([6, 7, 0], [7, 0, 1], [0, 1, 2]):
        state = {n: np.zeros(shape, bool) for n in STATES}
        state["cld"][cells, 0, 0] = True
        state["age"] = np.zeros(shape, np.uint16)
        states.append(state)
    tables = run_statistics(run_of(states, scene))
    assert tables.steps["n_clouds"].tolist() == [1, 1, 1]
    assert tables.clouds["track"].nunique() == 1


def test_overlap_counts_against_a_dense_table():
    rng = np.random.default_rng(3)
    before = rng.integers(0, 5, 400)
    after = rng.integers(0, 4, 400)
    a, b, count = overlaps(before, after, 3)
    dense = np.zeros((5, 4), np.int64)
    np.add.at(dense, (before, after), 1)
    dense[0, :] = dense[:, 0] = 0
    got = np.zeros_like(dense)
    got[a, b] = count
    assert np.array_equal(got, dense)


def test_ties_go_to_the_larger_cloud_then_the_lower_number():
    tracker = Tracker()
    tracker.update(0, None, np.array([1, 1, 2, 2, 2]), np.array([0, 2, 3]))
    # one later cloud overlapping both by 2 cells: the larger earlier cloud (2, 3 cells) goes on
    track = tracker.update(1, np.array([1, 1, 2, 2]), np.array([1, 1, 1, 1]), np.array([0, 4]))
    life = tracker.lifetimes()
    assert track[1] == 1 and life.loc[0, "end"] == "merged"


def _reference_tracks(states, min_size):
    """Tracks from the Tracker fed with full-lattice flood-fill labels (no layer window, no shortcut)."""
    from .stats_reference import flood_fill

    tracker, previous, out = Tracker(), None, []
    for step, state in enumerate(states):
        cld = state["cld"]
        sizes, labels = flood_fill(cld, periodic=False)
        raw = np.bincount(labels.ravel(), minlength=len(sizes) + 1)[1:]
        # number the clouds as the statistics do: by decreasing size, ties in scan order of first cells
        firsts = [np.flatnonzero(labels.transpose(2, 1, 0).ravel() == k + 1)[0] for k in range(len(raw))]
        order = sorted(range(len(raw)), key=lambda k: (-raw[k], firsts[k]))
        number = np.zeros(len(raw) + 1, np.int64)
        kept = [k for k in order if raw[k] >= min_size]
        number[[k + 1 for k in kept]] = np.arange(1, len(kept) + 1)
        ids = number[labels].transpose(2, 1, 0).ravel()
        before = previous if previous is not None else np.zeros_like(ids)
        tracks = tracker.update(step, before, ids, np.concatenate([[0], raw[kept]]))
        out.extend(zip([step] * len(kept), range(1, len(kept) + 1), raw[kept], tracks[1:]))
        previous = ids
    return out, tracker.lifetimes()


def test_a_history_whose_cloudy_layers_move_tracks_as_the_full_lattice_does(tmp_path):
    """Clouds rise and sink between steps, so the layer window of each step differs from the last."""
    rng = np.random.default_rng(11)
    shape, states = (10, 8, 7), []
    for step in range(12):
        state = {n: np.zeros(shape, bool) for n in STATES}
        lo = int(rng.integers(0, 4))
        hi = int(rng.integers(lo + 1, shape[2] + 1))
        state["cld"][:, :, lo:hi] = rng.random((shape[0], shape[1], hi - lo)) < 0.35
        if step == 5:
            state["cld"][:] = False  # an empty step in the middle
        state["age"] = np.zeros(shape, np.uint16)
        states.append(state)
    tables = run_statistics(run_of(states), min_size=2)
    expected, life = _reference_tracks(states, 2)
    got = list(tables.clouds[["step", "cloud", "size", "track"]].itertuples(index=False, name=None))
    assert got == [tuple(int(v) for v in row) for row in expected]
    pd.testing.assert_frame_equal(tables.lifetimes.drop(columns="lifetime_s"), life)


@pytest.mark.parametrize("birth", BIRTHS)
@pytest.mark.parametrize("end", ENDS)
def test_the_kind_of_a_track_follows_its_birth_and_end(birth, end):
    want = ("censored" if birth == "start" or end == "end" else
            "whole" if (birth, end) == ("appeared", "vanished") else "fragment")
    assert KINDS[int(track_kinds([BIRTHS.index(birth)], [ENDS.index(end)])[0])] == want


def test_a_cloud_seen_from_its_appearance_to_its_end_is_whole(tmp_path):
    run = series(tmp_path, [row(0, 1, 0), row(0, 1, 0) + row(6, 9, 2), row(0, 1, 0) + row(6, 8, 2), row(0, 1, 0)])
    life = run_statistics(run).lifetimes
    whole = life[life.kind == "whole"]
    assert len(whole) == 1 and (whole.birth.iloc[0], whole.end.iloc[0]) == ("appeared", "vanished")
    assert whole.lifetime.iloc[0] == 2 and not whole.censored.iloc[0]
    assert (life[life.kind == "censored"].censored).all() and len(life) == 2

