"""The fast multiple scattering: its limits, its energy, and one model in every renderer."""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import MetaballSet
from cavis.render import make_renderer, multiple
from cavis.render.multiple import (OCTAVES, SIZE_RADIUS, coarsen, diffusion_share, meet_again, multiple_optics,
                                   multiple_weight, octave_series, optical_size, weight_factors)
from cavis.scene import Optics

from .helpers import blob_set, clear_set_caches, looking_at, rel_rmse

BLACK = {"background.kind": "constant", "background.color": (0.0, 0.0, 0.0)}
FAST = ("numpy-march", "numpy")


def _slab_scene(kappa, renderer, scattering="multiple", elevation=90.0):
    """Eye and sun over a wide filled lattice of isotropic, conservative scatterers (albedo 1)."""
    return looking_at((20.0, 20.0, 11.0), distance=30.0, direction=(0.0, 0.0, -1.0), **BLACK, **{
        "camera.width": 6, "camera.height": 6, "camera.projection": "orthographic", "camera.parallel_scale": 2.0,
        "sun.elevation": elevation, "sun.color": (1.0, 1.0, 1.0), "sun.intensity": 1.0,
        "optics.kappa": kappa, "optics.albedo": 1.0, "optics.phase": "isotropic",
        "render.renderer": renderer, "optics.scattering": scattering})


def _h_conservative(mu, nodes=64):
    """Chandrasekhar's H-function of conservative isotropic scattering, ``H = 1 + mu H / 2 int H / (mu + mu')``."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    x, w = (x + 1) / 2, w / 2
    h = np.ones(nodes)
    for _ in range(4000):
        h = 1.0 / (1.0 - x / 2 * (w[None, :] * h[None, :] / (x[:, None] + x[None, :])).sum(axis=1))
    np.testing.assert_allclose(np.sum(w * h), 2.0, rtol=2e-3)  # its zeroth moment is 2 for omega = 1
    return 1.0 / (1.0 - mu / 2 * np.sum(w * h / (mu + x)))


def octave_sum(depth, size, kappa):
    """O of cavis.render.multiple: the chance to meet the cloud again times the octave series."""
    return meet_again(size, kappa) * octave_series(kappa * np.maximum(depth, 0.0))


SLAB = MetaballSet.from_lattice(np.ones((40, 40, 12), bool), 2.0, 1.0, (0.0, 0.0, 0.0))


@pytest.mark.parametrize("renderer", FAST)
def test_nothing_is_brighter_than_a_conservative_half_space_allows(renderer):
    """Albedo 1: the radiance sent back up never passes the semi-infinite medium's, ``E H(1)^2 / (8 pi)``, nor falls far below it."""
    bound = _h_conservative(1.0) ** 2 / (8 * np.pi)
    assert bound == pytest.approx(2.9078**2 / (8 * np.pi), rel=2e-3)  # H(1) = 2.9078 (Chandrasekhar 1960)
    for kappa in (0.01, 0.1, 1.0, 10.0, 100.0):
        image = make_renderer(_slab_scene(kappa, renderer)).render(SLAB)
        single = make_renderer(_slab_scene(kappa, renderer, "single")).render(SLAB)
        assert np.all(image <= bound), (kappa, image.max(), bound)
        assert np.all(image >= single)  # more orders add light, never take it
        if kappa >= 1.0 and renderer == "numpy-march":  # and a deep slab sends back most of it (87 to 97 %)
            assert image.min() >= 0.8 * bound, (kappa, image.min() / bound)


def test_the_octaves_are_bounded_and_vanish_with_the_optical_size():
    tau = np.array([0.0, 0.1, 1.0, 10.0, 1e3])
    size = np.array([0.0, 1e-6, 1.0, 10.0, 1e3])
    w = octave_sum(tau[:, None], size[None, :], kappa=1.0)
    total = sum(OCTAVES.b**i for i in range(1, OCTAVES.n + 1))
    assert np.all(w >= 0) and np.all(w <= total)
    assert np.all(w[:, 0] == 0)  # no cloud around: no second scattering
    assert np.all(np.diff(w, axis=0) <= 0)  # deeper from the sun: less light
    assert np.all(np.diff(w, axis=1) >= 0)  # a larger cloud: more light scattered again
    np.testing.assert_allclose(w[:, 1] / w[:, 2], 1e-6 / -np.expm1(-1.0), rtol=1e-5)  # linear in a thin cloud


