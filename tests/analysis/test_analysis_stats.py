"""Hand-computed statistics of small lattices, and an automaton's run against a state's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cavis import CloudAutomaton
from cavis.analysis import run_statistics, statistics
from cavis.errors import CavisError
from cavis.scene import Lattice, Metaball, Scene

from .runs import automaton_run, run_of

STATES = ("hum", "act", "cld", "ext")


def geometry(shape, radius=2.0, spacing=1.0, origin=(0.0, 0.0, 0.0), periodic=False):
    return Scene(lattice=Lattice(shape=shape, spacing=spacing, origin=origin,
                                 boundary="periodic-xy" if periodic else "zero"),
                 metaball=Metaball(radius=radius))


def one(state, min_size=1, **kwargs):
    tables = run_statistics(run_of(state, geometry(np.shape(state["cld"]), **kwargs)), min_size=min_size)
    clouds = tables.clouds
    return tables.steps.iloc[0], clouds["size"].tolist()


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
    row, sizes = one(small_state(), radius=0.4, spacing=0.5, origin=(0.0, 0.0, 8.0))
    assert (row["hum"], row["act"], row["cld"], row["ext"]) == (12, 1, 4, 2)
    assert row["cover"] == 3 / 12  # columns (0,0), (1,0), (3,2)
    assert row["volume_fraction"] == 4 / 36
    assert row["top_mean"] == pytest.approx(8.0 + 0.5 * (2 + 0 + 1) / 3)
    assert row["top_max"] == 8.0 + 0.5 * 2
    assert (row["n_metaballs"], row["mean_q"]) == (4, 1.0)
    # (0,0,0)-(1,0,0) is one cloud; (0,0,2) is two cells above, not touching; (3,2,1) alone
    assert sizes == [2, 1, 1]
    assert (row["n_clouds"], row["size_max"]) == (3, 2)
    assert row["size_mean"] == pytest.approx(4 / 3)


def test_periodic_boundary_joins_clouds_across_the_wrap():
    state = small_state()
    state["cld"][3, 0, 0] = True  # touches (0,0,0) only across the x wrap
    assert one(state)[0]["n_clouds"] == 4
    row, sizes = one(state, periodic=True)
    assert row["n_clouds"] == 3 and sizes == [3, 1, 1]
    # with the default minimum size the single cells are specks, counted apart
    row, sizes = one(state, min_size=2, periodic=True)
    assert (row["n_clouds"], row["n_specks"], row["speck_cells"], sizes) == (1, 2, 2, [3])


def test_metaball_count_and_mean_q_of_one_cell():
    state = {n: np.zeros((5, 5, 5), bool) for n in STATES}
    state["cld"][2, 2, 2] = True
    # D = 1.5 cells: the 1 + 6 + 12 points within distance < 1.5 each see the one cloud cell
    # among 19 lattice points, all inside the lattice, so q = 1/19 on each
    row, _ = one(state, radius=1.5)
    assert row["n_metaballs"] == 19
    assert row["mean_q"] == pytest.approx(1 / 19)


def test_empty_lattice_gives_zeros_and_nans():
    row, sizes = one({n: np.zeros((3, 2, 4), bool) for n in STATES})
    assert sizes == []
    assert (row["cld"], row["cover"], row["n_clouds"], row["n_metaballs"], row["size_max"]) == (0, 0, 0, 0, 0)
    assert all(math.isnan(row[k]) for k in ("top_mean", "top_max", "mean_q", "size_mean"))


def test_full_lattice_extreme():
    row, sizes = one({n: np.ones((3, 2, 4), bool) for n in STATES}, periodic=True)
    assert row["cover"] == 1.0 and row["volume_fraction"] == 1.0
    assert row["top_mean"] == row["top_max"] == 3.0
    assert sizes == [24] and row["mean_q"] == 1.0 and row["at_ceiling"]


def test_bad_states_are_refused():
    with pytest.raises(CavisError, match="cannot analyze a dict"):
        statistics({n: np.zeros((2, 2, 2), bool) for n in STATES})
    run = run_of({n: np.zeros((2, 2, 2), bool) for n in STATES})
    with pytest.raises(CavisError, match="not a run: no variable 'hum'"):
        statistics(run.drop_vars("hum"))
    with pytest.raises(CavisError, match="no dimension 'x'"):
        statistics(run.isel(x=0))


shapes = st.tuples(st.sampled_from([1, 2, 63, 64, 65, 130]), st.integers(1, 5), st.integers(1, 4))


@settings(max_examples=40, deadline=None)
@given(shapes, st.floats(0.0, 1.0), st.booleans(), st.integers(0, 2**32 - 1))
def test_bit_planes_agree_with_unpacked(shape, p, periodic, seed):
    """An automaton's packed planes (word boundaries at 64), run through its Dataset, give what the state gives."""
    rng = np.random.default_rng(seed)
    state = {n: rng.random(shape) < p for n in STATES}
    state["age"] = np.full(shape, 5, np.uint16)  # every cloud cell unlocked (T_ext 5)
    scene = geometry(shape, radius=0.85, spacing=0.5, origin=(0.0, 0.0, 3.0), periodic=periodic)
    ca = CloudAutomaton(shape, t_ext=5, scene=scene)
    ca.set_state(**state)
    packed = statistics(automaton_run(ca))
    unpacked = statistics(run_of(state, scene))
    assert packed.index.tolist() == [0]
    for key in unpacked:
        assert packed[key].iloc[0] == pytest.approx(unpacked[key].iloc[0], nan_ok=True, rel=1e-12), key
