"""The cross-fade of ``render.renderer = "auto"`` inside ``add_clouds``, and histories of actors and renderers.

Within the band of a threshold (:data:`cavis.render.auto.BLEND`) the actor
draws both the billboards and the march and mixes their (radiance,
transmittance) in the composite by the march's share: a screenshot is the
PNG the offscreen :class:`~cavis.render.auto.AutoRenderer` writes, and a slow
sweep of kappa through one actor shows no pop. One long-lived actor (and one
long-lived offscreen renderer) through updates that switch the method, the
sky, the exposure and the tone map gives the fresh plotter's (renderer's)
bytes at every step.
"""

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.render import auto
from cavis.render.auto import THICKNESS, estimate, thickness

from .helpers import blob_set, cloud_layer
from .test_clouds_in_a_scene import H, W, _plotter, _shot

pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]


def _kappa(balls, weight):
    """The kappa that gives ``balls`` the march's share ``weight`` by their thickness (smoothstep inverted)."""
    # u in [0, 1] across the band with 3u^2 - 2u^3 = weight: the root of the cubic in [0, 1]
    roots = np.roots([-2.0, 3.0, 0.0, -weight])
    u = float(next(r.real for r in roots if abs(r.imag) < 1e-9 and -1e-9 <= r.real <= 1 + 1e-9))
    t = THICKNESS * (1.0 - auto.BLEND) + u * 2.0 * auto.BLEND * THICKNESS
    return t / thickness(balls, 1.0)


@pytest.fixture(scope="module")
def layer():
    """(scene, balls) of the scene tests' cloud layer under "auto" at the band's middle (w = 0.5)."""
    sc, balls = cloud_layer(W, H, **{"render.renderer": "auto", "render.exposure": 1.6})
    sc = sc.replace(**{"optics.kappa": _kappa(balls, 0.5)})
    assert estimate(sc, balls).march_weight == pytest.approx(0.5)
    return sc, balls


def _mean_change(shots):
    """The mean change (codes) between consecutive screenshots."""
    codes = np.stack(shots).astype(np.float64)
    return np.abs(np.diff(codes, axis=0)).mean(axis=(1, 2, 3))


def test_inside_the_band_a_screenshot_is_the_png_of_the_auto_renderer(layer, tmp_path):
    import imageio.v3 as iio

    from cavis.render import add_clouds, make_renderer
    from cavis.render.image import write_png

    sc, balls = layer
    with make_renderer(sc) as renderer:
        write_png(tmp_path / "frame.png", renderer.render(balls), exposure=sc.render.exposure)
        assert renderer.last.method == "blend"
    png = iio.imread(tmp_path / "frame.png").astype(int)
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, sc, sky=True)
        shot = _shot(plotter)[:, :, :3]
        assert actor._hooks.blending
        assert actor.sun_passes == 2  # the billboards' sun pass and the march's light volume
        plotter.camera.azimuth += 5  # a camera move computes neither again
        _shot(plotter)
        assert actor.sun_passes == 2
    finally:
        plotter.close()
    assert np.abs(shot - png).max() <= 2  # measured: 0 (llvmpipe)
    assert np.abs(png - png.mean(axis=(0, 1))).max() > 40  # clouds in the frame
    # both methods are in it: it is neither alone (they differ by up to 103 codes here)
    for name in ("vtk", "vtk-march"):
        with make_renderer(sc.replace(**{"render.renderer": name})) as one:
            write_png(tmp_path / "one.png", one.render(balls), exposure=sc.render.exposure)
        assert np.abs(iio.imread(tmp_path / "one.png").astype(int) - shot).max() > 10, name


