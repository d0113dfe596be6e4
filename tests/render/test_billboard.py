"""The NumPy billboard renderer: closed forms, compositing, clipping, extremes."""

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.metaball import MetaballSet, chord_integral, quantize_q
from cavis.render import make_renderer
from cavis.render.background import background_image
from cavis.render.billboard import NumpyBillboardRenderer, composite
from cavis.render.camera import EyeCamera
from cavis.render.optics import scene_phase
from cavis.render.sun import light_direction, sun_irradiance

from .helpers import blob_set, looking_at, scene, single

CENTRE = (5.0, 20.0, 12.0)


def _closed_form_light(mode, read, kappa, q, radius):
    c0 = chord_integral(0.0, radius)
    return {
        ("paper", "after"): np.exp(-kappa * q * c0),
        ("paper", "before"): 1.0,
        ("slabs", "after"): 1.0,
        ("exact", "self"): np.exp(-kappa * q * c0 / 2),
        ("exact", "after"): 1.0,  # self_shadow off: only other metaballs shade it
    }[mode, read]


@pytest.mark.parametrize(
    "mode,read", [("paper", "after"), ("paper", "before"), ("slabs", "after"), ("exact", "after"), ("exact", "self")]
)
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_single_metaball_center_pixel_closed_form(mode, read, projection):
    kappa, q, radius = 0.8, 0.7, 2.0
    sc = looking_at(
        CENTRE, direction=(0.2, 1.0, 0.1),
        **{"render.sun_pass": mode, "render.sun_read": "after" if read == "self" else read,
           "render.self_shadow": read == "self", "render.sun_resolution": 65, "optics.kappa": kappa,
           "camera.projection": projection, "camera.parallel_scale": 4.0, "sun.intensity": 3.0},
    )
    renderer = NumpyBillboardRenderer(sc)
    balls = single(radius, q, CENTRE)
    e = sun_irradiance(sc.sun) * _closed_form_light(mode, read, kappa, q, radius)
    np.testing.assert_allclose(renderer.sun_light(balls)[0], e, rtol=1e-12)
    cam = EyeCamera.from_scene(sc.camera)
    r0 = q * chord_integral(0.0, radius)
    cos_theta = light_direction(sc.sun) @ -cam.forward
    intensity = sc.optics.albedo * kappa * scene_phase(sc.optics, cos_theta) * e
    bg = background_image(sc.background, cam)[12, 16]
    image = renderer.render(balls)
    np.testing.assert_allclose(image[12, 16], bg * np.exp(-kappa * r0) + r0 * intensity, rtol=2e-6)
    # outside the billboard: the sky
    np.testing.assert_array_equal(image[0, 0], background_image(sc.background, cam)[0, 0].astype(np.float32))


def test_quantized_textures_at_the_center_pixel():
    # 64 texels: the center pixel falls between four texels at s = sqrt(2) D / 64, level of q
    kappa, q, radius = 0.8, 0.7, 2.0
    sc = looking_at(CENTRE, **{"render.sun_pass": "paper", "render.sun_read": "before", "render.levels": 32,
                               "optics.kappa": kappa, "render.texture_size": 64})
    _, q_level = quantize_q(q, 32)
    r = q_level * chord_integral(np.sqrt(2) * radius / 64, radius)
    cam = EyeCamera.from_scene(sc.camera)
    intensity = kappa * scene_phase(sc.optics, light_direction(sc.sun) @ -cam.forward) * sun_irradiance(sc.sun)
    bg = background_image(sc.background, cam)[12, 16]
    image = NumpyBillboardRenderer(sc).render(single(radius, q, CENTRE))
    np.testing.assert_allclose(image[12, 16], bg * np.exp(-kappa * r) + r * intensity, rtol=2e-6)


def test_composite_equals_sequential_blending():
    rng = np.random.default_rng(2)
    n_pix, n_bb, f = 7, 5, 60
    pix = rng.integers(0, n_pix, f)
    drawn = rng.permutation(f)  # drawing order of the fragments
    log_a = -rng.exponential(1.0, f)
    log_a[:3] = -1e4  # opaque fragments
    r = rng.random(f)
    bb = rng.integers(0, n_bb, f)
    intensity = rng.random((n_bb, 3))
    bg = rng.random((n_pix, 3))
    buffer = bg.copy()
    for k in drawn:
        buffer[pix[k]] = buffer[pix[k]] * np.exp(log_a[k]) + r[k] * intensity[bb[k]]
    order = drawn[np.argsort(pix[drawn], kind="stable")]
    out = composite(pix[order], log_a[order], r[order], bb[order], intensity, bg)
    np.testing.assert_allclose(out, buffer, rtol=1e-12, atol=1e-300)


