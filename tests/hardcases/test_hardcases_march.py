"""The light-volume marcher on the nine hard cases (issue 16), and a camera inside a thick cloud.

The same small scenes as :mod:`tests.hardcases.test_hardcases`. Every case
checks: finite, non-negative images, no floating-point warnings, identical
images from two runs, the OpenGL march equal to the NumPy one to 1e-3 where
OpenGL is available, and an error against the ground truth within the bound
below (measured values with a margin of about 1.5x; ``pytest -s`` prints
them). Unlike the billboards, the march is meant to hold in every case.

==  ==========================================  ===============================================
#   case                                        bound or behavior tested
==  ==========================================  ===============================================
1   dense cloud, kappa * D = 1e3                the background hidden exactly in the core
                                                (rays stop there, opaque); below the ground truth's
                                                single-scattering maximum; rel. RMSE <= 0.15
2   empty lattice / full lattice                empty: the background exactly; full: <= 0.03
3   sun at the horizon / at the zenith          <= 0.02 each
4   g = 0.99, sun in view behind the cloud      <= 0.05 (the billboards: 0.25)
5   camera inside the cloud / very far away     inside: <= 0.05 (the billboards over-estimate
                                                ~3x); inside a thick cloud near its sunlit top:
                                                <= 0.14 at the defaults, <= 0.01 with 16 grid
                                                points per D and step D/16 (the error is the
                                                grid's and the step's against a mean free path
                                                of D/6); far: <= 0.01
6   8-bit buffer                                not applicable: the march's buffer is float32
7   one cell thick; D = 0.5, 2 and 6 cells      <= 0.05 each (the grid keeps 4 points per D)
8   T_ext >> run length; p exactly 0 and 1      p = 0: the background; p = 1: finite
9   NaN / inf in a scene                        the scene is refused before any renderer runs
                                                (:mod:`tests.hardcases.test_hardcases`)
==  ==========================================  ===============================================
"""

from __future__ import annotations

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import MetaballSet
from cavis.render.billboard import NumpyBillboardRenderer
from cavis.render.groundtruth import GroundTruthRenderer
from cavis.render.march import NumpyMarchRenderer
from cavis.render.optics import scene_phase
from cavis.render.sun import sun_irradiance

from .test_hardcases import SHAPE, blob, check, rel_rmse, scene, strict, truth

GL = bool(available_backends())


def march(sc, balls):
    """The NumPy march (twice, identical, checked) and, with OpenGL, the OpenGL one equal to it."""
    a = strict(lambda: NumpyMarchRenderer(sc).render(balls))
    b = strict(lambda: NumpyMarchRenderer(sc).render(balls))
    check(a)
    np.testing.assert_array_equal(a, b)
    if GL:
        from cavis.render.vtk_march import VTKMarchRenderer

        with VTKMarchRenderer(sc) as r:
            g = strict(r.render, balls)
        check(g)
        assert rel_rmse(g, a) <= 1e-3 if a.max() > 0 else np.array_equal(g, a)
    return a


def close_to_truth(sc, balls, bound):
    image, ref = march(sc, balls), truth(sc, balls)
    err = rel_rmse(image, ref)
    print(f"rel. RMSE {err:.4f} (bound {bound})")
    assert err <= bound
    return image, ref


# 1 ------------------------------------------------------------------------
def test_dense_cloud():
    balls = blob()
    images = {}
    for color in ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)):
        sc = scene(**{"optics.kappa": 500.0, "background.kind": "constant", "background.color": color})
        images[color] = march(sc, balls)
    sc = scene(**{"optics.kappa": 500.0})
    S, tau = NumpyMarchRenderer(sc).integrate(NumpyMarchRenderer(sc).light_volume(balls), balls.radius)
    core = np.isinf(tau)
    assert core.sum() > 50
    seen = images[(1.0,) * 3][core].astype(float) - images[(0.0,) * 3][core]
    assert np.all(seen == 0.0)
    ceiling = sc.optics.albedo * float(scene_phase(sc.optics, np.array([1.0]))[0]) * sun_irradiance(sc.sun).max()
    assert images[(0.0,) * 3].max() <= ceiling * (1 + 1e-6)
    close_to_truth(sc, balls, 0.15)


