"""Statistics by height and under 26-connectivity against the plain reference: profiles, cloud bases and tops."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cavis.analysis import run_statistics
from cavis.analysis.stats import CLOUD_COLUMNS, HEIGHT_COLUMNS, PROFILE_COLUMNS
from cavis.errors import CavisError, CavisWarning
from cavis.run import run_dataset
from cavis.scene import Lattice, Metaball, Scene

from .stats_reference import STATES, reference_clouds, reference_heights, reference_profile, reference_row

ORIGIN = (1.0, -2.0, 7.5)


def run_of(states, *, spacing=1.0, periodic=False, origin=ORIGIN):
    """A run's Dataset of states shaped (nx, ny, nz), saved at steps 0, 1, ..."""
    shape = states[0]["cld"].shape
    scene = Scene(lattice=Lattice(shape=shape, spacing=spacing, origin=origin,
                                  boundary="periodic-xy" if periodic else "zero"),
                  metaball=Metaball(radius=1.7 * spacing))
    zyx = [{**{n: np.asarray(s[n]).transpose(2, 1, 0) for n in STATES},
            "age": np.zeros(shape[::-1], np.uint16)} for s in states]
    return run_dataset(range(len(states)), zyx, scene, save_every=1)


def tables_of(states, **options):
    with warnings.catch_warnings():  # fewer than 3 states: noted, not the point here
        warnings.simplefilter("ignore", CavisWarning)
        return run_statistics(run_of(states, spacing=options.pop("spacing", 1.0),
                                     periodic=options.pop("periodic", False)), **options)


def rows(table, columns):
    return [tuple(r) for r in table[list(columns)].itertuples(index=False)]


def assert_rows(got, expected):
    assert len(got) == len(expected)
    for a, b in zip(got, expected):
        np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-12, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 7), st.integers(1, 6), st.integers(1, 5)),
    n_steps=st.integers(1, 3),
    p=st.floats(0.0, 0.7),
    periodic=st.booleans(),
    connectivity=st.sampled_from([6, 26]),
    min_size=st.integers(1, 3),
    spacing=st.sampled_from([0.5, 1.0, 2.0]),
    seed=st.integers(0, 2**16),
)
def test_layers_clouds_and_steps_match_the_plain_reference(shape, n_steps, p, periodic, connectivity, min_size,
                                                           spacing, seed):
    rng = np.random.default_rng(seed)
    states = [{n: rng.random(shape) < p for n in STATES} for _ in range(n_steps)]
    tables = tables_of(states, spacing=spacing, periodic=periodic, connectivity=connectivity, min_size=min_size)
    geometry = dict(spacing=spacing, origin_z=ORIGIN[2])
    clouds = [reference_clouds(s["cld"], periodic=periodic, connectivity=connectivity, min_size=min_size, **geometry)
              for s in states]
    profiles = [reference_profile(s["cld"], **geometry) for s in states]
    assert list(tables.clouds.columns) == list(CLOUD_COLUMNS)
    assert list(tables.profiles.columns) == list(PROFILE_COLUMNS)
    assert list(tables.heights.columns) == list(HEIGHT_COLUMNS)
    for step, (expected_clouds, expected_profile) in enumerate(zip(clouds, profiles)):
        mine = tables.clouds[tables.clouds["step"] == step]
        assert sorted(rows(mine, ("size", "base", "top"))) == expected_clouds  # exact: world z is one formula
        assert_rows(rows(tables.profiles[tables.profiles["step"] == step], PROFILE_COLUMNS[1:]), expected_profile)
        expected_row = reference_row(states[step], radius=1.7 * spacing, spacing=spacing, origin=ORIGIN,
                                     periodic=periodic, min_size=min_size, connectivity=connectivity, step=step)
        for name in ("n_clouds", "size_mean", "size_max", "n_specks", "speck_cells"):
            np.testing.assert_allclose(tables.steps.loc[step, name], expected_row[name], rtol=1e-12)
    assert_rows(rows(tables.heights, HEIGHT_COLUMNS),
                reference_heights(clouds, profiles, nz=shape[2], **geometry))
    assert tables.steps.attrs["connectivity"] == tables.profiles.attrs["connectivity"] == connectivity