def test_billboards_crossing_the_near_plane_are_clipped_not_dropped():
    # a far focal point puts the near plane at 2; a metaball 2.5 ahead and to the side crosses it
    sc = scene(width=61, height=41, **{"camera.position": (0.0, 0.0, 0.0), "camera.focal_point": (0.0, 2000.0, 0.0),
                                       "camera.fov": 120.0, "background.kind": "constant", "sun.intensity": 5.0})
    cam = EyeCamera.from_scene(sc.camera)
    assert cam.near == pytest.approx(2.0)
    center = np.array([1.8, 2.5, 0.3])
    image = NumpyBillboardRenderer(sc).render(single(2.0, 1.0, tuple(center)))
    # independent coverage: where each pixel ray meets the billboard plane
    _, d = cam.rays()
    n = -center / np.linalg.norm(center)
    t = -np.linalg.norm(center) / (d @ n)
    hit = t[..., None] * d
    s = np.linalg.norm(hit - center, axis=-1)
    depth = hit @ cam.forward
    covered = (t > 0) & (s < 2.0 * 0.999) & (depth >= cam.near)
    clipped = (t > 0) & (s < 2.0 * 0.999) & (depth < cam.near)
    changed = np.any(image != np.float32(sc.background.color), axis=-1)
    assert covered.sum() > 20 and clipped.sum() > 20
    assert np.all(changed[covered]) and not np.any(changed[clipped])
    assert np.all(np.isfinite(image)) and image.min() >= 0


def test_metaballs_behind_the_camera_are_skipped():
    sc = looking_at(CENTRE)
    cam = EyeCamera.from_scene(sc.camera)
    behind = tuple(cam.position - 1.0 * cam.forward)
    image = NumpyBillboardRenderer(sc).render(single(2.0, 1.0, behind))
    np.testing.assert_array_equal(image, background_image(sc.background, cam).astype(np.float32))


@pytest.mark.parametrize("levels", [None, 32])
@pytest.mark.parametrize("mode", ["paper", "slabs", "exact"])
def test_dense_and_empty_are_finite_and_non_negative(levels, mode):
    balls = blob_set()
    sc = looking_at((8.0, 7.0, 3.0), **{"optics.kappa": 1e3, "render.levels": levels, "render.sun_pass": mode})
    image = NumpyBillboardRenderer(sc).render(balls)
    assert np.all(np.isfinite(image)) and image.min() >= 0
    empty = NumpyBillboardRenderer(sc).render(MetaballSet.empty(2.0))
    bg = background_image(sc.background, EyeCamera.from_scene(sc.camera)).astype(np.float32)
    np.testing.assert_array_equal(empty, bg)
    # a dense cloud hides the sky behind it completely
    assert (image < 1e-6).all(axis=-1).sum() > 0 or image.max() > bg.max()


def test_unchanged_state_gives_identical_frames():
    balls = blob_set()
    sc = looking_at((8.0, 7.0, 3.0), **{"render.sun_pass": "paper", "sun.elevation": 90.0})
    r = NumpyBillboardRenderer(sc)
    np.testing.assert_array_equal(r.render(balls), r.render(balls))


def test_make_renderer_and_framebuffer_option():
    assert isinstance(make_renderer(scene()), NumpyBillboardRenderer)
    assert type(make_renderer(scene(**{"render.renderer": "groundtruth"}))).__name__ == "GroundTruthRenderer"
    with pytest.raises(CavisError, match="float32"):
        NumpyBillboardRenderer(scene(**{"render.framebuffer": "uint8"}))
    with pytest.raises(CavisError, match="light must have shape"):
        NumpyBillboardRenderer(scene()).render(blob_set(), light=np.zeros((1, 3)))


@pytest.mark.parametrize("kind", ["numpy", "groundtruth"])
def test_every_renderer_works_in_a_with_block(kind):
    from cavis.metaball import MetaballSet
    from cavis.render import make_renderer

    sc = scene(**{"render.renderer": kind, "camera.width": 8, "camera.height": 6})
    with make_renderer(sc) as renderer:
        image = renderer.render(MetaballSet.empty(2.0))
    assert image.shape == (6, 8, 3) and np.isfinite(image).all()
