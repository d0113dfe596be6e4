"""Statistics as tables: the DataFrame against the plain reference, geometry from the run's coordinates."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cavis
from cavis.analysis import run_statistics, statistics
from cavis.analysis.stats import COLUMNS
from cavis.errors import CavisError
from cavis.scene import Lattice, Metaball, Scene

from .runs import run_of
from .stats_reference import STATES, reference_row


def scene_for(shape, *, spacing=1.0, origin=(0.0, 0.0, 0.0), periodic=False, radius=2.0):
    return Scene(lattice=Lattice(shape=shape, spacing=spacing, origin=origin,
                                 boundary="periodic-xy" if periodic else "zero"),
                 metaball=Metaball(radius=radius))


def assert_row(got, expected):
    for name in COLUMNS:
        a, b = got[name], expected[name]
        if isinstance(b, float) and np.isnan(b):
            assert np.isnan(a), name
        else:
            assert a == pytest.approx(b, rel=1e-12, abs=1e-12), name


@settings(max_examples=60, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 9), st.integers(1, 8), st.integers(1, 6)),
    p=st.floats(0.0, 0.8),
    periodic=st.booleans(),
    min_size=st.integers(1, 4),
    spacing=st.sampled_from([0.5, 1.0, 2.0]),
    seed=st.integers(0, 2**16),
    connectivity=st.sampled_from([6, 26]),
)
def test_statistics_match_the_plain_reference(shape, p, periodic, min_size, spacing, seed, connectivity):
    rng = np.random.default_rng(seed)
    state = {n: rng.random(shape) < p for n in STATES}
    origin = (1.0, -2.0, 7.5)
    scene = scene_for(shape, spacing=spacing, origin=origin, periodic=periodic, radius=1.7 * spacing)
    table = statistics(run_of(state, scene), min_size=min_size, connectivity=connectivity)
    assert list(table.columns) == list(COLUMNS) and table.index.name == "step"
    expected = reference_row(state, radius=1.7 * spacing, spacing=spacing, origin=origin,
                             periodic=periodic, min_size=min_size, connectivity=connectivity)
    assert_row(table.iloc[0], expected)


def test_a_simulated_run_equals_its_automatons_states_one_by_one():
    """The statistics of ``cavis.simulate``'s run against the states of an automaton stepped alongside."""
    scene = cavis.default_scene()
    scene = dataclasses.replace(scene, lattice=dataclasses.replace(scene.lattice, origin=(3.0, 4.0, 8.0)))
    ca = cavis.CloudAutomaton(scene=scene)
    states = {0: ca.state()}
    for _ in range(10):
        ca.step(3)
        states[ca.t] = ca.state()
    tables = run_statistics(cavis.simulate(scene, 30, every=3))
    assert tables.steps.index.tolist() == list(range(0, 31, 3))
    assert tables.steps["time"].tolist() == pytest.approx([s / scene.animation.steps_per_second for s in range(0, 31, 3)])
    assert tables.steps["cld"].iloc[-1] > 100
    for step, state in states.items():
        expected = reference_row(state, radius=scene.metaball.radius, spacing=1.0, origin=(3.0, 4.0, 8.0),
                                 periodic=True, min_size=2, step=step, rate=scene.animation.steps_per_second)
        assert_row(tables.steps.loc[step], expected)
    # the cloud-top height is in the scene's world z (the bug: origin 0 used)
    assert tables.steps["top_max"].max() == pytest.approx(8.0 + scene.lattice.shape[2] - 1)


def test_sizes_table_is_long_and_agrees_with_the_steps_table():
    tables = run_statistics(cavis.simulate(cavis.default_scene(), 20))
    clouds = tables.clouds
    assert list(clouds.columns) == ["step", "cloud", "size", "track", "base", "top"]
    per_step = clouds.groupby("step")["size"]
    steps = tables.steps
    counted = per_step.size().reindex(steps.index, fill_value=0)
    assert (counted == steps["n_clouds"]).all()
    assert (per_step.max().reindex(steps.index, fill_value=0) == steps["size_max"]).all()
    assert (clouds.groupby("step")["size"].sum().reindex(steps.index, fill_value=0) + steps["speck_cells"]
            == steps["cld"]).all()
    # numbered by decreasing size within a step, each track at most once a step
    for _, one in clouds.groupby("step"):
        assert one["cloud"].tolist() == list(range(1, len(one) + 1))
        assert (np.diff(one["size"]) <= 0).all()
        assert one["track"].is_unique
    pd.DataFrame(tables.steps)  # a plain DataFrame: no ragged arrays


def test_regions_count_the_cells_of_each_control_point():
    scene = cavis.default_scene()
    run = cavis.simulate(scene, 12, every=4)
    seen = {int(step): cavis.run.state_at(run, int(step))["cld"] for step in run["step"].values}
    tables = run_statistics(run)
    regions = tables.regions
    assert len(regions) == len(seen) * len(scene.seeding.control)
    nx, ny, nz = scene.lattice.shape
    i, j, k = np.meshgrid(*(np.arange(n) for n in (nx, ny, nz)), indexing="ij")
    world = np.stack([i, j, k], -1) * scene.lattice.spacing + np.asarray(scene.lattice.origin)
    for row in regions.itertuples():
        cp = scene.seeding.control[row.control].keyframes[0]
        inside = ((world - np.asarray(cp.position)) ** 2).sum(-1) < cp.radius**2
        assert row.cells == inside.sum()
        assert row.cld == (seen[row.step] & inside).sum()
        assert row.volume_fraction == pytest.approx(row.cld / row.cells)


