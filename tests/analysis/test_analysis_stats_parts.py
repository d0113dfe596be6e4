"""Cloud labeling, column tops and the size distribution.

The lattices are (nz, ny, nx) arrays, the layout of the analysis: cell
``[k, j, i]`` is lattice point (i, j, k), and the wrap joins across the last
two axes (y and x).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cavis.analysis.components import CONNECTIVITIES, cloud_sizes, label_clouds
from cavis.analysis.stats import column_tops, size_distribution
from cavis.errors import CavisError

from .stats_reference import flood_fill


def xyz(cld):
    """A (nz, ny, nx) lattice as the reference's (nx, ny, nz)."""
    return cld.transpose(2, 1, 0)


def test_components_hand_counted():
    cld = np.zeros((3, 5, 6), bool)  # (nz, ny, nx)
    cld[0, 0, 0:2] = True  # a bar of 2 along x
    cld[0, 4, 4] = cld[1, 4, 5] = True  # diagonal neighbors: two clouds of 1
    cld[0:3, 2, 3] = True  # a column of 3
    cld[2, 0, 5] = True  # alone (it would touch the bar across the x wrap, at another z)
    assert cloud_sizes(cld).tolist() == [3, 2, 1, 1, 1]
    labels, n = label_clouds(cld)
    assert n == 5 and labels[0, 0, 0] == labels[0, 0, 1] != labels[0, 2, 3]


def test_periodic_wrap_joins_across_x_and_y_only():
    cld = np.zeros((3, 4, 5), bool)  # (nz, ny, nx)
    cld[1, 1, 0] = cld[1, 1, 4] = True  # across the x wrap
    cld[0, 0, 2] = cld[0, 3, 2] = True  # across the y wrap
    cld[0, 1, 1] = cld[2, 1, 1] = True  # z never wraps (and they are 2 apart anyway)
    assert cloud_sizes(cld, periodic=False).tolist() == [1] * 6
    assert cloud_sizes(cld, periodic=True).tolist() == [2, 2, 1, 1]
    labels, n = label_clouds(cld, periodic=True)
    assert n == 4 and labels[1, 1, 0] == labels[1, 1, 4] and labels[0, 0, 2] == labels[0, 3, 2]
    assert labels[0, 1, 1] != labels[2, 1, 1]


def test_periodic_wrap_chains_through_several_clouds():
    # A joins B across the x wrap, B joins C across the y wrap; D stays apart
    cld = np.zeros((1, 6, 6), bool)  # (nz, ny, nx)
    cld[0, 2, [0, 1]] = True  # A
    cld[0, [0, 1, 2], 5] = True  # B
    cld[0, 5, [4, 5]] = True  # C
    cld[0, 5, 2] = True  # D
    assert cloud_sizes(cld).tolist() == [3, 2, 2, 1]
    labels, n = label_clouds(cld, periodic=True)
    assert n == 2 and cloud_sizes(cld, periodic=True).tolist() == [7, 1]
    assert labels[0, 2, 0] == labels[0, 5, 4] != labels[0, 5, 2]


def test_no_cloud_and_full_lattice():
    assert cloud_sizes(np.zeros((3, 3, 3), bool)).size == 0
    assert cloud_sizes(np.ones((3, 4, 2), bool), periodic=True).tolist() == [24]
    with pytest.raises(CavisError, match="3-d"):
        label_clouds(np.zeros((3, 3), bool))


@settings(max_examples=120, deadline=None)
@given(
    st.tuples(st.integers(1, 4), st.integers(1, 8), st.integers(1, 8)),
    st.floats(0.0, 0.6),
    st.booleans(),
    st.sampled_from(CONNECTIVITIES),
    st.integers(0, 2**16),
)
def test_components_match_flood_fill(shape, p, periodic, connectivity, seed):
    cld = np.random.default_rng(seed).random(shape) < p  # sparse ones too, where the wrap's diagonals count
    sizes, want = flood_fill(xyz(cld), periodic, connectivity)
    labels, n = label_clouds(cld, periodic, connectivity)
    assert cloud_sizes(cld, periodic, connectivity).tolist() == sizes
    assert len({(a, b) for a, b in zip(labels[cld], xyz(want)[cld])}) == n  # the same partition of the cells


@pytest.mark.parametrize("connectivity, structure", [(6, None), (26, np.ones((3, 3, 3), bool))])
def test_labels_of_a_zyx_lattice_match_scipy_ndimage_and_wrap_across_x_and_y(connectivity, structure):
    from scipy import ndimage

    cld = np.random.default_rng(connectivity).random((4, 7, 11)) < 0.35  # (nz, ny, nx)
    labels, n = label_clouds(cld, connectivity=connectivity)
    want, n_want = ndimage.label(cld, structure=structure)
    assert n == n_want and labels.shape == cld.shape and np.array_equal(labels > 0, cld)
    assert len({(a, b) for a, b in zip(labels[cld], want[cld])}) == n  # the same partition of the cells
    # the wrap joins the first and last x (axis 2) and y (axis 1), never z (axis 0)
    edge = np.zeros((4, 7, 11), bool)
    edge[2, 3, [0, -1]] = edge[1, [0, -1], 5] = edge[[0, -1], 4, 8] = True
    wrapped, _ = label_clouds(edge, periodic=True, connectivity=connectivity)
    assert wrapped[2, 3, 0] == wrapped[2, 3, -1] and wrapped[1, 0, 5] == wrapped[1, -1, 5]
    assert wrapped[0, 4, 8] != wrapped[-1, 4, 8]


