"""Ctrl-C, SIGTERM and SIGHUP at random moments never change an earlier view or render (issue 31).

``view --out V.png --vti V.vti`` over an earlier view, ``render --out DIR``
over an earlier render of fewer frames (:mod:`stop_signals` says what a
trial must leave). ``cavis render`` keeps the frames it completed, by
design, so that a rerun resumes: an interrupted render may add whole frames
of the new run (each the same bytes as the reference's) and nothing else;
every earlier file is unchanged, the video included, except the manifest
once every new frame is whole (written before the video, it is then the new
run's, byte for byte).
"""

import os

import pytest

from cavis.gl import available_backends
from faults import snapshot
from stop_signals import CHUNKS, LOCK, Case, inputs, made, run_chunk, same  # noqa: F401 (inputs: a fixture)

pytestmark = [
    pytest.mark.slow,
    pytest.mark.trials,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]


@pytest.fixture(scope="module")
def view_case(tmp_path_factory, inputs):
    where, run = tmp_path_factory.mktemp("view"), inputs["runs"]["A"]
    common = ["--iso", 0.5, "--vti", "v.vti", "--out", "v.png"]
    earlier, _ = made(where, "earlier", ["view", run, "--step", 2, *common])
    assert sorted(p.name for p in earlier.iterdir()) == ["v.png", "v.vti", "v_density.vti"]
    reference, duration = made(where, "reference", ["view", run, *common])
    new = snapshot(reference)

    def check(folder, before, interrupted):
        same(snapshot(folder), before if interrupted else new)

    return Case(earlier, ["view", run, *common], duration, seed=3, check=check)


@pytest.mark.parametrize("chunk", CHUNKS)
def test_view_over_an_earlier_view(tmp_path, view_case, chunk):
    # no trial may crash: a signal raised in the first import of a VTK module (vtkPythonUtil::AddModule
    # dereferences the NULL result of its call into Python) was a SIGSEGV in about 1 trial of 693 (2 of the
    # 350 SIGINT and SIGTERM trials sent in the command's first half) until cavis.interrupt deferred those
    # imports; none since in 342 trials with new seeds, 210 of them sent at 25 to 40 % of the command, the
    # imports' time
    run_chunk(tmp_path, view_case, chunk)


def without_lock(snap):
    """A snapshot without the lock file (its bytes are the last run's process id)."""
    return {k: v for k, v in snap.items() if os.path.basename(k) != LOCK}


@pytest.fixture(scope="module")
def render_case(tmp_path_factory, inputs):
    where = tmp_path_factory.mktemp("render")
    args = ["render", inputs["scenes"]["A"], "--out", "R", "--video", "mp4", "--no-progress"]
    earlier, _ = made(where, "earlier", [*args, "--frames", 2])
    reference, duration = made(where, "reference", args)
    new = without_lock(snapshot(reference))
    frames = {k for k in new if k.startswith("R/frames/frame_")}
    assert len(frames) == 6
    manifest = "R/cavis-render.json"

    def check(folder, before, interrupted):
        now = snapshot(folder)
        assert (f"R/{LOCK}" in now) == (f"R/{LOCK}" in before)  # the lock file stays, as after any run
        now, old = without_lock(now), without_lock(before)
        if not interrupted:
            same(now, new)
            return
        if now.get(manifest) != old.get(manifest):  # the new run's, once its every frame is whole
            assert now.get(manifest) == new[manifest]
            assert frames <= now.keys(), "the new manifest before every frame"
        for path, entry in old.items():  # every other earlier file as it was (the video of 2 frames included)
            assert path == manifest or now.get(path) == entry, path
        for path in now.keys() - old.keys():  # only whole frames of the new run beside them
            assert path in frames and now[path] == new[path], path

    return Case(earlier, args, duration, seed=4, check=check)


@pytest.mark.parametrize("chunk", CHUNKS)
def test_render_over_an_earlier_render(tmp_path, render_case, chunk):
    run_chunk(tmp_path, render_case, chunk)