def test_an_empty_lattice_has_zero_profiles_and_no_bases_or_tops():
    empty = {n: np.zeros((3, 4, 5), bool) for n in STATES}
    tables = tables_of([empty, empty], connectivity=26)
    assert tables.clouds.empty and list(tables.clouds.columns) == list(CLOUD_COLUMNS)
    assert len(tables.profiles) == 2 * 5 and (tables.profiles[["cells", "cloud_fraction"]] == 0).all().all()
    assert tables.profiles["z"].tolist() == [7.5 + k for k in range(5)] * 2
    heights = tables.heights
    assert (heights[["cloud_fraction", "bases", "tops"]] == 0).all().all()
    assert heights[["base_fraction", "top_fraction"]].isna().all().all()


def test_a_full_lattice_is_one_cloud_from_the_bottom_to_the_ceiling():
    full = {n: np.ones((4, 3, 5), bool) for n in STATES}
    tables = tables_of([full], spacing=0.5, periodic=True, connectivity=26)
    (cloud,) = tables.clouds.itertuples()
    assert (cloud.size, cloud.base, cloud.top) == (60, 7.5, 7.5 + 0.5 * 4) and cloud.top == tables.steps.attrs["ceiling"]
    assert (tables.profiles["cloud_fraction"] == 1).all() and (tables.heights["cloud_fraction"] == 1).all()
    assert tables.heights["bases"].tolist() == [1, 0, 0, 0, 0] and tables.heights["tops"].tolist() == [0, 0, 0, 0, 1]
    assert tables.heights["base_fraction"].sum() == tables.heights["top_fraction"].sum() == 1


def test_one_cell_lattice():
    one = {n: np.ones((1, 1, 1), bool) for n in STATES}
    tables = tables_of([one], periodic=True, connectivity=26, min_size=1)
    assert rows(tables.clouds, ("size", "base", "top")) == [(1, 7.5, 7.5)]
    assert rows(tables.profiles, PROFILE_COLUMNS) == [(0, 7.5, 1, 1.0)]
    assert rows(tables.heights, HEIGHT_COLUMNS) == [(7.5, 1.0, 1, 1, 1.0, 1.0)]


def test_26_connectivity_joins_a_cloud_across_the_corner_of_the_wrap_and_tracks_it_whole():
    """A diagonal staircase crossing the x and y wrap at once: one cloud under 26, four under 6."""
    state = {n: np.zeros((6, 6, 4), bool) for n in STATES}
    for i, j, k in ((4, 4, 0), (5, 5, 1), (0, 0, 2), (1, 1, 3)):
        state["cld"][i, j, k] = True
    six = tables_of([state] * 3, periodic=True, min_size=1)
    many = tables_of([state] * 3, periodic=True, connectivity=26, min_size=1)
    assert six.steps["n_clouds"].tolist() == [4] * 3 and len(six.lifetimes) == 4
    assert many.steps["n_clouds"].tolist() == [1] * 3 and many.steps["size_max"].tolist() == [4] * 3
    assert rows(many.clouds, ("size", "base", "top")) == [(4, 7.5, 10.5)] * 3
    assert len(many.lifetimes) == 1 and many.lifetimes["lifetime"].tolist() == [3]
    # without the wrap the staircase is cut at the corner
    cut = tables_of([state], connectivity=26, min_size=1)
    assert sorted(rows(cut.clouds, ("size", "base", "top"))) == [(2, 7.5, 8.5), (2, 9.5, 10.5)]


def test_connectivity_is_6_or_26():
    state = {n: np.zeros((2, 2, 2), bool) for n in STATES}
    for bad in (18, 0, True, None):
        with pytest.raises(CavisError, match="connectivity must be 6 or 26"):
            tables_of([state], connectivity=bad)
