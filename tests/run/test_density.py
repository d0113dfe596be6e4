"""``cavis simulate --density``: the metaball density stored at the lattice points, checked point by point."""

from __future__ import annotations

import numpy as np
import pytest

import cavis
from cavis.run import open_run, schema

from faults import cavis as run_cavis
from faults import one_line, snapshot
from test_cf import cf_report
from test_run_write import small_scene


@pytest.fixture(scope="module")
def density_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("density")
    (folder / "s.toml").write_text(cavis.scene.scene_to_toml(small_scene()))
    run = run_cavis("simulate", "--scene", folder / "s.toml", "--steps", 6, "--save-every", 3, "--density",
                    "--out", folder / "d.nc")
    assert run.returncode == 0, run.stderr
    return folder / "d.nc"


def test_the_density_is_the_metaballs_sum_at_each_lattice_point(density_run):
    with open_run(density_run) as ds:
        assert ds["density"].dims == schema.DIMS and ds["density"].dtype == np.float32
        assert ds["density"].attrs["units"] == "1" and "--density" in ds.attrs["history"]
        x, y, z = np.meshgrid(ds.x.values, ds.y.values, ds.z.values, indexing="ij")
        points = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
        peak = 0.0
        for step in ds["step"].values:
            balls = ds.cavis.metaballs(int(step))  # evaluated directly at the points, not on the sampled grid
            want = balls.density(points).reshape(x.shape).transpose(2, 1, 0)
            got = ds["density"].sel(step=step).values
            peak = max(peak, want.max())
            np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
        assert peak > 0.5  # clouds were there to sum


def test_without_the_option_no_density_is_stored(tmp_path):
    assert run_cavis("simulate", "--steps", 2, "--out", tmp_path / "r.nc").returncode == 0
    with open_run(tmp_path / "r.nc") as ds:
        assert "density" not in ds


def test_density_is_for_a_run_file(tmp_path):
    one_line(run_cavis("simulate", "--steps", 2, "--density", "--out", tmp_path / "s.npz"), 2, "--density",
             "RUN.nc")
    assert snapshot(tmp_path) == {}


@pytest.mark.slow
def test_a_run_with_its_density_passes_the_cf_checker(density_run):
    scored, possible, failed = cf_report(density_run)
    assert failed == [] and scored == possible, failed
