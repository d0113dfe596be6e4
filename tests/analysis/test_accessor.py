"""``ds.cavis`` and the drawing functions on a run's Dataset: geometry from its coordinates only.

Every selection a researcher makes of a run (a step, a step and a range of
heights, every other column) must be drawn where its lattice points are in
the world. The expected positions here are the Dataset's own coordinates,
never cavis's geometry code.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import pyvista as pv
import xarray as xr

import cavis
from cavis import analysis
from cavis.errors import CavisError

from .test_view_runs import SPACING, run, run_file  # noqa: F401  (fixtures)

HALF = SPACING / 2

#: selections of the run (steps 0, 2, 4, 6; 20 x 16 x 6 points): name -> how to make it
SELECTIONS = {
    "one step": lambda ds: ds.isel(step=2),
    "one step, z from 2": lambda ds: ds.isel(step=2, z=slice(2, None)),
    "one step, a box": lambda ds: ds.isel(step=2, x=slice(4, 15), y=slice(3, 11), z=slice(1, 5)),
    "steps 2 to 6, z from 2": lambda ds: ds.sel(step=slice(2, 6)).isel(z=slice(2, None)),
}


def cell_bounds(ds):
    """(xmin, xmax, ymin, ymax, zmin, zmax) of the cells of ``ds``'s lattice points, from its coordinates."""
    return tuple(v for a in "xyz" for v in (float(ds[a].min()) - HALF, float(ds[a].max()) + HALF))


@pytest.fixture
def plotter():
    p = pv.Plotter(off_screen=True, window_size=(300, 240))
    yield p
    p.close()


@pytest.mark.gl
@pytest.mark.parametrize("name", list(SELECTIONS))
@pytest.mark.parametrize("axis, index", [("z", 1), ("x", 3), ("y", 2)])
def test_a_slice_of_a_selection_lies_where_its_coordinates_say(run, plotter, name, axis, index):
    part = SELECTIONS[name](run)
    actor = analysis.add_slice(plotter, part, axis, index)
    bounds = np.reshape(actor.mapper.dataset.bounds, (3, 2))
    want = np.reshape(cell_bounds(part), (3, 2)).copy()
    a = "xyz".index(axis)
    want[a] = float(part[axis][index])  # the plane through its lattice points
    assert np.allclose(bounds, want), (bounds, want)


@pytest.mark.gl
@pytest.mark.parametrize("name", list(SELECTIONS))
def test_isosurfaces_and_voxels_of_a_selection_lie_where_its_coordinates_say(run, plotter, name):
    part = SELECTIONS[name](run)
    one = part.isel(step=-1) if "step" in part.dims else part
    actors = analysis.add_isosurface(plotter, part, [0.2])
    outline = plotter.actors["cavis-outline"].mapper.dataset
    assert np.allclose(outline.bounds, cell_bounds(part))
    surface = actors[0.2].mapper.dataset
    radius = cavis.run.scene_of(run).metaball.radius
    lo = np.reshape(cell_bounds(part), (3, 2))[:, 0] + HALF - radius
    hi = np.reshape(cell_bounds(part), (3, 2))[:, 1] - HALF + radius
    assert surface.n_points and np.all(surface.points >= lo - 1e-9) and np.all(surface.points <= hi + 1e-9)
    # the voxels are the selection's cld cells, at its coordinates
    plotter.clear()
    voxels = analysis.add_voxels(plotter, part).mapper.dataset
    k, j, i = np.nonzero(one["cld"].values)
    expected = np.column_stack([one["x"].values[i], one["y"].values[j], one["z"].values[k]])
    order = lambda p: p[np.lexsort(p.T[::-1])]  # noqa: E731
    assert np.allclose(order(voxels.cell_centers().points), order(expected))


@pytest.mark.parametrize("name", list(SELECTIONS))
def test_to_pyvista_of_a_selection_puts_its_cells_at_its_coordinates(run, name):
    part = SELECTIONS[name](run)
    one = part.isel(step=-1) if "step" in part.dims else part
    blocks = part.cavis.to_pyvista(metaballs=True)
    assert isinstance(blocks, pv.MultiBlock) and blocks.keys() == ["lattice", "density"]
    lattice = blocks["lattice"]
    assert np.allclose(lattice.bounds, cell_bounds(part))
    cld = np.asarray(lattice.cell_data["cld"]).astype(bool)
    k, j, i = np.nonzero(one["cld"].values)
    expected = np.column_stack([one["x"].values[i], one["y"].values[j], one["z"].values[k]])
    order = lambda p: p[np.lexsort(p.T[::-1])]  # noqa: E731
    assert np.allclose(order(lattice.cell_centers().points[cld]), order(expected))
    assert lattice.field_data["step"][0] == int(one["step"])
    plain = analysis.to_pyvista(part, step=int(one["step"]) if "step" in part.dims else None)
    assert np.allclose(plain.bounds, lattice.bounds)


def test_to_pyvista_is_always_a_multiblock(run):
    blocks = run.cavis.to_pyvista(4)
    assert isinstance(blocks, pv.MultiBlock) and blocks.keys() == ["lattice"]
    assert blocks["lattice"].field_data["step"][0] == 4
    with pytest.raises(CavisError, match="step 3 was not saved"):
        run.cavis.to_pyvista(3)


