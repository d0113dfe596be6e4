"""The clouds as one prop of an ordinary PyVista scene (``cavis.render.add_clouds``).

Other props render exactly as without the clouds wherever no cloud covers
them; opaque geometry hides clouds behind it and is veiled by clouds in
front; the billboards follow the plotter's camera (a moved camera gives the
image of a fresh plotter set up with that camera); the sun pass runs only
when the clouds or the sun change; and a screenshot of the clouds alone is
the PNG that ``cavis render`` writes.
"""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import MetaballSet

from .helpers import blob_set, cloud_layer

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]

W, H = 160, 120


@pytest.fixture(scope="module")
def clouds():
    return cloud_layer(W, H)


def _plotter(sc, camera=None):
    import pyvista as pv

    plotter = pv.Plotter(off_screen=True, window_size=(W, H))
    cam = sc.camera if camera is None else camera
    plotter.camera.position = tuple(cam.position)
    plotter.camera.focal_point = tuple(cam.focal_point)
    plotter.camera.up = tuple(cam.up)
    plotter.camera.view_angle = cam.fov
    return plotter


def _coverage(sc, balls, plotter):
    """Pixels some billboard is blended into, for the plotter's camera (the NumPy renderer's count)."""
    from cavis.render.billboard import NumpyBillboardRenderer

    c = plotter.camera
    view = sc.replace(**{"camera.position": tuple(c.position), "camera.focal_point": tuple(c.focal_point),
                         "camera.up": tuple(c.up), "camera.fov": c.view_angle, "render.renderer": "numpy"})
    count, transmittance = NumpyBillboardRenderer(view).stack(balls)
    return count > 0, transmittance


def _scene_props(plotter, sc, balls, *, after_clouds=False, clouds=None):
    """Ground, a sphere in front of the clouds, one behind, the lattice outline, text, a translucent cube."""
    import pyvista as pv

    from cavis.render import add_clouds

    lo, hi = balls.centers.min(axis=0), balls.centers.max(axis=0)
    eye, center = np.asarray(sc.camera.position), balls.centers.mean(axis=0)
    plotter.set_background("white", top="skyblue")
    plotter.add_mesh(pv.Plane(center=(center[0], center[1], lo[2] - 3.0), i_size=80, j_size=80),
                     color="forestgreen")
    plotter.add_mesh(pv.Sphere(radius=2.5, center=eye + 0.6 * (center - eye) + (2.0, 0.0, 1.0)),
                     color=(1.0, 0.0, 0.0), lighting=False)  # in front of the clouds
    plotter.add_mesh(pv.Sphere(radius=5.0, center=center + 0.5 * (center - eye) + (-3.0, 0.0, 8.0)),
                     color=(0.0, 0.0, 1.0), lighting=False)  # behind them
    plotter.add_mesh(pv.Box(bounds=(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])).outline(), color="black")
    actor = None
    if clouds:
        actor = add_clouds(plotter, balls, sc)
    else:  # what add_clouds sets, without clouds
        plotter.renderer.SetUseOIT(False)  # the window keeps its multisampling, as add_clouds leaves it
    plotter.add_mesh(pv.Cube(center=center + (-8.0, -6.0, 0.0), x_length=6, y_length=6, z_length=6),
                     color="yellow", opacity=0.5)  # another translucent prop, drawn after the clouds
    plotter.add_text("cavis", font_size=8)
    return actor


def _shot(plotter):
    plotter.reset_camera_clipping_range()
    plotter.render()
    return plotter.screenshot(return_img=True).astype(int)


def _with_scattering(scene, scattering):
    """The scene with ``optics.scattering``; multiple scattering at exposure 0.6, where its clouds do not clip."""
    if scattering == "single":
        return scene
    return scene.replace(**{"optics.scattering": scattering, "render.exposure": 0.6})


def test_other_props_render_as_without_clouds_where_no_cloud_covers_them(clouds):
    sc, balls = clouds
    with_clouds, without = _plotter(sc), _plotter(sc)
    try:
        _scene_props(with_clouds, sc, balls, clouds=True)
        _scene_props(without, sc, balls, clouds=False)
        a, b = _shot(with_clouds), _shot(without)
        covered, transmittance = _coverage(sc, balls, with_clouds)
    finally:
        with_clouds.close()
        without.close()
    assert 0.1 < covered.mean() < 0.8  # clouds and uncovered props both in view
    np.testing.assert_array_equal(a[~covered], b[~covered])  # ground, background, lines, cube, text
    diff = np.abs(a - b).max(axis=2)
    assert (diff[covered & (transmittance < 0.9)] > 2).mean() > 0.5  # the clouds are drawn
    red = np.all(b == [255, 0, 0], axis=2)
    blue = np.all(b == [0, 0, 255], axis=2)
    assert red.sum() > 20 and (red & covered).sum() > 10  # the near sphere stands in front of clouds
    np.testing.assert_array_equal(a[red], b[red])  # ... and hides them
    veiled = blue & covered & (transmittance < 0.5)
    assert veiled.sum() > 10  # the far sphere stands behind thick cloud
    assert (diff[veiled] > 30).all()  # ... which veils it