def test_the_diffusion_takes_over_where_the_cloud_is_thick_and_turns_isotropic_far_from_the_sun():
    """w grows with the optical size, v with the depth toward the sun (both in transport mean free paths)."""
    size = np.array([0.0, 1e-4, 0.1, 1.0, 10.0, 1e3])
    depth, fluence = size.copy(), np.full(6, 3.0)
    optics = Optics(kappa=1.0, g=0.5)
    share, isotropic_share = diffusion_share(size, optics), multiple.isotropic_share(depth, optics)
    for w in (share, isotropic_share):
        assert w[0] == 0 and np.all(np.diff(w) >= 0) and 0 < w[2] < w[3] < 1 and w[-1] == 1.0
    octave, forward, isotropic = weight_factors(size, fluence, optics, depth)
    np.testing.assert_allclose(forward + isotropic, share * 3.0)  # the diffusion's part, in two
    np.testing.assert_allclose(isotropic, share * isotropic_share * 3.0)
    weight = multiple_weight(depth, octave, forward, 1.0)
    np.testing.assert_allclose(weight, (1 - share) * octave_sum(depth, size, 1.0) + share * (1 - isotropic_share) * 3.0)
    assert weight[-1] == pytest.approx(0.0) and isotropic[-1] == pytest.approx(3.0)  # thick: diffused and isotropic
    # a thin layer deep below the sun (a wide slab's base): its diffused light has turned isotropic
    thin = np.full(6, 0.1)
    _, forward_thin, isotropic_thin = weight_factors(thin, fluence, optics, depth)
    np.testing.assert_allclose(isotropic_thin / (forward_thin + isotropic_thin), isotropic_share)
    assert isotropic_thin[-1] / (forward_thin[-1] + isotropic_thin[-1]) == pytest.approx(1.0)
    factors32 = weight_factors(size.astype(np.float32), fluence.astype(np.float32), optics, depth.astype(np.float32))
    weight32 = multiple_weight(depth.astype(np.float32), *factors32[:2], 1.0)
    assert weight32.dtype == np.float32 and factors32[2].dtype == np.float32  # the light volume's fields stay float32
    np.testing.assert_allclose(weight32, weight, rtol=1e-5, atol=1e-7)
    # forward scattering lengthens the transport mean free path: less of the diffusion at one size
    assert np.all(diffusion_share(size[1:-1], Optics(kappa=1.0, g=0.9)) < share[1:-1])
    isotropic_phase = diffusion_share(size, Optics(kappa=1.0, g=0.9, phase="isotropic"))
    np.testing.assert_allclose(isotropic_phase, diffusion_share(size, Optics(kappa=1.0, g=0.0)))


def test_the_multiple_part_turns_less_than_single_scattering_and_keeps_its_side():
    for g in (-0.5, 0.3, 0.9):
        m = multiple_optics(Optics(g=g)).g
        assert np.sign(m) == np.sign(g) and abs(m) < abs(g)


def test_coarsening_averages_blocks_and_repeats_an_odd_edge():
    field = np.arange(5 * 4 * 3, dtype=float).reshape(5, 4, 3)
    out = coarsen(field)
    assert out.shape == (3, 2, 2)
    assert out[0, 0, 0] == pytest.approx(field[:2, :2, :2].mean())
    padded = np.pad(field, [(0, 1), (0, 0), (0, 1)], mode="edge")
    assert out[2, 1, 1] == pytest.approx(padded[4:6, 2:4, 2:4].mean())


@pytest.mark.parametrize("renderer", FAST)
def test_optical_thickness_to_zero_gives_single_scattering(renderer):
    balls = blob_set()
    lo, hi = balls.bounds()
    center = tuple((np.asarray(lo) + np.asarray(hi)) / 2)
    excess = []
    for kappa in (1e-2, 1e-3, 1e-4, 1e-5):
        sc = looking_at(center, distance=40.0, direction=(0.3, 1.0, -0.2), **BLACK, **{
            "camera.width": 24, "camera.height": 18, "optics.kappa": kappa, "render.renderer": renderer})
        single = make_renderer(sc).render(balls).astype(np.float64)
        multiple = make_renderer(sc.replace(**{"optics.scattering": "multiple"})).render(balls).astype(np.float64)
        excess.append(multiple.sum() / single.sum() - 1)
    assert excess[0] > 0.05 and excess[2] < 0.02 * excess[0]  # a hundredth of kappa: a hundredth of the excess
    # the light scattered again grows as kappa^2 where single scattering grows as kappa: each tenth of kappa takes
    # a tenth of the excess, closer as kappa falls (from kappa 1e-2 the diffusion's share, 1 - exp(-BLEND t), is not
    # yet linear: 0.120, 0.102, 0.1002 measured)
    ratios = np.array(excess[1:]) / np.array(excess[:-1])
    assert np.all(np.diff(ratios) < 0) and ratios[0] < 0.15 and ratios[-1] == pytest.approx(0.1, rel=0.01)


