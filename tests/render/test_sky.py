"""The Preetham-Shirley-Smits (1999) daylight sky (cavis.render.sky).

The reference values are worked out by hand from the paper's appendix A.2,
written here independently of the module (plain ``math``).
"""

import math

import numpy as np
import pytest

from cavis.render import sky, sun


def _dir(elevation, azimuth):
    return sun.sun_direction(elevation, azimuth)


# appendix A.2 at T = 2 and T = 6, by hand: A = a T + b ...
PEREZ_Y = {2: (-1.1056, -0.2833, 5.2797, -2.3359, 0.2363), 6: (-0.3908, -1.7049, 5.1889, -1.8535, -0.0317)}
PEREZ_X = {2: (-0.2978, -0.1322, 0.2117, -1.0271, 0.0386), 6: (-0.375, -0.3982, 0.2101, -1.2835, 0.0254)}
PEREZ_YC = {2: (-0.2942, -0.1808, 0.1944, -1.7419, 0.0311), 6: (-0.361, -0.5608, 0.1628, -1.9183, -0.0125)}


@pytest.mark.parametrize("t", [2, 6])
def test_perez_coefficients_match_the_appendix(t):
    c = sky.perez_coefficients(t)
    np.testing.assert_allclose(c["Y"], PEREZ_Y[t], atol=1e-12)
    np.testing.assert_allclose(c["x"], PEREZ_X[t], atol=1e-12)
    np.testing.assert_allclose(c["y"], PEREZ_YC[t], atol=1e-12)


def _zenith_luminance_by_hand(t, theta_s):
    chi = (4 / 9 - t / 120) * (math.pi - 2 * theta_s)
    return (4.0453 * t - 4.9710) * math.tan(chi) - 0.2155 * t + 2.4192


@pytest.mark.parametrize("t, theta_s", [(2, 0.0), (2, math.radians(60)), (6, math.radians(30)), (6, math.pi / 2)])
def test_zenith_luminance_matches_the_formula(t, theta_s):
    assert sky.zenith_luminance(t, theta_s) == pytest.approx(_zenith_luminance_by_hand(t, theta_s), rel=1e-12)


def test_zenith_luminance_worked_values():
    # T = 2, sun 30 degrees high: chi = (4/9 - 1/60)(pi/3) = 0.447968, tan = 0.480551
    assert sky.zenith_luminance(2, math.radians(60)) == pytest.approx(3.1196 * 0.480551 + 1.9882, abs=1e-4)
    # the sun at the horizon: chi = 0, Y_z = 2.4192 - 0.2155 T
    assert sky.zenith_luminance(6, math.pi / 2) == pytest.approx(1.1262, abs=1e-12)


def test_zenith_chromaticity_matches_the_cubics():
    t, th = 3.0, math.radians(45)
    x = ((0.00166 * th**3 - 0.00375 * th**2 + 0.00209 * th) * t * t
         + (-0.02903 * th**3 + 0.06377 * th**2 - 0.03202 * th + 0.00394) * t
         + (0.11693 * th**3 - 0.21196 * th**2 + 0.06052 * th + 0.25886))
    y = ((0.00275 * th**3 - 0.00610 * th**2 + 0.00317 * th) * t * t
         + (-0.04214 * th**3 + 0.08970 * th**2 - 0.04153 * th + 0.00516) * t
         + (0.15346 * th**3 - 0.26756 * th**2 + 0.06670 * th + 0.26688))
    assert sky.zenith_chromaticity(t, th) == pytest.approx((x, y), rel=1e-12)
    assert 0.22 < x < 0.30 and 0.22 < y < 0.32  # a bluish white


def _perez_by_hand(theta, gamma, a, b, c, d, e):
    return (1 + a * math.exp(b / math.cos(theta))) * (1 + c * math.exp(d * gamma) + e * math.cos(gamma) ** 2)


def test_luminance_over_zenith_is_the_perez_ratio():
    t, el, az = 4.0, 35.0, 20.0
    theta_s = math.radians(90 - el)
    view_el, view_az = 20.0, 100.0
    v, s = _dir(view_el, view_az), _dir(el, az)
    gamma = math.acos(float(v @ s))
    theta = math.radians(90 - view_el)
    ratio = _perez_by_hand(theta, gamma, *_perez_y_at(t)) / _perez_by_hand(0.0, theta_s, *_perez_y_at(t))
    _, _, Y = sky.sky_xyY(np.array([v, [0, 0, 1.0]]), el, az, t)
    assert Y[1] == pytest.approx(1000 * _zenith_luminance_by_hand(t, theta_s), rel=1e-12)
    assert Y[0] / Y[1] == pytest.approx(ratio, rel=1e-9)