@pytest.mark.parametrize("scattering", ["single", "multiple"])
def test_a_moved_camera_gives_the_image_of_a_fresh_plotter_and_no_new_sun_pass(clouds, scattering, monkeypatch):
    from cavis.render import add_clouds
    from cavis.render._vtk import clouds as clouds_module

    skies = []
    real_sky = clouds_module._Hooks._sky
    monkeypatch.setattr(clouds_module._Hooks, "_sky", lambda self, *a: skies.append(1) or real_sky(self, *a))
    sc, balls = clouds
    sc = _with_scattering(sc, scattering)
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, sc, sky=True)
        _shot(plotter)
        moves = [lambda c: setattr(c, "azimuth", c.azimuth + 30),
                 lambda c: c.zoom(1.6),
                 lambda c: setattr(c, "position", tuple(np.asarray(c.position) + (10.0, -5.0, 8.0))),
                 lambda c: setattr(c, "elevation", c.elevation - 10)]
        for move in moves:
            move(plotter.camera)
            moved = _shot(plotter)
            fresh = _plotter(sc)
            try:
                for attr in ("position", "focal_point", "up", "view_angle"):
                    setattr(fresh.camera, attr, getattr(plotter.camera, attr))
                add_clouds(fresh, balls, sc, sky=True)
                expected = _shot(fresh)
            finally:
                fresh.close()
            assert np.abs(moved - expected).max() <= 2
            assert np.abs(moved - expected).mean() < 0.05
        assert actor.sun_passes == 1  # the camera moved four times
        drawn = len(skies)
        other = blob_set((24, 20, 6), fraction=0.2, seed=12, radius=2.0)
        actor.update(other)
        _shot(plotter)
        assert len(skies) == drawn  # new clouds under the same camera: the sky is kept
        plotter.camera.azimuth += 10
        _shot(plotter)
        assert actor.sun_passes == 2
        actor.update(scene=sc.replace(**{"sun.elevation": sc.sun.elevation - 20.0}))
        low_sun = _shot(plotter)
        assert actor.sun_passes == 3
        actor.update(scene=sc)
        assert np.abs(_shot(plotter) - low_sun).max() > 10  # the sun change shows
    finally:
        plotter.close()


def test_a_screenshot_of_clouds_alone_is_the_png_cavis_render_writes(clouds, tmp_path):
    import imageio.v3 as iio

    from cavis.render import add_clouds
    from cavis.render.image import write_png
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    sc, balls = clouds
    multiple = sc.replace(**{"optics.scattering": "multiple", "render.exposure": 0.6})
    for name, scene, sky in [("gradient sky", sc.replace(**{"render.exposure": 1.6}), True),
                             ("plotter background", sc.replace(**{"background.kind": "constant",
                                                                  "background.color": (0.1, 0.2, 0.4)}), False),
                             ("multiple scattering", multiple, True),
                             ("the sky's light", sc.replace(**{"optics.sky_light": True, "render.exposure": 1.2}), True)]:
        with VTKBillboardRenderer(scene) as renderer:
            write_png(tmp_path / "frame.png", renderer.render(balls), exposure=scene.render.exposure)
        png = iio.imread(tmp_path / "frame.png").astype(int)
        plotter = _plotter(scene)
        try:
            if not sky:
                from cavis.render.image import to_srgb8

                plotter.set_background(to_srgb8(np.array([[scene.background.color]]), scene.render.exposure).reshape(3) / 255.0)
            add_clouds(plotter, balls, scene, sky=sky)
            shot = _shot(plotter)[:, :, :3]
        finally:
            plotter.close()
        assert np.abs(shot - png).max() <= 2, name
        assert np.abs(png - png.mean(axis=(0, 1))).max() > 40, name  # clouds in the frame


@pytest.mark.parametrize("scattering", ["single", "multiple"])
def test_one_long_lived_actor_through_an_animation_matches_fresh_plotters(clouds, scattering):
    from cavis.render import add_clouds

    sc, _ = clouds
    sc = _with_scattering(sc, scattering)
    sets = [blob_set((24, 20, 6), fraction=f, seed=s, radius=2.0) for f, s in [(0.05, 1), (0.4, 2), (0.2, 3)]]
    sets.insert(2, MetaballSet.interpolate(sets[1], sets[2], 0.5))
    sets.append(MetaballSet.empty(2.0))
    sets.append(sets[1])
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, sets[0], sc, name="clouds")
        history = []
        for balls in sets:
            actor.update(balls)
            history.append(_shot(plotter))
    finally:
        plotter.close()
    for i, balls in enumerate(sets):
        fresh = _plotter(sc)
        try:
            add_clouds(fresh, balls, sc)
            np.testing.assert_array_equal(history[i], _shot(fresh), err_msg=f"set {i}")
        finally:
            fresh.close()


