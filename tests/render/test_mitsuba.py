"""The Mitsuba 3 renderer: single scattering against the ground truth, every order against an exact slab."""

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.metaball import MetaballSet

from .helpers import blob_set, looking_at, rel_rmse

mi = pytest.importorskip("mitsuba", reason="the Mitsuba renderer needs the extra: pip install 'cavis[mitsuba]'")

from cavis.render.mitsuba import MitsubaRenderer  # noqa: E402

BLACK = {"background.kind": "constant", "background.color": (0.0, 0.0, 0.0)}


def _blob_scene(width, height, **values):
    balls = blob_set()
    lo, hi = balls.bounds()
    center = tuple((np.asarray(lo) + np.asarray(hi)) / 2)
    scene = looking_at(center, distance=40.0, direction=(0.3, 1.0, -0.2), **{"camera.width": width,
                       "camera.height": height, "camera.fov": 35.0, "optics.kappa": 0.6, **values})
    return scene, balls


def _box_filtered_ground_truth(scene, balls, factor=3):
    """The ground truth averaged over each pixel's area (``factor`` x ``factor`` rays), as Mitsuba's box filter."""
    from cavis.render.groundtruth import GroundTruthRenderer

    w, h = scene.camera.width, scene.camera.height
    fine = GroundTruthRenderer(scene.replace(**{"camera.width": factor * w, "camera.height": factor * h}))
    return fine.render(balls).reshape(h, factor, w, factor, 3).mean(axis=(1, 3))


def test_single_scattering_agrees_with_the_ground_truth_within_the_noise():
    scene, balls = _blob_scene(40, 30, **BLACK, **{"render.max_order": 1, "render.spp": 64})
    first = MitsubaRenderer(scene, seed=1).render(balls)
    second = MitsubaRenderer(scene, seed=2).render(balls)
    truth = _box_filtered_ground_truth(scene, balls)
    noise = rel_rmse(first, second) / np.sqrt(2)  # of one render
    assert 0.005 < noise < 0.2
    for image in (first, second):
        assert rel_rmse(image, truth) < 1.25 * noise
    # the mean over the image: noise / sqrt(pixels) at most a few times
    mean_of_two = (first + second) / 2
    assert abs(mean_of_two.mean() / truth.mean() - 1) < 0.02
    # a second order is far outside that noise: the comparison could fail
    double = MitsubaRenderer(scene.replace(**{"render.max_order": 2}), seed=1).render(balls)
    assert double.mean() > 1.1 * truth.mean()


def _h_function(omega, mu, nodes=64):
    """Chandrasekhar's H-function of isotropic scattering with albedo ``omega`` at ``mu`` (independent reference).

    Iterates ``1 / H(mu) = sqrt(1 - omega) + omega / 2 * int_0^1 mu' H(mu') / (mu + mu') dmu'``
    on Gauss-Legendre nodes of [0, 1].
    """
    x, w = np.polynomial.legendre.leggauss(nodes)
    x, w = (x + 1) / 2, w / 2
    h = np.ones(nodes)
    for _ in range(500):
        h = 1.0 / (np.sqrt(1 - omega) + omega / 2 * ((w * x * h)[None, :] / (x[:, None] + x[None, :])).sum(axis=1))
    # its zeroth moment is known in closed form: a check of the iteration
    np.testing.assert_allclose(np.sum(w * h), 2 / omega * (1 - np.sqrt(1 - omega)), rtol=1e-9)
    return 1.0 / (np.sqrt(1 - omega) + omega / 2 * np.sum(w * x * h / (mu + x)))


def test_every_order_from_a_deep_slab_matches_chandrasekhars_h_function():
    """Sun and eye overhead a half-space of isotropic scatterers: I = omega E H(1)^2 / (8 pi) (Chandrasekhar 1960)."""
    omega = 0.9
    scene = looking_at((0.0, 0.0, 0.0), distance=5.0, direction=(0.0, 0.0, -1.0), **BLACK, **{
        "camera.width": 8, "camera.height": 8, "camera.projection": "orthographic", "camera.parallel_scale": 1.0,
        "sun.elevation": 90.0, "sun.color": (1.0, 1.0, 1.0), "sun.intensity": 1.0,
        "optics.kappa": 1.0, "optics.albedo": omega, "optics.phase": "isotropic",
        "render.max_order": None, "render.spp": 256})
    # a homogeneous slab 60 x 60 wide and 30 deep below z = 0 (transmission exp(-30 sqrt(3 (1 - omega))) ~ 1e-7)
    n = 7
    spacing = np.array([60.0, 60.0, 30.0]) / n  # grid points at the texel centers: the box is [-30, 30]^2 x [-30, 0]
    grid = (np.ones((n, n, n)), np.array([-30.0, -30.0, -30.0]) + spacing / 2, spacing)
    images = []
    for seed in (1, 2):
        renderer = MitsubaRenderer(scene, seed=seed)
        loaded = mi.load_dict(renderer.scene_dict(max_order=None, grid=grid))
        images.append(np.asarray(mi.render(loaded, spp=256, seed=seed))[..., 0].mean())
    expected = omega * 1.0 * _h_function(omega, 1.0) ** 2 / (8 * np.pi)  # H(1) = 1.8501 for omega = 0.9
    spread = abs(images[0] - images[1])
    assert abs(np.mean(images) / expected - 1) < 0.02, (images, expected)
    assert abs(np.mean(images) / (omega / (8 * np.pi)) - 1) > 0.5  # single scattering alone would be far off
    assert spread / expected < 0.02  # the noise of the two estimates is below the tolerance


def test_the_sky_is_seen_where_there_are_no_clouds_in_the_right_orientation():
    from cavis.render.background import background_image
    from cavis.render.camera import EyeCamera

    scene, _ = _blob_scene(32, 24, **{"render.spp": 16, "camera.fov": 80.0})
    image = MitsubaRenderer(scene).render(MetaballSet.empty(2.0))
    expected = background_image(scene.background, EyeCamera.from_scene(scene.camera))
    assert rel_rmse(image, expected) < 0.01
    assert image[0].mean() != pytest.approx(image[-1].mean(), rel=0.01)  # a gradient, the right way up


def test_one_seed_gives_the_same_bytes_and_two_seeds_differ():
    scene, balls = _blob_scene(16, 12, **{"render.max_order": 1, "render.spp": 8})
    a, b = (MitsubaRenderer(scene, seed=3).render(balls) for _ in range(2))
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, MitsubaRenderer(scene, seed=4).render(balls))


def test_more_orders_carry_more_light():
    scene, balls = _blob_scene(16, 12, **BLACK, **{"render.spp": 32})
    means = [MitsubaRenderer(scene.replace(**{"render.max_order": k})).render(balls).mean() for k in (1, 2, None)]
    assert means[0] < means[1] < means[2]


def test_without_the_extra_or_with_an_unknown_variant_a_one_line_refusal(monkeypatch):
    import sys

    scene, _ = _blob_scene(8, 6)
    monkeypatch.setenv("CAVIS_MITSUBA_VARIANT", "no_such_variant")
    with pytest.raises(CavisError, match="Mitsuba variant 'no_such_variant' is not available"):
        MitsubaRenderer(scene)
    monkeypatch.delenv("CAVIS_MITSUBA_VARIANT")
    monkeypatch.setitem(sys.modules, "mitsuba", None)
    with pytest.raises(CavisError, match=r"pip install 'cavis\[mitsuba\]'"):
        MitsubaRenderer(scene)