def _perez_y_at(t):
    rows = [(0.1787, -1.4630), (-0.3554, 0.4275), (-0.0227, 5.3251), (0.1206, -2.5771), (-0.0670, 0.3703)]
    return [a * t + b for a, b in rows]


def test_xyz_matrix_takes_d65_to_white():
    np.testing.assert_allclose(sky.XYZ_TO_SRGB @ [0.95047, 1.0, 1.08883], [1, 1, 1], atol=2e-3)


def _sphere(n=60):
    el, az = np.meshgrid(np.linspace(-90, 90, n), np.linspace(-180, 180, 2 * n))
    return np.stack([np.cos(np.radians(el)) * np.cos(np.radians(az)),
                     np.cos(np.radians(el)) * np.sin(np.radians(az)), np.sin(np.radians(el))], axis=-1)


@pytest.mark.parametrize("elevation", [0.0, 0.001, 5.0, 30.0, 89.999, 90.0, -5.0])
@pytest.mark.parametrize("turbidity", [sky.MIN_TURBIDITY, 3.0, sky.MAX_TURBIDITY])
def test_finite_everywhere_and_not_negative(elevation, turbidity):
    d = _sphere()
    with np.errstate(all="raise", under="ignore"):
        rgb = sky.sky_radiance(d, elevation, 40.0, turbidity, intensity=35.0)
    assert rgb.shape == d.shape
    assert np.all(np.isfinite(rgb)) and np.all(rgb >= 0)
    assert rgb.max() > 0


def test_below_the_horizon_sees_the_horizon_and_straight_down_is_finite():
    up = sky.sky_radiance(np.array([_dir(0.0, 70.0), [0, 0, -1.0]]), 30.0, 10.0, 3.0)
    down = sky.sky_radiance(np.array([_dir(-40.0, 70.0)]), 30.0, 10.0, 3.0)
    np.testing.assert_allclose(down[0], up[0], rtol=1e-12)
    assert np.all(np.isfinite(up[1]))


def test_symmetric_about_the_sun_azimuth_plane():
    az = 25.0
    offsets = np.array([10.0, 45.0, 90.0, 160.0])
    left = np.array([_dir(e, az + o) for e in (5.0, 30.0, 70.0) for o in offsets])
    right = np.array([_dir(e, az - o) for e in (5.0, 30.0, 70.0) for o in offsets])
    np.testing.assert_allclose(sky.sky_radiance(left, 40.0, az, 3.0), sky.sky_radiance(right, 40.0, az, 3.0), rtol=1e-9)


def test_brighter_towards_the_sun():
    el, az = 30.0, 0.0
    azimuths = [0.0, 30.0, 60.0, 90.0, 120.0]  # at the sun's elevation, moving away from it
    _, _, Y = sky.sky_xyY(np.array([_dir(el, a) for a in azimuths]), el, az, 3.0)
    assert np.all(np.diff(Y) < 0)
    # the circumsolar region is several times the zenith
    _, _, Yz = sky.sky_xyY(np.array([[0, 0, 1.0]]), el, az, 3.0)
    assert Y[0] > 3 * Yz[0]


def test_clear_sky_is_blue_at_the_zenith():
    rgb = sky.sky_radiance(np.array([[0, 0, 1.0]]), 45.0, 0.0, 2.5)[0]
    assert rgb[2] > rgb[1] > rgb[0]


def test_unit_is_the_sun_intensity_over_the_direct_normal_illuminance():
    t_v, white = sky._zenith_sun()
    assert 0.7 < t_v < 0.9  # one air mass of clear air
    assert 95_000 < sky.SOLAR_ILLUMINANCE * t_v < 115_000  # clear-sky direct normal illuminance, lux
    assert sky.luminance_scale(35.0) == pytest.approx(35.0 / (sky.SOLAR_ILLUMINANCE * t_v), rel=1e-12)
    d = np.array([_dir(50.0, 10.0), [0, 0, 1.0]])
    np.testing.assert_allclose(sky.sky_radiance(d, 30.0, 0.0, 3.0, intensity=70.0),
                               2 * sky.sky_radiance(d, 30.0, 0.0, 3.0, intensity=35.0), rtol=1e-12)
    # balanced by the zenith sun's white, the radiance's luminance is the model's, scaled
    x, y, Y = sky.sky_xyY(d, 30.0, 0.0, 3.0)
    rgb = sky.sky_radiance(d, 30.0, 0.0, 3.0, intensity=35.0) * white
    lum = (np.linalg.inv(sky.XYZ_TO_SRGB) @ rgb.T)[1]
    np.testing.assert_allclose(lum, Y * sky.luminance_scale(35.0), rtol=1e-9)
    # the zenith sun's white has luminance 1, like sun_color(90)
    assert (np.linalg.inv(sky.XYZ_TO_SRGB) @ white)[1] == pytest.approx(1.0, abs=2e-3)