def test_plotters_made_after_one_with_clouds_render_normally(clouds):
    import pyvista as pv

    from cavis.render import add_clouds

    sc, balls = clouds

    def sphere_image():
        p = pv.Plotter(off_screen=True, window_size=(W, H))
        try:
            p.add_mesh(pv.Sphere(), color="red")
            return p.screenshot(return_img=True).astype(int)
        finally:
            p.close()

    before = sphere_image()
    plotter = _plotter(sc)
    add_clouds(plotter, balls, sc, sky=True)
    first = _shot(plotter)
    plotter.close()
    np.testing.assert_array_equal(sphere_image(), before)
    again = _plotter(sc)
    try:
        add_clouds(again, balls, sc, sky=True)
        np.testing.assert_array_equal(_shot(again), first)
    finally:
        again.close()


def test_add_clouds_refuses_what_is_not_a_scene(clouds):
    from cavis.errors import CavisError
    from cavis.render import add_clouds

    sc, balls = clouds
    with pytest.raises(CavisError, match="add_clouds needs"):
        add_clouds(object(), balls, sc)


@pytest.mark.parametrize("sun_pass, framebuffer", [("paper", "float32"), ("slabs", "float32"),
                                                   ("exact", "uint8"), ("paper", "uint8")])
def test_every_sun_pass_and_buffer_match_the_renderer_inside_a_plotter(clouds, sun_pass, framebuffer):
    """The GPU sun passes render in a window of their own in the middle of the plotter's render."""
    from cavis.render import add_clouds
    from cavis.render.image import to_srgb8
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    sc, balls = clouds
    sc = sc.replace(**{"render.sun_pass": sun_pass, "render.framebuffer": framebuffer, "render.sun_resolution": 64})
    with VTKBillboardRenderer(sc) as renderer:
        frame = to_srgb8(renderer.render(balls), sc.render.exposure).astype(int)
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, sc, sky=True)
        first = _shot(plotter)[..., :3]
        plotter.camera.azimuth += 5
        _shot(plotter)
        plotter.camera.azimuth -= 5
        again = _shot(plotter)[..., :3]
        actor.close()
    finally:
        plotter.close()
    assert np.abs(first - frame).max() <= 2 and np.abs(again - frame).max() <= 2
    assert np.abs(frame - frame.mean(axis=(0, 1))).max() > 40  # clouds in the frame


def test_clouds_added_to_a_plotter_that_already_rendered_with_multisampling(clouds):
    """PyVista's default theme multisamples; add_clouds keeps it, even after a first render (issue 27)."""
    from cavis.render import add_clouds

    sc, balls = clouds
    used, fresh = _plotter(sc), _plotter(sc)
    try:
        used.screenshot(return_img=True)
        samples = used.ren_win.GetMultiSamples()  # the default theme's, as many as the GL gives (4 on llvmpipe)
        assert samples > 0
        add_clouds(used, balls, sc, sky=True)
        add_clouds(fresh, balls, sc, sky=True)
        np.testing.assert_array_equal(_shot(used), _shot(fresh))
        assert used.ren_win.GetMultiSamples() == samples
    finally:
        used.close()
        fresh.close()


def test_supersampling_and_enlarged_screenshots_keep_the_clouds_right(clouds):
    """SSAA renders into a buffer larger than the window; an enlarged screenshot renders in tiles."""
    from cavis.render import add_clouds

    sc, balls = clouds
    plain, ssaa = _plotter(sc), _plotter(sc)
    try:
        add_clouds(plain, balls, sc, sky=True)
        add_clouds(ssaa, balls, sc, sky=True)
        ssaa.enable_anti_aliasing("ssaa")
        a, b = _shot(plain), _shot(ssaa)
        assert np.abs(a - b).mean() < 1.0 and (np.abs(a - b).max(axis=2) > 2).mean() < 0.05  # edges smoothed only
        plain.render()
        big = plain.screenshot(return_img=True, scale=2).astype(int)
    finally:
        plain.close()
        ssaa.close()
    wide = _plotter(sc)
    try:
        wide.window_size = (2 * W, 2 * H)
        add_clouds(wide, balls, sc, sky=True)
        expected = _shot(wide)
    finally:
        wide.close()
    assert big.shape == expected.shape and np.abs(big - expected).max() <= 2


