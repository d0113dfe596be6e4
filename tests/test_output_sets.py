"""Outputs that belong together are written together: a stats folder, a view's files, a state and its series.

Each case runs the ``cavis`` command in a subprocess with a timeout and
checks the exit code, one line on stderr, no traceback, and that nothing
was created, changed or left behind. Also here: output paths checked before
any work, option values refused in one line, file names that are not
UTF-8, and runs from a saved state that repeat themselves.
"""

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from cavis.atomic import _host, atomic_folder, atomic_set
from cavis.errors import CavisError
from faults import cavis, one_line, snapshot
from test_pipeline import SMALL, write_scene

#: a process id beyond pid_max: a writer that cannot be alive
DEAD = 2 ** 22 + 4242
#: stdout strict UTF-8, as in a UTF-8 terminal (the C.UTF-8 locale would escape surrogates instead)
STRICT = {**os.environ, "PYTHONIOENCODING": "utf-8"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two run files: A with a control point (stats writes regions.*), B without one."""
    where = tmp_path_factory.mktemp("runs")
    with_control = where / "a.toml"
    write_scene(with_control, SMALL)
    without = where / "b.toml"
    write_scene(without, dict(SMALL, seeding={"seed": 3, "control": []}))
    without.write_text(without.read_text().replace("[seeding]\n", "[seeding]\nbackground = [0.2, 0.02, 0.002]\n"))
    out = {}
    for name, scene in (("A", with_control), ("B", without)):
        out[name] = where / f"{name}.nc"
        run = cavis("simulate", "--scene", scene, "--steps", 6, "--save-every", 2, "--out", out[name])
        assert run.returncode == 0, run.stderr
    return out


@pytest.fixture(scope="module")
def reference(runs, tmp_path_factory):
    """``cavis stats`` of A and of B, each into a fresh folder."""
    where = tmp_path_factory.mktemp("reference")
    for name, path in runs.items():
        assert cavis("stats", path, "--out", where / name, "--no-progress").returncode == 0
    return {name: snapshot(where / name) for name in runs}


def without_lock(snap):
    return {k: v for k, v in snap.items() if k != ".cavis-lock"}


# 1 ------------------------------------------------------------------ a stats folder is one result
@pytest.mark.slow
def test_a_second_stats_into_a_folder_replaces_the_first_wholly(tmp_path, runs, reference):
    out = tmp_path / "D"
    assert cavis("stats", runs["A"], "--out", out, "--no-progress").returncode == 0
    assert snapshot(out) == reference["A"] and "regions.csv" in reference["A"]
    run = cavis("stats", runs["B"], "--out", out, "--no-progress")
    assert run.returncode == 0, run.stderr
    assert snapshot(out) == reference["B"]  # no regions.csv of A beside B's tables
    assert "regions.csv" not in reference["B"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"]  # no temporary or old folder beside it


@pytest.mark.slow
def test_a_folder_with_files_cavis_did_not_write_is_refused_and_left_alone(tmp_path, runs):
    out = tmp_path / "D"
    assert cavis("stats", runs["A"], "--out", out, "--no-progress").returncode == 0
    (out / "notes.txt").write_text("my notes")
    before = snapshot(tmp_path)
    one_line(cavis("stats", runs["B"], "--out", out), 2, "'notes.txt'", "not written by cavis", "another folder")
    assert snapshot(tmp_path) == before
    (out / "notes.txt").unlink()
    (out / "plots").mkdir()  # a subfolder is not cavis's either
    (out / "stats.csv").unlink()
    (out / "stats.csv").mkdir()  # nor a folder under a name cavis writes
    before = snapshot(tmp_path)
    one_line(cavis("stats", runs["B"], "--out", out), 2, "'plots'", "'stats.csv'")
    assert snapshot(tmp_path) == before


@pytest.mark.slow
def test_a_symbolic_link_to_a_stats_folder_stays_a_link(tmp_path, runs, reference):
    real = tmp_path / "real"
    assert cavis("stats", runs["A"], "--out", real, "--no-progress").returncode == 0
    link = tmp_path / "link"
    link.symlink_to(real)
    assert cavis("stats", runs["B"], "--out", link, "--no-progress").returncode == 0
    assert link.is_symlink() and snapshot(real) == reference["B"]


@pytest.mark.slow
def test_two_stats_into_one_folder_at_once_give_one_whole_result(tmp_path, runs, reference):
    out = tmp_path / "D"
    procs = [subprocess.Popen([sys.executable, "-m", "cavis", "stats", str(runs[name]), "--out", str(out),
                               "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for name in ("A", "B")]
    results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    for code, err in results:
        assert code in (0, 2), err
        if code == 2:
            assert err.strip().splitlines() == [err.strip()] and "in use by another cavis run" in err, err
    assert any(code == 0 for code, _ in results)
    assert without_lock(snapshot(out)) in (reference["A"], reference["B"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"]


@pytest.mark.slow
def test_a_killed_swap_is_cleaned_or_undone_by_the_next_run(tmp_path, runs, reference):
    out = tmp_path / "D"
    assert cavis("stats", runs["A"], "--out", out, "--no-progress").returncode == 0
    half = tmp_path / f".D.{_host()}-{DEAD}.x1y2z3.part"  # a dead run's new set, or the old one it swapped out
    half.mkdir()
    (half / "stats.csv").write_text("half")
    assert cavis("stats", runs["B"], "--out", out, "--no-progress").returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"] and snapshot(out) == reference["B"]

    # killed between the two renames of a swap without RENAME_EXCHANGE: D is gone, the old set aside
    aside = tmp_path / f".D.{_host()}-{DEAD}.x1y2z3.old"
    out.rename(aside)
    half.mkdir()
    (half / "stats.csv").write_text("the new set, maybe not whole")
    with pytest.raises(RuntimeError, match="failed"), atomic_folder(out, {"stats.csv"}) as folder:
        (folder / "stats.csv").write_text("this run fails")
        raise RuntimeError("failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D"] and snapshot(out) == reference["B"]


def test_a_folder_is_swapped_by_two_renames_where_no_exchange_exists(tmp_path, monkeypatch):
    import cavis.atomic

    monkeypatch.setattr(cavis.atomic, "_exchange", lambda a, b: False)
    out = tmp_path / "D"
    for text in ("one", "two"):
        with atomic_folder(out, {"a.txt", "b.txt"}) as folder:
            (folder / "a.txt").write_text(text)
            if text == "one":
                (folder / "b.txt").write_text(text)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["D"]
    assert sorted(p.name for p in out.iterdir()) == ["a.txt"] and (out / "a.txt").read_text() == "two"


# 2 ------------------------------------------------------------------ the files of one output, together
def test_a_set_puts_no_file_in_place_before_every_file_is_whole(tmp_path):
    from cavis.automaton.io import save_state

    first, second = tmp_path / "a.npz", tmp_path / "b.npz"
    second.write_bytes(b"old")
    state = {k: np.zeros((4, 4, 2), bool) for k in ("hum", "act", "cld", "ext")}
    with pytest.raises(CavisError, match="broken"), atomic_set():
        save_state(first, state)
        assert not first.exists()  # written under a temporary name only
        raise CavisError("broken")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.npz"] and second.read_bytes() == b"old"
    with atomic_set():
        save_state(first, state)
        save_state(second, state)
    assert first.read_bytes() == second.read_bytes()
    with pytest.raises(CavisError, match="written twice"), atomic_set():
        save_state(first, state)
        save_state(first, state)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz", "b.npz"]


# 3 ------------------------------------------------------------------ checks before any work
def test_a_folder_at_the_video_path_is_refused_before_any_frame(tmp_path):
    scene = tmp_path / "s.toml"
    write_scene(scene, dict(SMALL, animation={**SMALL["animation"], "duration": 20.0}))  # 240 frames
    out = tmp_path / "out"
    (out / "animation.mp4").mkdir(parents=True)
    before = snapshot(tmp_path)
    start = time.monotonic()
    one_line(cavis("render", scene, "--out", out, "--no-progress"), 2, "animation.mp4", "is a folder")
    assert time.monotonic() - start < 30
    assert snapshot(tmp_path) == before  # no frames folder, no manifest, no lock
    (out / "animation.mp4").rmdir()
    (out / "cavis-render.json").mkdir()
    one_line(cavis("render", scene, "--out", out, "--video", "none"), 2, "cavis-render.json", "is a folder")
    assert sorted(p.name for p in out.iterdir()) == ["cavis-render.json"]


@pytest.fixture(scope="module")
def state_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("state") / "s.npz"
    assert cavis("simulate", "--steps", 3, "--out", out).returncode == 0
    return out


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r.nc"
    assert cavis("simulate", "--steps", 3, "--out", out).returncode == 0
    return out


@pytest.mark.parametrize("level", ["-1", "0", "nan", "inf"])
def test_an_isosurface_level_that_no_density_reaches_is_refused(tmp_path, run_file, level):
    one_line(cavis("view", run_file, "--iso", level, "--out", tmp_path / "v.png"), 2, "--iso", "> 0")
    one_line(cavis("view", run_file, "--series", "--iso", level, "--out", tmp_path / "v.gif"), 2, "--iso")
    assert list(tmp_path.iterdir()) == []


def test_huge_step_intervals_are_one_line(tmp_path):
    huge = str(10 ** 30)
    one_line(cavis("simulate", "--steps", 2, "--save-every", huge, "--out", tmp_path / "r.nc"), 2, "--save-every")
    one_line(cavis("simulate", "--steps", 2, "--save-every", "1e30", "--out", tmp_path / "s.npz"), 2,
             "--save-every", "integer")
    one_line(cavis("stats", "--steps", 2, "--every", huge, "--out", tmp_path / "d"), 2, "--every")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_output_names_that_are_not_utf8_are_written(tmp_path, run_file):
    name = os.fsdecode(b"\xff")  # '\udcff': the byte kept by surrogateescape

    def written(*args):
        run = cavis(*args, env=STRICT, cwd=tmp_path)
        assert run.returncode == 0, run.stderr
        assert "\ufffd" in run.stdout and run.stderr.strip() == "", run.stdout + run.stderr
        return run

    written("simulate", "--steps", 2, "--save-every", 1, "--out", f"{name}.npz")
    written("simulate", "--steps", 2, "--out", f"{name}.nc")
    written("stats", f"{name}.nc", "--out", f"{name}stats", "--no-progress")
    written("view", run_file, "--iso", 0.3, "--out", f"{name}.png", "--vti", f"{name}.vti")
    scene = tmp_path / "small.toml"
    write_scene(scene, SMALL)
    written("render", scene, "--out", f"{name}render", "--frames", 2, "--no-progress")
    names = sorted(os.listdir(os.fsencode(tmp_path)))
    assert names == sorted([b"\xff.npz", b"\xff.series.npz", b"\xff.nc", b"\xffstats", b"\xff.png", b"\xff.vti",
                            b"\xff_density.vti", b"\xffrender", b"small.toml"])
    assert len(os.listdir(tmp_path / f"{name}stats")) >= 7
    assert sorted(os.listdir(tmp_path / f"{name}render")) == [".cavis-lock", "animation.mp4", "cavis-render.json",
                                                             "frames"]


# 4 ------------------------------------------------------------------ a run from a state repeats itself
@pytest.mark.slow
def test_a_run_from_a_state_gives_the_same_bytes_every_time(tmp_path, state_file):
    path, data = tmp_path / "r.nc", {}  # one name: the run's history holds the command line
    for name, extra in (("a", ()), ("b", ()), ("c", ("--seed", 5)), ("d", ("--seed", 5))):
        run = cavis("simulate", "--init", state_file, "--steps", 3, "--out", path, *extra)
        assert run.returncode == 0, run.stderr
        data[name] = path.read_bytes()
        if name == "a":
            path.rename(tmp_path / "a.nc")
    assert data["a"] == data["b"]  # no fresh random seed: the seed comes from the state
    assert data["c"] == data["d"] and data["c"] != data["a"]  # --seed still decides
    from cavis.automaton.io import load_state, state_seed
    from cavis.run import open_run, scene_of

    with open_run(tmp_path / "a.nc") as ds:
        assert scene_of(ds).seeding.seed == state_seed(load_state(state_file))


def test_the_derived_seed_is_said_in_the_help():
    text = " ".join(cavis("simulate", "--help").stdout.split())
    assert "derived from the state's contents" in text
