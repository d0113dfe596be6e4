"""Outputs and runs that can neither lose nor mix data, tried as a user (or a careless script) would.

Each case runs the ``cavis`` command in a subprocess with a timeout and
checks the exit code (2 for bad input, 1 for a failure of the system), one
line on stderr, no traceback, and that nothing was created, changed or left
behind. Device nodes are made with ``os.mknod`` in a temporary folder; the
machine's own are never touched.
"""

import json
import os
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cavis.gl import available_backends

from faults import cavis, one_line, snapshot
from test_pipeline import SMALL, write_scene

needs_gl = pytest.mark.skipif(not available_backends(), reason="no OpenGL library")


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "small.toml"
    write_scene(path, SMALL)
    return path


@pytest.fixture
def run_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "s.nc"
    assert cavis("simulate", "--steps", 3, "--out", out).returncode == 0
    return out


def special_files(folder):
    """A character device, a FIFO, a socket, a folder and symbolic links to the first two, in ``folder``."""
    made = {}
    made["device"] = folder / "dev.npz"
    os.mknod(made["device"], stat.S_IFCHR | 0o666, os.makedev(1, 3))  # what /dev/null is
    made["fifo"] = folder / "fifo.npz"
    os.mkfifo(made["fifo"])
    made["socket"] = folder / "sock.npz"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(made["socket"]))
    sock.close()
    made["folder"] = folder / "dir.npz"
    made["folder"].mkdir()
    made["link to device"] = folder / "link-dev.npz"
    made["link to device"].symlink_to(made["device"])
    made["dangling link"] = folder / "nowhere.npz"
    made["dangling link"].symlink_to(folder / "missing" / "x.npz")
    return made


# 1 ------------------------------------------------------------------ special files at an output path
@pytest.mark.parametrize("kind", ["device", "fifo", "socket", "folder", "link to device", "dangling link"])
def test_an_output_that_is_not_a_regular_file_is_refused_and_left_alone(tmp_path, kind):
    target = special_files(tmp_path)[kind]
    before = snapshot(tmp_path)
    run = cavis("simulate", "--steps", 2, "--out", target, timeout=60)
    one_line(run, 2, "--out", str(target))
    assert snapshot(tmp_path) == before
    if kind == "device":
        assert stat.S_ISCHR(os.lstat(target).st_mode) and os.major(os.lstat(target).st_rdev) == 1