def test_inside_the_band_with_props_a_multisampled_window_and_soft_particles(layer):
    """Meshes through the clouds (soft billboards, the march ending at their depth) in the default multisampled window.

    Where neither method draws cloud, the props are as without clouds; where
    both do, the blend lies between the two one-method frames.
    """
    import pyvista as pv

    from cavis.render import add_clouds

    sc, balls = layer
    center = balls.centers.mean(axis=0)
    lo = balls.centers.min(axis=0)

    def shot(renderer):
        plotter = _plotter(sc)
        try:
            plotter.set_background("white", top="skyblue")
            plotter.add_mesh(pv.Plane(center=(center[0], center[1], lo[2] + 1.0), i_size=80, j_size=80),
                             color="forestgreen")  # through the clouds' lowest layer: soft billboards
            plotter.add_mesh(pv.Sphere(radius=4.0, center=center), color="red", lighting=False)  # inside
            actor = None
            if renderer is not None:
                actor = add_clouds(plotter, balls, sc.replace(**{"render.renderer": renderer}), sky=False)
            image = _shot(plotter)
            assert plotter.ren_win.GetMultiSamples() > 0
            return image, actor
        finally:
            plotter.close()

    blend, actor = shot("auto")
    assert actor._hooks.blending and actor._hooks.soft
    billboards, _ = shot("vtk")
    march, _ = shot("vtk-march")
    bare, _ = shot(None)
    untouched = np.all(billboards == bare, axis=2) & np.all(march == bare, axis=2)
    assert 0.2 < untouched.mean() < 0.95
    np.testing.assert_array_equal(blend[untouched], bare[untouched])
    # where both methods draw cloud, the blend lies between them (the encoding is monotone; a code of
    # rounding). Not where only one does: a pixel either method leaves alone keeps the window's
    # multisampled edge, one composited starts from the resolved scene (see clouds.py)
    both = np.any(billboards != bare, axis=2) & np.any(march != bare, axis=2)
    assert both.mean() > 0.05
    low, high = np.minimum(billboards, march)[both], np.maximum(billboards, march)[both]
    assert np.all(blend[both] >= low - 1) and np.all(blend[both] <= high + 1)
    assert np.abs(billboards - march).max() > 10  # the two differ: the test can fail


def test_an_enlarged_screenshot_inside_the_band_renders_each_tile_with_both_methods(layer):
    """A scale-2 screenshot renders in tiles: each tile has its buffers (and march texture) and its rays."""
    from cavis.render import add_clouds

    sc, balls = layer
    plain = _plotter(sc)
    try:
        add_clouds(plain, balls, sc, sky=True)
        _shot(plain)
        big = plain.screenshot(return_img=True, scale=2).astype(int)
    finally:
        plain.close()
    wide = _plotter(sc)
    try:
        wide.window_size = (2 * W, 2 * H)
        actor = add_clouds(wide, balls, sc, sky=True)
        expected = _shot(wide)
        assert actor._hooks.blending
    finally:
        wide.close()
    assert big.shape == expected.shape and np.abs(big - expected).max() <= 2  # measured: 1


def _sweep(sc, balls, kappas, monkeypatch=None):
    """Screenshots of one long-lived actor through ``kappas``, and each frame's method."""
    from cavis.render import add_clouds

    plotter = _plotter(sc)
    shots, methods = [], []
    try:
        actor = add_clouds(plotter, balls, sc.replace(**{"optics.kappa": kappas[0]}), sky=True)
        for kappa in kappas:
            scene = sc.replace(**{"optics.kappa": float(kappa)})
            actor.update(scene=scene)
            shots.append(_shot(plotter)[:, :, :3])
            methods.append(estimate(scene, balls).method)
    finally:
        plotter.close()
    return shots, methods


def test_a_slow_sweep_of_kappa_through_one_actor_shows_no_pop(layer, monkeypatch):
    """Issue 27's goal for animations: the largest change between frames at most 3x the median change.

    Kappa steps by 0.8 % a frame (the paper animation's thickness moves by
    about 0.4 % a frame, issue 27), so the band spans 12 frames. Measured
    (160 x 120, llvmpipe): 2.3x with the cross-fade (largest 0.27 codes,
    median 0.12); the same actor switching at the threshold (the band shrunk
    to nothing: add_clouds before the cross-fade) 62x, one frame changing by
    2.1 codes on average. The cross-fade spreads the difference of the
    methods over the band's frames: at 1.3 % a frame (+- 10 % in 16 frames)
    it measures 7.5x, the switch 36x.
    """
    sc, balls = layer
    k0 = _kappa(balls, 0.5)
    kappas = np.linspace(0.94 * k0, 1.06 * k0, 16)  # the band is k0 * (1 +- 0.05); no frame at k0 itself
    shots, methods = _sweep(sc, balls, kappas)
    assert set(methods) == {"vtk", "blend", "vtk-march"} and methods.count("blend") >= 10
    change = _mean_change(shots)
    ratio = change.max() / np.median(change)
    print("cross-fade: largest / median change", ratio, change.round(3))
    assert ratio <= 3.0
    # the hard switch of before, through the same actor: it pops (the test can fail)
    monkeypatch.setattr(auto, "BLEND", 1e-9)
    switched, methods = _sweep(sc, balls, kappas)
    assert "blend" not in methods
    change = _mean_change(switched)
    ratio = change.max() / np.median(change)
    print("switch: largest / median change", ratio, change.round(3))
    assert ratio > 3.0


