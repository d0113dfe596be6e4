"""``optics.sky_light``: the sky's light scattered once on the clouds, in single scattering (issue 27).

Every fast renderer adds ``omega E_sky F / (4 pi)`` with F the first order
of the multiple mode's sky channel on the same column depths
(:func:`cavis.render.multiple.sky_first_order`); Mitsuba's sky pass lights
the clouds with the sky scattered once; the ground truth refuses it.
"""

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.gl import available_backends
from cavis.render import make_renderer, multiple
from cavis.render.background import background_image
from cavis.render.camera import EyeCamera
from cavis.render.image import cloud_mask, to_srgb8
from cavis.render.multiple import SKY_BOUND, SKY_OCTAVES, meet_again, octave_series, sky_first_order, sky_irradiance, sky_weight
from cavis.scene import default_scene

from .helpers import blob_set, looking_at, paper_set, rel_rmse

BLACK = {"background.kind": "constant", "background.color": (0.0, 0.0, 0.0)}
FAST = ("numpy", "numpy-march")

#: the issue's back-lit paper scene: low sun ahead of the camera, a forward-peaked phase, the physical sky
BACK_LIT = {"sun.azimuth": 90.0, "sun.elevation": 12.0, "optics.g": 0.85, "background.kind": "sky"}


def _blob_scene(width=40, height=30, **values):
    balls = blob_set()
    lo, hi = balls.bounds()
    center = tuple((np.asarray(lo) + np.asarray(hi)) / 2)
    return looking_at(center, distance=40.0, direction=(0.3, 1.0, -0.2), **{
        "camera.width": width, "camera.height": height, "camera.fov": 35.0, "optics.kappa": 0.6, **values}), balls


def _sky_term(scene, balls, renderer):
    """The image with ``optics.sky_light`` minus the one without (same renderer): the sky's light alone."""
    images = []
    for on in (True, False):
        with make_renderer(scene.replace(**{"render.renderer": renderer, "optics.sky_light": on})) as r:
            images.append(r.render(balls).astype(np.float64))
    return images[0] - images[1]


def test_the_first_order_is_the_sky_weight_without_its_octaves():
    rng = np.random.default_rng(3)
    up, down, size = rng.uniform(0, 8, (3, 50))
    bg = default_scene().background
    kappa = 0.7
    first = sky_first_order(up, down, kappa, bg)
    lum = np.array([0.2126, 0.7152, 0.0722])
    e_up, e_down = (float(lum @ e) for e in sky_irradiance(bg))
    expected = (e_up * np.exp(-kappa * up) + e_down * np.exp(-kappa * down)) / (e_up + e_down)
    np.testing.assert_allclose(first, expected, rtol=1e-12)
    meet = meet_again(size, kappa)
    terms = [np.minimum(np.exp(-kappa * d) + meet * octave_series(kappa * d, SKY_OCTAVES), SKY_BOUND) for d in (up, down)]
    np.testing.assert_allclose(sky_weight(up, down, meet, kappa, bg), (e_up * terms[0] + e_down * terms[1]) / (e_up + e_down),
                               rtol=1e-9, atol=1e-12)
    assert np.any(terms[0] == SKY_BOUND) and np.any(terms[0] < SKY_BOUND)  # both sides of the bound drawn
    assert sky_first_order(np.float32(up), np.float32(down), kappa, bg).dtype == np.float32  # the light volume's


def test_no_point_under_a_uniform_sky_sees_more_than_a_conservative_half_space_and_a_thick_top_sees_as_much():
    """The exact answer: under a hemisphere of uniform radiance L, a conservative half-space holds the uniform
    radiance L everywhere (it solves the transport equation and the boundary condition), so every point of it
    scatters omega L: per unit of that hemisphere's E = 2 pi L (sky_irradiance), its term is 2 at every depth. A
    cloud lit by the same sky sees no more anywhere (the maximum principle: no radiance inside exceeds the
    largest that lights it); the octaves' sum alone gave 1 + 3.7 where a thick cloud meets the sky."""
    bg = default_scene().replace(**{"background.kind": "constant", "background.color": (0.3, 0.3, 0.3)}).background
    up_e, down_e = sky_irradiance(bg)
    np.testing.assert_allclose(up_e, 2 * np.pi * 0.3)  # E = 2 pi L from each hemisphere
    depth = np.linspace(0.0, 30.0, 301)
    ground = np.full_like(depth, 1e4)  # the lower hemisphere's light never arrives: the upper's alone
    for kappa in (0.3, 1.0, 5.0):
        for meet in (0.0, 0.5, 1.0):
            term = sky_weight(depth, ground, np.full_like(depth, meet), kappa, bg) * 2.0  # per unit of the upper E
            assert np.all(term <= 2.0 + 1e-12), (kappa, meet, term.max())
        thick_top = sky_weight(np.zeros(1), np.full(1, 1e4), np.ones(1), kappa, bg)[0] * 2.0
        assert thick_top == pytest.approx(2.0, rel=1e-12), kappa


