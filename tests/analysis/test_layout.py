"""One array layout: the analysis reads, keeps and draws a run's (z, y, x) arrays as they are.

On a lattice with nx, ny and nz all different, a cell set at a known
(z, y, x) index of the run's arrays must be drawn at the world point of its
coordinates, (x[i], y[j], z[k]), in every view: a layout mixed up anywhere
moves it, or fails on the shape.
"""

from __future__ import annotations

import numpy as np
import pytest

from cavis.analysis import label_clouds, lattice_grid, to_pyvista
from cavis.analysis import palette
from cavis.analysis.slices import cloud_voxels, slice_colors, slice_mesh
from cavis.analysis.sources import one_step
from cavis.run import run_dataset
from cavis.scene import Lattice, Metaball, Scene

NX, NY, NZ = 7, 5, 3
SPACING, ORIGIN = 0.5, (1.0, -2.0, 3.0)
#: the (z, y, x) index of the one cloud cell, and of a humid cell elsewhere
CLOUD, HUMID = (2, 1, 4), (0, 3, 6)


@pytest.fixture(scope="module")
def run():
    zeros = np.zeros((NZ, NY, NX), np.uint8)
    state = {n: zeros.copy() for n in ("hum", "act", "cld", "ext", "age")}
    state["cld"][CLOUD] = 1
    state["age"][CLOUD] = 3
    state["hum"][HUMID] = 1
    scene = Scene(lattice=Lattice(shape=(NX, NY, NZ), spacing=SPACING, origin=ORIGIN), metaball=Metaball(radius=0.8))
    return run_dataset([0], [state], scene)


def world(run, index):
    """The world point of the run's cell [k, j, i], from its coordinates."""
    k, j, i = index
    return np.array([run["x"].values[i], run["y"].values[j], run["z"].values[k]])


def test_a_step_holds_the_run_s_arrays_in_their_layout(run):
    state = one_step(run).state
    assert all(state[n].shape == (NZ, NY, NX) for n in (*palette.STATES, "age"))
    assert np.argwhere(state["cld"]).tolist() == [list(CLOUD)] and state["age"][CLOUD] == 3
    assert np.array_equal(state["hum"], run["hum"].isel(step=0).values != 0)


@pytest.mark.parametrize("axis, a", [("z", 0), ("y", 1), ("x", 2)])
def test_the_slice_through_a_cell_shows_it_at_its_world_point(run, axis, a):
    state = one_step(run).state
    g = run.cavis.geometry
    mesh = slice_mesh(state, axis, CLOUD[a], "cld", spacing=g.spacing, origin=g.origin)
    rgb = np.asarray(mesh.cell_data["rgb"])
    lit = mesh.cell_centers().points[np.all(rgb == palette.COLORS["cld"], axis=1)]
    assert np.allclose(lit, [world(run, CLOUD)])
    # the colors come vertical axis first: (ny, nx) of a z slice, (nz, nx) of y, (nz, ny) of x
    colors = slice_colors(state, axis, CLOUD[a], "cld")
    assert colors.shape == tuple(n for d, n in enumerate((NZ, NY, NX)) if d != a) + (3,)
    assert mesh.n_cells == colors.shape[0] * colors.shape[1]


def test_voxels_and_the_lattice_grid_put_the_cell_at_its_world_point(run):
    state = one_step(run).state
    g = run.cavis.geometry
    voxels = cloud_voxels(state, spacing=g.spacing, origin=g.origin)
    assert np.allclose(voxels.cell_centers().points, [world(run, CLOUD)])
    grid = lattice_grid(state, spacing=g.spacing, origin=g.origin)
    assert grid.dimensions == (NX + 1, NY + 1, NZ + 1)
    for index, name in ((CLOUD, "cld"), (HUMID, "hum")):
        cell = grid.find_containing_cell(world(run, index))
        assert grid.cell_data[name][cell] == 1 and grid.cell_data[name].sum() == 1
    assert grid.cell_data["age"][grid.find_containing_cell(world(run, CLOUD))] == 3


def test_to_pyvista_puts_the_metaballs_and_their_q_around_the_cell(run):
    blocks = to_pyvista(run, metaballs=True)
    lattice, density = blocks["lattice"], blocks["density"]
    # one metaball per lattice point within the radius 0.8 of the cloud cell: q > 0 there only
    distance = np.linalg.norm(lattice.cell_centers().points - world(run, CLOUD), axis=1)
    assert np.array_equal(np.asarray(lattice.cell_data["q"]) > 0, distance <= 0.8)
    # and the density is > 0 at the cell, and only within two radii of it (a metaball's reach from its center)
    rho = np.asarray(density.point_data["density"])
    reach = np.linalg.norm(density.points - world(run, CLOUD), axis=1)
    assert rho[np.argmin(reach)] > 0 and reach[rho > 0].max() <= 2 * 0.8 + 1e-9


def test_clouds_of_the_run_s_arrays_are_labeled_where_they_are(run):
    labels, n = label_clouds(one_step(run).state["cld"])
    assert n == 1 and np.argwhere(labels).tolist() == [list(CLOUD)]
