"""The second built-in scene, ``default_scene("realistic")``: the paper's with daylight, and its goals (issue 27).

Front-lit (the paper's sun) and back-lit (sun azimuth 90, elevation 12, g = 0.85):
at most 0.5 % of the cloud pixels clip and at most 1 % are darker than 30/255 in
every channel. The paper's own model, back-lit, has 42 % of them that dark.
"""

import numpy as np
import pytest

from cavis.cli import main
from cavis.errors import CavisError
from cavis.gl import available_backends
from cavis.pipeline import FrameSource, Timeline, simulate_cld
from cavis.render import make_renderer
from cavis.render.background import background_image
from cavis.render.camera import EyeCamera
from cavis.render.image import cloud_mask, scene_exposure, to_srgb8
from cavis.scene import BUILT_IN_SCENES, default_scene, scene_to_dict

needs_gl = pytest.mark.skipif(not available_backends(), reason="no OpenGL library")

#: what the realistic scene changes in the paper's, and nothing else
CHANGES = {
    ("optics", "scattering"): "multiple",
    ("optics", "sky_light"): True,
    ("background", "kind"): "sky",
    ("render", "exposure"): "auto",
    ("render", "tone_map"): "filmic",
}

BACK_LIT = {"sun.azimuth": 90.0, "sun.elevation": 12.0, "optics.g": 0.85}


def flat(scene):
    return {(section, key): value for section, table in scene_to_dict(scene).items() if isinstance(table, dict)
            for key, value in table.items()}


def test_the_realistic_scene_is_the_papers_with_daylight_and_nothing_else():
    paper, real = flat(default_scene()), flat(default_scene("realistic"))
    differ = {k: real[k] for k in real if real[k] != paper.get(k)}
    assert differ == CHANGES
    assert default_scene("paper") == default_scene()
    assert BUILT_IN_SCENES[0] == "paper"


def test_an_unknown_built_in_scene_is_one_line():
    with pytest.raises(CavisError, match=r"unknown built-in scene 'sunset' \(known: paper, realistic\)"):
        default_scene("sunset")


def cloud_pixels(scene):
    """Frame 0 of ``scene`` as it is written (its exposure and tone map), and its cloud pixels' mask."""
    timeline = Timeline.from_scene(scene, 1)
    source = FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)
    with make_renderer(scene) as renderer:
        image = renderer.render(source.metaballs(0))
    sky = background_image(scene.background, EyeCamera.from_scene(scene.camera), scene.sun)
    cloud = cloud_mask(image, sky)
    assert cloud.mean() > 0.1  # the frame has clouds to judge
    return to_srgb8(image, scene_exposure(scene, image, sky), scene.render.tone_map), cloud


@needs_gl
@pytest.mark.gl
@pytest.mark.parametrize("light", ["front", "back"])
def test_realistic_frames_neither_clip_nor_go_black(light):
    scene = default_scene("realistic")
    pixels, cloud = cloud_pixels(scene.replace(**BACK_LIT) if light == "back" else scene)
    clipped = np.any(pixels == 255, axis=-1)[cloud].mean()
    dark = (pixels.max(axis=-1) < 30)[cloud].mean()
    assert clipped <= 0.005 and dark <= 0.01, (clipped, dark)  # measured: 0 and 0 (400 x 300, frame 0)


@needs_gl
@pytest.mark.gl
def test_the_papers_model_back_lit_has_the_black_cores_the_realistic_one_removes():
    pixels, cloud = cloud_pixels(default_scene().replace(**BACK_LIT))
    assert (pixels.max(axis=-1) < 30)[cloud].mean() > 0.2  # measured 0.42: the test above is not trivially met


@needs_gl
@pytest.mark.gl
def test_cavis_demo_renders_the_realistic_scene_and_says_its_exposure(tmp_path, capsys):
    assert main(["demo", "--scene", "realistic", "--frames", "1", "--video", "none", "--no-progress",
                 "--out", str(tmp_path / "demo")]) == 0
    said = capsys.readouterr().out
    assert "1 frames in" in said and "(metered on frame 0)" in said, said
    assert (tmp_path / "demo" / "frames" / "frame_00000.png").is_file()
