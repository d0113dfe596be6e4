"""``cavis view`` end to end, and its refusals."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from cavis.cli import main

from .runs import run_of


def write_run(path, states, steps=None):
    """A run file of ``states`` (shaped (nx, ny, nz)) at ``steps``, as the views read it."""
    run_of(states, steps=steps).to_netcdf(path, engine="h5netcdf")
    return path


@pytest.fixture
def state_file(tmp_path):
    """A run file of one state, and the state."""
    shape = (12, 10, 4)
    state = {n: np.zeros(shape, bool) for n in ("hum", "act", "cld", "ext")}
    state["cld"][3:8, 2:6, 1:3] = True
    state["hum"][:, :, 3] = True
    state["age"] = np.zeros(shape, np.uint16)
    return write_run(tmp_path / "state.nc", state), state


@pytest.mark.gl
def test_view_writes_the_picture_and_vti(tmp_path, state_file, capsys):
    import pyvista as pv

    path, state = state_file
    out, vti = tmp_path / "view.png", tmp_path / "lattice.vti"
    argv = ["view", str(path), "--slice", "z[1]", "--slice", "x[4]", "--iso", "0.3", "--panel-size", "240x180",
            "--iso-method", "marching-cubes", "--vti", str(vti), "--out", str(out)]
    assert main(argv) == 0
    assert "wrote" in capsys.readouterr().out
    height, width, _ = iio.imread(out).shape
    assert height == 180 and width >= 720  # the x slice's panel takes its aspect (a flat slice widens it)
    back = pv.read(vti)
    assert np.array_equal(np.asarray(back.cell_data["cld"]).reshape(state["cld"].shape, order="F"), state["cld"])
    assert "density" in pv.read(tmp_path / "lattice_density.vti").point_data


@pytest.mark.gl
def test_view_of_a_series_as_montage_and_gif(tmp_path, state_file):
    _, state = state_file
    empty = {k: np.zeros_like(v) for k, v in state.items()}
    run = write_run(tmp_path / "run.nc", [empty, state, empty], [0, 5, 10])
    args = ["view", str(run), "--series", "--slice", "z[1]", "--panel-size", "160x120"]
    assert main([*args, "--out", str(tmp_path / "m.png")]) == 0
    assert iio.imread(tmp_path / "m.png").shape == (120, 480, 3)
    assert main([*args, "--out", str(tmp_path / "a.gif")]) == 0
    assert iio.imread(tmp_path / "a.gif").shape[0] == 3


@pytest.mark.gl
def test_view_of_a_series_without_series_shows_its_last_step(tmp_path, state_file, capsys):
    _, state = state_file
    empty = {k: np.zeros_like(v) for k, v in state.items()}
    run = write_run(tmp_path / "run.nc", [empty, empty, state], [0, 5, 10])
    args = ["view", str(run), "--slice", "z[1]", "--panel-size", "160x120"]
    assert main([*args, "--out", str(tmp_path / "last.png")]) == 0  # was: unknown key 'format'
    assert "step 10" in capsys.readouterr().out
    assert main([*args, "--step", "10", "--out", str(tmp_path / "10.png")]) == 0
    assert main([*args, "--step", "5", "--out", str(tmp_path / "5.png")]) == 0
    last = iio.imread(tmp_path / "last.png")
    assert np.array_equal(last, iio.imread(tmp_path / "10.png"))
    assert np.count_nonzero(np.any(last != iio.imread(tmp_path / "5.png"), axis=-1)) > 100
    assert main([*args, "--step", "4", "--out", str(tmp_path / "4.png")]) == 2
    assert "saved: steps 0 to 10 every 5" in capsys.readouterr().err


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--slice", "q=1"], "slice must look like"),
        (["--slice", "z[9]"], "outside the lattice"),
        (["--panel-size", "big"], "--panel-size"),
        (["--radius", "0", "--iso", "0.3"], "--radius"),
        (["--vti", "{tmp}/x.vtk"], ".vti"),
        (["--iso-method", "marching-cubes"], "--iso-method applies to isosurfaces"),
        (["--series", "--fps", "0", "--out", "{tmp}/a.gif"], "--fps must be > 0"),
        (["--series", "--columns", "2", "--out", "{tmp}/a.gif"], "--columns lays out a montage"),
        (["--series"], "--series needs --out"),
    ],
)
def test_view_bad_input_is_one_line_and_exit_2(tmp_path, state_file, capsys, extra, message):
    path, _ = state_file
    out = tmp_path / "v.png"
    extra = [a.format(tmp=tmp_path) for a in extra]
    if extra != ["--series"] and "--out" not in extra:  # --series alone: the refusal of no --out
        extra += ["--out", str(out)]
    argv = ["view", str(path), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("cavis: error:") and message in err and err.count("\n") == 1
    assert not out.exists() and not (tmp_path / "a.gif").exists()


def test_view_without_out_needs_a_display(state_file, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["view", str(state_file[0])]) == 2
    assert "--out" in capsys.readouterr().err
