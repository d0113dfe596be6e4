"""The VTK renderer offscreen: repeated renders, several renderers in one process, a dropped Python wrapper."""

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.gl import available_backends
from cavis.metaball import MetaballSet, chord_integral

from .helpers import blob_set, looking_at

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]


@pytest.fixture(scope="module")
def case():
    balls = blob_set((12, 10, 5), fraction=0.35, seed=5)
    sc = looking_at(tuple(balls.centers.mean(axis=0)), distance=26.0, direction=(0.2, 1.0, -0.2),
                    **{"camera.width": 48, "camera.height": 36, "render.renderer": "vtk", "render.sun_pass": "paper",
                       "render.sun_resolution": 64})
    return sc, balls


def test_render_twice_and_in_a_second_renderer_gives_the_same_image(case):
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    sc, balls = case
    with VTKBillboardRenderer(sc) as first:
        a = first.render(balls)
        b = first.render(balls)
        sky = first.render(MetaballSet.empty(balls.radius))
    with VTKBillboardRenderer(sc) as second:  # a new window after the first was finalized
        c = second.render(balls)
    cloud = np.abs(a - sky).max(axis=2) > 0.02
    assert cloud.mean() > 0.05 and not cloud.all()  # clouds and sky both in view
    assert sky.min() > 0.05  # the sky is not black
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)


def test_changing_metaballs_between_frames(case):
    """Fewer, then more billboards than before: buffers are reused and regrown correctly."""
    from cavis.render.billboard import NumpyBillboardRenderer
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    sc, balls = case
    few = MetaballSet(balls.centers[::7], balls.q[::7], balls.radius)
    reference = NumpyBillboardRenderer(sc)
    with VTKBillboardRenderer(sc) as renderer:
        for state in (balls, few, balls):
            np.testing.assert_allclose(renderer.render(state), reference.render(state), atol=1e-3)


def test_closed_renderer_refuses_and_close_is_idempotent(case):
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    sc, balls = case
    renderer = VTKBillboardRenderer(sc)
    renderer.close()
    renderer.close()
    with pytest.raises(CavisError, match="closed"):
        renderer.render(balls)


def test_make_renderer_builds_the_vtk_renderer(case):
    from cavis.render import make_renderer
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    renderer = make_renderer(case[0])
    try:
        assert isinstance(renderer, VTKBillboardRenderer)
    finally:
        renderer.close()


def test_actor_keeps_working_after_its_python_reference_is_dropped():
    """VTK re-creates the Python wrapper of an actor that lives on in a renderer; the shader must still get its values."""
    import gc

    from cavis.render._vtk.blending import CLEAR_COLORS
    from cavis.render._vtk.framebuffer import OffscreenTarget
    from cavis.render.vtk_billboard import BillboardActor

    target = OffscreenTarget(16, 16)
    try:
        actor = BillboardActor(radius=1.0, kappa=3.0)
        actor.set_billboards([[0.0, 0.0, 0.0]], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5], [[1.0, 2.0, 3.0]])
        actor.attach(target.renderer)
        del actor
        gc.collect()
        cam = target.renderer.GetActiveCamera()
        cam.ParallelProjectionOn()
        cam.SetPosition(0, 0, 10)
        cam.SetFocalPoint(0, 0, 0)
        cam.SetParallelScale(1.0)
        cam.SetClippingRange(1, 20)
        target.set_clear_color(CLEAR_COLORS["view"])
        target.render()
        pixel = target.read()[7, 7]  # center at (-1/16, 1/16)
    finally:
        target.close()
    R = 0.5 * chord_integral(np.hypot(1 / 16, 1 / 16), 1.0)
    np.testing.assert_allclose(pixel, [R, 2 * R, 3 * R, np.exp(-3.0 * R)], rtol=1e-5)
