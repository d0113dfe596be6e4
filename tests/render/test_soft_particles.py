"""Soft particles and multisampling of ``add_clouds`` (issue 27).

A mesh that cuts the billboards used to cut each billboard plane with the
depth test: every plane crossing the mesh left a jump in the image, drawn as
contour rings and fan-shaped streaks along the line where the mesh meets the
clouds. The billboards now fade by the scene's depth over the chord of their
metaball (:data:`cavis.render._vtk.shaders.SOFT_DEC`); the light-volume
march, which ends each ray exactly at the mesh's depth, is the reference.
Billboards no mesh cuts are drawn exactly as before, and a window's
multisampling is kept (the multisampled scene is resolved before the clouds
read it) instead of switched off.
"""

import warnings

import numpy as np
import pytest

from cavis.gl import available_backends

from .helpers import cloud_layer

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]

W, H = 320, 240
#: the sloped plane through the cloud layer: it rises across the view
NORMAL = np.array([-0.35, 0.0, 1.0])
GREEN = (0.3, 0.5, 0.3)


@pytest.fixture(scope="module")
def layer():
    sc, balls = cloud_layer(W, H, distance=35.0)
    return sc, balls, balls.centers.mean(axis=0)


def _shot(sc, balls, *, renderer="vtk", mesh=None, clouds=True, multi_samples=0):
    import pyvista as pv

    from cavis.render import add_clouds

    plotter = pv.Plotter(off_screen=True, window_size=(W, H))
    try:
        plotter.ren_win.SetMultiSamples(multi_samples)
        cam = sc.camera
        plotter.camera.position = tuple(cam.position)
        plotter.camera.focal_point = tuple(cam.focal_point)
        plotter.camera.up = tuple(cam.up)
        plotter.camera.view_angle = cam.fov
        if mesh is not None:
            plotter.add_mesh(mesh, color=GREEN, lighting=False)
        if clouds:
            add_clouds(plotter, balls, sc.replace(**{"render.renderer": renderer}))
        else:
            plotter.renderer.SetUseOIT(False)
        plotter.reset_camera_clipping_range()
        plotter.render()
        image = plotter.screenshot(return_img=True).astype(float)
        samples = plotter.ren_win.GetMultiSamples()
    finally:
        plotter.close()
    return image, samples


def _slope(center):
    import pyvista as pv

    return pv.Plane(center=tuple(center), direction=tuple(NORMAL), i_size=150, j_size=150)


def _high_pass(image):
    """The image's gray level less its Gaussian blur (sigma 2 px): rings and streaks, not the shading."""
    from scipy import ndimage

    gray = image[..., :3].mean(axis=2)
    return gray - ndimage.gaussian_filter(gray, 2.0)


def _cut_pixels(sc, balls, center):
    """Pixels whose ray meets the plane inside the chord of a metaball: where the mesh cuts billboards."""
    from cavis.render.march import NumpyMarchRenderer

    _, directions = NumpyMarchRenderer(sc).camera.rays()
    eye = np.asarray(sc.camera.position)
    normal = NORMAL / np.linalg.norm(NORMAL)
    t_plane = ((center - eye) @ normal) / (directions @ normal)
    rel = balls.centers - eye
    radius2 = float(balls.radius) ** 2
    cut = np.zeros(directions.shape[:2], bool)
    for row in range(directions.shape[0]):
        t_center = directions[row] @ rel.T  # (W, N): the center's distance along each ray
        perp2 = (rel**2).sum(axis=1)[None] - t_center**2
        chord = np.sqrt(np.clip(radius2 - perp2, 0.0, None))
        cut[row] = ((np.abs(t_plane[row][:, None] - t_center) < chord) & (perp2 < radius2)).any(axis=1)
    return cut