def test_the_scene_takes_the_sky_and_the_tone_map():
    from cavis.errors import CavisError
    from cavis.scene import default_scene, scene_from_toml, scene_to_toml

    s = default_scene().replace(**{"background.kind": "sky", "background.turbidity": 4.5, "render.tone_map": "filmic"})
    assert scene_from_toml(scene_to_toml(s)) == s
    assert default_scene().background.turbidity == 3.0 and default_scene().render.tone_map == "none"
    for key, value, match in (("background.turbidity", 1.9, "turbidity"), ("background.turbidity", 10.5, "turbidity"),
                              ("render.tone_map", "reinhard", "tone_map")):
        with pytest.raises(CavisError, match=match):
            default_scene().replace(**{key: value})


def _sky_scene(**values):
    import cavis

    return cavis.default_scene().replace(**{"camera.width": 80, "camera.height": 60, "background.kind": "sky",
                                            **values})


@pytest.mark.gl
@pytest.mark.parametrize("renderer, scattering", [("numpy", "single"), ("vtk", "single"), ("vtk", "multiple"),
                                                  ("vtk-march", "single"), ("vtk-march", "multiple")])
def test_every_renderer_draws_the_physical_sky(renderer, scattering):
    """Where no cloud is, each renderer shows the sky of background_image (the sun passed along), finite and blue."""
    from cavis.gl import available_backends
    from cavis.metaball import MetaballSet
    from cavis.render import make_renderer
    from cavis.render.background import background_image
    from cavis.render.camera import EyeCamera
    from cavis.render.image import cloud_mask

    if renderer != "numpy" and not available_backends():
        pytest.skip("no OpenGL library")
    sc = _sky_scene(**{"render.renderer": renderer, "optics.scattering": scattering})
    expected = background_image(sc.background, EyeCamera.from_scene(sc.camera), sc.sun)
    from cavis.pipeline import FrameSource, Timeline, simulate_cld

    timeline = Timeline.from_scene(sc, 1)
    balls = FrameSource(sc, simulate_cld(sc, timeline.last_step), timeline).metaballs(0)
    with make_renderer(sc) as r:
        empty = r.render(MetaballSet.empty(float(balls.radius)))
        image = r.render(balls)
    np.testing.assert_allclose(empty, expected, rtol=2e-3, atol=1e-5)  # float32 against float64
    assert np.all(np.isfinite(image))
    clouds = cloud_mask(image, expected)
    assert 0.02 < clouds.mean() < 0.9  # clouds, and sky around them
    top = expected[: sc.camera.height // 4][~clouds[: sc.camera.height // 4]]
    assert np.all(top[:, 2] > top[:, 0])  # a blue sky above


@pytest.mark.slow
def test_a_render_warns_once_when_its_clouds_clip_and_the_filmic_curve_keeps_them(tmp_path):
    import subprocess
    import sys

    from cavis.scene import scene_to_toml

    sc = _sky_scene(**{"background.kind": "gradient", "optics.scattering": "multiple", "render.renderer": "vtk",
                       "animation.duration": 2 / 24})
    said = {}
    for name, tone in (("none", "none"), ("filmic", "filmic")):
        path = tmp_path / f"{name}.toml"
        path.write_text(scene_to_toml(sc.replace(**{"render.tone_map": tone})))
        out = subprocess.run([sys.executable, "-m", "cavis", "render", str(path), "--out", str(tmp_path / name),
                              "--video", "none", "--no-progress"], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        said[name] = out.stderr
    warnings = [line for line in said["none"].splitlines() if "clip" in line]
    assert len(warnings) == 1 and "render.tone_map" in warnings[0], said["none"]
    assert "clip" not in said["filmic"], said["filmic"]
