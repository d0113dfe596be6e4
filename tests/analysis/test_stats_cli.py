"""``cavis stats`` end to end: a scene run, a run file, several runs compared, and refusals."""

from __future__ import annotations

import imageio.v3 as iio
import pandas as pd
import pytest

from cavis.cli import main

SCENE = """
[lattice]
shape = [20, 16, 5]
spacing = 0.5
origin = [0.0, 0.0, 4.0]
t_ext = 2
boundary = "periodic-xy"
[seeding]
seed = 3
[[seeding.control]]
position = [5.0, 4.0, 5.0]
radius = 6.0
p_hum = 0.3
p_act = 0.02
p_ext = 0.005
[metaball]
radius = 1.0
"""

TABLES = ("stats", "clouds", "lifetimes", "regions", "profiles", "heights")


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    return path


def assert_frames_equal(got, expected):
    pd.testing.assert_frame_equal(got.reset_index(drop=True), expected.reset_index(drop=True),
                                  check_dtype=False, check_categorical=False, rtol=1e-12)


def read(out, stem):
    return pd.read_csv(out / f"{stem}.csv")


def test_a_scene_run_writes_the_tables_of_python(tmp_path, scene_file, capsys):
    from cavis import load_scene, simulate
    from cavis.analysis import run_statistics

    out = tmp_path / "out"
    argv = ["stats", "--scene", str(scene_file), "--steps", "8", "--every", "2", "--connectivity", "26"]
    assert main([*argv, "--out", str(out)]) == 0
    report = capsys.readouterr().out
    assert "5 steps recorded" in report and "26-connected" in report
    for name in ("timeseries.png", "size_distribution.png", "lifetimes.png", "profiles.png", "time_height.png",
                 "cloud_heights.png"):
        assert iio.imread(out / name).shape[0] > 300 and name in report
    expected = run_statistics(simulate(load_scene(scene_file), 8, every=2), connectivity=26)
    assert expected.steps["cld"].iloc[-1] > 0  # the scene does make clouds
    assert_frames_equal(read(out, "stats"), expected.steps.reset_index())
    assert_frames_equal(read(out, "lifetimes"), expected.lifetimes.reset_index().astype({"birth": str, "end": str}))
    for stem in ("clouds", "regions", "profiles", "heights"):
        assert_frames_equal(read(out, stem), getattr(expected, stem))
        assert f"{stem}.csv" in report
    # the geometry is the scene's: world z of the top layer 4 + 0.5 * 4
    assert read(out, "stats")["top_max"].max() <= 6.0


def test_a_run_file_gives_the_statistics_of_its_scene(tmp_path, scene_file):
    """The issue's bug: a saved run read without --scene used the paper scene's geometry."""
    from cavis import load_scene, simulate
    from cavis.analysis import run_statistics

    run = tmp_path / "run.nc"
    assert main(["simulate", "--scene", str(scene_file), "--steps", "8", "--save-every", "2", "--out", str(run)]) == 0
    out = tmp_path / "out"
    assert main(["stats", str(run), "--out", str(out)]) == 0
    expected = run_statistics(simulate(load_scene(scene_file), 8, every=2))
    assert_frames_equal(read(out, "stats"), expected.steps.reset_index())


def test_several_seeds_are_summarized_and_other_scenes_kept_apart(tmp_path, scene_file):
    runs = []
    for seed in (1, 2, 3):
        runs.append(tmp_path / f"seed{seed}.nc")
        argv = ["simulate", "--scene", str(scene_file), "--steps", "6", "--save-every", "3", "--seed", str(seed),
                "--out", str(runs[-1])]
        assert main(argv) == 0
    other = tmp_path / "paper.nc"
    assert main(["simulate", "--steps", "6", "--save-every", "3", "--out", str(other)]) == 0
    out = tmp_path / "out"
    assert main(["stats", *map(str, runs), str(other), "--out", str(out)]) == 0
    long = read(out, "stats")
    assert long["run"].unique().tolist() == ["seed1.nc", "seed2.nc", "seed3.nc", "paper.nc"]
    groups = long.groupby("run")["group"].first()
    assert groups["seed1.nc"] == groups["seed2.nc"] == groups["seed3.nc"] != groups["paper.nc"]
    summary = read(out, "summary")
    seeds = long[long["group"] == groups["seed1.nc"]]
    for step, part in seeds.groupby("step"):
        row = summary[(summary["group"] == groups["seed1.nc"]) & (summary["step"] == step)].iloc[0]
        assert row["cld_mean"] == pytest.approx(part["cld"].mean())
        assert row["cld_std"] == pytest.approx(part["cld"].std())
        half = 4.302653 * part["cld"].std() / 3**0.5  # Student's t, 2 degrees of freedom, 97.5 %
        assert (row["cld_ci_low"], row["cld_ci_high"]) == pytest.approx((part["cld"].mean() - half,
                                                                         part["cld"].mean() + half))
        assert row["cld_count"] == 3
    assert iio.imread(out / "comparison.png").shape[0] > 300


