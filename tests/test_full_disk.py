"""A full disk during each writer: one failure line, and an earlier output left whole.

Each writer runs as the ``cavis`` command in a subprocess, on a real tiny
file system (a tmpfs, :func:`faults.small_disk`) filled to ten levels of
free space (:func:`faults.fill_to`), with an earlier complete output at the
path where the writer replaces one. At each level the command either

- fails: exit 1, one stderr line ``cavis: failed: writing 'FILE': No space
  left on device ...`` naming a file under its final name, no traceback, no
  ``Exception ignored``, no death by a signal, nothing said on stdout about
  a file written, and the disk exactly as before (the earlier output
  byte-identical, nothing new, no temporary file left); or
- succeeds: exit 0, and the output is whole and new (the bytes, or the
  arrays, of a reference written on a roomy disk), with nothing else left.

The sizes are picked so that most levels fail and the highest ones succeed.
Every level is marked slow (seconds each, a subprocess on a tmpfs): the
quick suite runs the three writer-level tests at the end of the file. The
writers: ``simulate --out RUN.nc``, ``simulate --out S.npz`` (with its
series), ``stats --out DIR``, ``view --out V.png --vti V.vti``, ``view
--series --out A.mp4``, ``render --out DIR`` (new, and over a complete
render), ``explore SCENE --steps N`` with TMPDIR on the full disk, ``bench
render --out`` and ``bench sun-resolution --cache``. A render resumes by
design, so a failed one may keep whole frames and its manifest, never a
part of a frame or a video. Known defects of ``cavis/pipeline.py`` are
expected failures: its video is encoded by an unchecked ffmpeg that talks
on the terminal, and ``--overwrite`` over another scene's render deletes
that scene's frames first and keeps its video.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest

from cavis.gl import available_backends
from faults import cavis, default_stop_signals, fill_to, free_levels, one_line, small_disk, snapshot
from test_pipeline import SMALL, write_scene

needs_gl = pytest.mark.skipif(not available_backends(), reason="no OpenGL library")
#: what a failure line says of a full disk
FULL = "No space left on device"


def levels(low, high, *, spacing="log"):
    """Ten free-space levels (bytes) as pytest params, marked slow."""
    values = free_levels(10, low, high) if spacing == "log" else [int(v) for v in np.linspace(low, high, 10)]
    return [pytest.param(v, id=f"{v}B", marks=pytest.mark.slow) for v in values]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """Scenes ``a.toml`` (SMALL) and ``b.toml`` (another seed), their runs ``A.nc`` and ``B.nc``, a state."""
    where = tmp_path_factory.mktemp("inputs")
    write_scene(where / "a.toml", SMALL)
    write_scene(where / "b.toml", dict(SMALL, seeding=dict(SMALL["seeding"], seed=8)))
    for name in "AB":
        run = cavis("simulate", "--scene", where / f"{name.lower()}.toml", "--steps", 6, "--save-every", 2,
                    "--out", where / f"{name}.nc")
        assert run.returncode == 0, run.stderr
    run = cavis("simulate", "--steps", 3, "--out", where / "state.npz")
    assert run.returncode == 0, run.stderr
    return where


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """Outputs made once on a roomy disk, by name (earlier outputs and references)."""
    where = tmp_path_factory.mktemp("made")
    cache = {}

    def get(name, *args):
        if name not in cache:
            out = where / name
            run = cavis(*[str(a).replace("OUT", str(out)) for a in args])
            assert run.returncode == 0, run.stderr
            cache[name] = out
        return cache[name]

    return get


@contextlib.contextmanager
def full_disk(tmp_path, size_kib, free, earlier=()):
    """A tmpfs of ``size_kib`` KiB holding copies of ``earlier`` (paths), filled to ``free`` bytes free.

    Yields ``(disk, before)``: the mount point and a snapshot of what is on
    it besides the filler.
    """
    with small_disk(tmp_path, size_kib) as disk:
        for source in earlier:
            if source.is_dir():
                shutil.copytree(source, disk / source.name, symlinks=True)
            else:
                shutil.copy2(source, disk / source.name)
        before = snapshot(disk)
        fill_to(disk, free)
        yield disk, before


def on_disk(disk):
    """What is on ``disk``, without the filler."""
    now = snapshot(disk)
    now.pop(".filler", None)
    return now


def check_failed_or_whole(run, disk, before, whole, *, locks=False):
    """The run failed with one line and left ``disk`` as ``before``, or succeeded and ``whole(disk)`` holds.

    With ``locks``, lock files (:mod:`cavis.lock`, rewritten by each run of a
    locked folder) are left out of the comparison. Returns True when it failed.
    """
    assert run.returncode >= 0, f"killed by signal {-run.returncode}: {run.stderr[-2000:]}"
    assert "Traceback" not in run.stderr and "Exception ignored" not in run.stderr, run.stderr[-4000:]
    if run.returncode == 0:
        said = run.stderr.strip().splitlines()
        assert all(line.startswith("cavis: warning: ") for line in said), run.stderr  # a warning of the data
        whole(disk)
        return False
    line = one_line(run, 1, FULL, str(disk))
    assert ".part" not in line, line  # the file under its final name, not a temporary one
    assert "wrote" not in run.stdout, run.stdout
    now = on_disk(disk)
    if locks:
        now, before = ({k: v for k, v in d.items() if not k.endswith(".cavis-lock")} for d in (now, before))
    assert now == before  # the earlier output byte-identical, nothing new, no temporary file
    return True


def same_arrays(path, reference):
    """``path`` holds the variables of ``reference`` (a run or an .npz), value for value."""
    if path.suffix == ".npz":
        with np.load(path) as got, np.load(reference) as want:
            assert sorted(got.files) == sorted(want.files)
            for key in want.files:
                np.testing.assert_array_equal(got[key], want[key])
        return
    import h5py

    with h5py.File(path, "r") as got, h5py.File(reference, "r") as want:
        for name in ("hum", "act", "cld", "ext", "age", "step", "time"):
            np.testing.assert_array_equal(got[name][()], want[name][()])


def only(disk, names):
    """``disk`` holds exactly the regular files ``names`` (and folders above them)."""
    files = sorted(k for k, v in on_disk(disk).items() if v[2] is not None)
    assert files == sorted(names), files


# 1 ------------------------------------------------------------------ simulate --out RUN.nc
@pytest.mark.parametrize("free", levels(4096, 700_000))
def test_a_run_file_on_a_full_disk(tmp_path, inputs, made, free):
    reference = made("run.nc", "simulate", "--steps", 20, "--save-every", 1, "--out", "OUT")
    earlier = inputs / "B.nc"
    with full_disk(tmp_path, 2048, free, [earlier]) as (disk, before):
        run = cavis("simulate", "--steps", 20, "--save-every", 1, "--out", disk / "B.nc")

        def whole(disk):
            only(disk, ["B.nc"])
            same_arrays(disk / "B.nc", reference)

        check_failed_or_whole(run, disk, before, whole)


# 2 ------------------------------------------------------------------ simulate --out S.npz (and its series)
@pytest.mark.parametrize("free", levels(4096, 400_000))
def test_a_state_and_its_series_on_a_full_disk(tmp_path, made, free):
    reference = made("s.npz", "simulate", "--steps", 20, "--save-every", 1, "--out", "OUT")
    earlier = made("old", "simulate", "--steps", 4, "--save-every", 2, "--seed", 3, "--out", "OUT/s.npz")
    with full_disk(tmp_path, 2048, free, [earlier / "s.npz", earlier / "s.series.npz"]) as (disk, before):
        run = cavis("simulate", "--steps", 20, "--save-every", 1, "--out", disk / "s.npz")

        def whole(disk):
            only(disk, ["s.npz", "s.series.npz"])
            same_arrays(disk / "s.npz", reference)
            same_arrays(disk / "s.series.npz", reference.with_name("s.series.npz"))

        check_failed_or_whole(run, disk, before, whole)


# 3 ------------------------------------------------------------------ stats --out DIR over an earlier result
@pytest.mark.parametrize("free", levels(4096, 600_000))
def test_stats_on_a_full_disk_leave_the_earlier_result_whole(tmp_path, inputs, made, free):
    new = made("stats-A", "stats", inputs / "A.nc", "--out", "OUT", "--no-progress")
    old = made("stats-B", "stats", inputs / "B.nc", "--out", "OUT", "--no-progress")
    with small_disk(tmp_path, 2048) as disk:
        shutil.copy2(inputs / "A.nc", disk / "A.nc")
        shutil.copytree(old, disk / "st")
        before = snapshot(disk)
        fill_to(disk, free)
        run = cavis("stats", disk / "A.nc", "--out", disk / "st", "--no-progress")

        def whole(disk):
            got = {k: v for k, v in snapshot(disk / "st").items() if k != ".cavis-lock"}
            want = {k: v for k, v in snapshot(new).items() if k != ".cavis-lock"}
            assert got == want  # wholly the new result: none of B's files beside A's
            assert sorted(p.name for p in disk.iterdir()) == [".filler", "A.nc", "st"]

        check_failed_or_whole(run, disk, before, whole)


# 4 ------------------------------------------------------------------ view --out V.png --vti V.vti
VIEW = ("--iso", 0.3, "--threshold", "--samples-per-cell", 4)


@needs_gl
@pytest.mark.parametrize("free", levels(4096, 400_000))
def test_a_view_and_its_vti_files_on_a_full_disk(tmp_path, inputs, made, free):
    new = made("view-new", "view", inputs / "A.nc", "--out", "OUT/v.png", "--vti", "OUT/v.vti", *VIEW)
    old = made("view-old", "view", inputs / "A.nc", "--step", 2, "--out", "OUT/v.png", "--vti", "OUT/v.vti", *VIEW)
    names = ["v.png", "v.vti", "v_density.vti"]
    with full_disk(tmp_path, 2048, free, [inputs / "A.nc", *(old / n for n in names)]) as (disk, before):
        run = cavis("view", disk / "A.nc", "--out", disk / "v.png", "--vti", disk / "v.vti", *VIEW)

        def whole(disk):
            only(disk, ["A.nc", *names])
            got, want = snapshot(disk), snapshot(new)
            assert all(got[n] == want[n] for n in names)  # all three new, none left of the old view

        check_failed_or_whole(run, disk, before, whole)


@needs_gl
@pytest.mark.parametrize("free", levels(4096, 400_000))
def test_a_view_series_animation_on_a_full_disk(tmp_path, inputs, made, free):
    args = ("--series", "--threshold", "--panel-size", "96x80")
    new = made("series-new", "view", inputs / "A.nc", *args, "--out", "OUT/anim.mp4")
    old = made("series-old", "view", inputs / "B.nc", *args, "--out", "OUT/anim.mp4")
    with full_disk(tmp_path, 2048, free, [inputs / "A.nc", old / "anim.mp4"]) as (disk, before):
        run = cavis("view", disk / "A.nc", *args, "--out", disk / "anim.mp4")

        def whole(disk):
            only(disk, ["A.nc", "anim.mp4"])
            assert snapshot(disk)["anim.mp4"] == snapshot(new)["anim.mp4"]

        check_failed_or_whole(run, disk, before, whole)


# 5 ------------------------------------------------------------------ render SCENE --out DIR
def frames_whole(folder, digest_of):
    """Every frame under ``folder/frames`` is a whole PNG of the scene; no temporary file is left."""
    from cavis.pipeline import frame_done

    frames = folder / "frames"
    names = sorted(os.listdir(frames)) if frames.is_dir() else []
    assert all(not n.startswith(".") for n in names), names
    for n in names:
        assert frame_done(frames / n, SMALL["camera"]["width"], SMALL["camera"]["height"], digest_of), n
    return names


@needs_gl
@pytest.mark.parametrize("free", levels(0, 54_000, spacing="linear"))
def test_a_render_on_a_full_disk_keeps_whole_frames_only(tmp_path, inputs, made, free):
    """A render resumes: a failed one keeps whole frames (and its manifest), never a part of one."""
    from cavis.pipeline import scene_hash
    from cavis.scene import load_scene

    new = made("render-new", "render", inputs / "a.toml", "--out", "OUT", "--no-progress")
    digest = scene_hash(load_scene(inputs / "a.toml"))
    with full_disk(tmp_path, 1024, free) as (disk, before):
        run = cavis("render", inputs / "a.toml", "--out", disk / "r", "--no-progress")
        assert run.returncode >= 0 and "Traceback" not in run.stderr and "Exception ignored" not in run.stderr, \
            run.stderr
        if run.returncode == 0:
            got = {k: v for k, v in snapshot(disk / "r").items() if k != ".cavis-lock"}
            assert got == {k: v for k, v in snapshot(new).items() if k != ".cavis-lock"}
            return
        line = one_line(run, 1, FULL, str(disk))
        assert ".part" not in line, line
        if (disk / "r").exists():
            frames_whole(disk / "r", digest)
            assert not (disk / "r" / "animation.mp4").exists()  # a video only of every frame
            assert not (disk / "r" / ".cavis-lock").exists()
            left = sorted(os.listdir(disk / "r"))
            assert set(left) <= {"cavis-render.json", "frames"}, left


@needs_gl
@pytest.mark.parametrize("free", levels(0, 30_000, spacing="linear"))
def test_a_render_over_a_complete_one_on_a_full_disk_leaves_it_whole(tmp_path, inputs, made, free):
    """Every frame is there already: only the video is written again, or the old one stays."""
    old = made("render-new", "render", inputs / "a.toml", "--out", "OUT", "--no-progress")
    with full_disk(tmp_path, 1024, free, [old]) as (disk, before):
        run = cavis("render", inputs / "a.toml", "--out", disk / old.name, "--no-progress")

        def whole(disk):
            got = {k: v for k, v in on_disk(disk).items() if not k.endswith(".cavis-lock")}
            assert got == {k: v for k, v in before.items() if not k.endswith(".cavis-lock")}

        check_failed_or_whole(run, disk, before, whole, locks=True)


@needs_gl
@pytest.mark.parametrize("free", levels(0, 30_000, spacing="linear")[:2])
def test_a_render_over_another_scene_on_a_full_disk_is_wholly_old_or_new(tmp_path, inputs, made, free):
    old = made("render-b", "render", inputs / "b.toml", "--out", "OUT", "--no-progress")
    new = made("render-new", "render", inputs / "a.toml", "--out", "OUT", "--no-progress")
    with full_disk(tmp_path, 1024, free, [old]) as (disk, before):
        run = cavis("render", inputs / "a.toml", "--out", disk / old.name, "--no-progress", "--overwrite")
        assert run.returncode >= 0 and "Traceback" not in run.stderr, run.stderr
        got = {k: v for k, v in snapshot(disk / old.name).items() if k != ".cavis-lock"}
        if run.returncode == 0:
            assert got == {k: v for k, v in snapshot(new).items() if k != ".cavis-lock"}
        else:
            one_line(run, 1, FULL, str(disk))
            assert got == {k: v for k, v in snapshot(old).items() if k != ".cavis-lock"}


# 6 ------------------------------------------------------------------ explore SCENE --steps N, TMPDIR full
def explore(scene, tmpdir, steps):
    """Start ``cavis explore SCENE --steps N`` with TMPDIR ``tmpdir``; stop it once it serves."""
    env = {**os.environ, "TMPDIR": str(tmpdir)}
    proc = subprocess.Popen([sys.executable, "-m", "cavis", "explore", str(scene), "--steps", str(steps),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, preexec_fn=default_stop_signals)
    try:
        first = proc.stdout.readline()
        served = "serving" in first
        if served:
            proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, first + out, err), served


@pytest.mark.parametrize("free", levels(4096, 400_000))
def test_explore_with_a_full_temporary_folder(tmp_path, inputs, free):
    pytest.importorskip("trame")
    with full_disk(tmp_path, 2048, free) as (disk, before):
        run, served = explore(inputs / "a.toml", disk, 60)
        assert run.returncode >= 0, run.stderr[-2000:]
        assert "Traceback" not in run.stderr and "Exception ignored" not in run.stderr, run.stderr[-4000:]
        if served:
            assert run.returncode in (0, 130), run.stderr
        else:
            line = one_line(run, 1, FULL, str(disk))
            assert ".part" not in line, line
        assert on_disk(disk) == before  # the temporary run and its folder are gone, however it ended


# 7 ------------------------------------------------------------------ bench verbs that write
BENCH = ("--quick", "--scenes", "paper", "--renderers", "numpy", "--frames", 1, "--no-scaling")


@needs_gl
@pytest.mark.slow
@pytest.mark.parametrize("free", [4096, 60_000])
def test_a_bench_report_on_a_full_disk_leaves_the_earlier_one_whole(tmp_path, made, free):
    """Passes while each file of the report, rewritten in place, frees its own older bytes first.

    The report is not written as one set (cavis/bench/render.py writes its
    files one by one, in place): a kill between two leaves a mixed folder.
    """
    made("bench", "bench", "render", "--out", "OUT", *BENCH)
    old = tmp_path / "bench"  # an earlier, shorter report (fewer rows): the new one needs more room than it
    shutil.copytree(made("bench"), old)
    for name in ("report.md", "results.csv"):
        text = (old / name).read_text().splitlines(keepends=True)
        (old / name).write_text("".join(text[:3]))
    with full_disk(tmp_path, 2048, free, [old]) as (disk, before):
        run = cavis("bench", "render", "--out", disk / old.name, *BENCH, timeout=300)

        def whole(disk):
            assert sorted(on_disk(disk)) == sorted(before)  # the same files; their times differ

        check_failed_or_whole(run, disk, before, whole)


@needs_gl
@pytest.mark.slow
@pytest.mark.parametrize("free", [4096, 100_000])
def test_a_bench_cache_on_a_full_disk(tmp_path, free):
    with full_disk(tmp_path, 1024, free) as (disk, before):
        run = cavis("bench", "sun-resolution", "paper", "--frames", 1, "--cache", disk / "cache", timeout=300)
        assert run.returncode >= 0 and "Traceback" not in run.stderr, run.stderr
        line = one_line(run, 1, FULL, str(disk))
        assert ".part" not in line, line
        assert not [k for k in on_disk(disk) if k.startswith("cache/")]  # no partial ground truth


# 8 ------------------------------------------------------------------ the helpers, in this process
def test_an_mp4_that_ffmpeg_cannot_finish_raises_and_says_nothing(tmp_path, capfd):
    from cavis.video import write_mp4

    frames = [np.random.default_rng(i).integers(0, 255, (80, 96, 3), dtype=np.uint8) for i in range(6)]
    with small_disk(tmp_path, 512) as disk:
        fill_to(disk, 20_000)
        with pytest.raises(OSError) as info:
            write_mp4(disk / "a.mp4", frames, 6)
        assert info.value.errno == errno.ENOSPC
        assert capfd.readouterr().err == ""  # ffmpeg's own lines are kept
        (disk / ".filler").unlink()
        assert write_mp4(disk / "a.mp4", frames, 6) == 6


def test_a_short_write_without_errno_on_a_full_disk_is_one_line(tmp_path):
    from cavis.atomic import atomic_path
    from cavis.errors import CavisFailure

    with small_disk(tmp_path, 512) as disk:
        fill_to(disk, 8192)
        with pytest.raises(CavisFailure, match=f"writing '{disk}/a.npy': {FULL}"):
            with atomic_path(disk / "a.npy") as tmp, open(tmp, "wb") as fh:
                np.save(fh, np.zeros(100_000))  # NumPy's tofile: "800000 requested and ... written"
        assert sorted(os.listdir(disk)) == [".filler"]


def test_a_full_disk_in_a_folder_being_built_names_the_final_path(tmp_path):
    from cavis.atomic import atomic_folder, atomic_path
    from cavis.errors import CavisFailure

    with small_disk(tmp_path, 512) as disk:
        fill_to(disk, 8192)
        with pytest.raises(CavisFailure, match=f"writing '{disk}/out/big.bin': {FULL}"):
            with atomic_folder(disk / "out", {"big.bin"}) as folder:
                with atomic_path(folder / "big.bin") as tmp:
                    tmp.write_bytes(b"x" * 100_000)
        assert sorted(os.listdir(disk)) == [".filler"]