# 2 ------------------------------------------------------------------------
def test_empty_lattice_is_the_background():
    sc = scene()
    empty = MetaballSet.from_lattice(np.zeros(SHAPE, bool), 2.0)
    np.testing.assert_allclose(march(sc, empty), truth(sc, empty), rtol=1e-6, atol=0)


def test_full_lattice():
    close_to_truth(scene(**{"optics.kappa": 0.3}), MetaballSet.from_lattice(np.ones(SHAPE, bool), 2.0), 0.03)


# 3 ------------------------------------------------------------------------
@pytest.mark.parametrize("elevation", [0.0, 90.0])
def test_grazing_and_zenith_sun(elevation):
    close_to_truth(scene(**{"sun.elevation": elevation, "optics.kappa": 0.5}), blob(), 0.02)


# 4 ------------------------------------------------------------------------
def test_strong_forward_scattering_sun_behind_the_cloud():
    sc = scene(**{"optics.g": 0.99, "sun.elevation": 12.0, "sun.azimuth": 90.0, "optics.kappa": 0.5})
    image, _ = close_to_truth(sc, blob(), 0.05)
    assert image.max() > 1.0


# 5 ------------------------------------------------------------------------
def test_camera_inside_the_cloud():
    sc = scene(distance=0.0001, direction=(0.0, 1.0, 0.0),
               **{"camera.position": (5.5, 3.0, 1.5), "camera.focal_point": (5.5, 11.0, 1.5), "optics.kappa": 0.2})
    close_to_truth(sc, MetaballSet.from_lattice(np.ones(SHAPE, bool), 2.0), 0.05)


@pytest.mark.slow
def test_camera_inside_a_thick_cloud():
    """Near the sunlit top of a thick slab (a mean free path ~ D / 6): bounded, and converging with the grid.

    Measured: 0.091 at the defaults (4 grid points per D, step D/4), 0.006
    with 16 points per D and step D/16 (against a ground truth of step D/16);
    the billboards 0.89. Half the rays stop inside the cloud.
    """
    sc = scene(distance=0.0001, direction=(0.0, 1.0, 0.0),
               **{"camera.position": (5.5, 3.0, 4.0), "camera.focal_point": (5.5, 11.0, 4.0), "optics.kappa": 0.5})
    balls = MetaballSet.from_lattice(np.ones(SHAPE, bool), 2.0)
    image, ref = close_to_truth(sc, balls, 0.14)
    r = NumpyMarchRenderer(sc)
    _, tau = r.integrate(r.light_volume(balls), balls.radius)
    assert np.isinf(tau).mean() > 0.3
    fine = sc.replace(**{"render.volume_samples": 16, "render.march_step": 1.0 / 16})
    fine_truth = GroundTruthRenderer(sc, step=balls.radius / 16).render(balls)
    assert rel_rmse(march(fine, balls), fine_truth) <= 0.01
    assert rel_rmse(NumpyBillboardRenderer(sc).render(balls), ref) >= 0.5


def test_camera_very_far_away():
    sc = scene(distance=2e4)
    image, _ = close_to_truth(sc, blob(), 0.01)
    empty = NumpyMarchRenderer(sc).render(MetaballSet.empty(2.0))
    assert np.abs(image - empty).max() < 1e-2


# 7 ------------------------------------------------------------------------
@pytest.mark.parametrize("radius", [0.5, 2.0, 6.0])
def test_one_cell_thick_and_extreme_radii(radius):
    cld = np.zeros((12, 12, 1), bool)
    cld[2:10, 3:9, 0] = True
    balls = MetaballSet.from_lattice(cld, radius)
    sc = scene(**{"lattice.shape": (12, 12, 1), "optics.kappa": 1.0 / radius})
    close_to_truth(sc, balls, 0.05)


# 8 ------------------------------------------------------------------------
@pytest.mark.parametrize("p", [0.0, 1.0])
def test_long_lifetime_and_certain_probabilities(p):
    from cavis.automaton import CloudAutomaton

    sc = scene(**{"lattice.t_ext": 65535, "seeding.background": (p, p, 0.0)})
    ca = CloudAutomaton(scene=sc)
    ca.step(6)
    balls = MetaballSet.from_lattice(ca.state()["cld"], 2.0)
    image = march(sc, balls)
    if p == 0.0:
        np.testing.assert_allclose(image, NumpyMarchRenderer(sc).render(MetaballSet.empty(2.0)), rtol=0, atol=0)