def test_geometry_comes_from_the_coordinates(run):
    every_other = run.isel(x=slice(1, None, 2), y=slice(None, None, 2), z=slice(1, None, 2))
    g = every_other.cavis.geometry
    assert g.spacing == pytest.approx(2 * SPACING)
    assert g.origin == pytest.approx((float(run.x[1]), float(run.y[0]), float(run.z[1])))
    assert g.shape == (every_other.sizes["x"], every_other.sizes["y"], every_other.sizes["z"])
    assert g.radius == cavis.run.scene_of(run).metaball.radius
    with pytest.raises(CavisError, match="not evenly spaced by one spacing"):  # one spacing in x, y and z
        run.isel(x=slice(None, None, 2)).cavis.geometry


def test_a_state_is_one_step_in_the_files_layout(run):
    state = run.cavis.state(4)
    assert state["cld"].dims == ("z", "y", "x") and state["cld"].dtype == bool
    assert int(state["step"]) == 4
    np.testing.assert_array_equal(state["cld"].values, cavis.run.state_at(run, 4)["cld"].transpose(2, 1, 0))
    np.testing.assert_array_equal(state["age"].values, run["age"].sel(step=4).values)
    assert int(run.cavis.state()["step"]) == 6  # default: the last
    assert int(run.isel(step=1).cavis.state()["step"]) == 2
    with pytest.raises(CavisError, match="only step 2"):
        run.isel(step=1).cavis.state(4)


def test_metaballs_sit_at_the_coordinates_of_the_cloud_cells(run):
    part = run.isel(z=slice(2, None))
    balls = part.cavis.metaballs(4)
    one = part.sel(step=4)
    k, j, i = np.nonzero(one["cld"].values)
    clouds = {tuple(p) for p in np.round(np.column_stack([one["x"].values[i], one["y"].values[j],
                                                           one["z"].values[k]]), 9)}
    grid = {(x, y, z) for x in np.round(one["x"].values, 9) for y in np.round(one["y"].values, 9)
            for z in np.round(one["z"].values, 9)}
    centers = {tuple(p) for p in np.round(np.asarray(balls.centers), 9)}
    assert len(clouds) > 20 and clouds <= centers <= grid  # every cloud cell has one; all sit on the lattice points


def test_the_accessor_statistics_are_the_module_functions(run):
    pd.testing.assert_frame_equal(run.cavis.statistics(), analysis.statistics(run))
    sel = run.sel(step=slice(2, 6))
    pd.testing.assert_frame_equal(sel.cavis.statistics(), analysis.statistics(sel))
    tables, same = run.cavis.run_statistics(), analysis.run_statistics(run)
    pd.testing.assert_frame_equal(tables.steps, same.steps)
    pd.testing.assert_frame_equal(tables.lifetimes, same.lifetimes)


def test_the_entry_points_take_no_geometry_and_no_other_source(run):
    import inspect

    import cavis

    overrides = {"spacing", "origin", "radius", "periodic", "scene", "time", "steps", "every", "states", "times"}
    for name in ("statistics", "run_statistics", "to_pyvista", "build_view", "view", "montage", "animate",
                 "add_slice", "add_voxels", "add_isosurface"):
        taken = overrides & set(inspect.signature(getattr(analysis, name)).parameters)
        assert taken <= ({"time"} if name == "add_isosurface" else set()), (name, taken)  # an image's time
    state = cavis.run.state_at(run, 2)
    automaton = cavis.CloudAutomaton(scene=cavis.run.scene_of(run))
    for source in (state, automaton):
        with pytest.raises(CavisError, match=f"cannot analyze a {type(source).__name__}: give a run's Dataset"):
            analysis.statistics(source)
        with pytest.raises(CavisError, match="cannot analyze"):
            analysis.add_slice(None, source, "z", 1)


@pytest.mark.gl
def test_a_slice_index_outside_the_selection_is_refused(run, plotter):
    part = run.isel(step=2, z=slice(2, None))  # 4 planes left
    with pytest.raises(CavisError, match=r"slice z\[4\] is outside the lattice \(0 <= index < 4 along z\)"):
        analysis.add_slice(plotter, part, "z", 4)


@pytest.mark.parametrize("order", ["import cavis; import xarray", "import xarray; import cavis",
                                   "import cavis.analysis.accessor; import xarray"])
def test_the_accessor_is_there_whichever_is_imported_first(order, run_file):
    code = (f"{order}; import sys\n"
            "ds = xarray.open_dataset(sys.argv[1], engine='h5netcdf')\n"
            "print(ds.cavis.geometry.spacing, type(ds.cavis).__name__)")
    out = subprocess.run([sys.executable, "-c", code, str(run_file)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(SPACING), "RunAccessor"]


def test_import_cavis_does_not_import_xarray():
    code = "import sys, cavis; print('xarray' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "False", out.stderr


def test_a_plain_xarray_dataset_that_is_no_run_says_so():
    ds = xr.Dataset({"a": ("t", [1, 2])})
    with pytest.raises(CavisError, match="not a run"):
        ds.cavis.geometry
