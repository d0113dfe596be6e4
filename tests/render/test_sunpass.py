"""The three sun passes: exact optical depth, the sequential paper buffer, slabs."""

import numpy as np
import pytest

from cavis.metaball import MetaballSet, chord_integral
from cavis.render import sunpass
from cavis.render.sun import light_direction, sun_irradiance
from cavis.render.sunview import SunView
from cavis.render.texture import BillboardTextures

from .helpers import blob_set, scene


def _march_to_sun(metaballs, point, d):
    """Independent reference: Gauss-Legendre quadrature of density() along the ray to the sun.

    Between the points where the ray enters or leaves a sphere the density is
    a polynomial of degree 6 in the ray parameter, so 5 nodes per piece are exact.
    """
    oc = metaballs.centers - point
    b = oc @ -d
    disc = metaballs.radius**2 - (np.einsum("ij,ij->i", oc, oc) - b * b)
    hit = disc > 0
    breaks = np.concatenate([[0.0], b[hit] - np.sqrt(disc[hit]), b[hit] + np.sqrt(disc[hit])])
    breaks = np.unique(np.clip(breaks, 0.0, None))
    x, w = np.polynomial.legendre.leggauss(5)
    lo, hi = breaks[:-1], breaks[1:]
    lam = (0.5 * (hi - lo))[:, None] * x + (0.5 * (hi + lo))[:, None]
    rho = metaballs.density(point - lam.reshape(-1, 1) * d).reshape(lam.shape)
    return float(np.sum(0.5 * (hi - lo) * (rho @ w)))


