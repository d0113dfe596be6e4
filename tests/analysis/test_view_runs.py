"""Views and PyVista data of run files: geometry, step and time from the run (``to_pyvista``, the view
functions, ``cavis view RUN``)."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

import cavis
from cavis.analysis import palette
from cavis.cli import main
from cavis.errors import CavisError

SPACING, ORIGIN = 0.5, (3.0, -2.0, 7.0)
SHAPE = (20, 16, 6)
STEPS = [0, 2, 4, 6]
SCENE = f"""\
[lattice]
shape = {list(SHAPE)}
spacing = {SPACING}
origin = {list(ORIGIN)}
t_ext = 3
boundary = "zero"

[seeding]
seed = 7
[[seeding.control]]
position = [8.0, 2.0, 8.0]
radius = 4.0
p_hum = 0.6
p_act = 0.05
p_ext = 0.002

[metaball]
radius = 1.0

[animation]
steps_per_second = 4
"""


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    """A run of 6 steps saved every 2 (steps 0, 2, 4, 6), spacing 0.5, origin (3, -2, 7), written by cavis simulate."""
    folder = tmp_path_factory.mktemp("run")
    (folder / "scene.toml").write_text(SCENE)
    argv = ["simulate", "--scene", str(folder / "scene.toml"), "--steps", "6", "--save-every", "2",
            "--out", str(folder / "run.nc")]
    assert main(argv) == 0
    return folder / "run.nc"


@pytest.fixture
def run(run_file):
    with cavis.open_run(run_file) as ds:
        yield ds


def _world_cells(ds, step):
    """World positions (x, y, z) of the run's cld cells at ``step``, from its coordinates."""
    cld = ds["cld"].sel(step=step).values  # (z, y, x)
    k, j, i = np.nonzero(cld)
    return np.column_stack([ds["x"].values[i], ds["y"].values[j], ds["z"].values[k]])


# --------------------------------------------------------------------------
# to_pyvista
# --------------------------------------------------------------------------
def test_to_pyvista_of_a_run_puts_the_lattice_and_the_density_in_world_coordinates(run):
    from cavis.analysis import to_pyvista

    blocks = to_pyvista(run, metaballs=True, step=4)
    lattice, density = blocks["lattice"], blocks["density"]
    assert lattice.dimensions == tuple(n + 1 for n in SHAPE)
    assert np.allclose(lattice.spacing, SPACING) and np.allclose(lattice.origin, np.array(ORIGIN) - SPACING / 2)
    # the cld cells' centers are the run's own x, y, z of those cells
    cld = np.asarray(lattice.cell_data["cld"]).astype(bool)
    centers = lattice.cell_centers().points[cld]
    expected = _world_cells(run, 4)
    assert len(expected) > 50
    order = lambda p: p[np.lexsort(p.T[::-1])]  # noqa: E731
    assert np.allclose(order(centers), order(expected))
    # the density, sampled on its own finer grid, peaks among those cells (in world units too)
    values = np.asarray(density.point_data["density"])
    top = density.points[values >= 0.9 * values.max()]
    lo, hi = expected.min(axis=0) - SPACING / 2, expected.max(axis=0) + SPACING / 2
    assert len(top) and np.all(top >= lo) and np.all(top <= hi)
    centroid = (density.points * values[:, None]).sum(axis=0) / values.sum()
    assert np.linalg.norm(centroid - expected.mean(axis=0)) < SPACING
    # the scene's radius: the density reaches D = 1.0 beyond the lattice points
    assert np.allclose(np.reshape(density.bounds, (3, 2))[:, 0], np.array(ORIGIN) - 1.0)
    assert lattice.field_data["step"][0] == 4 and lattice.field_data["time"][0] == 1.0


def test_to_pyvista_takes_one_step_of_a_run_or_a_path_and_a_state_through_a_run(run, run_file):
    from cavis.analysis import to_pyvista
    from cavis.metaball import MetaballSet

    one = to_pyvista(run.sel(step=2))
    assert one.field_data["step"][0] == 2 and np.allclose(one.origin, np.array(ORIGIN) - SPACING / 2)
    assert np.array_equal(one.cell_data["cld"], to_pyvista(run, step=2).cell_data["cld"])
    last = to_pyvista(run_file)  # a path: the last saved step
    assert last.field_data["step"][0] == 6
    assert np.array_equal(last.cell_data["cld"], to_pyvista(run).cell_data["cld"])
    with pytest.raises(CavisError, match=r"step 3 was not saved \(saved: steps 0 to 6 every 2\)"):
        to_pyvista(run, step=3)
    with pytest.raises(CavisError, match="only step 2"):
        to_pyvista(run.sel(step=2), step=4)
    # a plain state is no source: it reaches the analysis as a run of its scene, placed and timed by it
    state = cavis.run.state_at(run, 4)
    with pytest.raises(CavisError, match="cannot analyze a dict: give a run's Dataset"):
        to_pyvista(state)
    zyx = {name: value.transpose(2, 1, 0) for name, value in state.items()}
    placed = to_pyvista(cavis.run.run_dataset([4], [zyx], cavis.run.scene_of(run)))
    assert np.allclose(placed.origin, np.array(ORIGIN) - SPACING / 2) and placed.field_data["time"][0] == 1.0
    assert np.array_equal(placed.cell_data["cld"], to_pyvista(run, step=4).cell_data["cld"])
    metaballs = MetaballSet.from_lattice(state["cld"], 1.0, spacing=SPACING, origin=ORIGIN)
    both = to_pyvista(run.sel(step=4), metaballs)
    assert np.allclose(both["lattice"].origin, np.array(ORIGIN) - SPACING / 2)
    with pytest.raises(CavisError, match="MetaballSet"):
        to_pyvista(run, metaballs="yes")