def _histories(sc, balls):
    """(metaballs, scene) updates that switch the method, the sky, the exposure and the tone map."""
    other = blob_set((24, 20, 6), fraction=0.2, seed=12, radius=2.0)
    k_thin, k_mid, k_thick = 0.75 * sc.optics.kappa, sc.optics.kappa, 1.5 * sc.optics.kappa
    k_other = _kappa(other, 0.3)

    def at(kappa, kind, exposure, tone_map):
        return sc.replace(**{"optics.kappa": kappa, "background.kind": kind, "render.exposure": exposure,
                             "render.tone_map": tone_map})

    steps = [
        (balls, at(k_thin, "gradient", 1.6, "none"), "vtk"),
        (balls, at(k_mid, "gradient", 1.6, "none"), "blend"),
        (balls, at(k_mid, "sky", 1.6, "none"), "blend"),
        (balls, at(k_mid, "sky", "auto", "filmic"), "blend"),
        (balls, at(k_thick, "sky", "auto", "filmic"), "vtk-march"),
        (balls, at(k_thick, "constant", 1.2, "filmic"), "vtk-march"),
        (other, at(k_other, "constant", "auto", "none"), "blend"),  # other clouds, in the band
        (balls, at(k_thin, "constant", "auto", "filmic"), "vtk"),
        (balls, at(k_mid, "gradient", 1.0, "filmic"), "blend"),
        (balls, at(k_thin, "gradient", 1.6, "none"), "vtk"),  # where it began
    ]
    for b, scene, method in steps:
        assert estimate(scene, b).method == method
    return steps


@pytest.mark.slow
def test_one_long_lived_actor_through_method_sky_exposure_and_tone_map_matches_fresh_plotters(layer):
    from cavis.render import add_clouds

    sc, balls = layer
    steps = _histories(sc, balls)
    plotter = _plotter(sc)
    try:
        actor = add_clouds(plotter, balls, steps[0][1], sky=True, name="clouds")
        history = []
        for b, scene, _ in steps:
            actor.update(b, scene=scene)  # together: "auto" exposure meters these clouds, as a fresh actor does
            history.append(_shot(plotter))
    finally:
        plotter.close()
    for i, (b, scene, method) in enumerate(steps):
        fresh = _plotter(scene)
        try:
            add_clouds(fresh, b, scene, sky=True)
            np.testing.assert_array_equal(history[i], _shot(fresh), err_msg=f"step {i} ({method})")
        finally:
            fresh.close()
    np.testing.assert_array_equal(history[0], history[-1])
    assert all(np.abs(history[i] - history[i + 1]).max() > 2 for i in range(len(history) - 1))  # each step shows


def test_one_long_lived_auto_renderer_across_methods_equals_a_fresh_one_per_frame(layer):
    """The offscreen renderer's history (tests/render/test_vtk_march.py compares a long-lived one with
    long-lived one-method renderers; here each frame is a fresh "auto" renderer's)."""
    from cavis.metaball import MetaballSet
    from cavis.render import make_renderer

    sc, balls = layer
    small = sc.replace(**{"camera.width": 64, "camera.height": 48})
    sets = [MetaballSet(balls.centers, np.minimum(balls.q * f, 1.0), balls.radius) for f in (0.75, 1.0, 1.6, 1.0, 0.75)]
    sets.insert(3, MetaballSet.empty(balls.radius))
    methods = [estimate(small, b).method for b in sets]
    assert methods == ["vtk", "blend", "vtk-march", "vtk", "blend", "vtk"]
    with make_renderer(small) as long_lived:
        history = [long_lived.render(b).copy() for b in sets]
        assert long_lived.last.method == "vtk"
    for b, image, method in zip(sets, history, methods):
        with make_renderer(small) as fresh:
            np.testing.assert_array_equal(image, fresh.render(b), err_msg=method)
