"""Sun direction and color, the sky, and sRGB output."""

import imageio.v3 as iio
import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.render import background, image, sun
from cavis.render.camera import EyeCamera
from cavis.scene import Background, Sun

from .helpers import scene


def test_sun_direction_is_unit_and_points_at_elevation_azimuth():
    d = sun.sun_direction(30.0, 90.0)
    np.testing.assert_allclose(d, [0.0, np.cos(np.radians(30)), 0.5], atol=1e-15)
    np.testing.assert_allclose(sun.light_direction(Sun(elevation=30.0, azimuth=90.0)), -d)


def test_air_mass_limits():
    assert sun.air_mass(90.0) == pytest.approx(1.0, abs=1e-3)
    assert 35 < sun.air_mass(0.0) < 40
    assert sun.air_mass(-10.0) == sun.air_mass(0.0)


def test_sun_color_white_at_zenith_warm_and_dim_when_low():
    np.testing.assert_allclose(sun.sun_color(90.0), [1.0, 1.0, 1.0], rtol=1e-12)
    elevations = [80.0, 40.0, 20.0, 10.0, 5.0]
    colors = np.array([sun.sun_color(e) for e in elevations])
    luminance = colors @ [0.2126, 0.7152, 0.0722]
    warmth = colors[:, 0] / colors[:, 2]
    assert np.all(np.diff(luminance) < 0)  # dimmer as the sun sinks
    assert np.all(np.diff(warmth) > 0)  # redder as the sun sinks
    assert np.all(colors >= 0)


def test_sun_irradiance_uses_color_and_intensity():
    np.testing.assert_allclose(sun.sun_irradiance(Sun(color=(0.5, 1.0, 2.0), intensity=3.0)), [1.5, 3.0, 6.0])
    np.testing.assert_allclose(sun.sun_irradiance(Sun(elevation=90.0, intensity=2.0)), [2.0, 2.0, 2.0])


def test_gradient_sky_runs_from_horizon_to_zenith():
    bg = Background(kind="gradient", horizon=(1.0, 0.5, 0.0), zenith=(0.0, 0.5, 1.0))
    dirs = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, 0, -1.0], [np.sqrt(0.75), 0, 0.5]])
    np.testing.assert_allclose(
        background.background_radiance(bg, dirs), [[1, 0.5, 0], [0, 0.5, 1], [1, 0.5, 0], [0.5, 0.5, 0.5]]
    )
    const = Background(kind="constant", color=(0.1, 0.2, 0.3))
    np.testing.assert_allclose(background.background_radiance(const, dirs), np.tile([0.1, 0.2, 0.3], (4, 1)))


def test_sky_image_is_brighter_at_the_horizon_row_order_top_first():
    sc = scene(width=8, height=40, **{"camera.position": (0.0, 0.0, 0.0), "camera.focal_point": (0.0, 1.0, 0.2)})
    img = background.background_image(sc.background, EyeCamera.from_scene(sc.camera))
    assert img.shape == (40, 8, 3)
    # default sky: zenith darker than horizon; row 0 (top) looks highest
    assert img[0, 4].sum() < img[-1, 4].sum()


def _srgb_reference(x):
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def test_to_srgb8_matches_the_srgb_formula_with_exposure(tmp_path):
    lin = np.linspace(0, 1.2, 3 * 5 * 3).reshape(3, 5, 3)
    out = image.to_srgb8(lin, exposure=0.5)
    expected = np.round(255 * _srgb_reference(np.clip(lin * 0.5, 0, 1))).astype(np.uint8)
    np.testing.assert_array_equal(out, expected)
    path = tmp_path / "x.png"
    image.write_png(path, lin, exposure=0.5)
    np.testing.assert_array_equal(iio.imread(path), expected)
    assert [p.name for p in tmp_path.iterdir()] == ["x.png"]  # no temporary left


def test_to_srgb8_rejects_bad_input():
    with pytest.raises(CavisError, match="H, W, 3"):
        image.to_srgb8(np.zeros((3, 4)))
    with pytest.raises(CavisError, match="exposure"):
        image.to_srgb8(np.zeros((3, 4, 3)), exposure=0.0)
    assert image.to_srgb8(np.full((1, 1, 3), np.nan)).max() == 0


