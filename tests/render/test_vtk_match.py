"""The VTK renderer reproduces the NumPy billboard renderer (images, sun light) and bounds its 8-bit mode."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from cavis.gl import available_backends
from cavis.render.billboard import NumpyBillboardRenderer
from cavis.render.camera import EyeCamera
from cavis.render.raster import screen_boxes
from cavis.render.sun import light_direction, sun_irradiance
from cavis.render.sunview import SunView

from .helpers import blob_set, looking_at

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]


@pytest.fixture(scope="module")
def balls():
    return blob_set((16, 14, 6), fraction=0.3, seed=3)


def _scene(balls, **values):
    center = tuple(balls.centers.mean(axis=0))
    base = {
        "camera.width": 64, "camera.height": 48, "camera.parallel_scale": 9.0,
        "optics.kappa": 0.7, "render.renderer": "vtk", "render.sun_resolution": 96,
        "sun.elevation": 35.0, "sun.azimuth": 70.0,
    }
    base.update(values)
    return looking_at(center, distance=32.0, direction=(0.3, 1.0, -0.25), **base)


def _vtk(scene):
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    return VTKBillboardRenderer(scene)


@pytest.mark.parametrize("levels", [None, 32])
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_image_equals_numpy(balls, projection, levels):
    sc = _scene(balls, **{"camera.projection": projection, "render.levels": levels, "render.sun_pass": "exact"})
    reference = NumpyBillboardRenderer(sc)
    light = reference.sun_light(balls)
    expected = reference.render(balls, light)
    with _vtk(sc) as renderer:
        image = renderer.render(balls, light)
    assert image.shape == expected.shape and image.dtype == np.float32
    assert np.abs(expected - sc.background.horizon).max() > 0.05  # the clouds are in view
    np.testing.assert_allclose(image, expected, atol=1e-3, rtol=0)


@pytest.mark.parametrize("levels", [None, 32])
@pytest.mark.parametrize("read", ["after", "before"])
def test_gpu_paper_sun_light_equals_numpy(balls, read, levels):
    sc = _scene(balls, **{"render.sun_pass": "paper", "render.sun_read": read, "render.levels": levels})
    expected = NumpyBillboardRenderer(sc).sun_light(balls)
    with _vtk(sc) as renderer:
        light = renderer.sun_light(balls)
        renders = renderer.gpu_sun_pass.renders
    assert expected.min() < 0.2 * expected.max()  # real shadows
    np.testing.assert_allclose(light, expected, atol=1e-4, rtol=0)
    assert renders < len(balls.q) / 20  # batched, not one render per metaball


@pytest.mark.parametrize("read", ["after", "before"])
def test_gpu_paper_sun_light_with_crowded_pixels(balls, read):
    """A high sun over a coarse buffer: many centers per pixel, so several renders (4 readers each)."""
    sc = _scene(balls, **{"render.sun_pass": "paper", "render.sun_read": read, "render.sun_resolution": 20,
                          "sun.elevation": 84.0})
    expected = NumpyBillboardRenderer(sc).sun_light(balls)
    with _vtk(sc) as renderer:
        light = renderer.sun_light(balls)
        renders = renderer.gpu_sun_pass.renders
    assert renders >= 2
    np.testing.assert_allclose(light, expected, atol=1e-4, rtol=0)


@pytest.mark.parametrize("levels", [None, 32])
def test_gpu_slabs_sun_light_equals_numpy(balls, levels):
    sc = _scene(balls, **{"render.sun_pass": "slabs", "render.slabs": 5, "render.levels": levels})
    expected = NumpyBillboardRenderer(sc).sun_light(balls)
    with _vtk(sc) as renderer:
        light = renderer.sun_light(balls)
        assert renderer.gpu_sun_pass.renders == 4  # the last slab is read by no one
    np.testing.assert_allclose(light, expected, atol=1e-4, rtol=0)


def test_end_to_end_render_equals_numpy_with_paper_sun_pass(balls):
    sc = _scene(balls, **{"render.sun_pass": "paper"})
    expected = NumpyBillboardRenderer(sc).render(balls)
    with _vtk(sc) as renderer:
        image = renderer.render(balls)
    np.testing.assert_allclose(image, expected, atol=1e-3, rtol=0)


def _blends_at_reads(sc, balls):
    """Billboards multiplied into each metaball's sun-view pixel up to its ("after") read."""
    frame = SunView.from_centers(light_direction(sc.sun), balls.centers, balls.radius, sc.render.sun_resolution)
    pa, pb = frame.pixel_center(*frame.pixel_of(balls.centers))
    a, b, t = frame.coords(balls.centers)
    pairs = cKDTree(np.c_[pa, pb]).sparse_distance_matrix(cKDTree(np.c_[a, b]), balls.radius * 1.001, p=np.inf,
                                                         output_type="ndarray")
    rank = np.argsort(np.argsort(t, kind="stable"), kind="stable")
    keep = rank[pairs["j"]] <= rank[pairs["i"]]
    return np.bincount(pairs["i"][keep], minlength=len(t))


def _blends_per_pixel(sc, balls):
    """An upper bound on the billboards covering each pixel, from their screen boxes."""
    cam = EyeCamera.from_scene(sc.camera)
    _, u, v = cam.billboard_frames(balls.centers)
    c0, c1, r0, r1 = screen_boxes(cam, balls.centers, u, v, balls.radius)
    count = np.zeros((cam.height + 1, cam.width + 1))
    ok = (c1 >= c0) & (r1 >= r0)
    for r_lo, r_hi, c_lo, c_hi in zip(r0[ok], r1[ok], c0[ok], c1[ok]):
        count[r_lo:r_hi + 1, c_lo:c_hi + 1] += 1
    return count[:-1, :-1]


def test_uint8_sun_light_within_bound(balls):
    from tests.render.oracles import uint8_bound

    sc = _scene(balls, **{"render.sun_pass": "paper"})
    sun = sun_irradiance(sc.sun)
    with _vtk(sc) as renderer:
        exact = renderer.sun_light(balls) / sun
    with _vtk(sc.replace(**{"render.framebuffer": "uint8"})) as renderer:
        coarse = renderer.sun_light(balls) / sun
    np.testing.assert_allclose(exact, exact[:, :1].repeat(3, axis=1))
    exact, coarse = exact[:, 0], coarse[:, 0]
    blends = _blends_at_reads(sc, balls)
    error = np.abs(coarse - exact)
    assert np.all(error <= uint8_bound(blends, "transmittance") + 1e-6)
    assert error.max() > 0.2 / 255  # the 8-bit buffer really is coarser
    assert np.allclose(coarse * 255, np.round(coarse * 255), atol=1e-4)  # multiples of 1/255


def test_uint8_image_within_bound(balls):
    from tests.render.oracles import uint8_bound

    sc = _scene(balls, **{"render.sun_pass": "exact", "sun.intensity": 0.5})
    light = NumpyBillboardRenderer(sc).sun_light(balls)
    with _vtk(sc) as renderer:
        exact = renderer.render(balls, light)
    with _vtk(sc.replace(**{"render.framebuffer": "uint8"})) as renderer:
        coarse = renderer.render(balls, light)
    assert exact.max() < 0.95  # no saturation in this scene
    blends = _blends_per_pixel(sc, balls)[:, :, None]
    background = np.max([sc.background.horizon, sc.background.zenith])
    bound = uint8_bound(blends, "radiance") + background * uint8_bound(blends, "transmittance")
    error = np.abs(coarse - exact)
    assert np.all(error <= bound + 1e-6)
    assert error.max() > 0.2 / 255
