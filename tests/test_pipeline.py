"""The frame loop: time line arithmetic, atomic frames, resume after a kill."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cavis.errors import CavisError
from cavis.pipeline import Timeline, frame_path, render_animation
from cavis.pipeline import SequentialExecutor
from cavis.scene import scene_from_dict

SMALL = {
    "lattice": {"shape": [24, 24, 6], "t_ext": 3, "boundary": "periodic-xy"},
    "seeding": {
        "seed": 7,
        "control": [{"position": [12, 12, 2], "radius": 10, "p_hum": 0.3, "p_act": 0.01, "p_ext": 0.002}],
    },
    "camera": {"position": [12, -30, 4], "focal_point": [12, 12, 3], "width": 64, "height": 48},
    "render": {"renderer": "numpy"},
    "animation": {"duration": 0.5, "fps": 12, "steps_per_second": 6, "warmup_steps": 8},
}


def small_scene(**changes):
    return scene_from_dict(SMALL).replace(**changes)


def write_scene(path, data):
    lines = []
    for section, values in data.items():
        if section == "seeding":
            lines.append("[seeding]")
            lines.append(f"seed = {values['seed']}")
            if not values["control"]:
                lines.append("control = []")  # no control points (an omitted key takes the paper scene's)
            for cp in values["control"]:
                lines.append("[[seeding.control]]")
                lines += [f"{k} = {v!r}" for k, v in cp.items()]
            continue
        lines.append(f"[{section}]")
        lines += [f"{k} = {v!r}".replace("'", '"') for k, v in values.items()]
    path.write_text("\n".join(lines) + "\n")


def test_timeline_steps_and_weights():
    scene = small_scene()
    tl = Timeline.from_scene(scene)
    assert tl.n_frames == 6
    assert tl.step_and_weight(0) == (8, 0.0)
    step, w = tl.step_and_weight(1)
    assert step == 8 and w == pytest.approx(0.5)
    assert tl.step_and_weight(2) == (9, 0.0)
    assert tl.last_step == 11  # frame 5 is step 10.5
    assert Timeline.from_scene(scene, n_frames=2).n_frames == 2
    with pytest.raises(CavisError):
        Timeline.from_scene(scene, n_frames=0)


class CountingRenderer:
    """Stands in for a real renderer: an image that encodes sum(q) of the frame."""

    def __init__(self, fail_at=None):
        self.calls = 0
        self.fail_at = fail_at

    def render(self, metaballs):
        if self.calls == self.fail_at:
            raise RuntimeError("renderer died")
        self.calls += 1
        value = float(np.sum(metaballs.q)) / 3456.0  # mean q over the 24x24x6 lattice
        return np.full((48, 64, 3), value, dtype=np.float32)


def test_interrupted_render_resumes_to_the_same_frames(tmp_path):
    scene = small_scene()
    ref = render_animation(scene, tmp_path / "ref", executor=SequentialExecutor(CountingRenderer()), video="none", progress=False)
    with pytest.raises(RuntimeError):
        render_animation(scene, tmp_path / "run", executor=SequentialExecutor(CountingRenderer(fail_at=3)), video="none", progress=False)
    frames = sorted((tmp_path / "run" / "frames").iterdir())
    assert [p.name for p in frames] == [f"frame_{i:05d}.png" for i in range(3)]  # no partial file
    again = CountingRenderer()
    out = render_animation(scene, tmp_path / "run", executor=SequentialExecutor(again), video="none", progress=False)
    assert again.calls == 3 and out["rendered"] == 3
    for a, b in zip(ref["frames"], out["frames"]):
        assert a.read_bytes() == b.read_bytes()
    # frame 1 is interpolated between the steps of frames 0 and 2
    assert len({p.read_bytes() for p in ref["frames"][:3]}) == 3


def test_another_scene_in_the_same_folder_is_refused(tmp_path):
    render_animation(small_scene(), tmp_path, n_frames=1, executor=SequentialExecutor(CountingRenderer()), video="none", progress=False)
    other = small_scene(**{"optics.kappa": 3.0})
    with pytest.raises(CavisError, match="another scene"):
        render_animation(other, tmp_path, n_frames=1, executor=SequentialExecutor(CountingRenderer()), video="none", progress=False)
    out = render_animation(other, tmp_path, n_frames=1, executor=SequentialExecutor(CountingRenderer()), video="none",
                           progress=False, overwrite=True)
    assert out["rendered"] == 1


class RampRenderer:
    """Frames of clearly different grey levels (GIF merges near-equal frames)."""

    def __init__(self):
        self.calls = 0

    def render(self, metaballs):
        self.calls += 1
        return np.full((48, 64, 3), self.calls / 6.0, dtype=np.float32)


def test_video_holds_every_frame(tmp_path):
    imageio = pytest.importorskip("imageio.v2")
    out = render_animation(small_scene(), tmp_path, executor=SequentialExecutor(RampRenderer()), video="gif", progress=False)
    frames = imageio.mimread(out["video"])
    assert len(frames) == 6
    assert [int(f[0, 0, 0]) for f in frames] == sorted({int(f[0, 0, 0]) for f in frames})
    out = render_animation(small_scene(), tmp_path, executor=SequentialExecutor(RampRenderer()), video="mp4", progress=False)
    assert out["rendered"] == 0
    with imageio.get_reader(out["video"]) as reader:
        video = [frame for frame in reader]
    assert len(video) == 6
    assert video[0].shape == (48, 64, 3)


@pytest.mark.slow
@pytest.mark.parametrize("scattering", ["single", "multiple"])
def test_cli_render_killed_then_rerun_matches_uninterrupted(tmp_path, scattering):
    scene_file = tmp_path / "small.toml"
    write_scene(scene_file, {**SMALL, "optics": {"scattering": scattering}})
    cavis = [sys.executable, "-m", "cavis", "render", str(scene_file), "--video", "none", "--no-progress"]
    subprocess.run(cavis + ["--out", str(tmp_path / "ref")], check=True, capture_output=True)
    proc = subprocess.Popen(cavis + ["--out", str(tmp_path / "run")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not frame_path(tmp_path / "run", 1).exists():
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = sorted(p.name for p in (tmp_path / "run" / "frames").iterdir() if p.name.endswith(".png"))
    assert 0 < len(done)
    subprocess.run(cavis + ["--out", str(tmp_path / "run")], check=True, capture_output=True)
    for f in range(6):
        assert frame_path(tmp_path / "ref", f).read_bytes() == frame_path(tmp_path / "run", f).read_bytes()
    # a frame killed mid-write leaves a temporary file; the rerun removes it
    assert sorted(p.name for p in (tmp_path / "run" / "frames").iterdir()) == [
        f"frame_{i:05d}.png" for i in range(6)
    ]


def test_a_failed_png_write_stops_the_render_and_leaves_only_whole_frames(tmp_path, monkeypatch):
    """Frames are written in the background while the next renders; a failed write still raises."""
    import cavis.pipeline as image  # the frame loop writes through its own name

    real = image.write_png

    def flaky(path, linear, exposure=1.0, text=None, tone_map="none"):
        if path.name == frame_path(tmp_path, 3).name:
            raise OSError(28, "No space left on device")
        real(path, linear, exposure, text, tone_map)

    monkeypatch.setattr(image, "write_png", flaky)
    with pytest.raises(OSError, match="No space left"):
        render_animation(small_scene(), tmp_path, n_frames=8, video="none", progress=False)
    written = sorted(p.name for p in (tmp_path / "frames").glob("*.png"))
    assert written == [frame_path(tmp_path, f).name for f in range(3)]  # 0, 1, 2; nothing after 3


def test_cli_reports_a_refused_output_folder_in_one_line(tmp_path, capsys):
    from cavis.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    scene = Path(__file__).resolve().parents[1] / "examples" / "scene.toml"
    assert main(["render", str(scene), "--out", str(blocker / "out"), "--frames", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cavis: error: ") and "is a file, not a folder" in err and "\n" not in err
    assert blocker.read_text() == "not a folder"


def test_executors_get_an_absolute_folder_and_frames_they_did_not_write_are_a_failure(tmp_path, monkeypatch):
    """A Dask worker runs in its own folder: a relative --out would put the frames there."""
    from cavis.errors import CavisFailure

    class Idle:
        seen = None

        def start(self, scene, stack):
            pass

        def render(self, scene, cld_steps, timeline, out_dir, frames, progress=True, exposure=None, linear=False):
            Idle.seen = out_dir  # and writes nothing, as a worker writing elsewhere would

    monkeypatch.chdir(tmp_path)
    with pytest.raises(CavisFailure, match=r"3 frame\(s\) were reported rendered but are not in"):
        render_animation(small_scene(), "relative/out", n_frames=3, video="none", progress=False, executor=Idle())
    assert Idle.seen == tmp_path / "relative" / "out" and Idle.seen.is_absolute()


def test_a_frame_of_another_scene_of_the_same_size_does_not_count(tmp_path):
    from cavis.pipeline import frame_done, scene_hash

    first = render_animation(small_scene(), tmp_path / "a", n_frames=2, executor=SequentialExecutor(RampRenderer()),
                             video="none", progress=False)
    other = small_scene(**{"seeding.seed": 8})
    path = first["frames"][0]
    assert frame_done(path, 64, 48, scene_hash(small_scene()))
    assert not frame_done(path, 64, 48, scene_hash(other))