@pytest.mark.parametrize("renderer", FAST)
def test_a_black_sky_lights_nothing(renderer):
    sc, balls = _blob_scene(24, 18, **BLACK)
    assert np.all(sky_first_order(np.ones(3), np.ones(3), 1.0, sc.background) == 0.0)
    assert np.all(_sky_term(sc, balls, renderer) == 0.0)


@pytest.mark.parametrize("renderer", FAST)
def test_the_sky_term_grows_with_the_skys_radiance(renderer):
    terms = []
    for c in (0.1, 0.2, 0.4):
        sc, balls = _blob_scene(24, 18, **{"background.kind": "constant", "background.color": (c, c, c)})
        terms.append(_sky_term(sc, balls, renderer))
    assert terms[0].max() > 1e-3 and terms[0].min() >= 0.0  # it adds light, where the clouds are
    np.testing.assert_allclose(terms[1], 2 * terms[0], rtol=1e-4, atol=1e-6)  # linear in the radiance
    np.testing.assert_allclose(terms[2], 4 * terms[0], rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("kappa", [0.05, 0.3])
def test_billboards_and_marchers_part_on_the_sky_light_no_more_than_on_the_sun(kappa):
    """The billboards read the sky's light at the metaballs' centers, the march along the rays.

    Measured (relative RMSE of the billboards' term against the march's,
    and the ratio of their means), kappa 0.05 / 0.1 / 0.3 / 0.6: the sky's
    0.049 / 0.10 / 0.30 / 0.47 (0.95 / 0.90 / 0.73 / 0.55), the sun's single
    scattering on a black sky 0.074 / 0.13 / 0.30 / 0.43 (0.98 / 0.95 / 0.84 / 0.73):
    where the cloud is thick both fall below the march (the light at a
    center is below that on the metaball's skin), the sky's about as far.
    """
    sc, balls = _blob_scene(**{"optics.kappa": kappa, "background.kind": "gradient"})
    bb, march = (_sky_term(sc, balls, r) for r in FAST)
    sun_bb, sun_march = (make_renderer(sc.replace(**BLACK, **{"render.renderer": r})).render(balls) for r in FAST)
    sky_error, sun_error = rel_rmse(bb, march), rel_rmse(sun_bb, sun_march)
    print(f"kappa {kappa}: billboards vs march, the sky's term {sky_error:.4f} (means {bb.mean() / march.mean():.3f}), "
          f"the sun's {sun_error:.4f}")
    assert march.mean() > 1e-3
    assert sky_error < 1.15 * sun_error
    if kappa < 0.1:  # a thin cloud: the two agree
        assert sky_error < 0.07
        assert bb.mean() == pytest.approx(march.mean(), rel=0.08)


@pytest.mark.gl
@pytest.mark.skipif(not available_backends(), reason="no OpenGL library")
@pytest.mark.parametrize("pair", [("vtk-march", "numpy-march"), ("vtk", "numpy")])
def test_the_opengl_renderers_match_their_numpy_references(pair):
    sc, balls = _blob_scene(**{"background.kind": "gradient", "optics.sky_light": True})
    images = []
    for name in pair:
        with make_renderer(sc.replace(**{"render.renderer": name})) as r:
            images.append(r.render(balls))
    without = make_renderer(sc.replace(**{"render.renderer": pair[1], "optics.sky_light": False})).render(balls)
    assert rel_rmse(images[0], images[1]) < 1e-4
    assert rel_rmse(without, images[1]) > 0.02  # the sky term is there to compare


def test_the_volume_holds_the_skys_first_order_alone():
    from cavis.render.lightvolume import scene_light_volume

    sc, balls = _blob_scene(**{"background.kind": "gradient"})
    assert scene_light_volume(balls, sc).multiple is None  # the paper's model: the sun alone
    volume = scene_light_volume(balls, sc.replace(**{"optics.sky_light": True}))
    assert volume.sky_only and volume.multiple.shape == volume.shape + (3,)
    assert np.all(volume.multiple[..., 0] == 0) and np.all(volume.multiple[..., 2] == 0)
    assert 0.0 < volume.multiple[..., 1].min() and volume.multiple[..., 1].max() <= 1.0 + 1e-6
    assert not scene_light_volume(balls, sc.replace(**{"optics.scattering": "multiple"})).sky_only


def test_multiple_scattering_implies_the_sky_light():
    sc, balls = _blob_scene(24, 18, **{"background.kind": "gradient", "optics.scattering": "multiple"})
    for renderer in FAST:
        assert np.all(_sky_term(sc, balls, renderer) == 0.0)  # the key changes nothing there
    assert multiple.sky_lights(sc.optics) and not multiple.sky_lights(sc.replace(**{"optics.scattering": "single"}).optics)


def test_the_ground_truth_refuses_the_sky_light_naming_who_draws_it():
    from cavis.render.groundtruth import GroundTruthRenderer

    sc = default_scene().replace(**{"optics.sky_light": True})
    with pytest.raises(CavisError, match=r"render.renderer.*sky_light.*mitsuba") as err:
        sc.replace(**{"render.renderer": "groundtruth"})
    assert "\n" not in str(err.value)
    with pytest.raises(CavisError, match=r"optics.sky_light.*numpy-march.*mitsuba.*max_order = 1"):
        GroundTruthRenderer(sc)


@pytest.mark.slow
def test_against_mitsuba_with_the_sky_scattered_once():
    """Back-lit (sun azimuth 90, elevation 12), single scattering of the sun and the sky, 80 x 60, 128 spp.

    Mitsuba at ``render.max_order = 1`` with ``optics.sky_light`` lights the
    clouds with the sky scattered once: the reference of the fast sky term.
    The gradient sky, whose environment map is exact (the physical sky's
    is sampled in 8 azimuths: its background alone is 29 % off the other
    renderers' on this view). Measured, relative RMSE of the NumPy march's
    image against Mitsuba's (seed 3; Mitsuba's own noise about 2 % and
    4.7 % of one render):

    ========================  =================  ====================
    phase                     with the sky light without
    ========================  =================  ====================
    isotropic                 0.037              0.128
    Henyey-Greenstein 0.85    0.092              0.097
    ========================  =================  ====================

    Bounds: 0.05 and 0.12, and at most 0.5 and 1.1 times the error without.
    The sky term's mean is 1.06 (isotropic) and 1.69 (g = 0.85) times
    Mitsuba's: the model scatters the sky isotropically, where a
    forward-peaked phase sends the eye mostly the sky behind the cloud, seen
    through all of it; and the vertical column's ``exp(-kappa tau)`` is the
    hemisphere's most transparent path through a flat layer.
    """
    pytest.importorskip("mitsuba", reason="the reference needs the extra: pip install 'cavis[mitsuba]'")
    from cavis.render.mitsuba import MitsubaRenderer

    bounds = {"isotropic": (0.05, 0.5), "henyey-greenstein": (0.12, 1.1)}
    for phase, (bound, gain) in bounds.items():
        sc, balls = _blob_scene(80, 60, **{**BACK_LIT, "background.kind": "gradient", "optics.phase": phase,
                                           "render.max_order": 1, "render.spp": 128, "optics.sky_light": True})
        reference = MitsubaRenderer(sc, seed=3).render(balls)
        on = make_renderer(sc.replace(**{"render.renderer": "numpy-march"})).render(balls)
        off = make_renderer(sc.replace(**{"render.renderer": "numpy-march", "optics.sky_light": False})).render(balls)
        print(f"{phase}: march with the sky light {rel_rmse(on, reference):.4f}, without {rel_rmse(off, reference):.4f}")
        assert rel_rmse(on, reference) < bound
        assert rel_rmse(on, reference) < gain * rel_rmse(off, reference)


def test_mitsuba_counts_the_sky_pass_that_lights_the_clouds():
    from cavis.render.mitsuba import path_vertices

    sc = default_scene().replace(**{"render.max_order": 1})
    per_path = [path_vertices(sc.replace(**{"optics.sky_light": on})) / (400 * 300 * sc.render.spp)
                for on in (False, True)]
    assert per_path == [2.0, 3.0]  # one order of the sun, then the sky seen (1) or scattered once (2)


def test_the_back_lit_cores_are_no_longer_black():
    """The issue's measurement: back-lit paper clouds (g 0.85, the physical sky), the scene's exposure.

    Measured on the paper scene's clouds after 20 steps at 160 x 120 (the
    NumPy billboards; the VTK ones and both marchers within 1 %): 41 % of
    the cloud pixels darker than 30/255 in every channel without the sky's
    light, none with it (41 % and none at 400 x 300 with "vtk" too; the
    issue counted 46 % on another frame).
    """
    balls = paper_set(20)
    sc = default_scene().replace(**{**BACK_LIT, "camera.width": 160, "camera.height": 120, "render.renderer": "numpy"})
    bg = background_image(sc.background, EyeCamera.from_scene(sc.camera), sc.sun)
    dark = {}
    for on in (False, True):
        image = make_renderer(sc.replace(**{"optics.sky_light": on})).render(balls)
        cloud = cloud_mask(image, bg)
        black = to_srgb8(image, sc.render.exposure).max(axis=-1) < 30
        dark[on] = np.count_nonzero(black & cloud) / np.count_nonzero(cloud)
    print(f"cloud pixels darker than 30/255: {dark[False]:.3f} without the sky light, {dark[True]:.3f} with it")
    assert dark[False] > 0.3
    assert dark[True] < 0.05
