"""The ground-truth ray marcher: closed form, convergence, agreement with the billboards in the thin limit."""

import numpy as np
import pytest
from scipy import integrate

from cavis.errors import CavisError
from cavis.metaball import MetaballSet, field, partial_chord_integral
from cavis.render.background import background_image
from cavis.render.billboard import NumpyBillboardRenderer
from cavis.render.camera import EyeCamera
from cavis.render.groundtruth import STEP_FRACTION, GroundTruthRenderer
from cavis.render.optics import scene_phase
from cavis.render.sun import light_direction, sun_irradiance

from .helpers import blob_set, looking_at, paper_set, rel_rmse, scene, single

CENTRE = (5.0, 20.0, 12.0)


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_single_metaball_center_pixel_closed_form(projection):
    kappa, q, radius = 0.9, 0.8, 2.0
    sc = looking_at(CENTRE, direction=(0.3, 1.0, -0.2),
                    **{"optics.kappa": kappa, "camera.projection": projection, "sun.intensity": 4.0})
    cam = EyeCamera.from_scene(sc.camera)
    d = light_direction(sc.sun)
    e = cam.forward  # the center pixel's ray runs through the center

    def integrand(lam):  # lam: signed distance from the center along the view ray
        w = lam * e
        t_sun = w @ d
        s_sun = np.linalg.norm(w - t_sun * d)
        t_view = np.exp(-kappa * q * partial_chord_integral(0.0, lam, radius))
        t_to_sun = np.exp(-kappa * q * partial_chord_integral(s_sun, t_sun, radius))
        return t_view * kappa * q * field(abs(lam), radius) * t_to_sun

    value, _ = integrate.quad(integrand, -radius, radius, points=[0.0], epsabs=0, epsrel=1e-12, limit=200)
    phase = scene_phase(sc.optics, d @ -e)
    bg = background_image(sc.background, cam)[12, 16]
    expected = bg * np.exp(-kappa * q * partial_chord_integral(0.0, radius, radius)) + value * phase * sun_irradiance(sc.sun)
    image = GroundTruthRenderer(sc, step=radius / 64).render(single(radius, q, CENTRE))
    np.testing.assert_allclose(image[12, 16], expected, rtol=1e-4)
    np.testing.assert_array_equal(image[0, 0], background_image(sc.background, cam)[0, 0].astype(np.float32))


def _scattered(image, sc):
    return image - background_image(sc.background, EyeCamera.from_scene(sc.camera))


@pytest.mark.parametrize("projection,phase", [("perspective", "isotropic"), ("orthographic", "henyey-greenstein")])
def test_thin_cloud_limit_all_renderers_agree(projection, phase):
    # far enough that a billboard's in-plane distance (s / cos beta for a ray at
    # angle beta off its axis) is within ~1e-4 of the ray's distance from the center
    balls = blob_set()
    sc = looking_at((8.0, 7.0, 3.0), distance=80.0, width=48, height=36,
                    **{"optics.kappa": 1e-5, "optics.phase": phase, "optics.g": 0.5, "camera.projection": projection,
                       "camera.parallel_scale": 10.0, "camera.fov": 22.5, "sun.intensity": 1e5})
    truth = _scattered(GroundTruthRenderer(sc, step=balls.radius / 32).render(balls), sc)
    assert truth.max() > 0.1
    for mode in ["paper", "slabs", "exact"]:
        bill = _scattered(NumpyBillboardRenderer(sc.replace(**{"render.sun_pass": mode})).render(balls), sc)
        assert rel_rmse(bill, truth) < 1e-3, mode


def test_image_brightens_toward_forward_scattering():
    sc = looking_at(CENTRE, direction=(0.0, 1.0, 0.0), **{"optics.g": 0.6, "sun.intensity": 5.0})
    balls = single(2.0, 1.0, CENTRE)
    toward_eye = {"sun.elevation": 10.0, "sun.azimuth": 90.0}  # sun behind the cloud: forward scattering
    behind_eye = {"sun.elevation": 10.0, "sun.azimuth": -90.0}
    for make in (GroundTruthRenderer, NumpyBillboardRenderer):
        forward = make(sc.replace(**toward_eye)).render(balls)
        backward = make(sc.replace(**behind_eye)).render(balls)
        assert np.all(forward >= backward)
        assert forward[12, 16].sum() > 2.0 * backward[12, 16].sum()


@pytest.mark.slow
def test_halving_the_step_changes_the_paper_scene_by_less_than_1e3():
    balls = paper_set()
    sc = scene(width=64, height=48, **{"render.renderer": "groundtruth"})
    step = STEP_FRACTION * balls.radius  # the default
    coarse = GroundTruthRenderer(sc).render(balls)
    fine = GroundTruthRenderer(sc, step=step / 2).render(balls)
    assert rel_rmse(coarse, fine) < 1e-3


def test_dense_cloud_and_empty_set_are_finite_and_non_negative():
    sc = looking_at((8.0, 7.0, 3.0), **{"optics.kappa": 1e3})
    image = GroundTruthRenderer(sc).render(blob_set())
    assert np.all(np.isfinite(image)) and image.min() >= 0
    assert np.any(np.all(image < 1e-6, axis=-1))  # opaque core, sky fully hidden
    empty = GroundTruthRenderer(sc).render(MetaballSet.empty(2.0))
    np.testing.assert_array_equal(empty, background_image(sc.background, EyeCamera.from_scene(sc.camera)).astype(np.float32))


def test_camera_inside_the_cloud_is_finite():
    balls = blob_set()
    sc = scene(**{"camera.position": (8.0, 7.0, 3.0), "camera.focal_point": (8.0, 20.0, 3.0)})
    for renderer in (GroundTruthRenderer(sc), NumpyBillboardRenderer(sc)):
        image = renderer.render(balls)
        assert np.all(np.isfinite(image)) and image.min() >= 0


def test_bad_step_is_rejected():
    with pytest.raises(CavisError, match="step"):
        GroundTruthRenderer(scene(), step=0.0)
