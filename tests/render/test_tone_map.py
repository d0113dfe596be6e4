"""Tone mapping before the sRGB encoding, and the warning when the clouds clip (issue 27)."""

import hashlib
import warnings

import imageio.v3 as iio
import numpy as np
import pytest

from cavis.errors import CavisError, CavisWarning
from cavis.render import image


def _ramp():
    rng = np.random.default_rng(7)
    x = np.concatenate([np.linspace(-0.5, 2.5, 200001), rng.gamma(0.7, 0.5, 300000),
                        [np.nan, np.inf, -np.inf, 0.0031308, 1.0]]).astype(np.float32)
    return x[: len(x) // 3 * 3].reshape(1, -1, 3)


# sha256 of to_srgb8(_ramp(), exposure) as cavis wrote it before tone maps existed (commit ea69acd)
BEFORE = {
    1.0: "26d85bf4cce37daa50464d64e8eeaf4dfb7bc35d723091d7965ca2a39f889057",
    0.37: "5ab6be7d1653d58df4b2fe2667ee6165a33ded409429bff109cbf8de38a00cdc",
    3.0: "640dd618da0a1be5792cefe4f9f6065ee4bb922cc30765a8adf4292306ddc15c",
}


@pytest.mark.parametrize("exposure", sorted(BEFORE))
def test_none_keeps_the_bytes(exposure):
    x = _ramp()
    out = image.to_srgb8(x, exposure, tone_map="none")
    assert hashlib.sha256(out.tobytes()).hexdigest() == BEFORE[exposure]
    np.testing.assert_array_equal(out, image.to_srgb8(x, exposure))


def _aces_by_hand(x):
    return x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14) / (2.51 / 2.43)


def test_filmic_is_the_narkowicz_curve_over_its_limit():
    x = np.array([0.0, 0.01, 0.18, 1.0, 4.0, 16.0])
    np.testing.assert_allclose(image.tone_map_curve(x, "filmic"), _aces_by_hand(x), rtol=1e-12)
    # f(1) = 2.54 / 3.16 * 2.43 / 2.51
    assert image.tone_map_curve(np.array(1.0), "filmic") == pytest.approx(0.778178, abs=1e-6)
    np.testing.assert_array_equal(image.tone_map_curve(x, "none"), x)


def test_filmic_is_monotone_from_zero_and_never_reaches_white():
    x = np.concatenate([[0.0], np.geomspace(1e-6, 1e6, 20001)])
    f = image.tone_map_curve(x, "filmic")
    assert f[0] == 0.0
    assert np.all(np.diff(f) > 0)
    assert np.all(f < 1.0)
    assert image.tone_map_curve(np.array(16.0), "filmic") < 0.99  # 16 x white still short of white


def test_filmic_bytes_keep_detail_where_none_clips():
    lin = np.linspace(0, 16, 3 * 200).reshape(1, 200, 3)
    none, film = image.to_srgb8(lin, 1.0, "none"), image.to_srgb8(lin, 1.0, "filmic")
    assert np.mean(none == 255) > 0.9
    assert np.all(np.diff(film.ravel().astype(int)) >= 0) and film.max() < 255
    assert film[0, 0, 0] == 0


def test_write_png_tone_maps(tmp_path):
    lin = np.linspace(0, 3, 3 * 4 * 3).reshape(3, 4, 3)
    image.write_png(tmp_path / "f.png", lin, exposure=0.5, tone_map="filmic")
    np.testing.assert_array_equal(iio.imread(tmp_path / "f.png"), image.to_srgb8(lin, 0.5, "filmic"))


def test_unknown_tone_map_is_refused():
    with pytest.raises(CavisError, match="tone map"):
        image.to_srgb8(np.zeros((2, 2, 3)), 1.0, "reinhard")


def test_clipping_counts_only_cloud_pixels_at_the_top_code():
    bg = np.full((10, 10, 3), 2.0)  # a sky brighter than white is no cloud pixel
    img = bg.copy()
    img[:2] = 0.5  # 20 cloud pixels, none clipped
    img[2, :3] = (1.2, 0.4, 0.4)  # 3 clipped in red
    assert image.clipped_fraction(img, bg) == (3, 23)
    assert image.clipped_fraction(img, bg, exposure=0.5) == (0, 23)
    assert image.clipped_fraction(img, bg, tone_map="filmic") == (0, 23)


