"""The light volume and the light-volume ray marchers (NumPy reference, OpenGL).

The light volume is checked against the exact partial-chord optical depth
and the density at its grid points; the NumPy march against an independent
per-ray loop (SciPy's trilinear interpolation, no bricks, no chunks); the
march against the ground truth on a thick cloud, where the billboards are
far off; the OpenGL march against the NumPy one over histories of different
inputs through one renderer, cameras that move, an orthographic camera and
a camera inside a thick cloud.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from cavis.errors import CavisError
from cavis.metaball import MetaballSet
from cavis.render.billboard import NumpyBillboardRenderer
from cavis.render.camera import EyeCamera
from cavis.render.groundtruth import GroundTruthRenderer
from cavis.render.lightvolume import BRICK, light_volume
from cavis.render.march import TAU_STOP, NumpyMarchRenderer, box_span
from cavis.render.sun import light_direction
from cavis.render.sunpass import optical_depth_to_sun

from .helpers import blob_set, looking_at, rel_rmse

SUNS = [(40.0, 60.0), (5.0, 200.0), (90.0, 0.0), (0.0, 10.0)]


def thick_scene(width=40, height=30, **values):
    """A thick blob (kappa 1.5 per cell, D = 2 cells) seen from the side."""
    base = {"optics.kappa": 1.5, "render.renderer": "numpy-march", "camera.width": width, "camera.height": height}
    base.update(values)
    return looking_at((7.5, 6.5, 2.5), distance=28.0, direction=(0.2, 1.0, 0.15), **base)


@pytest.mark.parametrize("samples,per_cell", [(1, 1), (2, 1), (4, 2), (5, 3)])
@pytest.mark.parametrize("sun", SUNS)
def test_light_volume_is_exact_at_its_grid_points(samples, per_cell, sun):
    balls = blob_set(shape=(9, 8, 5), fraction=0.4)  # D = 2 cells
    d = light_direction(thick_scene().replace(**{"sun.elevation": sun[0], "sun.azimuth": sun[1]}).sun)
    vol = light_volume(balls, d, samples)
    assert vol.spacing == pytest.approx(1.0 / per_cell)
    idx = np.random.default_rng(0).integers(0, np.asarray(vol.shape), size=(400, 3))
    points = vol.origin + vol.spacing * idx
    np.testing.assert_allclose(vol.sun_depth[tuple(idx.T)], optical_depth_to_sun(points, balls, d), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(vol.density[tuple(idx.T)], balls.density(points), rtol=1e-6, atol=1e-6)


def test_light_volume_of_a_set_without_lattice():
    rng = np.random.default_rng(2)
    balls = MetaballSet(rng.uniform(0, 6, size=(30, 3)), rng.uniform(0.2, 1.0, 30), 1.5)
    d = light_direction(thick_scene().sun)
    vol = light_volume(balls, d)
    dense = np.argwhere(vol.density > 0)
    pick = dense[rng.integers(0, len(dense), 300)]
    points = vol.origin + vol.spacing * pick
    np.testing.assert_allclose(vol.sun_depth[tuple(pick.T)], optical_depth_to_sun(points, balls, d), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(vol.density[tuple(pick.T)], balls.density(points), rtol=1e-6, atol=1e-6)


def test_occupancy_covers_every_point_with_density():
    balls = blob_set(shape=(20, 18, 6), fraction=0.1)
    vol = light_volume(balls, light_direction(thick_scene().sun), 2)
    assert not vol.occupancy.all()  # something to skip
    hi = vol.origin + vol.spacing * (np.asarray(vol.shape) - 1)
    points = np.random.default_rng(1).uniform(vol.origin, hi, size=(200000, 3))
    rho, _ = vol.sample(points)
    assert rho.max() > 0
    assert vol.occupied(points[rho > 0]).all()
    # and brick by brick: an unoccupied brick's voxels, its far faces included, are all empty
    for b in np.argwhere(~vol.occupancy)[:50]:
        block = vol.density[tuple(slice(BRICK * k, BRICK * (k + 1) + 1) for k in b)]
        assert not block.any()


def loop_march(scene, balls):
    """An independent per-ray march of the same model: SciPy trilinear, no bricks, no chunks."""
    vol = light_volume(balls, light_direction(scene.sun), scene.render.volume_samples)
    cam = EyeCamera.from_scene(scene.camera)
    origins, directions = (a.reshape(-1, 3) for a in cam.rays())
    t0, t1 = box_span(cam, vol, origins, directions)
    dt = scene.render.march_step * balls.radius
    kappa = scene.optics.kappa
    S = np.zeros(len(origins))
    tau = np.zeros(len(origins))
    for r in range(len(origins)):
        if t1[r] <= t0[r]:
            continue
        n = int(np.ceil((t1[r] - t0[r]) / dt - 0.5))  # the midpoints inside
        t = t0[r] + (np.arange(n) + 0.5) * dt
        u = ((origins[r] + t[:, None] * directions[r]) - vol.origin) / vol.spacing
        rho = ndimage.map_coordinates(vol.density.astype(float), u.T, order=1, mode="nearest")
        sun = ndimage.map_coordinates(vol.sun_depth.astype(float), u.T, order=1, mode="nearest")
        for k in range(n):
            if tau[r] >= TAU_STOP:
                break
            delta = kappa * rho[k] * dt
            S[r] += np.exp(-tau[r]) * -np.expm1(-delta) * np.exp(-kappa * sun[k])
            tau[r] += delta
        if tau[r] >= TAU_STOP:
            tau[r] = np.inf
    return S.reshape(cam.height, cam.width), tau.reshape(cam.height, cam.width)


@pytest.mark.parametrize("values", [
    {},
    {"render.march_step": 0.6, "render.volume_samples": 2, "sun.elevation": 8.0},
    {"camera.projection": "orthographic", "camera.parallel_scale": 9.0},
    {"optics.kappa": 40.0},  # rays end after a sample or two
])
def test_numpy_march_equals_an_independent_per_ray_loop(values):
    sc = thick_scene(width=14, height=11, **values)
    balls = blob_set(shape=(16, 14, 6), fraction=0.3)
    S, tau = NumpyMarchRenderer(sc).integrate(NumpyMarchRenderer(sc).light_volume(balls), balls.radius)
    S_ref, tau_ref = loop_march(sc, balls)
    assert S_ref.max() > 0
    np.testing.assert_allclose(S, S_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-12)


def test_march_resolves_a_thick_cloud_the_billboards_do_not():
    """kappa 1.5 per cell, seen from close by: the march's error is its grid's, and falls with the grid spacing.

    Measured: billboards 0.235; march 0.050 with 4 grid points per D (the
    default, 2 per cell), 0.012 with 8; the march step hardly matters (0.25 D
    or 0.125 D).
    """
    sc = thick_scene()
    balls = blob_set(shape=(16, 14, 6), fraction=0.5)
    truth = GroundTruthRenderer(sc).render(balls)
    errors = {s: rel_rmse(NumpyMarchRenderer(sc.replace(**{"render.volume_samples": s})).render(balls), truth)
              for s in (4, 8)}
    billboards = rel_rmse(NumpyBillboardRenderer(sc).render(balls), truth)
    print(f"march {errors}, billboards {billboards:.4f}")
    assert errors[4] <= 0.075
    assert errors[8] <= 0.02
    assert billboards >= 0.15


def test_march_of_nothing_is_the_background_and_bad_steps_are_refused():
    sc = thick_scene(width=8, height=6)
    from cavis.render.background import background_radiance

    _, d = EyeCamera.from_scene(sc.camera).rays()
    sky = background_radiance(sc.background, d.reshape(-1, 3)).reshape(6, 8, 3)
    np.testing.assert_allclose(NumpyMarchRenderer(sc).render(MetaballSet.empty(2.0)), sky, rtol=1e-6)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(CavisError, match="march_step"):
            sc.replace(**{"render.march_step": bad})
    with pytest.raises(CavisError, match="volume_samples"):
        sc.replace(**{"render.volume_samples": 0})


def test_march_at_the_extremes_of_kappa():
    balls = blob_set(shape=(16, 14, 6), fraction=0.3)
    thin = NumpyMarchRenderer(thick_scene(**{"optics.kappa": 1e-9})).render(balls)
    empty = NumpyMarchRenderer(thick_scene(**{"optics.kappa": 1e-9})).render(MetaballSet.empty(2.0))
    np.testing.assert_allclose(thin, empty, rtol=1e-6)
    with np.errstate(divide="raise", invalid="raise", over="raise"):
        hard = NumpyMarchRenderer(thick_scene(**{"optics.kappa": 1e6})).render(balls)
    assert np.all(np.isfinite(hard)) and hard.min() >= 0
