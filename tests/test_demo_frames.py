"""The demo scene's first second and a half, rendered four ways: every frame is byte-identical.

Sequentially in one renderer, one frame per fresh process, on two Dask
workers, and killed at frame 16 then resumed. Frames depend on their input
alone; the demo's early frames (metaball counts that grow from frame to
frame) are where a renderer's leftover state showed.
"""

import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from cavis.gl import available_backends
from cavis.distributed import DaskExecutor
from cavis.pipeline import frame_path, render_animation
from cavis.scene import default_scene

pytestmark = [
    pytest.mark.slow,
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]

FRAMES = 40

#: renders frame argv[2] of the demo scene into the folder argv[1] with a fresh renderer
ONE_FRAME = """
import sys
from cavis.pipeline import FrameSource, Timeline, render_frame, simulate_cld
from cavis.render import make_renderer
from cavis.scene import default_scene
out, frame = sys.argv[1], int(sys.argv[2])
scene = default_scene()
timeline = Timeline.from_scene(scene, {frames})
source = FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)
with make_renderer(scene) as renderer:
    render_frame(renderer, source, out, frame, scene.render.exposure)
""".format(frames=FRAMES)


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq")
    render_animation(default_scene(), out, n_frames=FRAMES, video="none", progress=False)
    return out


def _same_frames(a, b):
    for f in range(FRAMES):
        assert frame_path(a, f).read_bytes() == frame_path(b, f).read_bytes(), f"frame {f}"


def test_one_frame_per_fresh_process_matches_the_sequential_render(sequential, tmp_path):
    (tmp_path / "frames").mkdir()

    def one(frame):
        subprocess.run([sys.executable, "-c", ONE_FRAME, str(tmp_path), str(frame)], check=True,
                       capture_output=True, timeout=300)

    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(one, range(FRAMES)))
    _same_frames(sequential, tmp_path)


def test_two_dask_workers_match_the_sequential_render(sequential, tmp_path):
    pytest.importorskip("distributed")
    render_animation(default_scene(), tmp_path, n_frames=FRAMES, video="none", progress=False, executor=DaskExecutor(workers=2))
    _same_frames(sequential, tmp_path)


def test_a_render_killed_at_frame_16_resumes_to_the_same_frames(sequential, tmp_path):
    cmd = [sys.executable, "-m", "cavis", "demo", "--out", str(tmp_path), "--frames", str(FRAMES),
           "--video", "none", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not frame_path(tmp_path, 16).exists():
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = [f for f in range(FRAMES) if frame_path(tmp_path, f).exists()]
    assert 16 in done and len(done) < FRAMES
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    _same_frames(sequential, tmp_path)


def test_the_early_demo_frames_match_the_numpy_renderer(sequential):
    """No frame's mean is off the NumPy reference's by more than 1/255 (what the blotch broke)."""
    import imageio.v3 as iio

    from cavis.pipeline import FrameSource, Timeline, simulate_cld
    from cavis.render.billboard import NumpyBillboardRenderer
    from cavis.render.image import to_srgb8

    scene = default_scene()
    timeline = Timeline.from_scene(scene, FRAMES)
    source = FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)
    reference = NumpyBillboardRenderer(scene)
    for f in range(0, FRAMES, 3):
        ours = iio.imread(frame_path(sequential, f)).astype(float)
        theirs = to_srgb8(reference.render(source.metaballs(f)), scene.render.exposure).astype(float)
        assert abs(ours.mean() - theirs.mean()) <= 1.0, f"frame {f}"
        assert np.abs(ours - theirs).max() <= 3, f"frame {f}"


#: frames of the multiple-scattering checks (its per-set fields are cached per process)
MULTIPLE_FRAMES = 12

#: renders frame argv[2] of the demo scene with multiple scattering into argv[1], in a process of its own
ONE_MULTIPLE_FRAME = """
import sys
from cavis.pipeline import FrameSource, Timeline, render_frame, simulate_cld
from cavis.render import make_renderer
from tests.test_demo_frames import multiple_scene
out, frame = sys.argv[1], int(sys.argv[2])
scene = multiple_scene()
timeline = Timeline.from_scene(scene, {frames})
source = FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)
with make_renderer(scene) as renderer:
    render_frame(renderer, source, out, frame, scene.render.exposure)
""".format(frames=MULTIPLE_FRAMES)


def multiple_scene():
    """The demo scene with the fast multiple scattering, at an exposure where its clouds do not clip."""
    return default_scene().replace(**{"optics.scattering": "multiple", "render.exposure": 0.15})


@pytest.fixture(scope="module")
def multiple_sequential(tmp_path_factory):
    out = tmp_path_factory.mktemp("multiple")
    render_animation(multiple_scene(), out, n_frames=MULTIPLE_FRAMES, video="none", progress=False)
    return out


def _same_multiple_frames(a, b):
    for f in range(MULTIPLE_FRAMES):
        assert frame_path(a, f).read_bytes() == frame_path(b, f).read_bytes(), f"frame {f}"


def test_multiple_scattering_in_one_fresh_process_per_frame_matches_the_sequential_render(multiple_sequential,
                                                                                         tmp_path):
    """Each process starts with empty per-set caches, the sequential render fills and reuses its own."""
    (tmp_path / "frames").mkdir()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

    def one(frame):
        subprocess.run([sys.executable, "-c", ONE_MULTIPLE_FRAME, str(tmp_path), str(frame)], check=True,
                       capture_output=True, timeout=300, cwd=root)

    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(one, range(MULTIPLE_FRAMES)))
    _same_multiple_frames(multiple_sequential, tmp_path)


def test_multiple_scattering_on_two_dask_workers_matches_the_sequential_render(multiple_sequential, tmp_path):
    pytest.importorskip("distributed")
    render_animation(multiple_scene(), tmp_path, n_frames=MULTIPLE_FRAMES, video="none", progress=False,
                     executor=DaskExecutor(workers=2))
    _same_multiple_frames(multiple_sequential, tmp_path)