def test_turning_on_what_the_clouds_cannot_draw_with_is_undone_with_a_warning(clouds):
    from cavis.render import add_clouds

    sc, balls = clouds
    plotter, fresh = _plotter(sc), _plotter(sc)
    try:
        add_clouds(plotter, balls, sc, sky=True)
        add_clouds(fresh, balls, sc, sky=True)
        expected = _shot(fresh)
        _shot(plotter)
        plotter.enable_anti_aliasing("msaa")
        plotter.enable_depth_peeling()
        with pytest.warns(RuntimeWarning, match="switched off depth peeling,") as record:
            shot = _shot(plotter)
        assert "multisampling" not in str(record[0].message)  # kept (issue 27)
        np.testing.assert_array_equal(shot, expected)
    finally:
        plotter.close()
        fresh.close()


def test_closed_clouds_draw_nothing_refuse_updates_and_a_closed_plotter_releases_the_sun_window(clouds):
    import gc

    from cavis.errors import CavisError
    from cavis.render import add_clouds

    sc, balls = clouds
    paper = sc.replace(**{"render.sun_pass": "paper", "render.sun_resolution": 64})
    plotter, empty = _plotter(paper), _plotter(paper)
    try:
        actor = add_clouds(plotter, balls, paper, sky=False)
        with_clouds = _shot(plotter)
        actor.close()
        assert np.abs(_shot(plotter) - _shot(empty)).max() == 0 and np.abs(with_clouds - _shot(empty)).max() > 30
        with pytest.raises(CavisError, match="closed"):
            actor.update(balls)
    finally:
        plotter.close()
        empty.close()
    plotter = _plotter(paper)
    actor = add_clouds(plotter, balls, paper)
    _shot(plotter)
    resources = actor._hooks.res
    assert resources.model.sun is not None  # the GPU sun pass's own window
    plotter.close()  # no actor.close(): what ordinary PyVista code does
    del actor, plotter
    gc.collect()
    assert resources.model.sun is None and resources.buffers is None


def _sky_png(sc, tmp_path):
    """The sky alone as the PNG `cavis render` writes of a frame without metaballs."""
    import imageio.v3 as iio

    from cavis.render.image import write_png
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    with VTKBillboardRenderer(sc) as renderer:
        write_png(tmp_path / "sky.png", renderer.render(MetaballSet.empty(2.0)), exposure=sc.render.exposure)
    return iio.imread(tmp_path / "sky.png").astype(int)


def test_empty_clouds_with_the_sky_still_draw_the_sky(clouds, tmp_path):
    """No metaball, sky=True: the screenshot is the sky `cavis render` writes (VTK 9.5 once drew nothing)."""
    from cavis.render import add_clouds

    sc, _ = clouds
    empty = MetaballSet.empty(2.0)
    png = _sky_png(sc, tmp_path)
    plotter = _plotter(sc)
    try:
        plotter.set_background("black")
        add_clouds(plotter, empty, sc, sky=True)
        shot = _shot(plotter)[:, :, :3]
    finally:
        plotter.close()
    assert png.mean() > 100  # a sky, not black
    assert np.abs(shot - png).max() <= 2


def test_empty_clouds_draw_the_sky_under_a_camera_far_from_the_origin(clouds, tmp_path):
    """The sky alone is culled by no frustum and stays out of the bounds reset_camera uses."""
    import pyvista as pv

    from cavis.render import add_clouds

    sc, _ = clouds
    shift = np.array([500.0, 500.0, 0.0])
    far = sc.replace(**{"camera.position": tuple(np.asarray(sc.camera.position) + shift),
                        "camera.focal_point": tuple(np.asarray(sc.camera.focal_point) + shift)})
    empty = MetaballSet.empty(2.0)
    png = _sky_png(far, tmp_path)
    plotter = _plotter(far)
    try:
        plotter.set_background("black")
        actor = add_clouds(plotter, empty, far, sky=True)
        plotter.renderer.ResetCameraClippingRange()
        shot = _shot(plotter)[:, :, :3]
        sphere = pv.Sphere(center=tuple(np.asarray(far.camera.focal_point)), radius=3.0)
        plotter.add_mesh(sphere, reset_camera=False)
        assert np.allclose(plotter.renderer.ComputeVisiblePropBounds(), sphere.bounds)
        actor.update(MetaballSet(np.asarray([far.camera.focal_point]), np.ones(1), 2.0))
        assert np.allclose(plotter.renderer.ComputeVisiblePropBounds(), sphere.bounds)  # the ball is inside
    finally:
        plotter.close()
    assert png.mean() > 100  # a sky, not black
    assert np.abs(shot - png).max() <= 2
