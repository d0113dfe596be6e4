"""Per-step statistics against hand-computed values, and bit-planes against unpacked arrays."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cavis.analysis.stats import (
    FIELDS,
    frame_statistics,
    plane_statistics,
    read_csv,
    series_statistics,
    write_csv,
)
from cavis.errors import CavisError

STATES = ("hum", "act", "cld", "ext")


def small_state():
    shape = (4, 3, 3)
    state = {n: np.zeros(shape, bool) for n in STATES}
    for cell in [(0, 0, 0), (0, 0, 2), (1, 0, 0), (3, 2, 1)]:
        state["cld"][cell] = True
    state["hum"][:, 1, :] = True  # 12 cells
    state["act"][2, 2, 2] = True
    state["ext"][1, 0, 0] = state["ext"][3, 2, 1] = True
    return state


def test_hand_computed_small_lattice():
    # radius 0.4 world units at spacing 0.5 is 0.8 cells: each metaball sees only its own point
    row, sizes = frame_statistics(small_state(), radius=0.4, spacing=0.5, origin=(0.0, 0.0, 8.0))
    assert (row["hum"], row["act"], row["cld"], row["ext"]) == (12, 1, 4, 2)
    assert row["cover"] == 3 / 12  # columns (0,0), (1,0), (3,2)
    assert row["volume_fraction"] == 4 / 36
    assert row["top_mean"] == pytest.approx(8.0 + 0.5 * (2 + 0 + 1) / 3)
    assert row["top_max"] == 8.0 + 0.5 * 2
    assert (row["n_metaballs"], row["mean_q"]) == (4, 1.0)
    # (0,0,0)-(1,0,0) is one cloud; (0,0,2) is two cells above, not touching; (3,2,1) alone
    assert sizes.tolist() == [2, 1, 1]
    assert (row["n_clouds"], row["size_max"]) == (3, 2)
    assert row["size_mean"] == pytest.approx(4 / 3)


def test_periodic_boundary_joins_clouds_across_the_wrap():
    state = small_state()
    state["cld"][3, 0, 0] = True  # touches (0,0,0) only across the x wrap
    assert frame_statistics(state)[0]["n_clouds"] == 4
    row, sizes = frame_statistics(state, periodic=True)
    assert row["n_clouds"] == 3 and sizes.tolist() == [3, 1, 1]


def test_metaball_count_and_mean_q_of_one_cell():
    state = {n: np.zeros((5, 5, 5), bool) for n in STATES}
    state["cld"][2, 2, 2] = True
    # D = 1.5 cells: the 1 + 6 + 12 points within distance < 1.5 each see the one cloud cell
    # among 19 lattice points, all inside the lattice, so q = 1/19 on each
    row, _ = frame_statistics(state, radius=1.5)
    assert row["n_metaballs"] == 19
    assert row["mean_q"] == pytest.approx(1 / 19)


def test_empty_lattice_gives_zeros_and_nans():
    row, sizes = frame_statistics({n: np.zeros((3, 2, 4), bool) for n in STATES})
    assert sizes.size == 0
    assert (row["cld"], row["cover"], row["n_clouds"], row["n_metaballs"], row["size_max"]) == (0, 0, 0, 0, 0)
    assert all(math.isnan(row[k]) for k in ("top_mean", "top_max", "mean_q", "size_mean"))


def test_full_lattice_extreme():
    row, sizes = frame_statistics({n: np.ones((3, 2, 4), bool) for n in STATES}, periodic=True)
    assert row["cover"] == 1.0 and row["volume_fraction"] == 1.0
    assert row["top_mean"] == row["top_max"] == 3.0
    assert sizes.tolist() == [24] and row["mean_q"] == 1.0


def test_bad_states_are_refused():
    with pytest.raises(CavisError, match="lacks"):
        frame_statistics({"cld": np.zeros((2, 2, 2), bool)})
    with pytest.raises(CavisError, match="shape"):
        frame_statistics({n: np.zeros((2, 2, 2 + (n == "ext")), bool) for n in STATES})


def test_series_statistics_and_csv_round_trip(tmp_path):
    empty = {n: np.zeros((4, 3, 3), bool) for n in STATES}
    stats = series_statistics([0, 5], [empty, small_state()], radius=0.4, spacing=0.5)
    assert stats["step"].tolist() == [0, 5]
    assert stats["cld"].tolist() == [0, 4] and stats["n_clouds"].tolist() == [0, 3]
    assert stats["sizes"].tolist() == [2, 1, 1] and stats["sizes_step"].tolist() == [5, 5, 5]
    write_csv(stats, tmp_path / "stats.csv")
    back = read_csv(tmp_path / "stats.csv")
    for name in FIELDS:
        assert np.array_equal(back[name], stats[name], equal_nan=True), name
    with pytest.raises(CavisError):
        series_statistics([0], [empty, empty])


shapes = st.tuples(st.sampled_from([1, 2, 63, 64, 65, 130]), st.integers(1, 5), st.integers(1, 4))


@settings(max_examples=40, deadline=None)
@given(shapes, st.floats(0.0, 1.0), st.booleans(), st.integers(0, 2**32 - 1))
def test_bit_planes_agree_with_unpacked(pack_reference, shape, p, periodic, seed):
    rng = np.random.default_rng(seed)
    state = {n: rng.random(shape) < p for n in STATES}
    planes = {n: pack_reference(state[n]) for n in STATES}
    kwargs = dict(radius=1.7, spacing=0.5, origin=(0.0, 0.0, 3.0), periodic=periodic)
    row_p, sizes_p = plane_statistics(planes, shape[0], **kwargs)
    row_u, sizes_u = frame_statistics(state, **kwargs)
    assert row_p.keys() == row_u.keys()
    for key in row_u:
        assert row_p[key] == pytest.approx(row_u[key], nan_ok=True, rel=1e-12), key
    assert np.array_equal(sizes_p, sizes_u)


def test_reference_packer_matches_the_automaton_layout(pack_reference):
    from cavis.automaton.bitplane import pack

    bits = np.random.default_rng(2).random((130, 3, 2)) < 0.5
    assert np.array_equal(pack(bits), pack_reference(bits))
