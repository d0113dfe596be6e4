"""Cloud labeling, column tops and the size distribution."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cavis.analysis.components import cloud_sizes, label_clouds
from cavis.analysis.stats import column_tops, size_distribution
from cavis.errors import CavisError


def flood_fill_sizes(cld, periodic):
    """Slow reference: breadth-first search over face neighbors."""
    nx, ny, nz = cld.shape
    seen = np.zeros_like(cld)
    sizes = []
    for start in zip(*np.nonzero(cld)):
        if seen[start]:
            continue
        seen[start] = True
        queue, size = deque([start]), 0
        while queue:
            i, j, k = queue.popleft()
            size += 1
            for di, dj, dk in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)):
                a, b, c = i + di, j + dj, k + dk
                if periodic:
                    a, b = a % nx, b % ny
                if 0 <= a < nx and 0 <= b < ny and 0 <= c < nz and cld[a, b, c] and not seen[a, b, c]:
                    seen[a, b, c] = True
                    queue.append((a, b, c))
        sizes.append(size)
    return sorted(sizes, reverse=True)


def test_components_hand_counted():
    cld = np.zeros((6, 5, 3), bool)
    cld[0:2, 0, 0] = True  # a bar of 2
    cld[4, 4, 0] = cld[5, 4, 1] = True  # diagonal neighbors: two clouds of 1
    cld[3, 2, 0:3] = True  # a column of 3
    cld[5, 0, 2] = True  # alone (it would touch the bar across the x wrap, at another z)
    assert cloud_sizes(cld).tolist() == [3, 2, 1, 1, 1]
    labels, n = label_clouds(cld)
    assert n == 5 and labels[0, 0, 0] == labels[1, 0, 0] != labels[3, 2, 0]


def test_periodic_wrap_joins_across_x_and_y_only():
    cld = np.zeros((5, 4, 3), bool)
    cld[0, 1, 1] = cld[4, 1, 1] = True  # across the x wrap
    cld[2, 0, 0] = cld[2, 3, 0] = True  # across the y wrap
    cld[1, 1, 0] = cld[1, 1, 2] = True  # z never wraps (and they are 2 apart anyway)
    assert cloud_sizes(cld, periodic=False).tolist() == [1] * 6
    assert cloud_sizes(cld, periodic=True).tolist() == [2, 2, 1, 1]


def test_periodic_wrap_chains_through_several_clouds():
    # A joins B across the x wrap, B joins C across the y wrap; D stays apart
    cld = np.zeros((6, 6, 1), bool)
    cld[[0, 1], 2, 0] = True  # A
    cld[5, [0, 1, 2], 0] = True  # B
    cld[[4, 5], 5, 0] = True  # C
    cld[2, 5, 0] = True  # D
    assert cloud_sizes(cld).tolist() == [3, 2, 2, 1]
    labels, n = label_clouds(cld, periodic=True)
    assert n == 2 and cloud_sizes(cld, periodic=True).tolist() == [7, 1]
    assert labels[0, 2, 0] == labels[4, 5, 0] != labels[2, 5, 0]


def test_no_cloud_and_full_lattice():
    assert cloud_sizes(np.zeros((3, 3, 3), bool)).size == 0
    assert cloud_sizes(np.ones((3, 4, 2), bool), periodic=True).tolist() == [24]
    with pytest.raises(CavisError, match="3-d"):
        label_clouds(np.zeros((3, 3), bool))


@settings(max_examples=60, deadline=None)
@given(
    arrays(bool, st.tuples(st.integers(1, 7), st.integers(1, 7), st.integers(1, 4))),
    st.booleans(),
)
def test_components_match_flood_fill(cld, periodic):
    assert cloud_sizes(cld, periodic).tolist() == flood_fill_sizes(cld, periodic)


def zyx(cld):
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
