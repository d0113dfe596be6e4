"""The cloud age's colors: one per age 0..T_ext, 'none' at 0, and a slice of the age colored by them."""

from __future__ import annotations

import numpy as np
import pytest

from cavis.analysis import palette
from cavis.analysis.slices import legend_entries, slice_colors
from cavis.errors import CavisError


@pytest.mark.parametrize("t_ext", [1, 5, 12])
def test_the_age_table_has_a_distinct_color_per_age_and_none_at_zero(t_ext):
    table = palette.age_table(t_ext)
    assert table.shape == (t_ext + 1, 3) and table.dtype == np.uint8
    assert tuple(table[0]) == palette.NONE
    assert len({tuple(row) for row in table}) == t_ext + 1
    luminance = table[1:].astype(float) @ [0.2126, 0.7152, 0.0722]
    assert np.all(np.diff(luminance) > 0)  # a sequential map: older is lighter


def test_ages_above_t_ext_take_its_color():
    colors = palette.age_colors(np.array([0, 3, 5, 9]), 5)
    assert np.array_equal(colors[3], colors[2]) and tuple(colors[0]) == palette.NONE


def test_a_slice_of_the_age_is_colored_by_its_own_cells():
    rng = np.random.default_rng(3)
    age = rng.integers(0, 6, size=(6, 5, 4))
    state = {name: age > 0 for name in palette.STATES} | {"age": age}
    colors = slice_colors(state, "y", 2, "age", t_ext=5)
    assert np.array_equal(colors, palette.age_table(5)[age[:, 2, :]])
    rows = legend_entries("age", 5)
    assert [label for label, _ in rows] == ["age 5", "age 4", "age 3", "age 2", "age 1", "no cloud"]


def test_a_slice_of_the_age_needs_an_age():
    state = {name: np.zeros((3, 3, 3), bool) for name in palette.STATES}
    with pytest.raises(CavisError, match="holds no age"):
        slice_colors(state, "z", 1, "age")
