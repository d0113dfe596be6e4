"""Blend arithmetic of the VTK billboard actor, read back from the float and 8-bit buffers."""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import chord_integral

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]

W, H, HALF_H = 64, 48, 2.0  # window and half its height in world units
PIXEL = 2 * HALF_H / H


@pytest.fixture(scope="module")
def targets():
    from cavis.render._vtk.framebuffer import OffscreenTarget

    made = {fb: OffscreenTarget(W, H, fb) for fb in ("float32", "uint8")}
    yield made
    for t in made.values():
        t.close()


def _ortho(target):
    """Look down -z at the x-y plane: pixel (r, c) center at world (x, y) of :func:`_pixel_xy`."""
    cam = target.renderer.GetActiveCamera()
    cam.UseExplicitProjectionTransformMatrixOff()
    cam.ParallelProjectionOn()
    cam.SetPosition(0, 0, 10)
    cam.SetFocalPoint(0, 0, 0)
    cam.SetViewUp(0, 1, 0)
    cam.SetParallelScale(HALF_H)
    cam.SetClippingRange(1, 20)


def _pixel_xy(r, c):
    return -HALF_H * W / H + (c + 0.5) * PIXEL, HALF_H - (r + 0.5) * PIXEL


def _draw(target, output, centers, q, light, kappa=0.9, radius=1.0):
    from cavis.render._vtk.actor import BillboardActor
    from cavis.render._vtk.blending import CLEAR_COLORS

    target.renderer.RemoveAllViewProps()
    actor = BillboardActor(radius=radius, kappa=kappa, output=output)
    actor.attach(target.renderer)
    n = len(centers)
    actor.set_billboards(centers, np.tile([1.0, 0, 0], (n, 1)), np.tile([0, 1.0, 0], (n, 1)), q, light)
    _ortho(target)
    target.set_clear_color(CLEAR_COLORS["view" if output == "view" else "sun"])
    target.render()
    return target.read().copy()


def _r_a(center, q, kappa, radius, r, c):
    x, y = _pixel_xy(r, c)
    R = q * chord_integral(np.hypot(x - center[0], y - center[1]), radius)
    return R, np.exp(-kappa * R)


# pixels: in both squares, only in the first, only in the second, in neither
PIXELS = [(24, 34), (26, 24), (20, 44), (2, 2)]
CENTRES = np.array([[0.0, 0.0, -1.0], [0.7, 0.3, 0.0]])
Q = np.array([0.6, 0.9])
LIGHT = np.array([[1.0, 0.5, 0.25], [0.2, 0.4, 0.8]])


@pytest.mark.parametrize("order", [(0, 1), (1, 0)])
def test_view_blend_is_buffer_times_a_plus_r_times_i_in_upload_order(targets, order):
    kappa = 0.9
    order = list(order)
    image = _draw(targets["float32"], "view", CENTRES[order], Q[order], LIGHT[order], kappa)
    for r, c in PIXELS:
        rgb, alpha = np.zeros(3), 1.0
        for k in order:  # drawn first = first blended, whatever the depth
            R, A = _r_a(CENTRES[k], Q[k], kappa, 1.0, r, c)
            rgb = rgb * A + R * LIGHT[k]
            alpha *= A
        np.testing.assert_allclose(image[r, c, :3], rgb, atol=2e-6)
        np.testing.assert_allclose(image[r, c, 3], alpha, atol=2e-6)
    # the two orders really differ where the billboards overlap
    assert not np.allclose(image[PIXELS[0]][:3], _draw(targets["float32"], "view", CENTRES[order[::-1]],
                                                       Q[order[::-1]], LIGHT[order[::-1]], kappa)[PIXELS[0]][:3])


def test_sun_blend_multiplies_transmittances(targets):
    kappa = 1.7
    image = _draw(targets["float32"], "sun", CENTRES, Q, None, kappa)
    for r, c in PIXELS:
        expect = np.prod([_r_a(CENTRES[k], Q[k], kappa, 1.0, r, c)[1] for k in range(2)])
        np.testing.assert_allclose(image[r, c], expect, rtol=5e-6)
    assert image[PIXELS[3]].tolist() == [1.0, 1.0, 1.0, 1.0]


def test_huge_kappa_is_not_discarded(targets):
    # A underflows to 0 in float32; VTK's template discards alpha <= 0, the floor keeps the blend
    image = _draw(targets["float32"], "view", CENTRES[:1], Q[:1], LIGHT[:1], kappa=500.0)
    r, c = 23, 31  # next to the center: kappa R ~ 300
    R, A = _r_a(CENTRES[0], Q[0], 500.0, 1.0, r, c)
    assert np.float32(A) == 0.0
    np.testing.assert_allclose(image[r, c, :3], R * LIGHT[0], rtol=1e-5)
    assert image[r, c, 3] < 1e-29


def test_uint8_floor_in_a_deep_stack(targets):
    """Stacked transmittance sticks at 1/255 in the 8-bit buffer, and keeps falling in float32."""
    r, c = 23, 31  # a pixel next to the shared center
    x, y = _pixel_xy(r, c)
    radius, q = 1.0, 1.0
    kappa = -np.log(0.6) / chord_integral(np.hypot(x, y), radius)  # A = 0.6 at that pixel
    reads = {}
    for fb, target in targets.items():
        reads[fb] = [
            _draw(target, "sun", np.zeros((k, 3)), np.full(k, q), None, kappa, radius)[r, c, 0]
            for k in (6, 12, 16)
        ]
    np.testing.assert_allclose(reads["float32"], 0.6 ** np.array([6, 12, 16]), rtol=1e-5)
    floor = 1.0 / 255.0
    assert reads["uint8"][0] > floor  # 0.6^6 = 0.047 is still above the floor
    np.testing.assert_allclose(reads["uint8"][1:], floor, rtol=1e-6)  # stuck: 0.6 * 1/255 rounds back up
    assert reads["float32"][2] < floor / 10
