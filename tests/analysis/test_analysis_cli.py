"""``cavis view`` and ``cavis stats`` end to end, and their refusals."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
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


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    return path


def test_stats_writes_csv_and_plots_equal_to_python(tmp_path, scene_file, capsys):
    from cavis import CloudAutomaton, load_scene
    from cavis.analysis.stats import FIELDS, read_csv, statistics

    out = tmp_path / "out"
    assert main(["stats", "--scene", str(scene_file), "--steps", "6", "--every", "2", "--out", str(out)]) == 0
    assert "4 steps recorded" in capsys.readouterr().out
    for name in ("timeseries.png", "size_distribution.png"):
        assert iio.imread(out / name).shape[0] > 300
    scene = load_scene(scene_file)
    expected = statistics(CloudAutomaton(scene.lattice.shape, scene=scene), 6, every=2, radius=1.0,
                          spacing=0.5, origin=(0.0, 0.0, 4.0))
    got = read_csv(out / "stats.csv")
    assert got["step"].tolist() == [0, 2, 4, 6]
    assert expected["cld"][-1] > 0  # the scene does make clouds
    for name in FIELDS:
        assert np.allclose(got[name], expected[name], equal_nan=True), name
    sizes = np.loadtxt(out / "cloud_sizes.csv", delimiter=",", skiprows=1, dtype=np.int64, ndmin=2)
    assert np.array_equal(sizes[:, 1], expected["sizes"])


def test_stats_over_a_saved_series(tmp_path, scene_file):
    from cavis import CloudAutomaton, load_scene
    from cavis.analysis.stats import read_csv, series_statistics
    from cavis.automaton.io import save_series

    scene = load_scene(scene_file)
    automaton = CloudAutomaton(scene.lattice.shape, scene=scene)
    states = []
    for _ in range(3):
        automaton.step(2)
        states.append(automaton.state())
    save_series(tmp_path / "run.npz", [2, 4, 6], states)
    out = tmp_path / "out"
    assert main(["stats", "--scene", str(scene_file), "--series", str(tmp_path / "run.npz"), "--out", str(out)]) == 0
    expected = series_statistics([2, 4, 6], states, radius=1.0, spacing=0.5, origin=(0, 0, 4.0), periodic=True)
    got = read_csv(out / "stats.csv")
    assert np.array_equal(got["n_clouds"], expected["n_clouds"])
    assert np.allclose(got["cover"], expected["cover"])


@pytest.mark.parametrize(
    "argv, message",
    [
        (["stats", "--out", "{tmp}/o"], "--steps"),
        (["stats", "--steps", "-1", "--out", "{tmp}/o"], "--steps"),
        (["stats", "--steps", "3", "--every", "0", "--out", "{tmp}/o"], "--every"),
        (["stats", "--steps", "3", "--series", "{tmp}/x.npz", "--out", "{tmp}/o"], "not both"),
        (["stats", "--scene", "{tmp}/missing.toml", "--steps", "1", "--out", "{tmp}/o"], "cannot read"),
    ],
)
def test_stats_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cavis: error:") and message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


@pytest.fixture
def state_file(tmp_path):
    from cavis.automaton.io import save_state

    shape = (12, 10, 4)
    state = {n: np.zeros(shape, bool) for n in ("hum", "act", "cld", "ext")}
    state["cld"][3:8, 2:6, 1:3] = True
    state["hum"][:, :, 3] = True
    path = tmp_path / "state.npz"
    save_state(path, state)
    return path, state


@pytest.mark.gl
def test_view_writes_the_picture_and_vti(tmp_path, state_file, capsys):
    import pyvista as pv

    path, state = state_file
    out, vti = tmp_path / "view.png", tmp_path / "lattice.vti"
    argv = ["view", str(path), "--slice", "z=1", "--slice", "x=4", "--iso", "0.3", "--panel-size", "240x180",
            "--iso-method", "marching-cubes", "--vti", str(vti), "--out", str(out)]
    assert main(argv) == 0
    assert "wrote" in capsys.readouterr().out
    assert iio.imread(out).shape == (180, 720, 3)
    back = pv.read(vti)
    assert np.array_equal(np.asarray(back.cell_data["cld"]).reshape(state["cld"].shape, order="F"), state["cld"])
    assert "density" in pv.read(tmp_path / "lattice_density.vti").point_data


@pytest.mark.gl
def test_view_of_a_series_as_montage_and_gif(tmp_path, state_file):
    from cavis.automaton.io import save_series

    _, state = state_file
    empty = {k: np.zeros_like(v) for k, v in state.items()}
    save_series(tmp_path / "run.npz", [0, 5, 10], [empty, state, empty])
    args = ["view", str(tmp_path / "run.npz"), "--series", "--slice", "z=1", "--panel-size", "160x120"]
    assert main([*args, "--out", str(tmp_path / "m.png")]) == 0
    assert iio.imread(tmp_path / "m.png").shape == (120, 480, 3)
    assert main([*args, "--out", str(tmp_path / "a.gif")]) == 0
    assert iio.imread(tmp_path / "a.gif").shape[0] == 3


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--slice", "q=1"], "slice must look like"),
        (["--slice", "z=9"], "outside the lattice"),
        (["--panel-size", "big"], "--panel-size"),
        (["--radius", "0", "--iso", "0.3"], "--radius"),
        (["--vti", "{tmp}/x.vtk"], ".vti"),
    ],
)
def test_view_bad_input_is_one_line_and_exit_2(tmp_path, state_file, capsys, extra, message):
    path, _ = state_file
    out = tmp_path / "v.png"
    argv = ["view", str(path), *(a.format(tmp=tmp_path) for a in extra), "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("cavis: error:") and message in err and err.count("\n") == 1
    assert not out.exists()


def test_view_without_out_needs_a_display(state_file, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["view", str(state_file[0])]) == 2
    assert "--out" in capsys.readouterr().err
