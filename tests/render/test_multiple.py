"""The fast multiple scattering: its limits, its energy, and one model in every renderer."""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import MetaballSet
from cavis.render import make_renderer
from cavis.render.multiple import OCTAVES, SIZE_RADIUS, multiple_weight, optical_size

from .helpers import blob_set, looking_at, rel_rmse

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


SLAB = MetaballSet.from_lattice(np.ones((40, 40, 12), bool), 2.0, 1.0, (0.0, 0.0, 0.0))


@pytest.mark.parametrize("renderer", FAST)
def test_nothing_is_brighter_than_a_conservative_half_space_allows(renderer):
    """Albedo 1: the radiance sent back up never passes the semi-infinite medium's, ``E H(1)^2 / (8 pi)``."""
    bound = _h_conservative(1.0) ** 2 / (8 * np.pi)
    assert bound == pytest.approx(2.9078**2 / (8 * np.pi), rel=2e-3)  # H(1) = 2.9078 (Chandrasekhar 1960)
    for kappa in (0.01, 0.1, 1.0, 10.0, 100.0):
        image = make_renderer(_slab_scene(kappa, renderer)).render(SLAB)
        single = make_renderer(_slab_scene(kappa, renderer, "single")).render(SLAB)
        assert np.all(image <= bound), (kappa, image.max(), bound)
        assert np.all(image >= single)  # more orders add light, never take it


def test_the_weight_is_bounded_and_vanishes_with_the_optical_size():
    tau = np.array([0.0, 0.1, 1.0, 10.0, 1e3])
    size = np.array([0.0, 1e-6, 1.0, 10.0, 1e3])
    w = multiple_weight(tau[:, None], size[None, :], kappa=1.0)
    total = sum(OCTAVES.b**i for i in range(1, OCTAVES.n + 1))
    assert np.all(w >= 0) and np.all(w <= total)
    assert np.all(w[:, 0] == 0)  # no cloud around: no second scattering
    assert np.all(np.diff(w, axis=0) <= 0)  # deeper from the sun: less light
    assert np.all(np.diff(w, axis=1) >= 0)  # a larger cloud: more light scattered again
    np.testing.assert_allclose(w[:, 1] / w[:, 2], 1e-6 / -np.expm1(-1.0), rtol=1e-5)  # linear in a thin cloud


@pytest.mark.parametrize("renderer", FAST)
def test_optical_thickness_to_zero_gives_single_scattering(renderer):
    balls = blob_set()
    lo, hi = balls.bounds()
    center = tuple((np.asarray(lo) + np.asarray(hi)) / 2)
    excess = []
    for kappa in (1e-2, 1e-3, 1e-4):
        sc = looking_at(center, distance=40.0, direction=(0.3, 1.0, -0.2), **BLACK, **{
            "camera.width": 24, "camera.height": 18, "optics.kappa": kappa, "render.renderer": renderer})
        single = make_renderer(sc).render(balls)
        multiple = make_renderer(sc.replace(**{"optics.scattering": "multiple"})).render(balls)
        excess.append(multiple.sum() / single.sum() - 1)
    assert excess[0] > 0.05 and excess[-1] < 0.02 * excess[0]  # a hundredth of kappa: a hundredth of the excess
    # the light scattered again grows as kappa^2 where single scattering grows as kappa
    assert excess[1] / excess[0] == pytest.approx(0.1, rel=0.05)
    assert excess[2] / excess[1] == pytest.approx(0.1, rel=0.05)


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
