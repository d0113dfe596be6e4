"""Center densities (eq. 7) against a direct triple loop, every boundary cell included."""

import itertools
import math

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.metaball import center_density


def direct(cld, D):
    """Eq. 7 by brute force: mean of cld over in-lattice points at distance < D."""
    nx, ny, nz = cld.shape
    m = math.ceil(D)
    q = np.zeros(cld.shape)
    for i, j, k in itertools.product(range(nx), range(ny), range(nz)):
        total = count = 0
        for a, b, c in itertools.product(range(-m, m + 1), repeat=3):
            x, y, z = i + a, j + b, k + c
            if a * a + b * b + c * c < D * D and 0 <= x < nx and 0 <= y < ny and 0 <= z < nz:
                total += int(cld[x, y, z])
                count += 1
        q[i, j, k] = total / count
    return q


CASES = [
    ((6, 5, 4), 0.5),
    ((6, 5, 4), 1.0),
    ((7, 4, 5), 1.5),
    ((7, 6, 5), 2.0),
    ((3, 8, 2), 2.5),
    ((7, 7, 3), 3.0),
    ((2, 9, 6), 3.2),
    ((1, 1, 1), 2.0),
    ((9, 1, 4), 1.8),
]


@pytest.mark.parametrize("method", ["runs", "fft", "auto"])
@pytest.mark.parametrize("shape, D", CASES)
def test_matches_direct_loop(shape, D, method):
    rng = np.random.default_rng(abs(hash((shape, D))) % 2**32)
    cld = rng.random(shape) < 0.4
    # exact: the same integers divided once, so bit-for-bit equal
    np.testing.assert_array_equal(center_density(cld, D, method=method), direct(cld, D))


def test_blocks_of_planes_agree_with_one_block(monkeypatch):
    from cavis.metaball import center

    rng = np.random.default_rng(3)
    cld = rng.random((11, 6, 5)) < 0.4
    for D in (1.5, 2.0, 3.2):
        whole = center_density(cld, D, method="runs")
        monkeypatch.setattr(center, "BLOCK_CELLS", 2 * 6 * 5)  # two x-planes per block
        np.testing.assert_array_equal(center_density(cld, D, method="runs"), whole)
        np.testing.assert_array_equal(whole, direct(cld, D))
        monkeypatch.undo()


def test_integer_and_float_inputs_agree():
    rng = np.random.default_rng(1)
    cld = rng.random((5, 6, 4)) < 0.5
    ref = center_density(cld, 2.0)
    for dtype in (np.uint8, np.int32, np.float32, np.float64):
        np.testing.assert_array_equal(center_density(cld.astype(dtype), 2.0), ref)
    assert ref.dtype == np.float64 and ref.shape == cld.shape


@pytest.mark.parametrize("D", [1.0, 2.0, 4.5, 9.0])
def test_all_ones_gives_one(D):
    q = center_density(np.ones((12, 10, 7), bool), D)
    np.testing.assert_array_equal(q, 1.0)


def test_all_zeros_gives_zero():
    assert not center_density(np.zeros((4, 4, 4), bool), 3.0).any()


def ball_size_inside(center, shape, D):
    """n: lattice points within D of center that lie inside the lattice (count, not the algorithm)."""
    axes = [np.arange(n) - c for n, c in zip(shape, center)]
    d2 = axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2 + axes[2][None, None, :] ** 2
    return int((d2 < D * D).sum())


@pytest.mark.parametrize("cell", [(0, 0, 0), (0, 4, 0), (1, 0, 5), (10, 9, 5), (5, 4, 2), (10, 0, 3)])
def test_isolated_cell_gives_one_over_n(cell):
    shape, D = (11, 10, 6), 2.5
    cld = np.zeros(shape, bool)
    cld[cell] = True
    q = center_density(cld, D)
    # q at the cell itself is 1/n(cell); at any neighbor p within D it is 1/n(p)
    assert q[cell] == 1.0 / ball_size_inside(cell, shape, D)
    for p in [(cell[0], cell[1], min(cell[2] + 1, 5)), (max(cell[0] - 2, 0), cell[1], cell[2])]:
        assert q[p] == 1.0 / ball_size_inside(p, shape, D)
    assert np.count_nonzero(q) == ball_size_inside(cell, shape, D)  # the ball is symmetric


def test_large_radius_runs_equals_fft():
    rng = np.random.default_rng(5)
    cld = rng.random((30, 25, 12)) < 0.2
    for D in (5.0, 7.3):
        np.testing.assert_array_equal(center_density(cld, D, method="runs"), center_density(cld, D, method="fft"))


def test_radius_beyond_lattice_is_the_global_mean():
    rng = np.random.default_rng(2)
    cld = rng.random((4, 5, 3)) < 0.5
    q = center_density(cld, 50.0)
    np.testing.assert_array_equal(q, cld.sum() / cld.size)


@pytest.mark.parametrize(
    "cld, D, match",
    [
        (np.ones((3, 3)), 1.0, "3-D"),
        (np.ones((0, 3, 3)), 1.0, "3-D"),
        (np.full((2, 2, 2), 0.5), 1.0, "0 and 1"),
        (np.full((2, 2, 2), "a"), 1.0, "dtype"),
        (np.ones((2, 2, 2)), 0.0, "radius"),
        (np.ones((2, 2, 2)), np.nan, "radius"),
    ],
)
def test_bad_input(cld, D, match):
    with pytest.raises(CavisError, match=match):
        center_density(cld, D)


def test_bad_method():
    with pytest.raises(CavisError, match="method"):
        center_density(np.ones((2, 2, 2)), 1.0, method="convolve")


@pytest.mark.parametrize("method", ["runs", "fft"])
@pytest.mark.parametrize("shape, D", CASES)
def test_density_summary_matches_the_direct_loop(shape, D, method):
    """Count of q > 0 and sum of q without q, every layer and only the cloudy ones."""
    from cavis.metaball.center import ball_reach, density_summary

    rng = np.random.default_rng(abs(hash((shape, D, 1))) % 2**32)
    cld = rng.random(shape) < 0.3
    cld[: shape[0] // 3] = False  # empty planes at the start, skipped with planes=
    q = direct(cld, D)
    expected = (int((q > 0).sum()), q.sum())
    count, total = density_summary(cld, D, method=method)
    assert count == expected[0] and total == pytest.approx(expected[1], rel=1e-12, abs=1e-12)
    planes = np.flatnonzero(cld.any(axis=(1, 2)))
    if planes.size:
        m = ball_reach(D)
        window = (max(int(planes[0]) - m, 0), min(int(planes[-1]) + 1 + m, shape[0]))
        count, total = density_summary(cld, D, method=method, planes=window)
        assert count == expected[0] and total == pytest.approx(expected[1], rel=1e-12, abs=1e-12)


def test_density_summary_refuses_planes_that_leave_cells_out():
    from cavis.metaball.center import density_summary

    cld = np.zeros((6, 4, 4), bool)
    cld[4, 1, 1] = True
    for planes, match in (((0, 3), "leave out"), ((-1, 6), "planes must"), ((2, 7), "planes must"),
                          ((4, 3), "planes must")):
        with pytest.raises(CavisError, match=match):
            density_summary(cld, 1.5, planes=planes)