def test_26_connectivity_joins_edges_and_corners_and_wraps_with_them():
    cld = np.zeros((4, 5, 6), bool)  # (nz, ny, nx)
    cld[1, 1, 1] = cld[2, 2, 2] = True  # corner neighbors
    cld[0, 1, 4] = cld[1, 2, 4] = True  # edge neighbors
    assert cloud_sizes(cld).tolist() == [1, 1, 1, 1]
    assert cloud_sizes(cld, connectivity=26).tolist() == [2, 2]
    # across the x wrap one layer up and one row over; across both wraps at the corner
    wrap = np.zeros((4, 5, 6), bool)
    wrap[0, 2, 0] = wrap[1, 1, 5] = True
    wrap[3, 0, 0] = wrap[2, 4, 5] = True
    assert cloud_sizes(wrap, periodic=True).tolist() == [1, 1, 1, 1]
    assert cloud_sizes(wrap, periodic=True, connectivity=26).tolist() == [2, 2]
    assert cloud_sizes(wrap, connectivity=26).tolist() == [1, 1, 1, 1]
    # z never wraps, under any neighborhood
    top_bottom = np.zeros((4, 3, 3), bool)
    top_bottom[[0, 3], 1, 1] = True
    assert cloud_sizes(top_bottom, periodic=True, connectivity=26).tolist() == [1, 1]


def test_26_connectivity_one_cell_empty_and_full_lattices_and_bad_values():
    one = np.zeros((1, 1, 1), bool)
    assert cloud_sizes(one, True, 26).size == 0
    one[0, 0, 0] = True
    assert cloud_sizes(one, True, 26).tolist() == [1]
    assert cloud_sizes(np.ones((3, 4, 2), bool), periodic=True, connectivity=26).tolist() == [24]
    checkerboard = np.indices((4, 4, 3)).sum(axis=0) % 2 == 0  # no two cells share a face
    assert cloud_sizes(checkerboard).tolist() == [1] * 24
    assert cloud_sizes(checkerboard, connectivity=26).tolist() == [24]
    for bad in (18, 4, True, "26"):
        with pytest.raises(CavisError, match="connectivity must be 6 or 26"):
            cloud_sizes(one, connectivity=bad)


def zyx(cld):
    """An (nx, ny, nz) lattice built by hand as the analysis's (nz, ny, nx)."""
    return np.ascontiguousarray(cld.transpose(2, 1, 0))


def test_column_tops_hand_computed():
    cld = np.zeros((70, 2, 4), bool)
    cld[0, 0, [0, 2]] = True  # top 2
    cld[65, 1, 3] = True  # top 3 (second word)
    cld[69, 0, 0] = True  # top 0
    assert column_tops(zyx(cld)) == (3, 2 + 3 + 0, 3)
    assert column_tops(zyx(np.zeros((5, 3, 2), bool))) == (0, 0, -1)


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 130), st.integers(1, 4), st.integers(1, 5))))
def test_column_tops_match_a_per_column_scan(cld):
    column = cld.any(axis=2)
    tops = [max(np.flatnonzero(cld[i, j])) for i, j in zip(*np.nonzero(column))]
    expected = (len(tops), int(sum(tops)), max(tops) if tops else -1)
    assert column_tops(zyx(cld)) == expected


def test_size_distribution_bins():
    lo, hi, density = size_distribution([1, 1, 2, 3, 4, 7, 8, 1024], n_steps=2)
    assert lo.tolist() == [1, 2, 4, 8, 1024]
    assert hi.tolist() == [2, 4, 8, 16, 2048]
    assert density.tolist() == [2 / 1 / 2, 2 / 2 / 2, 2 / 4 / 2, 1 / 8 / 2, 1 / 1024 / 2]
    assert all(a.size == 0 for a in size_distribution([]))
    with pytest.raises(CavisError):
        size_distribution([0, 3])


@pytest.mark.parametrize("connectivity", CONNECTIVITIES)
@pytest.mark.parametrize("shape", [(1, 1, 1), (1, 1, 3), (3, 1, 1), (5, 1, 1), (1, 3, 3), (2, 2, 1), (1, 8, 2)])
def test_thin_lattices_are_labeled_like_the_flood_fill(shape, connectivity):
    # connected-components-3d 4.1 raised or misreported on these with 26-connectivity
    rng = np.random.default_rng(sum(shape))
    for _ in range(20):
        cld = rng.random(shape) < 0.5
        labels, n = label_clouds(cld, connectivity=connectivity)
        sizes, want = flood_fill(xyz(cld), False, connectivity=connectivity)
        assert n == len(sizes) and labels.shape == shape
        assert len({(a, b) for a, b in zip(labels[cld], xyz(want)[cld])}) == n  # the same partition of the cells
