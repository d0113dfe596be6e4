"""The cloud age's colors: one per age 0..T_ext of a cloud cell, 'none' where no cloud, and a slice of them."""

from __future__ import annotations

import numpy as np
import pytest

from cavis.analysis import palette
from cavis.analysis.slices import legend_entries, slice_colors
from cavis.errors import CavisError


@pytest.mark.parametrize("t_ext", [0, 1, 5, 12])
def test_the_age_table_has_a_distinct_color_per_age(t_ext):
    table = palette.age_table(t_ext)
    assert table.shape == (t_ext + 1, 3) and table.dtype == np.uint8
    assert len({tuple(row) for row in table} | {palette.NONE}) == t_ext + 2  # none differs from every age
    luminance = table.astype(float) @ [0.2126, 0.7152, 0.0722]
    assert np.all(np.diff(luminance) > 0)  # a sequential map: older is lighter


def test_a_new_cloud_cell_has_age_0_and_a_color_and_a_cell_without_cloud_has_none():
    colors = palette.age_colors(np.array([0, 0, 3, 5, 9]), np.array([True, False, True, True, True]), 5)
    assert tuple(colors[0]) != palette.NONE and tuple(colors[1]) == palette.NONE
    assert np.array_equal(colors[4], colors[3])  # ages above T_ext take its color


def test_a_slice_of_the_age_is_colored_by_its_own_cells():
    rng = np.random.default_rng(3)
    age = rng.integers(0, 6, size=(4, 5, 6))  # (nz, ny, nx)
    cld = rng.random((4, 5, 6)) < 0.6
    state = {name: cld for name in palette.STATES} | {"age": np.where(cld, age, 0)}
    colors = slice_colors(state, "y", 2, "age", t_ext=5)
    table = palette.age_table(5)
    assert colors.shape == (4, 6, 3)  # a y slice: (nz, nx), z up and x right
    for (k, i), on in np.ndenumerate(cld[:, 2, :]):
        assert tuple(colors[k, i]) == (tuple(table[age[k, 2, i]]) if on else palette.NONE)
    rows = legend_entries("age", 5)
    assert [label for label, _ in rows] == [f"age {a}" for a in range(5, -1, -1)] + ["no cloud"]


def test_an_age_legend_of_a_long_lifetime_samples_a_few_ages():
    rows = legend_entries("age", 65535)
    assert [label for label, _ in rows][0] == "age 65535" and rows[-2][0] == "age 0"
    assert len(rows) <= 9


def test_a_slice_of_the_age_needs_an_age():
    state = {name: np.zeros((3, 3, 3), bool) for name in palette.STATES}
    with pytest.raises(CavisError, match="holds no age"):
        slice_colors(state, "z", 1, "age")
