"""``render.exposure = "auto"``: metered once, on the animation's first frame; the same bytes however rendered."""

import json

import numpy as np
import pytest
from PIL import Image

from cavis.errors import CavisError
from cavis.pipeline import MANIFEST, FrameSource, SequentialExecutor, Timeline, frame_path, render_animation, simulate_cld
from cavis.render import make_renderer
from cavis.render.background import background_image
from cavis.render.camera import EyeCamera
from cavis.render.image import scene_exposure
from cavis.scene import scene_from_toml, scene_to_toml

from test_pipeline import small_scene


def auto(**changes):
    return small_scene(**{"render.exposure": "auto", **changes})


def pixels(path):
    return np.asarray(Image.open(path))


def metered_by_hand(scene):
    """The meter written from its definition: 0.9911 (the radiance encoded as 255) over the 99th
    percentile of the largest channel of frame 0's cloud pixels (tone map "none")."""
    timeline = Timeline.from_scene(scene)
    source = FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)
    with make_renderer(scene) as renderer:
        image = np.asarray(renderer.render(source.metaballs(0)), dtype=np.float64)
    sky = background_image(scene.background, EyeCamera.from_scene(scene.camera), scene.sun)
    cloud = np.any(np.abs(image - sky) > 1e-4 * (1 + np.abs(sky)), axis=-1)
    assert cloud.sum() > 50  # the first frame has clouds to meter
    top = ((254.5 / 255 + 0.055) / 1.055) ** 2.4
    return top / np.percentile(image[cloud].max(axis=1), 99)


def test_auto_is_a_scene_value_that_survives_a_toml_round_trip():
    scene = auto()
    assert scene.render.exposure == "auto"
    assert scene_from_toml(scene_to_toml(scene)).render.exposure == "auto"
    assert scene_from_toml('[render]\nexposure = "auto"\n').render.exposure == "auto"
    assert scene_from_toml("[render]\nexposure = 2\n").render.exposure == 2.0


@pytest.mark.parametrize("value", ["bright", "Auto", "", 0, -1.5, True])
def test_other_exposures_are_refused_in_one_line(value):
    text = f"[render]\nexposure = {json.dumps(value)}\n"
    with pytest.raises(CavisError, match="render.exposure") as info:
        scene_from_toml(text)
    assert "\n" not in str(info.value)
    with pytest.raises(CavisError, match="render.exposure"):
        small_scene(**{"render.exposure": value})


def test_a_number_is_the_exposure_and_nothing_is_metered():
    def never():
        raise AssertionError("a numeric exposure rendered a frame to meter")

    assert scene_exposure(small_scene(**{"render.exposure": 0.7}), never) == 0.7


def test_auto_meters_frame_0_once_and_every_frame_takes_that_value(tmp_path):
    scene = auto()
    expected = metered_by_hand(scene)
    out = render_animation(scene, tmp_path / "auto", video="none", progress=False)
    recorded = json.loads((tmp_path / "auto" / MANIFEST).read_text())["exposure"]
    assert recorded == pytest.approx(expected, rel=1e-9)
    assert expected != pytest.approx(1.0, rel=0.05)  # the meter moved the exposure: the comparison below tells
    fixed = render_animation(small_scene(**{"render.exposure": recorded}), tmp_path / "fixed", video="none",
                             progress=False)
    for a, b in zip(out["frames"], fixed["frames"]):
        assert np.array_equal(pixels(a), pixels(b)), a.name  # one value for every frame: no pumping
    plain = pixels(render_animation(small_scene(), tmp_path / "one", n_frames=1, video="none",
                                    progress=False)["frames"][0])
    assert not np.array_equal(pixels(out["frames"][0]), plain)


def test_frames_do_not_depend_on_which_frames_were_rendered_before(tmp_path):
    scene = auto()
    whole = render_animation(scene, tmp_path / "whole", video="none", progress=False)["frames"]
    n = len(whole)
    for gone in ([0, 2], [n - 1]):  # the metered frame itself, or only a later one, missing
        run = tmp_path / f"run-{gone[0]}"
        render_animation(scene, run, video="none", progress=False)
        for f in gone:
            frame_path(run, f).unlink()
        again = render_animation(scene, run, video="none", progress=False)
        assert again["rendered"] == len(gone)
        for a, b in zip(whole, again["frames"]):
            assert a.read_bytes() == b.read_bytes(), (gone, a.name)
    first = render_animation(scene, tmp_path / "first", n_frames=1, video="none", progress=False)["frames"][0]
    assert first.read_bytes() == whole[0].read_bytes()  # a shorter render of the same scene meters the same frame


def test_a_custom_executor_meters_through_its_first_frame(tmp_path):
    calls = []

    class Counting(SequentialExecutor):
        def first_frame(self, scene, cld_steps, timeline):
            calls.append(len(cld_steps))
            return super().first_frame(scene, cld_steps, timeline)

    scene = auto()
    render_animation(scene, tmp_path / "a", video="none", progress=False, executor=Counting())
    assert len(calls) == 1
    render_animation(scene, tmp_path / "a", video="none", progress=False, executor=Counting())
    assert len(calls) == 1  # nothing to render: nothing metered