def test_the_optical_size_is_the_blurred_density_times_its_width():
    density = np.zeros((41, 41, 41))
    density[20, 20, 20] = 1.0
    radius = 2.0 / SIZE_RADIUS  # a Gaussian of width 2 = 4 grid spacings, well inside the grid
    size = optical_size(density, 0.5, radius)
    assert size.sum() == pytest.approx(1.0 * 2.0, rel=1e-3)  # the blur keeps the mass; times the width
    assert size.argmax() == np.ravel_multi_index((20, 20, 20), size.shape)
    np.testing.assert_allclose(optical_size(np.full((9, 9, 9), 3.0), 1.0, 0.1)[4, 4, 4], 3.0 * SIZE_RADIUS * 0.1,
                               rtol=1e-4)


@pytest.mark.gl
@pytest.mark.skipif(not available_backends(), reason="no OpenGL library")
@pytest.mark.parametrize("pair", [("vtk-march", "numpy-march"), ("vtk", "numpy")])
def test_the_opengl_renderers_match_their_numpy_references(pair):
    balls = blob_set()
    lo, hi = balls.bounds()
    center = tuple((np.asarray(lo) + np.asarray(hi)) / 2)
    sc = looking_at(center, distance=40.0, direction=(0.3, 1.0, -0.2), **{
        "camera.width": 40, "camera.height": 30, "optics.scattering": "multiple"})
    images = []
    for name in pair:
        with make_renderer(sc.replace(**{"render.renderer": name})) as r:
            images.append(r.render(balls))
    single = make_renderer(sc.replace(**{"render.renderer": pair[1], "optics.scattering": "single"})).render(balls)
    assert rel_rmse(images[0], images[1]) < 1e-4
    assert rel_rmse(single, images[1]) > 0.05  # the multiple part is there to compare


def test_closer_to_every_order_than_single_scattering_is():
    mi = pytest.importorskip("mitsuba", reason="the reference needs the extra: pip install 'cavis[mitsuba]'")
    del mi
    balls = blob_set()
    lo, hi = balls.bounds()
    center = tuple((np.asarray(lo) + np.asarray(hi)) / 2)
    sc = looking_at(center, distance=40.0, direction=(0.3, 1.0, -0.2), **BLACK, **{
        "camera.width": 32, "camera.height": 24, "optics.kappa": 1.0, "optics.scattering": "multiple",
        "render.renderer": "mitsuba", "render.spp": 64})
    reference = make_renderer(sc).render(balls)
    multiple = make_renderer(sc.replace(**{"render.renderer": "numpy-march"})).render(balls)
    single = make_renderer(sc.replace(**{"render.renderer": "numpy-march", "optics.scattering": "single"})).render(balls)
    assert rel_rmse(multiple, reference) < 0.5 * rel_rmse(single, reference)


