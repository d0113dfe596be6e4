"""MetaballSet: construction from a lattice, eq. 6 at points and on grids, interpolation."""

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.metaball import LatticeGeometry, MetaballSet, center_density, field, field_integral


def brute_density(points, centers, q, D):
    """Eq. 6 summed over every metaball (all pairs; the reference)."""
    r = np.linalg.norm(points[:, None, :] - centers[None, :, :], axis=2)
    return (q[None, :] * field(r, D)).sum(axis=1)


D = 1.0  # the cloud fixture's radius: 1.67 cells, 19 points per ball


@pytest.fixture
def cloud():
    rng = np.random.default_rng(11)
    cld = rng.random((9, 7, 5)) < 0.1
    return cld, MetaballSet.from_lattice(cld, D, spacing=0.6, origin=(-2.0, 1.0, 3.5))


def test_from_lattice_layout(cloud):
    cld, mset = cloud
    q = center_density(cld, D / 0.6)
    idx = np.argwhere(q > 0)  # C order of (i, j, k)
    assert len(mset) == len(idx) and len(mset) < cld.size
    np.testing.assert_array_equal(mset.q, q[q > 0])
    np.testing.assert_allclose(mset.centers, np.array([-2.0, 1.0, 3.5]) + 0.6 * idx, rtol=0, atol=1e-15)
    assert mset.lattice == LatticeGeometry((9, 7, 5), 0.6, (-2.0, 1.0, 3.5))
    assert mset.radius == D
    assert np.all((mset.q > 0) & (mset.q <= 1))
    assert mset.centers.dtype == np.float64 and mset.q.dtype == np.float64
    with pytest.raises(ValueError):
        mset.q[0] = 0.5  # read-only


def test_bounds(cloud):
    _, mset = cloud
    lo, hi = mset.bounds()
    np.testing.assert_allclose(lo, mset.centers.min(axis=0) - D)
    np.testing.assert_allclose(hi, mset.centers.max(axis=0) + D)
    elo, ehi = MetaballSet.empty(1.0).bounds()
    assert np.all(elo > ehi)


def test_density_matches_brute_force(cloud):
    _, mset = cloud
    rng = np.random.default_rng(3)
    lo, hi = mset.bounds()
    pts = np.concatenate(
        [
            rng.uniform(lo - 1, hi + 1, (3000, 3)),
            mset.centers[:50],  # on centers
            mset.centers[:50] + [D, 0, 0],  # exactly at distance D
            [[1e6, 0, 0], [-1e6, 5, 5]],  # far away
        ]
    )
    ref = brute_density(pts, mset.centers, mset.q, mset.radius)
    got = mset.density(pts)
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-14)
    assert ref.max() > 1  # overlapping metaballs were summed
    assert mset.density(pts[0]) == pytest.approx(ref[0], rel=1e-13)


@pytest.mark.parametrize("radius_cells", [0.4, 1.0, 2.0, 2.83])
def test_lattice_density_any_radius(radius_cells):
    rng = np.random.default_rng(12)
    cld = rng.random((6, 5, 4)) < 0.15
    mset = MetaballSet.from_lattice(cld, 0.8 * radius_cells, spacing=0.8, origin=(1.0, -1.0, 0.5))
    lo, hi = mset.bounds()
    pts = rng.uniform(lo - 2, hi + 2, (4000, 3))
    ref = brute_density(pts, mset.centers, mset.q, mset.radius)
    np.testing.assert_allclose(mset.density(pts), ref, rtol=1e-13, atol=1e-14)
    # the same set without its lattice takes the k-d tree path
    loose = MetaballSet(mset.centers, mset.q, mset.radius)
    np.testing.assert_allclose(loose.density(pts), ref, rtol=1e-13, atol=1e-14)


def test_density_without_lattice():
    rng = np.random.default_rng(4)
    centers = rng.uniform(-3, 3, (200, 3))
    q = rng.uniform(0.01, 1, 200)
    mset = MetaballSet(centers, q, 0.9)
    assert mset.lattice is None
    pts = rng.uniform(-4, 4, (2000, 3))
    np.testing.assert_allclose(mset.density(pts), brute_density(pts, centers, q, 0.9), rtol=1e-13, atol=1e-14)
    with pytest.raises(CavisError, match="lattice"):
        mset.density_grid(2)


def test_empty_set():
    mset = MetaballSet.empty(2.0)
    assert len(mset) == 0
    np.testing.assert_array_equal(mset.density(np.zeros((5, 3))), 0.0)
    from_zeros = MetaballSet.from_lattice(np.zeros((4, 3, 2), bool), 2.0)
    assert len(from_zeros) == 0
    values, origin, spacing = from_zeros.density_grid(2)
    assert values.shape == (2 * 3 + 1 + 8, 2 * 2 + 1 + 8, 2 * 1 + 1 + 8) and not values.any()


