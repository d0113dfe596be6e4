"""Thick clouds in an ordinary PyVista scene: the light-volume march inside ``add_clouds``.

With ``render.renderer = "auto"`` (or ``"vtk-march"``) a thick cloud is
marched in the plotter: a screenshot of it alone is the PNG ``cavis render``
writes; other props render as without clouds where no cloud is; opaque
geometry inside or in front of the cloud ends the march (its depth); a moved
camera gives a fresh plotter's image and no new light volume; and one
long-lived actor through frames that switch between billboards and the
march matches fresh plotters.
"""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.metaball import MetaballSet
from cavis.render.auto import estimate

from .helpers import blob_set, cloud_layer
from .test_clouds_in_a_scene import H, W, _plotter, _shot

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]


@pytest.fixture(scope="module")
def thick():
    sc, balls = cloud_layer(W, H, fraction=0.45, **{"render.renderer": "auto", "optics.kappa": 1.5})
    assert estimate(sc, balls).renderer == "vtk-march"
    return sc, balls


def _eye_scene(sc, plotter):
    c = plotter.camera
    return sc.replace(**{"camera.position": tuple(c.position), "camera.focal_point": tuple(c.focal_point),
                         "camera.up": tuple(c.up), "camera.fov": c.view_angle})


@pytest.mark.parametrize("scattering", ["single", "multiple", "single+sky_light"])
def test_a_screenshot_of_thick_clouds_alone_is_the_png_cavis_render_writes(thick, tmp_path, scattering):
    import imageio.v3 as iio

    from cavis.render import add_clouds, make_renderer
    from cavis.render.image import write_png

    sc, balls = thick
    sc = sc.replace(**{"optics.scattering": scattering.split("+")[0], "optics.sky_light": "sky_light" in scattering})
    with make_renderer(sc) as renderer:
        write_png(tmp_path / "frame.png", renderer.render(balls), exposure=sc.render.exposure)
        assert renderer.last.renderer == "vtk-march"
    png = iio.imread(tmp_path / "frame.png").astype(int)
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, sc, sky=True)
        shot = _shot(plotter)[:, :, :3]
    finally:
        plotter.close()
    print("max difference", np.abs(shot - png).max(), "mean", np.abs(shot - png).mean())
    assert np.abs(shot - png).max() <= 3
    assert np.abs(shot - png).mean() < 0.2
    assert np.abs(png - png.mean(axis=(0, 1))).max() > 40  # clouds in the frame
    assert actor.sun_passes == 1


def test_props_and_depth_with_thick_clouds(thick):
    import pyvista as pv

    from cavis.render import add_clouds
    from cavis.render.march import NumpyMarchRenderer

    sc, balls = thick
    center = balls.centers.mean(axis=0)
    eye = np.asarray(sc.camera.position)
    shots = {}
    for clouds in (True, False):
        plotter = _plotter(sc)
        try:
            plotter.set_background("white", top="skyblue")
            plotter.add_mesh(pv.Plane(center=(center[0], center[1], -4.0), i_size=90, j_size=90), color="forestgreen")
            # a sphere in front of the cloud and one inside it
            plotter.add_mesh(pv.Sphere(radius=2.0, center=eye + 0.55 * (center - eye)), color=(1.0, 0.0, 0.0),
                             lighting=False)
            plotter.add_mesh(pv.Sphere(radius=3.0, center=center + (4.0, 0.0, 0.0)), color=(0.0, 0.0, 1.0),
                             lighting=False)
            if clouds:
                add_clouds(plotter, balls, sc)
            else:
                plotter.renderer.SetUseOIT(False)
            shots[clouds] = _shot(plotter)
            view = _eye_scene(sc, plotter)
        finally:
            plotter.close()
    r = NumpyMarchRenderer(view)
    _, tau = r.integrate(r.light_volume(balls), balls.radius)
    a, b = shots[True], shots[False]
    clear = tau == 0
    assert 0.1 < (~clear).mean() < 0.9
    np.testing.assert_array_equal(a[clear], b[clear])  # no cloud: untouched
    red = np.all(b[..., :3] == [255, 0, 0], axis=2)
    assert (red & ~clear).sum() > 10
    np.testing.assert_array_equal(a[red], b[red])  # in front: hides the cloud
    blue = np.all(b[..., :3] == [0, 0, 255], axis=2) & ~clear
    assert blue.sum() > 10
    # inside: veiled by the cloud in front of it
    assert np.all(np.abs(a[blue] - b[blue]).max(axis=1) > 2)
    cloudy = ~clear & ~red & ~blue
    assert (np.abs(a - b).max(axis=2)[cloudy] > 2).mean() > 0.5  # the clouds are drawn


