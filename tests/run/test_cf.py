"""Run files pass the IOOS compliance checker's CF-1.11 test at its strict criteria.

The checker (the ``compliance-checker`` test dependency) runs in its own
process, on files written by ``cavis simulate``; a file missing one CF
attribute fails it, which is checked too, so the test cannot pass vacuously.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

import cavis
from cavis.run import schema

from faults import cavis as run_cavis
from test_run_write import small_scene

CHECKER = Path(sys.executable).with_name("compliance-checker")


def cf_report(path):
    """The checker's cf:1.11 result for ``path`` at strict criteria: (scored, possible, the messages of what failed)."""
    if not CHECKER.exists():
        pytest.skip("compliance-checker is not installed (a test dependency)")
    import subprocess

    out = subprocess.run([str(CHECKER), "--test=cf:1.11", "--criteria=strict", "--format=json_new", "--output=-",
                          str(path)], capture_output=True, text=True, timeout=300)
    report = json.loads(out.stdout)
    result = next(iter(report.values()))["cf:1.11"]
    failed = [(check["name"], msg) for level in ("high_priorities", "medium_priorities", "low_priorities")
              for check in result[level] for msg in check["msgs"]]
    return result["scored_points"], result["possible_points"], failed


@pytest.fixture(scope="module")
def run_files(tmp_path_factory):
    """Runs written by cavis simulate: the built-in scene, and a small scene of 25 m per world unit."""
    folder = tmp_path_factory.mktemp("cf")
    assert run_cavis("simulate", "--steps", 4, "--save-every", 2, "--out", folder / "paper.nc").returncode == 0
    scene = small_scene()
    scene = dataclasses.replace(scene, lattice=dataclasses.replace(scene.lattice, meters_per_unit=25.0))
    (folder / "small.toml").write_text(cavis.scene.scene_to_toml(scene))
    made = run_cavis("simulate", "--scene", folder / "small.toml", "--steps", 3, "--out", folder / "small.nc")
    assert made.returncode == 0, made.stderr
    return {"paper": folder / "paper.nc", "small": folder / "small.nc"}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "small"])
def test_a_run_passes_the_cf_checker_with_nothing_left(run_files, name):
    scored, possible, failed = cf_report(run_files[name])
    assert failed == [] and scored == possible, failed


@pytest.mark.slow
def test_the_checker_finds_a_missing_unit(run_files, tmp_path):
    path = tmp_path / "no-units.nc"
    shutil.copy(run_files["small"], path)
    with h5py.File(path, "r+") as f:
        del f["z"].attrs["units"]
    scored, possible, failed = cf_report(path)
    assert scored < possible and any("units" in msg and "z" in msg for _, msg in failed), failed


def test_lengths_are_in_meters_per_world_unit_and_time_is_a_cf_time(run_files):
    with xr.open_dataset(run_files["small"], engine="h5netcdf") as plain:  # as any netCDF user reads it
        for axis, name in (("x", "projection_x_coordinate"), ("y", "projection_y_coordinate"), ("z", "height")):
            assert plain[axis].attrs["units"] == "25 m" and plain[axis].attrs["standard_name"] == name
        assert plain["z"].attrs["positive"] == "up"
        assert plain["time"].dtype.kind == "M"  # decoded from "seconds since ..." to datetimes
        seconds = (plain["time"].values - np.datetime64("2000-01-01")) / np.timedelta64(1, "s")
        geometry = plain.cavis.geometry  # the accessor reads the decoded times too
        np.testing.assert_allclose(seconds, plain["step"].values / small_scene().animation.steps_per_second)
        np.testing.assert_allclose(plain.cavis.statistics()["time"].values, seconds)
        assert geometry.spacing == 0.5
    with cavis.open_run(run_files["small"]) as ds:  # cavis keeps seconds
        assert ds["time"].dtype == np.float64 and ds["time"].attrs["units"] == schema.TIME_UNITS
        np.testing.assert_allclose(ds["time"].values, seconds)
    with cavis.open_run(run_files["paper"]) as ds:
        assert ds["x"].attrs["units"] == "100 m"  # the built-in scene's meters_per_unit
    assert cavis.default_scene().lattice.meters_per_unit == 100.0


@pytest.mark.parametrize("meters, units", [(1.0, "m"), (1000.0, "1000 m"), (0.25, "0.25 m"), (1 / 3, "0.33333333333333331 m")])
def test_length_units_are_udunits_scaled_meters(meters, units):
    lattice = cavis.scene.Lattice(meters_per_unit=meters)
    assert schema.length_units(lattice) == units
    assert float(units[:-2] or 1) == meters  # the scale reads back exactly
