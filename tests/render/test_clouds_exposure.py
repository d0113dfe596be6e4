"""``add_clouds`` with ``render.exposure = "auto"`` and ``render.tone_map = "filmic"``, as ``cavis render`` writes them.

The meter reads the clouds given to ``add_clouds`` (or to ``update`` with a
scene) from the scene's own camera, once: later ``update(metaballs)`` keep
it. The filmic curve applies to the sky and the clouds as in ``cavis
render``; a prop's pixels, already a picture, stay as drawn where no cloud is.
"""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.render.image import scene_exposure, to_srgb8

from .helpers import blob_set, cloud_layer
from .test_clouds_in_a_scene import H, W, _plotter, _shot

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]

@pytest.fixture(scope="module")
def clouds():
    sc, balls = cloud_layer(W, H)
    return sc.replace(**{"render.exposure": "auto", "render.tone_map": "filmic", "background.kind": "sky"}), balls


def _png(scene, balls):
    """What cavis render writes: the renderer's radiance, metered and tone-mapped."""
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    with VTKBillboardRenderer(scene) as renderer:
        image = renderer.render(balls)
    exposure = scene_exposure(scene, image)
    return to_srgb8(image, exposure, scene.render.tone_map).astype(int), exposure


def test_a_metered_filmic_screenshot_is_the_png_cavis_render_writes(clouds):
    from cavis.render import add_clouds

    sc, balls = clouds
    png, exposure = _png(sc, balls)
    assert exposure != pytest.approx(1.0, rel=0.05)  # metered: not the default
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, sc, sky=True)
        shot = _shot(plotter)[:, :, :3]
    finally:
        plotter.close()
    assert actor._hooks.exposure == pytest.approx(exposure, rel=1e-12)
    assert np.abs(shot - png).max() <= 2
    assert np.abs(png - png.mean(axis=(0, 1))).max() > 40  # clouds in the frame


def test_the_exposure_is_metered_once_and_kept_through_an_animation(clouds):
    from cavis.render import add_clouds

    sc, balls = clouds
    sets = [blob_set((24, 20, 6), fraction=f, seed=s, radius=2.0) for f, s in [(0.05, 1), (0.4, 2)]]
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, sc, sky=True)
        first = actor._hooks.exposure
        for later in sets:
            actor.update(later)
            _shot(plotter)[:, :, :3]
            assert actor._hooks.exposure == first  # an animation does not pump
        actor.update(sets[1], scene=sc.replace(**{"sun.elevation": 20.0}))  # a new scene: metered on its clouds
        assert actor._hooks.exposure == pytest.approx(_png(actor.scene, sets[1])[1], rel=1e-12)
        assert actor._hooks.exposure != first
    finally:
        plotter.close()


def test_props_stay_as_drawn_where_no_cloud_is_under_the_filmic_curve(clouds):
    import pyvista as pv

    from cavis.render import add_clouds

    sc, balls = clouds
    center = balls.centers.mean(axis=0)
    shots = []
    for with_clouds in (True, False):
        plotter = _plotter(sc)
        try:
            plotter.set_background("white", top="skyblue")
            plotter.add_mesh(pv.Plane(center=(center[0], center[1], balls.centers[:, 2].min() - 3), i_size=80,
                                      j_size=80), color="forestgreen")
            if with_clouds:
                add_clouds(plotter, balls, sc)
            else:
                plotter.renderer.SetUseOIT(False)
            shots.append(_shot(plotter)[:, :, :3])
        finally:
            plotter.close()
    a, b = shots
    changed = np.abs(a - b).max(axis=2) > 0
    assert 0.05 < changed.mean() < 0.9  # clouds drawn, and pixels without them
    ground = np.all(b == b[-1, W // 2], axis=2)  # the plane's color, seen at the bottom
    assert (ground & ~changed).sum() > 100  # ground outside the clouds: exactly as drawn