def test_the_column_depths_are_the_vertical_chords_of_the_density():
    """The trapezoid sums up and down the grid's columns against the exact partial chords (depth_grid)."""
    from cavis.render.lightvolume import density_grid, depth_grid
    from cavis.render.multiple import column_depths

    balls = blob_set()
    density, origin, spacing = density_grid(balls, 2)
    up, down = column_depths(density, spacing)
    for mine, direction in ((up, np.array([0.0, 0.0, -1.0])), (down, np.array([0.0, 0.0, 1.0]))):
        exact = depth_grid(balls, direction, 2, density, origin, spacing)
        inside = density > 0.1 * density.max()
        assert np.abs(mine - exact)[inside].max() < 0.03 * exact.max()
    # a column's depths up and down add to its whole chord
    np.testing.assert_allclose(up + down, np.broadcast_to(np.sum(density, axis=2, keepdims=True) * spacing, up.shape),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("radius, samples", [(2.0, 2), (2.0, 4), (1.0, 2), (3.0, 4)])
def test_the_grids_read_the_sun_pass_convolution_at_the_lattice_points(radius, samples, monkeypatch):
    """One convolution for the lattice's points per frame, and the depths still the exact partial chords."""
    from cavis.render import grid, sunpass
    from cavis.render.grid import density_grid, depth_grid

    for shape in ((1, 1, 1), (2, 2, 2), (9, 7, 5)):
        cells = np.zeros(shape, bool)
        cells[::2, ::2, :] = True
        cells[shape[0] // 2, shape[1] // 2, shape[2] // 2] = True
        balls = MetaballSet.from_lattice(cells, radius, 1.0, (0.0, 0.0, 0.0))
        direction = np.array([0.3, 0.5, -0.8]) / np.linalg.norm([0.3, 0.5, -0.8])
        sunpass.lattice_depth(balls, direction)  # the sun pass's, computed first
        calls = []
        real = grid.stencil_sum
        monkeypatch.setattr(grid, "stencil_sum", lambda *a: calls.append(1) or real(*a))
        density, origin, spacing = density_grid(balls, samples)
        tau = depth_grid(balls, direction, samples, density, origin, spacing)
        per_cell = grid.samples_per_cell(samples, radius, 1.0)
        assert len(calls) == per_cell**3 - 1  # every residue but the lattice points' own
        monkeypatch.setattr(grid, "stencil_sum", real)
        points = origin + spacing * np.stack(np.meshgrid(*map(np.arange, tau.shape), indexing="ij"), -1).reshape(-1, 3)
        exact = sunpass.optical_depth_to_sun(points, balls, direction).reshape(tau.shape)
        np.testing.assert_allclose(tau, exact, rtol=1e-9, atol=1e-9 * max(exact.max(), 1.0))


def test_one_set_under_another_sun_solves_the_diffusion_again():
    """The fluence is cached per set and sun: a new sun on the same set gives what a fresh set gives."""
    from cavis.render.multiple import fluence_field

    balls = blob_set()
    lo, hi = balls.bounds()
    sc = looking_at(tuple((np.asarray(lo) + np.asarray(hi)) / 2), distance=40.0, direction=(0.3, 1.0, -0.2),
                    **{"optics.scattering": "multiple"})
    first = fluence_field(balls, sc)[0]
    other = sc.replace(**{"sun.elevation": 20.0, "sun.azimuth": 200.0})
    second = fluence_field(balls, other)[0]
    fresh = fluence_field(MetaballSet(balls.centers, balls.q, balls.radius, lattice=balls.lattice), other)[0]
    np.testing.assert_array_equal(second, fresh)
    assert np.abs(second - first).max() > 0.05 * first.max()
    assert not first.flags.writeable  # shared between renderers: read-only


@pytest.mark.gl
@pytest.mark.skipif(not available_backends(), reason="no OpenGL library")
def test_one_march_renderer_through_different_sets_draws_each_as_a_fresh_one():
    """A history with multiple scattering: per-set fields, the second target and the textures never leak between frames."""
    from .helpers import single

    small = blob_set((12, 10, 5), fraction=0.08, seed=3)
    large = blob_set((12, 10, 5), fraction=0.45, seed=4)
    sets = [small, large, MetaballSet.empty(small.radius), MetaballSet.interpolate(small, large, 0.4),
            single(radius=small.radius, q=0.9, center=tuple(large.centers.mean(axis=0))), small]
    sc = looking_at(tuple(large.centers.mean(axis=0)), distance=24.0, direction=(0.3, 1.0, -0.25), **{
        "camera.width": 40, "camera.height": 30, "optics.scattering": "multiple", "render.renderer": "vtk-march"})
    with make_renderer(sc) as long_lived:
        history = [long_lived.render(balls).copy() for balls in sets]
    reference = make_renderer(sc.replace(**{"render.renderer": "numpy-march"}))
    for i, (balls, image) in enumerate(zip(sets, history)):
        clear_set_caches()
        with make_renderer(sc) as fresh:
            np.testing.assert_array_equal(image, fresh.render(balls), err_msg=f"set {i}")
        np.testing.assert_allclose(image, reference.render(balls), rtol=1e-4, atol=1e-5, err_msg=f"set {i}")
    assert all(np.abs(img - history[2]).max() > 0.01 for i, img in enumerate(history) if i != 2)  # clouds in view
