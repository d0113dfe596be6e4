"""The examples run as a user runs them and write what their docstrings promise."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cavis.gl import available_backends

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.gl,
    pytest.mark.skipif(not available_backends(), reason="no OpenGL library"),
]


def test_clouds_in_a_scene_orbits_36_frames_around_the_clouds(tmp_path):
    import imageio.v3 as iio

    run = subprocess.run([sys.executable, str(EXAMPLES / "clouds_in_a_scene.py"), str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "sun pass computed 1 time(s)" in run.stdout
    frames = iio.imread(tmp_path / "orbit.gif", index=None)[..., :3].astype(int)
    assert frames.shape == (36, 320, 480, 3)
    first = iio.imread(tmp_path / "frame_00.png")[..., :3].astype(int)
    assert np.abs(first - frames[0]).mean() < 8  # the GIF's palette against the PNG
    assert all(np.abs(frames[i] - frames[i + 1]).mean() > 0.5 for i in range(35))  # the camera moves
    white = (first.min(axis=2) > 140) & (np.ptp(first, axis=2) < 25)  # grey to white, neither sky nor ground
    assert 0.01 < white.mean() < 0.3  # clouds, lit, over ground and sky


def test_analysis_works_from_the_run_file_it_writes(tmp_path):
    import imageio.v3 as iio
    import pandas as pd
    import xarray as xr

    import cavis
    from cavis.analysis import statistics

    run = subprocess.run([sys.executable, str(EXAMPLES / "analysis.py"), str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "developed field: cover" in run.stdout
    with xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf") as ds:  # plain xarray reads it
        assert ds["step"].values.tolist() == list(range(0, 161, 2))
    table = pd.read_csv(tmp_path / "stats.csv", index_col="step")
    with cavis.open_run(tmp_path / "run.nc") as ds:
        expected = statistics(ds)
    pd.testing.assert_frame_equal(table, expected, check_dtype=False, rtol=1e-12)
    for name in ("timeseries.png", "sizes_and_lifetimes.png", "slices.png", "montage.png"):
        picture = iio.imread(tmp_path / name)
        assert picture.shape[0] > 300 and len(np.unique(picture.reshape(-1, picture.shape[-1]), axis=0)) > 20
    assert iio.imread(tmp_path / "isosurfaces.gif", index=None).shape[0] == 9


def test_thick_clouds_compares_the_renderers_on_the_solid_cloud(tmp_path):
    import imageio.v3 as iio

    run = subprocess.run([sys.executable, str(EXAMPLES / "thick_clouds.py"), str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "auto drew with vtk-march" in run.stdout
    errors = {}
    for line in (tmp_path / "errors.txt").read_text().splitlines():
        if "relative RMSE" in line:
            errors[line.split(":")[0]] = float(line.split("RMSE ")[1].split()[0])
    assert errors["auto"] < 0.03 and errors["vtk"] > 0.1
    image = iio.imread(tmp_path / "comparison.png")
    assert image.shape[:2] == (120, 480)
    left, middle = image[:, :160, :3].astype(int), image[:, 160:320, :3].astype(int)
    assert np.abs(left - middle).mean() < 2  # the march looks like the ground truth


def test_the_ensemble_compares_two_experiments_over_their_seeds(tmp_path):
    import pandas as pd

    run = subprocess.run([sys.executable, str(EXAMPLES / "ensemble.py"), str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "comparison.png").stat().st_size > 10_000
    summary = pd.read_csv(tmp_path / "summary.csv", header=[0, 1], index_col=[0, 1])
    last = summary.xs(100, level=1)
    counts = last[("cover", "count")]
    assert sorted(counts.tolist()) == [4, 8]  # the seeds of each experiment
    paper, drier = (last.loc[g, ("cover", "mean")] for g in sorted(last.index, key=lambda g: not g.startswith("paper")))
    assert drier < paper  # half the vapor: less cover, on average over the seeds
    assert (last[("cover", "std")] > 0).all()  # the seeds differ


def test_multiple_scattering_is_closer_to_every_order_than_single_scattering(tmp_path):
    import imageio.v3 as iio
    import re

    run = subprocess.run([sys.executable, str(EXAMPLES / "multiple_scattering.py"), str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    image = iio.imread(tmp_path / "comparison.png")
    errors = (tmp_path / "errors.txt").read_text()
    if "mitsuba" not in errors:
        pytest.skip("Mitsuba 3 is not installed: the example draws no reference")
    assert image.shape == (150, 3 * 200, 3)
    rmse = dict(re.findall(r"^(\w+): .*relative RMSE ([0-9.]+)", errors, flags=re.M))
    assert float(rmse["multiple"]) < 0.5 * float(rmse["single"])
    single, multiple = image[:, :200].astype(int), image[:, 200:400].astype(int)
    assert multiple.mean() > single.mean() + 5  # brighter clouds