@pytest.mark.parametrize("s", [1, 2, 3])
def test_density_grid_matches_brute_force(cloud, s):
    _, mset = cloud
    values, origin, spacing = mset.density_grid(s)
    assert spacing == pytest.approx(0.6 / s)
    ijk = np.stack(np.meshgrid(*[np.arange(n) for n in values.shape], indexing="ij"), axis=-1).reshape(-1, 3)
    pts = origin + spacing * ijk
    np.testing.assert_allclose(values.ravel(), brute_density(pts, mset.centers, mset.q, D), rtol=1e-13, atol=1e-14)
    # covers the lattice grown by D; lattice points are grid points
    lat_lo = np.array(mset.lattice.origin)
    lat_hi = lat_lo + 0.6 * (np.array(mset.lattice.shape) - 1)
    assert np.all(origin <= lat_lo - D + 1e-12)
    assert np.all(origin + spacing * (np.array(values.shape) - 1) >= lat_hi + D - 1e-12)
    k = np.rint((lat_lo - origin) / spacing)
    np.testing.assert_allclose(origin + spacing * k, lat_lo, atol=1e-12)


def test_density_integrates_to_sum_q():
    rng = np.random.default_rng(8)
    cld = rng.random((4, 3, 3)) < 0.5
    mset = MetaballSet.from_lattice(cld, 1.7, spacing=0.5)
    values, _, spacing = mset.density_grid(12)
    integral = values.sum() * spacing**3
    assert integral == pytest.approx(mset.q.sum() * field_integral(1.7), rel=1e-6)
    assert mset.total_mass() == pytest.approx(integral, rel=1e-6)


def test_interpolate():
    rng = np.random.default_rng(9)
    a_cld = rng.random((8, 6, 4)) < 0.2
    b_cld = np.roll(a_cld, 2, axis=0)
    a = MetaballSet.from_lattice(a_cld, 1.5)
    b = MetaballSet.from_lattice(b_cld, 1.5)
    for w, end in ((0.0, a), (1.0, b)):
        mid = MetaballSet.interpolate(a, b, w)
        np.testing.assert_array_equal(mid.centers, end.centers)
        np.testing.assert_array_equal(mid.q, end.q)
    w = 0.3
    mid = MetaballSet.interpolate(a, b, w)
    qa = center_density(a_cld, 1.5)
    qb = center_density(b_cld, 1.5)
    expect = (1 - w) * qa + w * qb
    np.testing.assert_allclose(mid.q, expect[expect > 0], rtol=1e-15)
    np.testing.assert_array_equal(mid.centers, np.argwhere(expect > 0).astype(float))
    assert len(mid) >= max(len(a), len(b))
    # density is linear in q, so it interpolates too
    pts = rng.uniform(0, 7, (500, 3))
    np.testing.assert_allclose(mid.density(pts), (1 - w) * a.density(pts) + w * b.density(pts), rtol=1e-12, atol=1e-14)


def test_interpolate_refuses_mismatches():
    a = MetaballSet.from_lattice(np.ones((3, 3, 3), bool), 1.5)
    with pytest.raises(CavisError, match="w must"):
        MetaballSet.interpolate(a, a, 1.5)
    with pytest.raises(CavisError, match="w must"):
        MetaballSet.interpolate(a, a, np.nan)
    with pytest.raises(CavisError, match="same lattice"):
        MetaballSet.interpolate(a, MetaballSet.from_lattice(np.ones((3, 3, 3), bool), 1.5, spacing=2.0), 0.5)
    with pytest.raises(CavisError, match="radii"):
        MetaballSet.interpolate(a, MetaballSet.from_lattice(np.ones((3, 3, 3), bool), 1.2), 0.5)
    with pytest.raises(CavisError, match="same lattice"):
        MetaballSet.interpolate(a, MetaballSet.empty(1.5), 0.5)


def test_explicit_lattice_is_checked():
    lat = LatticeGeometry((4, 4, 4), 0.5, (0.0, 0.0, 0.0))
    mset = MetaballSet([[0.5, 1.0, 1.5]], [0.5], 1.0, lattice=lat)
    assert mset.lattice_index.tolist() == [1 * 16 + 2 * 4 + 3]
    with pytest.raises(CavisError, match="points of the given lattice"):
        MetaballSet([[0.3, 1.0, 1.5]], [0.5], 1.0, lattice=lat)
    with pytest.raises(CavisError, match="distinct"):
        MetaballSet([[0.5, 1.0, 1.5]] * 2, [0.5, 0.5], 1.0, lattice=lat)


@pytest.mark.parametrize(
    "centers, q, radius, match",
    [
        (np.zeros((2, 2)), [0.5, 0.5], 1.0, "centers"),
        (np.zeros((2, 3)), [0.5], 1.0, "q must have shape"),
        (np.zeros((1, 3)), [0.0], 1.0, r"q must lie in \(0, 1\]"),
        (np.zeros((1, 3)), [1.5], 1.0, r"q must lie"),
        (np.zeros((1, 3)), [np.nan], 1.0, r"q must lie"),
        ([[np.inf, 0, 0]], [0.5], 1.0, "finite"),
        (np.zeros((1, 3)), [0.5], -1.0, "radius"),
    ],
)
def test_constructor_validation(centers, q, radius, match):
    with pytest.raises(CavisError, match=match):
        MetaballSet(centers, q, radius)


def test_bad_queries(cloud):
    _, mset = cloud
    with pytest.raises(CavisError, match="points"):
        mset.density(np.zeros((4, 2)))
    with pytest.raises(CavisError, match="finite"):
        mset.density([[0.0, np.nan, 0.0]])
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(CavisError, match="samples_per_cell"):
            mset.density_grid(bad)
