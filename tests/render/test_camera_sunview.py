"""The shared geometry: pixel rays, projection, matrices, billboard frames, the sun view."""

import numpy as np
import pytest

from cavis.render.camera import EyeCamera
from cavis.render.sunview import SunView, sun_basis

from .helpers import scene


@pytest.fixture(params=["perspective", "orthographic"])
def camera(request):
    sc = scene(width=7, height=5, **{"camera.projection": request.param, "camera.parallel_scale": 3.0})
    return EyeCamera.from_scene(sc.camera)


def test_frame_is_orthonormal_and_right_handed(camera):
    f, r, u = camera.forward, camera.right, camera.up
    np.testing.assert_allclose(np.array([f, r, u]) @ np.array([f, r, u]).T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(np.cross(f, u), r, atol=1e-14)


def test_points_on_a_pixel_ray_project_to_that_pixel_center(camera):
    o, d = camera.rays()
    points = o + 17.0 * d
    col, row, depth = camera.project(points)
    np.testing.assert_allclose(col, np.broadcast_to(np.arange(7), (5, 7)), atol=1e-10)
    np.testing.assert_allclose(row, np.broadcast_to(np.arange(5)[:, None], (5, 7)), atol=1e-10)
    assert np.all(depth > 0)


def test_opengl_matrices_give_the_same_ndc(camera):
    o, d = camera.rays()
    p = np.concatenate([o + 9.0 * d, np.ones(o.shape[:2] + (1,))], axis=-1)
    clip = p @ (camera.projection_matrix(0.5, 100.0) @ camera.view_matrix()).T
    ndc = clip[..., :2] / clip[..., 3:]
    x, y = camera.pixel_ndc()
    np.testing.assert_allclose(ndc[..., 0], np.broadcast_to(x, (5, 7)), atol=1e-12)
    np.testing.assert_allclose(ndc[..., 1], np.broadcast_to(y[:, None], (5, 7)), atol=1e-12)
    assert y[0] > y[-1]  # row 0 at the top


def test_billboard_frames_face_the_eye(camera):
    rng = np.random.default_rng(3)
    centers = camera.position + camera.forward * 20 + rng.normal(size=(50, 3)) * 5
    n, u, v = camera.billboard_frames(centers)
    to_eye = camera.position - centers
    if camera.perspective:
        np.testing.assert_allclose(n, to_eye / np.linalg.norm(to_eye, axis=1, keepdims=True), atol=1e-14)
    for a, b in [(n, u), (n, v), (u, v)]:
        np.testing.assert_allclose(np.einsum("ij,ij->i", a, b), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.cross(u, v), n, atol=1e-14)
    # straight ahead: u = right, v = up
    n0, u0, v0 = camera.billboard_frames(camera.position + 10 * camera.forward)
    np.testing.assert_allclose(u0[0], camera.right, atol=1e-14)
    np.testing.assert_allclose(v0[0], camera.up, atol=1e-14)


def test_view_order_is_far_first_and_stable_on_ties(camera):
    centers = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0]], float) + camera.position + 5 * camera.forward
    centers[1] += 10 * camera.forward
    assert camera.view_order(centers).tolist() == [1, 0, 2]


@pytest.mark.parametrize("direction", [(0, 0, -1), (0.3, -0.2, -0.9), (1, 0, 0), (0, 0, 1)])
def test_sun_basis_and_buffer_cover_every_billboard(direction):
    d, right, up = sun_basis(direction)
    np.testing.assert_allclose(np.cross(right, up), -d, atol=1e-14)  # looking along d, right-handed screen
    rng = np.random.default_rng(0)
    centers = rng.normal(size=(40, 3)) * [5, 3, 1]
    view = SunView.from_centers(direction, centers, 1.5, 64)
    a, b, _ = view.coords(centers)
    assert np.all(a - 1.5 >= view.a0 - 1e-12) and np.all(a + 1.5 <= view.a0 + view.side + 1e-12)
    assert np.all(b - 1.5 >= view.b0 - 1e-12) and np.all(b + 1.5 <= view.b0 + view.side + 1e-12)
    i, j = view.pixel_of(centers)
    pa, pb = view.pixel_center(i, j)
    assert np.all(np.abs(pa - a) <= view.pixel / 2 + 1e-12) and np.all(np.abs(pb - b) <= view.pixel / 2 + 1e-12)


def test_sun_order_nearest_first_stable_at_the_zenith():
    centers = np.array([[0, 0, 1.0], [5, 0, 3.0], [1, 1, 1.0], [2, 0, 3.0]])
    view = SunView.from_centers((0, 0, -1), centers, 1.0, 16)
    assert view.order(centers).tolist() == [1, 3, 0, 2]


def test_empty_sun_view_is_usable():
    view = SunView.from_centers((0, 0, -1), np.zeros((0, 3)), 1.0, 8)
    assert view.side == pytest.approx(2.0)


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_in_view_keeps_every_sphere_a_pixel_ray_touches_and_culls_far_ones(projection):
    sc = scene(**{"camera.projection": projection, "camera.width": 40, "camera.height": 30,
                  "camera.position": (0.0, -30.0, 0.0), "camera.focal_point": (0.0, 0.0, 0.0),
                  "camera.parallel_scale": 8.0})
    cam = EyeCamera.from_scene(sc.camera)
    rng = np.random.default_rng(3)
    centers = rng.uniform([-40, -40, -30], [40, 40, 30], size=(400, 3))
    radius = 2.0
    origins, dirs = (a.reshape(-1, 3) for a in cam.rays())
    # independent reference: does any pixel-center ray pass within the radius, in front of the eye?
    rel = centers[:, None, :] - origins[None, :, :]
    along = np.einsum("npk,pk->np", rel, dirs)
    dist2 = np.einsum("npk,npk->np", rel, rel) - along**2
    touched = ((dist2 < radius**2) & (along > 0)).any(axis=1)
    keep = cam.in_view(centers, radius)
    assert np.all(keep[touched])  # conservative: nothing visible is culled
    assert (~keep).sum() > 100  # and it does cull