def test_to_pyvista_of_a_simulated_run_takes_its_scene_and_step(run_file):
    from cavis.analysis import to_pyvista
    from cavis.scene import load_scene

    scene = load_scene(run_file.parent / "scene.toml")
    simulated = cavis.simulate(scene, 3, every=None)  # steps 0 and 3
    blocks = to_pyvista(simulated, metaballs=True)
    assert np.allclose(blocks["lattice"].origin, np.array(ORIGIN) - SPACING / 2)
    assert blocks["lattice"].field_data["step"][0] == 3 and blocks["lattice"].field_data["time"][0] == 0.75
    with pytest.raises(CavisError, match=r"step 2 was not saved"):
        to_pyvista(simulated, step=2)
    with pytest.raises(CavisError, match="cannot analyze a CloudAutomaton"):
        to_pyvista(cavis.CloudAutomaton(scene=scene))


# --------------------------------------------------------------------------
# the view functions
# --------------------------------------------------------------------------
@pytest.mark.gl
def test_build_view_of_a_run_takes_geometry_step_and_time_from_it(run):
    from cavis.analysis.panels import build_view
    from cavis.analysis.slices import lattice_bounds

    pl = build_view(run, step=2, slices=["z[2]"], threshold=True, panel_size=(240, 180))
    try:
        assert pl.renderer.actors["cavis-title"].GetInput().endswith("step 2, t = 0.5 s")
        pl.subplot(0, 1)
        assert pl.renderer.actors["cavis-title"].GetInput().endswith("step 2, t = 0.5 s")
        outline = pl.renderer.actors["cavis-outline"].mapper.dataset
        assert np.allclose(outline.bounds, lattice_bounds(SHAPE, SPACING, ORIGIN))
    finally:
        pl.close()
    pl = build_view(run.sel(step=4), slices=["z[2]"], panel_size=(240, 180))
    try:
        assert pl.renderer.actors["cavis-title"].GetInput().endswith("step 4, t = 1.0 s")
    finally:
        pl.close()


@pytest.mark.gl
def test_montage_and_animate_of_a_run_show_every_saved_step(run, tmp_path):
    from cavis.analysis.series import animate, montage

    (image,) = montage(run, kind="voxels", panel_size=(160, 120))
    assert image.shape == (120, 4 * 160, 3)
    panels = [image[:, k * 160:(k + 1) * 160] for k in range(4)]
    assert not np.array_equal(panels[1], panels[3])
    assert animate(run.sel(step=slice(2, 6)), tmp_path / "a.gif", kind="isosurface", levels=[0.3],
                   panel_size=(160, 120)) == 3
    assert iio.imread(tmp_path / "a.gif").shape[0] == 3


# --------------------------------------------------------------------------
# cavis view RUN
# --------------------------------------------------------------------------
def _view(*argv):
    return main(["view", *map(str, argv)])


@pytest.mark.gl
def test_view_of_a_run_shows_the_step_asked_for(run_file, tmp_path):
    args = [run_file, "--slice", "z[2]", "--panel-size", "240x180"]
    assert _view(*args, "--step", 2, "--out", tmp_path / "2.png") == 0
    assert _view(*args, "--step", 6, "--out", tmp_path / "6.png") == 0
    assert _view(*args, "--out", tmp_path / "last.png") == 0
    assert _view(*args, "--index", 1, "--out", tmp_path / "i1.png") == 0
    two, six = iio.imread(tmp_path / "2.png"), iio.imread(tmp_path / "6.png")
    assert two.shape == six.shape == (180, 240, 3)
    assert np.count_nonzero(np.any(two != six, axis=-1)) > 200
    assert np.array_equal(iio.imread(tmp_path / "last.png"), six)
    assert np.array_equal(iio.imread(tmp_path / "i1.png"), two)


