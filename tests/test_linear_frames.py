"""``render_animation(..., linear=True)`` / ``cavis render --linear``: each frame's radiance beside its PNG."""

import numpy as np
import pytest
from PIL import Image

from cavis.cli import main
from cavis.pipeline import (FrameSource, SequentialExecutor, Timeline, frame_path, linear_done, linear_path,
                            render_animation, simulate_cld)
from cavis.render import make_renderer
from cavis.render.image import to_srgb8

from test_pipeline import SMALL, small_scene, write_scene


def test_each_frame_has_its_radiance_and_the_png_is_its_encoding(tmp_path):
    scene = small_scene(**{"render.exposure": 1.3, "render.tone_map": "filmic"})
    out = render_animation(scene, tmp_path, video="none", progress=False, linear=True)
    timeline = Timeline.from_scene(scene)
    source = FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)
    with make_renderer(scene) as renderer:
        for f, png in enumerate(out["frames"]):
            radiance = np.load(linear_path(tmp_path, f))
            assert radiance.dtype == np.float32 and radiance.shape == (48, 64, 3)
            np.testing.assert_array_equal(radiance, renderer.render(source.metaballs(f)))  # before exposure
            assert np.array_equal(np.asarray(Image.open(png)), to_srgb8(radiance, 1.3, "filmic"))
    assert radiance.max() > 0


def test_a_rerun_with_linear_adds_the_radiance_and_keeps_the_pngs(tmp_path):
    scene = small_scene()
    plain = render_animation(scene, tmp_path, video="none", progress=False)
    before = [p.read_bytes() for p in plain["frames"]]
    assert not linear_path(tmp_path, 0).exists()
    again = render_animation(scene, tmp_path, video="none", progress=False, linear=True)
    assert again["rendered"] == len(before)  # no frame had its radiance
    assert [p.read_bytes() for p in again["frames"]] == before
    assert render_animation(scene, tmp_path, video="none", progress=False, linear=True)["rendered"] == 0


def test_a_truncated_or_foreign_npy_is_not_a_whole_frame(tmp_path):
    render_animation(small_scene(), tmp_path, video="none", progress=False, linear=True)
    path = linear_path(tmp_path, 1)
    assert linear_done(path, 64, 48)
    assert not linear_done(path, 48, 64)  # another size
    data = path.read_bytes()
    path.write_bytes(data[:-7])
    assert not linear_done(path, 64, 48)
    np.save(path, np.zeros((48, 64, 3)))  # float64
    assert not linear_done(path, 64, 48)
    out = render_animation(small_scene(), tmp_path, video="none", progress=False, linear=True)
    assert out["rendered"] == 1 and linear_done(path, 64, 48)


def test_a_frame_stopped_between_its_two_files_is_rendered_again(tmp_path, monkeypatch):
    import cavis.pipeline as image  # the frame loop writes through its own name

    real, calls = image.write_png, []

    def fail_third(path, *args, **kwargs):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(path, *args, **kwargs)

    scene = small_scene()
    monkeypatch.setattr(image, "write_png", fail_third)
    with pytest.raises(OSError):
        render_animation(scene, tmp_path, video="none", progress=False, linear=True)
    assert linear_path(tmp_path, 2).exists() and not frame_path(tmp_path, 2).exists()  # its radiance, no PNG
    monkeypatch.setattr(image, "write_png", real)
    out = render_animation(scene, tmp_path, video="none", progress=False, linear=True,
                           executor=SequentialExecutor())
    assert out["rendered"] == 6 - 2
    ref = render_animation(scene, tmp_path / "ref", video="none", progress=False, linear=True)
    for f in range(6):
        assert frame_path(tmp_path, f).read_bytes() == ref["frames"][f].read_bytes()
        assert linear_path(tmp_path, f).read_bytes() == linear_path(tmp_path / "ref", f).read_bytes()


def test_cavis_render_linear(tmp_path, capsys):
    write_scene(tmp_path / "s.toml", SMALL)
    assert main(["render", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "--linear", "--video", "none",
                 "--no-progress", "--frames", "2"]) == 0
    assert sorted(p.name for p in (tmp_path / "out" / "frames").iterdir()) == [
        "frame_00000.npy", "frame_00000.png", "frame_00001.npy", "frame_00001.png"]