def test_an_old_series_converted_with_its_scene_gives_the_statistics_of_its_states(tmp_path, scene_file):
    from cavis import CloudAutomaton, load_scene
    from cavis.analysis import statistics
    from cavis.automaton.io import save_series

    from .runs import run_of

    scene = load_scene(scene_file)
    automaton = CloudAutomaton(scene=scene)
    states = []
    for _ in range(3):
        automaton.step(2)
        states.append(automaton.state())
    save_series(tmp_path / "run.npz", [2, 4, 6], states)
    out = tmp_path / "out"
    assert main(["convert", str(tmp_path / "run.npz"), "--scene", str(scene_file), str(tmp_path / "run.nc")]) == 0
    assert main(["stats", str(tmp_path / "run.nc"), "--out", str(out)]) == 0
    got = read(out, "stats")
    assert got["step"].tolist() == [2, 4, 6]
    for state, (_, row) in zip(states, got.iterrows()):
        expected = statistics(run_of(state, scene)).iloc[0]
        assert row["top_mean"] == pytest.approx(expected["top_mean"], nan_ok=True)
        assert row["n_clouds"] == expected["n_clouds"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["stats", "--out", "{tmp}/o"], "--steps"),
        (["stats", "--steps", "-1", "--out", "{tmp}/o"], "--steps"),
        (["stats", "--steps", "3", "--every", "0", "--out", "{tmp}/o"], "--every"),
        (["stats", "--steps", "3", "--min-size", "0", "--out", "{tmp}/o"], "--min-size"),
        (["stats", "--steps", "3", "--connectivity", "18", "--out", "{tmp}/o"], "choose from 6, 26"),
        (["stats", "{tmp}/x.nc", "--steps", "3", "--out", "{tmp}/o"], "not both"),
        (["stats", "{tmp}/x.nc", "--out", "{tmp}/o"], "x.nc"),
        (["stats", "{tmp}/scene.toml", "--out", "{tmp}/o"], "is not a netCDF-4 run file"),
        (["stats", "--scene", "{tmp}/missing.toml", "--steps", "1", "--out", "{tmp}/o"], "cannot read"),
    ],
)
def test_stats_bad_input_is_one_line_and_exit_2(tmp_path, scene_file, capsys, argv, message):
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cavis: error:") and message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_parquet_tables_equal_the_csv_ones(tmp_path, scene_file):
    pytest.importorskip("pyarrow")
    out = tmp_path / "out"
    assert main(["stats", "--scene", str(scene_file), "--steps", "6", "--out", str(out)]) == 0
    for stem in TABLES:
        parquet = pd.read_parquet(out / f"{stem}.parquet")
        csv = read(out, stem)
        if stem in ("stats", "lifetimes"):
            parquet = parquet.reset_index()
        assert_frames_equal(parquet.astype({c: str for c in ("birth", "end") if c in parquet}), csv)


@pytest.fixture
def run_file(tmp_path, scene_file):
    run = tmp_path / "run.nc"
    assert main(["simulate", "--scene", str(scene_file), "--steps", "6", "--save-every", "3", "--out", str(run)]) == 0
    return run


@pytest.mark.parametrize(
    "argv, message",
    [
        (["stats", "{run}", "{tmp}/./run.nc", "--out", "{tmp}/o"], "given twice"),
        (["stats", "{run}", "--every", "2", "--out", "{tmp}/o"], "--every"),
        (["stats", "{run}", "--scene", "{tmp}/scene.toml", "--out", "{tmp}/o"], "carries its own scene"),
        (["stats", "{run}", "{tmp}/copy.nc", "--out", "{tmp}/o"], "same run twice"),
        (["stats", "{run}", "--out", "/proc/o"], "cannot write"),
    ],
)
def test_runs_bad_input_is_one_line_and_exit_2(tmp_path, run_file, capsys, argv, message):
    import shutil

    shutil.copy(run_file, tmp_path / "copy.nc")
    assert main([a.format(tmp=tmp_path, run=run_file) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cavis: error:") and message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_a_scene_run_too_large_for_memory_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    from cavis.cli import main, simulate

    monkeypatch.setattr(simulate, "available_memory", lambda: 50 * 2**20)  # 50 MiB: the paper lattice's 385 kB a state
    assert main(["stats", "--steps", "200", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "201 states of 80x80x10 cells need about" in err[0] and "cavis simulate --out" in err[0]
    assert not (tmp_path / "out").exists()
    assert main(["stats", "--steps", "20", "--out", str(tmp_path / "out"), "--no-progress"]) == 0