@pytest.mark.gl
def test_view_of_a_run_writes_the_vti_in_world_coordinates(run_file, tmp_path):
    import pyvista as pv

    vti = tmp_path / "lattice.vti"
    assert _view(run_file, "--step", 4, "--iso", 0.3, "--vti", vti, "--out", tmp_path / "v.png") == 0
    lattice, density = pv.read(vti), pv.read(tmp_path / "lattice_density.vti")
    assert np.allclose(lattice.origin, np.array(ORIGIN) - SPACING / 2) and np.allclose(lattice.spacing, SPACING)
    with cavis.open_run(run_file) as ds:
        cld = ds["cld"].sel(step=4).values.transpose(2, 1, 0)
    assert np.array_equal(np.asarray(lattice.cell_data["cld"]).reshape(SHAPE, order="F"), cld)
    assert np.allclose(np.reshape(density.bounds, (3, 2))[:, 0], np.array(ORIGIN) - 1.0)


@pytest.mark.gl
def test_view_series_of_isosurfaces_and_voxels(run_file, tmp_path):
    assert _view(run_file, "--series", "--iso", 0.3, "--panel-size", "160x120", "--out", tmp_path / "a.gif") == 0
    frames = iio.imread(tmp_path / "a.gif")
    assert frames.shape[0] == len(STEPS)
    assert np.count_nonzero(np.any(frames[1] != frames[3], axis=-1)) > 100
    assert _view(run_file, "--series", "--threshold", "--panel-size", "160x120", "--columns", 2,
                 "--out", tmp_path / "m.png") == 0
    assert iio.imread(tmp_path / "m.png").shape == (2 * 120, 2 * 160, 3)
    assert _view(run_file, "--series", "--steps", "2:4", "--slice", "y[6]", "--exaggeration", 2,
                 "--panel-size", "160x120", "--out", tmp_path / "s.png") == 0
    height, width, _ = iio.imread(tmp_path / "s.png").shape  # side slices: panels in the slice's aspect
    assert height <= 120 and width >= 2 * 160


def _slice_rows(image):
    """Rows and columns of the slice panel's left part (the legend strip cut off) that show slice colors."""
    colors = np.array([palette.NONE, *palette.COLORS.values()])
    left = image[:, : int(image.shape[1] * 0.65)]
    hit = (left[:, :, None, :] == colors[None, None]).all(axis=-1).any(axis=-1)
    return np.flatnonzero(hit.sum(axis=1) > 5), np.flatnonzero(hit.sum(axis=0) > 5)


@pytest.mark.gl
def test_view_exaggeration_stretches_a_side_slice(run_file, tmp_path):
    for e in (1, 2):
        assert _view(run_file, "--slice", "y[6]", "--exaggeration", e, "--panel-size", "400x300",
                     "--out", tmp_path / f"{e}.png") == 0
    (true, true_w), (tall, tall_w) = (_slice_rows(iio.imread(tmp_path / f"{e}.png")) for e in (1, 2))
    assert len(true) > 20
    assert 1.7 < (len(tall) / len(tall_w)) / (len(true) / len(true_w)) < 2.3  # the slice's aspect, doubled


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--step", "3"], r"--step 3: that step was not saved \(saved: steps 0 to 6 every 2\)"),
        (["--index", "4"], r"--index 4 is out of range: 4 steps saved"),
        (["--series", "--slice", "z[1]", "--iso", "0.3"], r"one --slice, --threshold or --iso.*not --slice z\[1\] and"),
        (["--series", "--slice", "z[1]", "--slice", "y[2]"], r"not --slice z\[1\] and --slice y\[2\]"),
        (["--series", "--threshold", "--iso", "0.3"], r"not --threshold and --iso 0.3"),
        (["--series", "--step", "2"], r"--step picks one step, --series"),
        (["--series", "--layout", "variables"], r"--layout variables"),
        (["--series", "--vti", "{tmp}/x.vti"], r"--vti saves one step"),
        (["--series", "--steps", "7:9"], r"--steps 7:9: no saved step in that range"),
        (["--series", "--steps", "7"], r"--steps must look like A:B"),
        (["--steps", "0:4"], r"--steps A:B picks steps of a --series"),
        (["--slice", "z[1]", "--exaggeration", "2"], r"--exaggeration 2 stretches z in side slices"),
        (["--series", "--threshold", "--exaggeration", "2"], r"this view has no slice"),
        (["--slice", "y[2]", "--exaggeration", "0"], r"--exaggeration must be a finite number > 0, got 0"),
        (["--fps", "3"], r"--fps applies to an animation"),
        (["--samples-per-cell", "3"], r"--samples-per-cell applies to isosurfaces"),
        (["--radius", "2"], r"--radius applies to isosurfaces"),
        (["--scene", "{scene}"], r"unrecognized arguments: --scene"),
    ],
)
def test_view_of_a_run_refuses_in_one_line(run_file, tmp_path, capsys, extra, message):
    import re

    out = tmp_path / "v.png"
    extra = [a.format(tmp=tmp_path, scene=run_file.parent / "scene.toml") for a in extra]
    assert _view(run_file, *extra, "--out", out) == 2
    err = capsys.readouterr().err
    assert err.startswith("cavis: error:") and err.count("\n") == 1, err
    assert re.search(message, err), err
    assert not out.exists() and not (tmp_path / "x.vti").exists()
