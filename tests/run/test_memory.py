"""A run held in memory (cavis.simulate) is the run file's Dataset without the file."""

from __future__ import annotations

import numpy as np
import pytest

import cavis
from cavis.errors import CavisError
from cavis.run import open_run, simulate, write_run

from test_run_write import small_scene


def same_attrs(a, b):
    assert set(a) == set(b), set(a) ^ set(b)
    for key in a:
        assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key


@pytest.mark.parametrize("steps, every", [(7, 3), (5, 1), (4, None), (0, 1)])
def test_in_memory_equals_the_written_file(tmp_path, steps, every):
    scene = small_scene()
    write_run(tmp_path / "r.nc", cavis.CloudAutomaton(scene=scene), steps, every=every)
    memory = simulate(scene, steps, every=every)
    with open_run(tmp_path / "r.nc") as disk:
        assert sorted(memory.variables) == sorted(disk.variables)
        for name in disk.variables:
            assert memory[name].dims == disk[name].dims and memory[name].dtype == disk[name].dtype, name
            np.testing.assert_array_equal(memory[name].values, disk[name].values, err_msg=name)
            same_attrs(memory[name].attrs, disk[name].attrs)
        same_attrs(memory.attrs, disk.attrs)
        assert memory.cavis.statistics().equals(disk.cavis.statistics())


def test_simulate_writes_and_opens_a_run_file(tmp_path):
    scene = small_scene()
    with simulate(scene, 4, every=2, out=tmp_path / "r.nc") as ds:
        assert ds["step"].values.tolist() == [0, 2, 4] and ds.encoding["source"] == str(tmp_path / "r.nc")
        np.testing.assert_array_equal(ds["cld"].values, simulate(scene, 4, every=2)["cld"].values)


def test_a_memory_run_writes_a_file_cavis_opens(tmp_path):
    simulate(small_scene(), 3).to_netcdf(tmp_path / "m.nc", engine="h5netcdf")
    with open_run(tmp_path / "m.nc") as ds:
        assert ds["step"].values.tolist() == [0, 1, 2, 3]
        assert ds["cld"].encoding["chunksizes"] == (1, 6, 20, 24)


@pytest.mark.parametrize("every", [0, -1, 1.5, True])
def test_a_bad_interval_is_refused(every):
    with pytest.raises(CavisError, match="every must be an integer >= 1"):
        simulate(small_scene(), 3, every=every)