@pytest.mark.parametrize("direction", [(0.3, -0.5, -0.8), (0.0, 0.0, -1.0), (-0.99, 0.1, -0.05)])
def test_exact_optical_depth_matches_a_quadrature_toward_the_sun(direction):
    d = np.asarray(direction) / np.linalg.norm(direction)
    rng = np.random.default_rng(4)
    balls = MetaballSet(rng.uniform(0, 8, size=(60, 3)), rng.uniform(0.05, 1, 60), 1.7)
    points = np.vstack([balls.centers[:10], rng.uniform(0, 8, size=(20, 3))])
    tau = sunpass.optical_depth_to_sun(points, balls, d)
    reference = np.array([_march_to_sun(balls, p, d) for p in points])
    assert reference.max() > 1.0
    np.testing.assert_allclose(tau, reference, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("direction", [(0.3, -0.5, -0.8), (0.0, 0.0, -1.0), (0.99, 0.1, -0.05)])
def test_lattice_stencil_equals_the_pair_search(direction):
    balls = blob_set()
    d = np.asarray(direction) / np.linalg.norm(direction)
    fast = sunpass.exact_transmittance(balls, d, 0.7)
    loose = MetaballSet(balls.centers, balls.q, balls.radius)  # no lattice: k-d tree pairs
    np.testing.assert_allclose(fast, sunpass.exact_transmittance(loose, d, 0.7), rtol=1e-12)
    ref = np.exp(-0.7 * np.array([_march_to_sun(balls, c, d) for c in balls.centers[::37]]))
    np.testing.assert_allclose(fast[::37], ref, rtol=1e-6)


def _sequential_buffer(balls, sc, key, strict):
    """Reference: draw each billboard into a real buffer, one at a time, and read pixels."""
    opts = sc.render
    d = light_direction(sc.sun)
    view = SunView.from_centers(d, balls.centers, balls.radius, opts.sun_resolution)
    tex = BillboardTextures(balls.radius, sc.optics.kappa, opts.levels, opts.texture_size)
    n = opts.sun_resolution
    pa, pb = view.pixel_center(np.arange(n)[None, :], np.arange(n)[:, None])  # buffer[j, i]
    pa, pb = np.broadcast_arrays(pa, pb)
    buffer = np.ones((n, n))
    a, b, _ = view.coords(balls.centers)
    pi, pj = view.pixel_of(balls.centers)
    out = np.zeros(len(balls))
    order = np.argsort(key, kind="stable")
    groups = [order[key[order] == k] for k in np.unique(key)] if strict else [[i] for i in order]
    for group in groups:
        if strict:  # read everyone in the group, then draw them all
            out[group] = buffer[pj[group], pi[group]]
        for i in group:
            x, y = pa - a[i], pb - b[i]
            inside = (np.abs(x) <= balls.radius) & (np.abs(y) <= balls.radius)
            _, log_a = tex.sample(np.full(inside.sum(), balls.q[i]), x[inside], y[inside])
            buffer[inside] *= np.exp(log_a)
            if not strict:
                out[i] = buffer[pj[i], pi[i]]
    return out


@pytest.mark.parametrize("levels", [None, 8])
def test_paper_pass_equals_a_sequential_buffer(levels):
    balls = blob_set(shape=(8, 7, 4), fraction=0.3)
    sc = scene(**{"render.sun_pass": "paper", "render.sun_resolution": 48, "render.levels": levels, "optics.kappa": 0.6})
    view = SunView.from_centers(light_direction(sc.sun), balls.centers, balls.radius, 48)
    rank = np.argsort(view.order(balls.centers))
    np.testing.assert_allclose(
        sunpass.sun_transmittance(balls, sc), _sequential_buffer(balls, sc, rank, strict=False), rtol=1e-10
    )
    before = sc.replace(**{"render.sun_read": "before"})
    t_after, t_before = sunpass.sun_transmittance(balls, sc), sunpass.sun_transmittance(balls, before)
    assert np.all(t_before >= t_after) and np.any(t_before > t_after)  # reading before skips the own billboard


def test_slabs_pass_equals_a_sequential_buffer():
    balls = blob_set(shape=(8, 7, 4), fraction=0.3)
    sc = scene(**{"render.sun_pass": "slabs", "render.slabs": 3, "render.sun_resolution": 40})
    view = SunView.from_centers(light_direction(sc.sun), balls.centers, balls.radius, 40)
    slab = sunpass.slab_index(view, balls.centers, 3)
    assert set(slab.tolist()) == {0, 1, 2}
    np.testing.assert_allclose(
        sunpass.sun_transmittance(balls, sc), _sequential_buffer(balls, sc, slab, strict=True), rtol=1e-10
    )


def test_three_passes_agree_without_overlap_along_the_sun():
    # a column of metaballs along the sun ray, spaced more than 2D apart: every
    # sun ray crosses whole metaballs, so only the self-shadowing conventions differ
    sc = scene(**{"sun.elevation": 50.0, "sun.azimuth": 20.0, "optics.kappa": 0.5, "render.sun_resolution": 513})
    d = light_direction(sc.sun)
    radius, q = 1.5, np.array([0.9, 0.4, 0.7, 1.0])
    centers = np.array([10.0, 10.0, 10.0]) + np.outer(np.arange(4) * 3.2, d)
    balls = MetaballSet(centers, q, radius)
    shadow = np.exp(-0.5 * np.concatenate([[0.0], np.cumsum(q * chord_integral(0.0, radius))[:-1]]))
    own = np.exp(-0.5 * q * chord_integral(0.0, radius))
    t = {
        (p, r): sunpass.sun_transmittance(balls, sc.replace(**{"render.sun_pass": p, "render.sun_read": r, "render.slabs": 4}))
        for p, r in [("paper", "after"), ("paper", "before"), ("slabs", "after"), ("exact", "after")]
    }
    np.testing.assert_allclose(t["exact", "after"], shadow, rtol=1e-12)  # self_shadow off (default)
    with_self = sunpass.sun_transmittance(balls, sc.replace(**{"render.sun_pass": "exact", "render.self_shadow": True}))
    np.testing.assert_allclose(with_self / np.sqrt(own), shadow, rtol=1e-12)
    np.testing.assert_allclose(t["paper", "before"], shadow, rtol=1e-4)
    np.testing.assert_allclose(t["slabs", "after"], shadow, rtol=1e-4)
    np.testing.assert_allclose(t["paper", "after"] / own, shadow, rtol=1e-4)


@pytest.mark.parametrize("mode", ["paper", "slabs", "exact"])
def test_sun_light_finite_for_dense_clouds_and_empty_sets(mode):
    balls = blob_set()
    sc = scene(**{"render.sun_pass": mode, "optics.kappa": 1e3, "render.levels": 32})
    light = sunpass.sun_light(balls, sc)
    assert light.shape == (len(balls), 3) and np.all(np.isfinite(light)) and np.all(light >= 0)
    assert light.min() == 0.0 and light.max() <= sun_irradiance(sc.sun).max()
    np.testing.assert_array_equal(light, sunpass.sun_light(balls, sc))  # deterministic
    assert sunpass.sun_light(MetaballSet.empty(2.0), sc).shape == (0, 3)


def test_zenith_sun_ties_are_stable():
    # many centers at equal sun depth: the paper pass must give the same E every time
    balls = blob_set(shape=(6, 6, 2), fraction=0.5)
    sc = scene(**{"render.sun_pass": "paper", "sun.elevation": 90.0})
    first = sunpass.sun_transmittance(balls, sc)
    np.testing.assert_array_equal(first, sunpass.sun_transmittance(balls, sc))
