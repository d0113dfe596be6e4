"""``cavis convert OLD.npz RUN.nc``: an old series or state becomes the run file cavis simulate would write."""

from __future__ import annotations

import numpy as np
import pytest

import cavis
from cavis.automaton import save_series, save_state
from cavis.run import check_run, open_run, write_run
from cavis.scene import scene_to_toml

from faults import cavis as run_cavis
from faults import one_line, snapshot
from test_run_write import small_scene


@pytest.fixture
def old_files(tmp_path, states_at):
    scene = small_scene()
    states = states_at(scene, [0, 3, 6])
    save_series(tmp_path / "s.series.npz", [0, 3, 6], [states[s] for s in (0, 3, 6)])
    save_state(tmp_path / "s.npz", states[6])
    (tmp_path / "scene.toml").write_text(scene_to_toml(scene))
    return scene, tmp_path


def test_a_series_converts_to_the_run_simulate_writes(old_files):
    scene, folder = old_files
    run = run_cavis("convert", folder / "s.series.npz", "--scene", folder / "scene.toml", folder / "r.nc")
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert run.stdout.strip() == f"wrote 3 states to {folder / 'r.nc'}"
    write_run(folder / "direct.nc", cavis.CloudAutomaton(scene=scene), 6, every=3)
    with open_run(folder / "r.nc") as got, open_run(folder / "direct.nc") as want:
        for name in want.variables:
            np.testing.assert_array_equal(got[name].values, want[name].values, err_msg=name)
        assert got.attrs["scene"] == want.attrs["scene"] and got.attrs["save_every"] == 3
        assert got.attrs["initial_state"] == f"converted from {str(folder / 's.series.npz')!r}"
        assert got.attrs["history"].startswith("cavis convert ")
    assert "OK: 3 saved states" in check_run(folder / "r.nc")


def test_a_state_converts_to_a_run_of_one_step(old_files):
    scene, folder = old_files
    assert run_cavis("convert", folder / "s.npz", "--scene", folder / "scene.toml", folder / "one.nc").returncode == 0
    with open_run(folder / "one.nc") as ds:
        assert ds["step"].values.tolist() == [0] and ds.cavis.geometry.spacing == scene.lattice.spacing


@pytest.mark.parametrize("case", ["no scene", "a run file", "not .nc", "wrong shape"])
def test_bad_input_is_one_line_and_writes_nothing(old_files, case):
    scene, folder = old_files
    if case == "wrong shape":
        (folder / "other.toml").write_text(scene_to_toml(cavis.default_scene()))
    write_run(folder / "r0.nc", cavis.CloudAutomaton(scene=scene), 1)
    before = snapshot(folder)
    args, words = {
        "no scene": ((folder / "s.npz", folder / "r.nc"), ("stores no scene", "--scene SCENE.toml")),
        "a run file": ((folder / "r0.nc", "--scene", folder / "scene.toml", folder / "r.nc"), ("needs no conversion",)),
        "not .nc": ((folder / "s.npz", "--scene", folder / "scene.toml", folder / "r.npz"), ("RUN.nc", ".nc")),
        "wrong shape": ((folder / "s.npz", "--scene", folder / "other.toml", folder / "r.nc"), ("lattice.shape",)),
    }[case]
    one_line(run_cavis("convert", *args), 2, *words)
    assert snapshot(folder) == before


def test_the_library_converts_with_a_scene_or_its_file_and_names_a_missing_one(old_files, tmp_path):
    from cavis.errors import CavisError
    from cavis.run.legacy import convert_npz

    scene, folder = old_files
    for k, given in enumerate((scene, folder / "scene.toml", str(folder / "scene.toml"))):
        assert convert_npz(folder / "s.series.npz", given, folder / f"lib{k}.nc") == 3
        with open_run(folder / f"lib{k}.nc") as ds:
            assert ds.attrs["scene"] == scene_to_toml(scene) and ds["step"].values.tolist() == [0, 3, 6]
    before = snapshot(folder)
    with pytest.raises(CavisError, match=r"scene '.*nowhere.toml'.*no such file"):
        convert_npz(folder / "s.series.npz", folder / "nowhere.toml", folder / "r.nc")
    assert snapshot(folder) == before