def test_warn_clipping_one_line_above_one_percent():
    bg = np.zeros((10, 10, 3))
    img = np.full((10, 10, 3), 0.5)
    img[0, 0] = 3.0  # 1 % exactly: silent
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert image.warn_clipping(img, bg) == pytest.approx(0.01)
        assert image.warn_clipping(bg, bg) == 0.0  # no clouds
    img[0, 1] = 3.0
    with pytest.warns(CavisWarning, match=r"2\.0 % of the cloud pixels \(2 of 100\)") as rec:
        image.warn_clipping(img, bg)
    assert len(rec) == 1 and "\n" not in str(rec[0].message)


@pytest.fixture(scope="module")
def paper_frames():
    """The paper scene after its warm-up (200 x 150, NumPy billboards): single and multiple scattering, and its sky."""
    from cavis.bench.render import bench_scene, scene_state
    from cavis.render import make_renderer
    from cavis.render.background import background_image
    from cavis.render.camera import EyeCamera

    sc = bench_scene("paper", quick=True).replace(**{"render.renderer": "numpy"})
    balls = scene_state(sc)
    frames = {}
    for scattering in ("single", "multiple"):
        with make_renderer(sc.replace(**{"optics.scattering": scattering})) as r:
            frames[scattering] = r.render(balls)
    return sc, frames, background_image(sc.background, EyeCamera.from_scene(sc.camera))


def test_the_warning_fires_on_multiple_scattering_and_not_with_filmic(paper_frames):
    sc, frames, bg = paper_frames
    exposure = sc.render.exposure
    with pytest.warns(CavisWarning, match="clip"):
        share = image.warn_clipping(frames["multiple"], bg, exposure)
    assert share > 0.5  # the issue: multiple scattering comes out white
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert image.warn_clipping(frames["multiple"], bg, exposure, "filmic") == 0.0
        assert image.warn_clipping(frames["single"], bg, exposure, "filmic") == 0.0
        # the paper scene clips ~2 % of its cloud pixels in red at exposure 1 (its warm 30 degree sun):
        # 0.8 keeps them all
        assert image.warn_clipping(frames["single"], bg, 0.8 * exposure) == 0.0
    assert 0.0 < image.clipped_fraction(frames["single"], bg, exposure)[0] / image.clipped_fraction(
        frames["single"], bg, exposure)[1] < 0.05


def test_write_npy_keeps_the_radiance(tmp_path):
    lin = np.linspace(0, 9, 3 * 4 * 3, dtype=np.float32).reshape(3, 4, 3)
    image.write_npy(tmp_path / "f.npy", lin)
    np.testing.assert_array_equal(np.load(tmp_path / "f.npy"), lin)
    assert [p.name for p in tmp_path.iterdir()] == ["f.npy"]
    with pytest.raises(CavisError, match="H, W, 3"):
        image.write_npy(tmp_path / "g.npy", np.zeros((3, 4)))


def test_auto_exposure_leaves_one_percent_to_clip():
    rng = np.random.default_rng(0)
    lin = rng.gamma(2.0, 1.0, (50, 40, 3))
    e = image.auto_exposure(lin)
    assert np.mean(np.any(lin * e > image.TOP_CODE_RADIANCE, axis=-1)) == pytest.approx(0.01, abs=2e-3)
    top = image.TOP_CODE_RADIANCE
    assert image.to_srgb8(np.array([[[top - 1e-6, top + 1e-6, 1.0]]])).tolist() == [[[254, 255, 255]]]
    assert image.auto_exposure(np.zeros((4, 4, 3))) == 1.0
    # only the cloud pixels count where a background is given
    bg = np.full((50, 40, 3), 100.0)
    img = bg.copy()
    img[:10] = 2.0
    assert image.auto_exposure(img, bg) == pytest.approx(image.TOP_CODE_RADIANCE / 2)
    # filmic: the key over the geometric mean luminance
    assert image.auto_exposure(np.full((2, 2, 3), 0.36), tone_map="filmic", key=0.18) == pytest.approx(0.5)


def test_auto_exposure_fits_the_multiple_scattering_frame(paper_frames):
    sc, frames, bg = paper_frames
    e = image.auto_exposure(frames["multiple"], bg)
    clipped, cloud = image.clipped_fraction(frames["multiple"], bg, e)
    assert clipped / cloud <= 0.011
    assert 0.1 < e < 0.5  # the issue: 0.15 ... 0.25 bring the clouds back