def test_no_regions_without_control_points_and_bad_min_size():
    state = run_of({n: np.zeros((3, 3, 3), bool) for n in STATES})
    tables = run_statistics(state)
    assert tables.regions.empty and tables.clouds.empty and tables.lifetimes.empty
    assert tables.steps["n_clouds"].iloc[0] == 0 and np.isnan(tables.steps["top_mean"].iloc[0])
    for bad in (0, -1, 1.5, True):
        with pytest.raises(CavisError, match="min_size"):
            run_statistics(state, min_size=bad)


def test_full_lattice_extreme():
    state = {n: np.ones((4, 3, 5), bool) for n in STATES}
    row = statistics(run_of(state, scene_for((4, 3, 5), periodic=True))).iloc[0]
    assert row["cover"] == 1 and row["n_clouds"] == 1 and row["size_max"] == 60 and row["at_ceiling"]
    assert row["mean_q"] == pytest.approx(1.0)


def test_an_automaton_reaches_the_statistics_through_a_run():
    ca = cavis.CloudAutomaton((4, 4, 2))
    with pytest.raises(CavisError, match="cannot analyze a CloudAutomaton: give a run's Dataset"):
        statistics(ca)
    with pytest.raises(CavisError, match="cannot analyze"):
        statistics(42)
    assert ca.t == 0  # refused before any step


def test_the_geometry_is_the_runs_coordinates():
    state = {n: np.zeros((2, 2, 3), bool) for n in STATES}
    state["cld"][0, 0, 1] = True
    run = run_of(state, scene_for((2, 2, 3), origin=(0.0, 0.0, 10.0)))
    assert statistics(run).iloc[0]["top_max"] == 11.0
    moved = run.assign_coords(x=[0.0, 2.0], y=[0.0, 2.0], z=[0.0, 2.0, 4.0])  # origin 0, spacing 2
    assert statistics(moved).iloc[0]["top_max"] == 2.0


@pytest.fixture
def run(tmp_path):
    from cavis.cli import main
    from cavis.scene import scene_to_toml

    scene = cavis.default_scene()
    scene = dataclasses.replace(scene, lattice=dataclasses.replace(scene.lattice, spacing=0.5, origin=(0.0, 0.0, 3.0)),
                                seeding=dataclasses.replace(scene.seeding, control=tuple(
                                    dataclasses.replace(cp, keyframes=tuple(
                                        dataclasses.replace(kf, position=tuple(0.5 * v for v in kf.position[:2]) + (3.0,),
                                                            radius=None if kf.radius is None else kf.radius / 2)
                                        for kf in cp.keyframes)) for cp in scene.seeding.control)),
                                metaball=Metaball(radius=1.0))
    (tmp_path / "s.toml").write_text(scene_to_toml(scene))
    path = tmp_path / "run.nc"
    assert main(["simulate", "--scene", str(tmp_path / "s.toml"), "--steps", "30", "--save-every", "10",
                 "--out", str(path)]) == 0
    with cavis.open_run(path) as ds:
        yield ds


def test_a_selection_of_a_run_keeps_its_world_geometry(run):
    whole = statistics(run)
    assert whole["top_max"].max() > 3.0 + 0.5 * 2  # clouds above the cut
    upper = run.isel(z=slice(2, None))
    cut = statistics(upper)
    assert cut.attrs["ceiling"] == whole.attrs["ceiling"] == 3.0 + 0.5 * 9
    assert np.array_equal(cut["top_max"], whole["top_max"], equal_nan=True)
    # every other x column: spacing 1 in x, not the scene's 0.5, is refused as uneven; a z cut is fine
    with pytest.raises(CavisError, match="evenly spaced"):
        statistics(run.isel(x=slice(None, None, 2)))
    # a window in x and y no longer wraps: a cloud cut by the window's edge is not joined across it
    window = run.isel(x=slice(0, 20), y=slice(0, 20))
    state = cavis.run.state_at(run)
    sub = {k: v[:20, :20] for k, v in state.items()}
    scene = cavis.run.scene_of(run)
    plain = Scene(lattice=Lattice(shape=(20, 20, 10), spacing=0.5, origin=(0.0, 0.0, 3.0)), metaball=Metaball(radius=1.0))
    assert statistics(window).iloc[-1]["n_clouds"] == statistics(run_of(sub, plain)).iloc[0]["n_clouds"]
    assert scene.lattice.boundary == "periodic-xy"


def test_one_record_lasts_the_record_interval(run):
    tables = run_statistics(run.isel(step=[1]))
    assert run.attrs["save_every"] == 10
    assert (tables.lifetimes["lifetime"] == 10).all() and tables.lifetimes["censored"].all()