@pytest.mark.slow
def test_a_sloped_plane_through_the_clouds_draws_no_rings_against_the_march(layer, monkeypatch):
    """Ring/streak energy: the rms high-pass of (billboards - march) where the plane cuts billboards.

    Billboards and the march differ by themselves (the energy with no plane
    is the floor); the hard cut adds rings and streaks on top of it, the
    soft particles at most half as much.
    """
    from cavis.render._vtk import clouds

    sc, balls, center = layer
    slope = _slope(center)
    soft, _ = _shot(sc, balls, mesh=slope)
    monkeypatch.setattr(clouds, "_SOFT_PARTICLES", False)
    hard, _ = _shot(sc, balls, mesh=slope)
    monkeypatch.undo()
    march, _ = _shot(sc, balls, renderer="vtk-march", mesh=slope)
    plane, _ = _shot(sc, balls, mesh=slope, clouds=False)
    free, _ = _shot(sc, balls)
    free_march, _ = _shot(sc, balls, renderer="vtk-march")

    visible = np.abs(march - plane).max(axis=2) > 3  # cloud in front of the plane
    cut = _cut_pixels(sc, balls, center)
    band = visible & cut
    assert band.sum() > 3000

    def energy(a, b):
        return float(np.sqrt((_high_pass(a - b)[band] ** 2).mean()))

    e_hard, e_soft, e_floor = energy(hard, march), energy(soft, march), energy(free, free_march)
    print(f"ring/streak energy over {band.sum()} px: hard cut {e_hard:.2f}, soft {e_soft:.2f}, no plane {e_floor:.2f}")
    assert e_hard > e_floor + 1.5  # the rings are there without the fade
    assert e_soft - e_floor < 0.5 * (e_hard - e_floor)
    assert np.abs(soft - hard)[~cut].max() <= 1  # away from the cut the fade changes nothing


def test_billboards_that_no_mesh_cuts_are_drawn_as_before(layer, monkeypatch):
    """The fade changes no byte where no mesh cuts a billboard: clouds alone, and over a ground far below.

    The soft shader is forced here (by default such scenes keep the plain
    one, as no prop reaches into the clouds).
    """
    import pyvista as pv

    from cavis.render._vtk import clouds

    sc, balls, center = layer
    ground = pv.Plane(center=(center[0], center[1], balls.centers[:, 2].min() - 8.0), i_size=150, j_size=150)
    monkeypatch.setattr(clouds, "_props_reach", lambda *_: True)
    soft = [_shot(sc, balls)[0], _shot(sc, balls, mesh=ground)[0]]
    monkeypatch.setattr(clouds, "_SOFT_PARTICLES", False)
    hard = [_shot(sc, balls)[0], _shot(sc, balls, mesh=ground)[0]]
    for a, b in zip(soft, hard):
        np.testing.assert_array_equal(a, b)


def test_soft_particles_only_where_a_prop_reaches_into_the_clouds(layer):
    """They cost more per fragment: a ground below the clouds, text, a translucent box keep the plain billboards."""
    import pyvista as pv

    from cavis.render._vtk.clouds import _props_reach

    sc, balls, center = layer
    z0 = balls.centers[:, 2].min() - balls.radius
    box = (balls.centers.min(axis=0) - balls.radius, balls.centers.max(axis=0) + balls.radius)
    plotter = pv.Plotter(off_screen=True, window_size=(W, H))
    try:
        plotter.add_text("cavis")
        plotter.add_mesh(pv.Plane(center=(center[0], center[1], z0 - 0.5), i_size=150, j_size=150))
        plotter.add_mesh(pv.Cube(center=tuple(center), x_length=4, y_length=4, z_length=4), opacity=0.5)
        assert not _props_reach(plotter.renderer, box)
        peak = plotter.add_mesh(pv.Cone(center=(center[0], center[1], z0), direction=(0, 0, 1), height=3, radius=2))
        assert _props_reach(plotter.renderer, box)
        peak.SetVisibility(False)
        assert not _props_reach(plotter.renderer, box)
    finally:
        plotter.close()


def test_multisampling_is_kept_and_the_clouds_still_draw(layer):
    """A 4x multisampled window keeps its samples (no warning) and draws the clouds of a single-sample one.

    Pixels near the plane's edges (which multisampling smooths) differ, and
    a little where the slope cuts the clouds: the resolved depth is one
    sample's, off the pixel center, and the slope's depth changes fast there.
    """
    from scipy import ndimage

    sc, balls, center = layer
    slope = _slope(center)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        msaa, samples = _shot(sc, balls, mesh=slope, multi_samples=4)
    assert samples == 4
    single, _ = _shot(sc, balls, mesh=slope)
    plane, _ = _shot(sc, balls, mesh=slope, clouds=False)
    clouded = np.abs(single - plane).max(axis=2) > 3
    assert clouded.mean() > 0.1  # the clouds are in the frame
    edges = ndimage.binary_dilation(np.abs(_high_pass(plane)) > 1.0, iterations=2)
    away = ~edges
    diff = np.abs(msaa - single).max(axis=2)
    print(f"msaa vs single sample away from edges: max {diff[away].max():.0f}, mean {diff[away].mean():.3f}")
    assert np.abs(msaa - plane).max(axis=2)[clouded & away].mean() > 10  # clouds drawn with msaa too
    assert diff[away].mean() < 0.5 and (diff[away] > 2).mean() < 0.03 and diff[away].max() <= 8