@pytest.mark.slow
@needs_gl
def test_view_and_render_refuse_special_outputs_before_any_work(tmp_path, run_file, scene_file):
    made = special_files(tmp_path)
    png_device = tmp_path / "dev.png"
    os.mknod(png_device, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    vti_fifo = tmp_path / "v.vti"
    os.mkfifo(vti_fifo)
    before = snapshot(tmp_path)
    one_line(cavis("view", run_file, "--out", png_device), 2, "character device")
    one_line(cavis("view", run_file, "--out", tmp_path / "v.png", "--vti", vti_fifo), 2, "FIFO")
    one_line(cavis("render", scene_file, "--out", made["device"], "--renderer", "numpy"), 2, "not a folder")
    one_line(cavis("stats", "--steps", 2, "--out", made["fifo"]), 2, "not a folder")
    assert snapshot(tmp_path) == before


def test_a_symbolic_link_to_a_regular_file_is_written_through(tmp_path):
    real = tmp_path / "real.npz"
    real.write_bytes(b"old")
    link = tmp_path / "link.npz"
    link.symlink_to(real)
    assert cavis("simulate", "--steps", 2, "--out", link).returncode == 0
    assert link.is_symlink() and real.stat().st_size > 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.npz", "real.npz"]


# 2 --------------------------------------------------------------- a full disk: checked writes
@pytest.mark.slow
@needs_gl
def test_a_full_disk_while_writing_vti_files_leaves_none_of_the_view(tmp_path, run_file):
    # RLIMIT_FSIZE makes a write past 150 kB fail, as a full disk does
    run = cavis("view", run_file, "--out", tmp_path / "v.png", "--vti", tmp_path / "v.vti", "--iso", 0.3,
                "--samples-per-cell", 4, limit_file_size=150_000)
    one_line(run, 1, "v_density.vti", "--debug")
    assert "wrote" not in run.stdout  # nothing reported as written
    assert list(tmp_path.iterdir()) == []  # the png and the lattice .vti are not put in place without the density


@needs_gl
def test_a_full_disk_during_a_render_is_one_failure_line_and_whole_frames(tmp_path, scene_file):
    out = tmp_path / "out"
    run = cavis("render", scene_file, "--out", out, "--video", "none", "--no-progress", limit_file_size=500)
    one_line(run, 1, "--debug")
    assert "Exception ignored" not in run.stderr
    frames = sorted((out / "frames").iterdir()) if (out / "frames").exists() else []
    assert all(not p.name.startswith(".") for p in frames)  # no temporary files left


def test_a_run_under_a_file_size_limit_leaves_no_cut_bytecode(tmp_path):
    # scripts/run lets Python keep the bytecode it compiles (PYTHONPYCACHEPREFIX); a .pyc written under the
    # limit would be cut at 500 bytes and break every later import of its module
    cache = tmp_path / "pycache"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(cache)
    run = cavis("simulate", "--steps", 1, "--out", tmp_path / "s.npz", env=env, limit_file_size=500)
    assert run.returncode == 1, run.stderr  # the state is larger than 500 bytes
    assert not list(cache.rglob("*.pyc"))
    assert cavis("--version", env=env).returncode == 0 and list(cache.rglob("*.pyc"))  # the cache works unlimited


def test_debug_shows_the_traceback_of_a_failure(tmp_path, scene_file):
    run = cavis("--debug", "render", scene_file, "--out", tmp_path / "o", "--video", "none", "--no-progress",
                "--renderer", "numpy", limit_file_size=500)
    assert run.returncode != 0 and "Traceback" in run.stderr


# 4 ------------------------------------------------------------------- one run at a time in a folder
@pytest.mark.slow
@needs_gl
def test_a_second_run_into_a_folder_in_use_is_refused_even_with_overwrite(tmp_path, scene_file):
    long = dict(SMALL, animation={**SMALL["animation"], "duration": 40.0})  # 480 frames: several seconds
    long_scene = tmp_path / "long.toml"
    write_scene(long_scene, long)
    other = dict(SMALL, camera={**SMALL["camera"], "width": 32, "height": 24})
    other_scene = tmp_path / "other.toml"
    write_scene(other_scene, other)
    out = tmp_path / "out"
    first = subprocess.Popen([sys.executable, "-m", "cavis", "render", str(long_scene), "--out", str(out),
                              "--video", "none", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any((out / "frames").glob("frame_*.png")):
        time.sleep(0.01)
    second = cavis("render", other_scene, "--out", out, "--overwrite", "--video", "none", "--no-progress")
    assert first.wait(timeout=120) == 0, first.stderr.read()
    one_line(second, 2, "in use by another cavis run", f"process {first.pid}")
    import imageio.v3 as iio

    frames = sorted((out / "frames").glob("frame_*.png"))
    assert len(frames) == 480 and {iio.imread(p).shape for p in frames[::20]} == {(48, 64, 3)}
    rerun = cavis("render", long_scene, "--out", out, "--video", "none", "--no-progress")
    assert rerun.returncode == 0 and "0 rendered, 480 already complete" in rerun.stdout


# 5 --------------------------------------------------------------- beyond the GL limits
@needs_gl
@pytest.mark.parametrize("size", [(16385, 8), (1000000, 1)])
def test_an_image_wider_than_the_gl_limit_is_refused_before_any_output(tmp_path, size):
    scene = dict(SMALL, camera={**SMALL["camera"], "width": size[0], "height": size[1]},
                 render={"renderer": "vtk"})
    path = tmp_path / "wide.toml"
    write_scene(path, scene)
    run = cavis("render", path, "--out", tmp_path / "out", "--frames", 1)
    one_line(run, 2, "GL_MAX")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@needs_gl
def test_a_view_larger_than_the_gl_limit_is_refused(tmp_path, run_file):
    one_line(cavis("view", run_file, "--panel-size", "100000x100000", "--out", tmp_path / "v.png"), 2, "GL_MAX")
    assert list(tmp_path.iterdir()) == []


# 6, 8, 9 ----------------------------------------------------------- refused before anything is written
@pytest.mark.slow
def test_refusals_that_leave_no_output_folder(tmp_path, scene_file):
    out = tmp_path / "out"
    one_line(cavis("render", scene_file, "--out", out, "--frames", 0, "--renderer", "numpy"), 2, "--frames")
    one_line(cavis("render", scene_file, "--out", out, "--scheduler", "not a url"), 2, "tcp://host:8786")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    one_line(cavis("simulate", "--steps", 1, "--out", blocker / "s.npz"), 2, "is a file, not a folder")
    one_line(cavis("render", scene_file, "--out", blocker / "o", "--renderer", "numpy"), 2, "is a file, not a folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "small.toml"]


@pytest.mark.slow
def test_view_refuses_an_output_that_would_not_be_a_png(tmp_path, run_file):
    one_line(cavis("view", run_file, "--out", tmp_path / "v.txt"), 2, ".png")
    one_line(cavis("view", run_file, "--out", tmp_path / "v.png", "--vti", tmp_path / "v.txt"), 2, ".vti")
    assert list(tmp_path.iterdir()) == []


def test_a_manifest_that_is_not_cavis_s_is_refused(tmp_path, scene_file):
    out = tmp_path / "out"
    out.mkdir()
    (out / "cavis-render.json").write_text(json.dumps([1, 2]))
    one_line(cavis("render", scene_file, "--out", out, "--renderer", "numpy", "--video", "none"), 2, "not cavis's")
    assert sorted(p.name for p in out.iterdir()) == ["cavis-render.json"]


@pytest.mark.slow
def test_only_whole_frames_of_the_right_size_count_and_dead_runs_leave_nothing(tmp_path, scene_file):
    out = tmp_path / "out"
    common = ("--renderer", "numpy", "--video", "none", "--no-progress")
    assert cavis("render", scene_file, "--out", out, *common).returncode == 0
    reference = {p.name: p.read_bytes() for p in (out / "frames").iterdir()}
    frames = out / "frames"
    (frames / "frame_00001.png").write_bytes(b"x")  # a one-byte junk file
    (frames / "frame_00002.png").write_bytes(reference["frame_00002.png"][:-20])  # truncated
    (frames / "frame_00003.png").write_bytes(reference["frame_00000.png"][:30] + b"junk")  # not whole
    from cavis.atomic import _host

    dead = f"{_host()}-{2 ** 22 + 12345}"  # beyond pid_max: a process that cannot be alive
    (out / f".animation.{dead}.abcd1234.part.mp4").write_bytes(b"half a video")
    (frames / f".frame_00004.{dead}.abcd1234.part.png").write_bytes(b"half a frame")
    run = cavis("render", scene_file, "--out", out, *common)
    assert run.returncode == 0 and "3 rendered, 3 already complete" in run.stdout, run.stdout + run.stderr
    assert {p.name: p.read_bytes() for p in frames.iterdir()} == reference
    assert sorted(p.name for p in out.iterdir()) == [".cavis-lock", "cavis-render.json", "frames"]
    (frames / "frame_00005.png").unlink()
    (frames / "frame_00005.png").mkdir()  # a folder where a frame belongs
    one_line(cavis("render", scene_file, "--out", out, *common), 2, "frame_00005.png", "not a frame file (a folder)")
    (frames / "frame_00005.png").rmdir()
    (frames / "frame_00005.png").symlink_to(frames / "frame_00000.png")
    one_line(cavis("render", scene_file, "--out", out, *common), 2, "frame_00005.png", "(a symbolic link)")


def test_a_killed_simulate_leaves_nothing_after_the_next_run(tmp_path):
    out = tmp_path / "s.npz"
    from cavis.atomic import _host

    dead = f"{_host()}-{2 ** 22 + 54321}"
    (tmp_path / f".s.{dead}.k3y9x0.part.npz").write_bytes(b"half a state")
    elsewhere = tmp_path / f".s.otherhost-{2 ** 22 + 54321}.k3y9x1.part.npz"  # a writer on another host
    elsewhere.write_bytes(b"being written")
    out.write_bytes(b"old")
    out.chmod(0o640)
    assert cavis("simulate", "--steps", 1, "--out", out).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["s.npz", elsewhere.name])
    assert (out.stat().st_mode & 0o777) == 0o640  # the replaced file keeps its permissions


# 3 ------------------------------------------------------------------ Dask: runs never share tasks
def test_two_runs_on_one_long_lived_cluster_write_their_own_frames(tmp_path):
    pytest.importorskip("distributed")
    from dask.distributed import LocalCluster

    from cavis.distributed import DaskExecutor
    from cavis.pipeline import render_animation
    from cavis.scene import scene_from_dict

    unseeded = {**SMALL, "seeding": {**SMALL["seeding"], "seed": None}}  # a fresh random seed each run
    scene = scene_from_dict(unseeded)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        runs = [render_animation(scene, tmp_path / name, video="none", progress=False,
                                 executor=DaskExecutor(scheduler=cluster.scheduler_address)) for name in ("a", "b")]
    assert [r["rendered"] for r in runs] == [6, 6]
    a, b = ([p.read_bytes() for p in r["frames"]] for r in runs)
    assert all(len(x) > 100 for x in a + b)
    assert a != b  # unseeded: other clouds, not the first run's frames again


@pytest.mark.slow
def test_a_successful_dask_run_prints_no_log_noise(tmp_path, scene_file):
    pytest.importorskip("distributed")
    run = cavis("render", scene_file, "--out", tmp_path / "o", "--workers", 2, "--renderer", "numpy",
                "--video", "none", "--no-progress")
    assert run.returncode == 0, run.stderr
    assert run.stderr.strip() == "", run.stderr


def test_an_unreachable_scheduler_leaves_no_folder(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import cavis.distributed
    from cavis.distributed import DaskExecutor
    from cavis.errors import CavisError
    from cavis.pipeline import render_animation
    from cavis.scene import scene_from_dict

    monkeypatch.setattr(cavis.distributed, "CONNECT_TIMEOUT", "1s")
    with pytest.raises(CavisError, match="cannot reach the Dask scheduler"):
        render_animation(scene_from_dict(SMALL), tmp_path / "out", video="none", progress=False,
                         executor=DaskExecutor(scheduler="tcp://127.0.0.1:1"))
    assert list(tmp_path.iterdir()) == []


def test_frames_rendered_sequentially_and_checked_sizes_agree(tmp_path):
    """frame_done reads the size from the header: a frame of another size does not count."""
    from cavis.pipeline import frame_done
    from cavis.render.image import write_png

    write_png(tmp_path / "f.png", np.zeros((6, 8, 3)))
    assert frame_done(tmp_path / "f.png", 8, 6)
    assert not frame_done(tmp_path / "f.png", 6, 8)
    assert not frame_done(tmp_path, 8, 6)
    os.mkfifo(tmp_path / "fifo.png")
    assert not frame_done(tmp_path / "fifo.png", 8, 6)  # and does not block