def test_to_srgb8_table_equals_colour_science_on_a_fine_grid():
    import colour

    lin = np.concatenate([np.linspace(0.0, 1.0, 600_000), np.geomspace(1e-12, 0.01, 600_000)]).reshape(-1, 400, 3)
    direct = np.round(np.asarray(colour.cctf_encoding(lin, function="sRGB")) * 255.0).astype(np.uint8)
    # every one of the 256 codes is hit, and the table gives the same code for every value
    assert len(np.unique(direct)) == 256
    np.testing.assert_array_equal(image.to_srgb8(lin), direct)
    # out of range, NaN and infinities are clipped, not wrapped around
    odd = np.array([[[-1.0, np.nan, np.inf], [2.0, -np.inf, 1.0]]])
    np.testing.assert_array_equal(image.to_srgb8(odd), [[[0, 0, 255], [255, 0, 255]]])


def test_colour_science_does_not_change_numpy_printing():
    import subprocess
    import sys

    code = (
        "import numpy as np; from cavis.render.sun import sun_color; from cavis.render.image import to_srgb8;"
        "sun_color(30.0); to_srgb8(np.zeros((1, 1, 3)));"
        "assert np.get_printoptions()['legacy'] is False, np.get_printoptions()"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_png_frames_say_they_are_srgb(tmp_path):
    """The sRGB chunk (perceptual intent) and the gAMA/cHRM fallback the PNG specification asks for."""
    import struct
    import zlib

    from PIL import Image

    from cavis.render.image import write_png

    write_png(tmp_path / "f.png", np.full((4, 5, 3), 0.25))
    data = (tmp_path / "f.png").read_bytes()
    chunks, pos = {}, 8
    while pos < len(data):
        (length,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        assert struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])[0] == zlib.crc32(kind + body)
        chunks.setdefault(kind, body)
        order = list(chunks)
        pos += 12 + length
    assert chunks[b"sRGB"] == b"\x00"
    assert struct.unpack(">I", chunks[b"gAMA"])[0] == 45455
    assert struct.unpack(">8I", chunks[b"cHRM"])[:2] == (31270, 32900)  # D65 white
    assert order.index(b"sRGB") < order.index(b"IDAT")
    with Image.open(tmp_path / "f.png") as img:
        assert img.info.get("srgb") == 0 and img.mode == "RGB"
        assert np.asarray(img)[0, 0, 0] == 137  # 0.25 encoded


def test_the_physical_sky_needs_the_sun_and_is_the_preetham_model():
    from types import SimpleNamespace

    from cavis.render import sky

    bg = SimpleNamespace(kind="sky", turbidity=4.0)  # the scene's Background gains turbidity with kind "sky"
    s = Sun(elevation=25.0, azimuth=-30.0, intensity=35.0)
    dirs = np.array([[0, 0, 1.0], [1.0, 0, 0], [0.6, -0.8, 0.0]])
    np.testing.assert_allclose(background.background_radiance(bg, dirs, s),
                               sky.sky_radiance(dirs, 25.0, -30.0, 4.0, 35.0))
    with pytest.raises(CavisError, match="sun"):
        background.background_radiance(bg, dirs)
    cam = EyeCamera.from_scene(scene(width=6, height=4).camera)
    assert background.background_image(bg, cam, s).shape == (4, 6, 3)


def test_hemisphere_radiance_of_each_kind():
    from types import SimpleNamespace

    const = Background(kind="constant", color=(0.1, 0.2, 0.3))
    up, down = background.hemisphere_radiance(const)
    np.testing.assert_allclose(up, 2 * np.pi * np.array([0.1, 0.2, 0.3]))
    np.testing.assert_allclose(down, up)
    grad = Background(kind="gradient", horizon=(1.0, 0.5, 0.0), zenith=(0.0, 0.5, 1.0))
    up, down = background.hemisphere_radiance(grad)
    np.testing.assert_allclose(up, np.pi * np.array([1.0, 1.0, 1.0]))
    np.testing.assert_allclose(down, 2 * np.pi * np.array([1.0, 0.5, 0.0]))
    # the physical sky: the quadrature converges, and agrees with uniform random directions
    as_sky = SimpleNamespace(kind="sky", turbidity=3.0)
    s = Sun(elevation=40.0, azimuth=10.0, intensity=1.0)
    up, down = background.hemisphere_radiance(as_sky, s)
    dense_up, dense_down = background.hemisphere_radiance(as_sky, s, nodes=200)
    np.testing.assert_allclose(up, dense_up, rtol=2e-3)
    np.testing.assert_allclose(down, dense_down, rtol=1e-3)
    rng = np.random.default_rng(3)
    v = rng.standard_normal((400_000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[:, 2] = np.abs(v[:, 2])
    np.testing.assert_allclose(2 * np.pi * background.background_radiance(as_sky, v, s).mean(axis=0), up, rtol=1e-2)