def test_an_opaque_wall_through_the_cloud_ends_the_march_at_its_depth(thick):
    """A wall across the cloud: each pixel is the wall's color behind the march stopped at the wall."""
    import pyvista as pv

    from cavis.render import add_clouds
    from cavis.render.image import to_srgb8
    from cavis.render.march import NumpyMarchRenderer, compose, pixel_terms

    sc, balls = thick
    sc = sc.replace(**{"optics.kappa": 0.3, "render.renderer": "vtk-march"})  # the wall shows through
    center = balls.centers.mean(axis=0)
    eye = np.asarray(sc.camera.position)
    normal = (center - eye) / np.linalg.norm(center - eye)
    color = np.array([0.8, 0.3, 0.1])  # linear
    plotter = _plotter(sc)
    try:
        plotter.add_mesh(pv.Plane(center=center, direction=normal, i_size=200, j_size=200),
                         color=to_srgb8(color[None, None]).reshape(3) / 255.0, lighting=False)
        add_clouds(plotter, balls, sc)
        shot = _shot(plotter)[..., :3]
        view = _eye_scene(sc, plotter)
    finally:
        plotter.close()
    r = NumpyMarchRenderer(view)
    _, directions = r.camera.rays()
    limit = ((center - eye) @ normal) / (directions @ normal)  # the wall along each ray
    S, tau = r.integrate(r.light_volume(balls), balls.radius, limit=limit)
    assert 0.1 < (tau > 0).mean() < 0.9
    # the scene's own pixels are not exposed (add_clouds scales the clouds and its sky): the wall as radiance
    wall = np.broadcast_to(color / sc.render.exposure, (view.camera.height * view.camera.width, 3))
    expected = to_srgb8(compose(pixel_terms(view, r.camera, background=wall), r.camera, S, tau),
                        sc.render.exposure).astype(int)
    full = r.integrate(r.light_volume(balls), balls.radius)[1]
    assert (full > tau + 0.5).sum() > 0.3 * (tau > 0).sum()  # the wall cuts off a good part of the cloud
    print("max difference", np.abs(shot - expected).max(), "mean", np.abs(shot - expected).mean())
    # a sample that lies within rounding of the wall is in one and out of the other: a few pixels differ more
    assert (np.abs(shot - expected).max(axis=2) <= 1).mean() > 0.995
    assert np.abs(shot - expected).max() <= 8


@pytest.mark.parametrize("scattering", ["single", "multiple"])
def test_a_moved_camera_gives_a_fresh_plotters_image_and_no_new_volume(thick, scattering, monkeypatch):
    from cavis.render import add_clouds, multiple

    solves = []
    real = multiple.sun_fluence  # the solve, where the fluence field calls it
    monkeypatch.setattr(multiple, "sun_fluence", lambda *a: solves.append(1) or real(*a))
    sc, balls = thick
    sc = sc.replace(**{"optics.scattering": scattering})
    balls = MetaballSet(balls.centers, balls.q, balls.radius, lattice=balls.lattice)  # a set no other test cached
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, sc, sky=True)
        _shot(plotter)
        for move in (lambda c: setattr(c, "azimuth", c.azimuth + 35), lambda c: c.zoom(1.5),
                     lambda c: setattr(c, "elevation", c.elevation + 15)):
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
        assert actor.sun_passes == 1
        assert len(solves) == (1 if scattering == "multiple" else 0)  # the fresh plotters drew the same set
    finally:
        plotter.close()


def test_one_actor_through_frames_that_switch_model_matches_fresh_plotters(thick):
    from cavis.metaball import MetaballSet
    from cavis.render import add_clouds

    sc, balls = thick
    thin = MetaballSet(balls.centers, balls.q * 0.1, balls.radius)
    sets = [balls, thin, MetaballSet.empty(2.0), blob_set((24, 20, 6), fraction=0.3, seed=5, radius=2.0), balls]
    models = [estimate(sc, b).renderer for b in sets]
    assert "vtk" in models and "vtk-march" in models
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, sets[0], sc)
        history = []
        for b in sets:
            actor.update(b)
            history.append(_shot(plotter))
    finally:
        plotter.close()
    for i, b in enumerate(sets):
        fresh = _plotter(sc)
        try:
            add_clouds(fresh, b, sc)
            np.testing.assert_array_equal(history[i], _shot(fresh), err_msg=f"set {i} ({models[i]})")
        finally:
            fresh.close()


def test_enlarged_screenshots_and_integer_kappa_keep_thick_clouds_right(thick):
    """A scale-2 screenshot renders in tiles (shifted window centers): each tile marches its own rays."""
    from cavis.render import add_clouds

    sc, balls = thick
    sc = sc.replace(**{"optics.kappa": 2})  # an int from Python: still a float uniform
    plain = _plotter(sc)
    try:
        add_clouds(plain, balls, sc, sky=True)
        small = _shot(plain)
        plain.render()
        big = plain.screenshot(return_img=True, scale=2).astype(int)
    finally:
        plain.close()
    wide = _plotter(sc)
    try:
        wide.window_size = (2 * W, 2 * H)
        add_clouds(wide, balls, sc, sky=True)
        expected = _shot(wide)
    finally:
        wide.close()
    assert np.abs(small - small.mean(axis=(0, 1))).max() > 40  # clouds drawn
    assert big.shape == expected.shape
    assert np.abs(big - expected).max() <= 3 and np.abs(big - expected).mean() < 0.1


def test_one_actor_through_scenes_that_switch_scattering_matches_fresh_plotters(thick):
    """The light volume holds the multiple fields: a new scattering, kappa, phase function or sky builds it again."""
    from cavis.render import add_clouds

    sc, balls = thick
    multiple = sc.replace(**{"optics.scattering": "multiple", "render.exposure": 0.5})
    scenes = [sc, multiple, multiple.replace(**{"optics.kappa": 3.0}), multiple.replace(**{"optics.g": 0.8}),
              multiple.replace(**{"background.kind": "constant", "background.color": (0.3, 0.3, 0.3)}), sc,
              sc.replace(**{"optics.sky_light": True}),  # the sky's light scattered once: its field, and its sky
              sc.replace(**{"optics.sky_light": True, "background.kind": "constant", "background.color": (0.3, 0.3, 0.3)})]
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, scenes[0], sky=True)
        history = []
        for scene in scenes:
            actor.update(scene=scene)
            history.append(_shot(plotter))
    finally:
        plotter.close()
    assert np.abs(history[0] - history[1]).mean() > 5  # multiple scattering changes the picture
    assert np.abs(history[5] - history[6]).mean() > 1  # and so does the sky's light
    for i, scene in enumerate(scenes):
        fresh = _plotter(scene)
        try:
            add_clouds(fresh, balls, scene, sky=True)
            np.testing.assert_array_equal(history[i], _shot(fresh), err_msg=f"scene {i}")
        finally:
            fresh.close()
