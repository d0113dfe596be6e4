"""The explorer's views without a browser: each choice, histories through one Explorer, composition.

Independent references: a fresh Explorer for the same choices (histories),
``add_clouds`` in a plain PyVista plotter with the scene's camera (the
clouds view), the metaball density evaluated at the isosurface's vertices
(the level), and the palette applied to the run's own arrays (slices).
"""

from __future__ import annotations

import concurrent.futures
import io
import time

import numpy as np
import pytest

from cavis.errors import CavisError

pytestmark = pytest.mark.gl


@pytest.fixture
def explorer(paper_run):
    from cavis.explore.session import Explorer

    with Explorer(paper_run, size=(320, 240), plot_size=(400, 200)) as e:
        yield e


def _differs(a, b):
    return np.abs(a.astype(int) - b.astype(int)).max()


def test_the_first_view_is_the_last_saved_step_with_middle_slices(explorer, paper_run):
    assert explorer.step == int(paper_run["step"].values[-1])
    assert explorer.time == pytest.approx(float(paper_run["time"].values[-1]))
    assert explorer.slices == {"x": 40, "y": 40, "z": 5}
    for image in (explorer.lattice_image(), explorer.clouds_image()):
        assert image.shape == (240, 320, 3) and image.dtype == np.uint8
        assert image.std() > 5  # something is drawn


def test_a_history_of_choices_gives_what_a_fresh_explorer_draws(explorer, paper_run):
    """Steps back and forth, slices, variables and levels through one long-lived Explorer."""
    from cavis.explore.session import Explorer

    for index, variable, y, level in ((3, "age", 10, 0.5), (9, "hum", 60, 0.2), (3, "cld", 10, 0.5)):
        explorer.set_index(index)
        explorer.set_variable(variable)
        explorer.set_slice("y", y)
        explorer.set_level(level)
        lattice, clouds = explorer.lattice_image(), explorer.clouds_image()
        with Explorer(paper_run, size=(320, 240), plot_size=(400, 200), variable=variable, level=level) as fresh:
            fresh.set_slice("y", y)
            fresh.set_index(index)
            assert _differs(lattice, fresh.lattice_image()) == 0
            assert _differs(clouds, fresh.clouds_image()) == 0
            assert explorer.plot_png() == fresh.plot_png()


def test_every_choice_changes_its_view_and_only_its_view(explorer):
    lattice, clouds = explorer.lattice_image(), explorer.clouds_image()
    for change in (lambda: explorer.set_slice("z", 1), lambda: explorer.set_variable("ext"),
                   lambda: explorer.set_level(0.6), lambda: explorer.set_slice("x", 5)):
        change()
        new = explorer.lattice_image()
        assert _differs(new, lattice) > 30
        assert _differs(explorer.clouds_image(), clouds) == 0  # the clouds do not depend on the slices
        lattice = new
    explorer.set_index(explorer.index - 3)
    assert _differs(explorer.clouds_image(), clouds) > 30
    assert _differs(explorer.lattice_image(), lattice) > 30


def test_the_slices_show_the_runs_cells_in_the_palette(explorer, paper_run):
    """The slice textures hold the palette's colors of the run's own arrays at the current step."""
    from cavis.analysis import palette

    explorer.set_index(6)
    step = explorer.step
    ds = paper_run.sel(step=step)
    for variable in ("combined", "cld", "age"):
        explorer.set_variable(variable)
        explorer.set_slice("z", 4)
        drawn = explorer._lattice_view._slices["z"].colors  # the texture VTK draws, (y, x, 3)
        zyx = {name: ds[name].values[4] for name in ("hum", "act", "cld", "ext", "age")}  # (y, x) at z = 4
        if variable == "combined":
            expected = palette.code_colors()[palette.combined_codes(zyx)]
        elif variable == "age":
            expected = palette.age_colors(zyx["age"], zyx["cld"], explorer.scene.lattice.t_ext)
            new = zyx["cld"].astype(bool) & (zyx["age"] == 0)  # cells that turned cloud this step
            assert new.any() and not (expected[new] == palette.NONE).all(axis=-1).any()
        else:
            expected = palette.bit_colors(zyx["cld"], "cld")
        assert np.array_equal(drawn, expected)


def test_the_isosurface_lies_at_the_level_of_the_metaball_density(explorer):
    import pyvista as pv

    explorer.set_level(0.4)
    actor = explorer._lattice_view._surface_actor
    assert actor.GetVisibility()
    points = np.asarray(pv.wrap(actor.mapper.GetInput()).points)
    density = explorer.metaballs.density(points[:: max(1, len(points) // 500)])
    assert np.median(np.abs(density - 0.4)) < 0.02


def test_a_step_without_clouds_hides_the_surface_and_shows_the_sky(explorer):
    explorer.set_index(0)  # step 0: no cloud yet
    assert len(explorer.metaballs) == 0
    assert not explorer._lattice_view._surface_actor.GetVisibility()
    sky = explorer.clouds_image()
    assert sky.std() > 1  # the gradient sky, not a blank window
    explorer.set_index(len(explorer.steps) - 1)
    assert _differs(explorer.clouds_image(), sky) > 30


def test_the_clouds_view_is_add_clouds_under_the_scenes_camera(explorer):
    """An independent PyVista plotter with add_clouds and the scene's camera, and its own screenshot."""
    import pyvista as pv

    from cavis.render import add_clouds

    cam = explorer.scene.camera
    plotter = pv.Plotter(off_screen=True, window_size=(320, 240))
    try:
        add_clouds(plotter, explorer.metaballs, explorer.scene, sky=True)
        plotter.camera.position, plotter.camera.focal_point = cam.position, cam.focal_point
        plotter.camera.up, plotter.camera.view_angle = cam.up, cam.fov
        plotter.show(auto_close=False)
        shot = plotter.screenshot(return_img=True)[:, :, :3]
        assert _differs(shot, explorer.clouds_image()) == 0
    finally:
        plotter.close()


def test_a_shared_camera_shows_the_clouds_from_the_lattice_views_camera(explorer):
    free = explorer.clouds_image()
    explorer.share_camera(True)
    assert explorer.clouds.renderer.GetActiveCamera() is explorer.lattice.renderer.GetActiveCamera()
    shared = explorer.clouds_image()
    assert _differs(shared, free) > 30
    explorer.lattice.camera.azimuth += 30  # turning the lattice view turns the clouds
    assert _differs(explorer.clouds_image(), shared) > 30
    explorer.share_camera(False)
    assert _differs(explorer.clouds_image(), free) == 0


def test_the_plot_marks_the_current_step(explorer):
    from PIL import Image

    def marker_columns():
        rgb = np.asarray(Image.open(io.BytesIO(explorer.plot_png())).convert("RGB")).astype(int)
        target = np.array([0, 114, 178])  # the marker's color: the palette's cld blue
        return np.flatnonzero((np.abs(rgb - target).sum(axis=2) < 30).sum(axis=0) > 40)

    last = marker_columns()
    explorer.set_index(2)
    early = marker_columns()
    assert last.size and early.size
    assert early.mean() < last.mean() - 100  # the marker moved left, to the earlier time
    explorer.set_index(len(explorer.steps) - 1)
    assert np.array_equal(marker_columns(), last)


@pytest.mark.parametrize("call, message", [
    (lambda e: e.set_step(3), "step 3 was not saved"),
    (lambda e: e.set_index(99), "out of range"),
    (lambda e: e.set_slice("w", 1), "unknown slice axis"),
    (lambda e: e.set_slice("z", 10), "outside the lattice"),
    (lambda e: e.set_variable("rain"), "unknown variable"),
    (lambda e: e.set_level(float("nan")), "finite number > 0"),
    (lambda e: e.set_level(0), "finite number > 0"),
])
def test_bad_choices_are_refused_in_one_line(explorer, call, message):
    with pytest.raises(CavisError, match=message):
        call(explorer)


def test_the_paper_lattice_is_drawn_without_coarsening(explorer, paper_run):
    """Within the bounds: the views draw the run's own metaballs, the density at 2 samples per cell."""
    from cavis.analysis import density_image
    from cavis.metaball import MetaballSet

    g = explorer.geometry
    assert explorer.coarsening == 1 and explorer.samples_per_cell == 2
    cld = paper_run["cld"].isel(step=explorer.index).values.transpose(2, 1, 0)
    expected = MetaballSet.from_lattice(cld, g.radius, spacing=g.spacing, origin=g.origin)
    assert np.array_equal(explorer.metaballs.centers, expected.centers)
    assert np.array_equal(explorer.metaballs.q, expected.q)
    assert np.array_equal(explorer.density.point_data["density"], density_image(expected).point_data["density"])
    assert explorer.density.bounds == density_image(expected).bounds


def test_the_state_is_the_files_arrays_in_their_layout(explorer, paper_run):
    """``state`` hands out the run's (z, y, x) arrays, shaped (nz, ny, nx) like the rest of the analysis."""
    explorer.set_index(6)
    ds = paper_run.isel(step=6)
    nx, ny, nz = explorer.geometry.shape
    for name in ("hum", "act", "cld", "ext", "age"):
        assert explorer.state[name].shape == (nz, ny, nx)
        assert np.array_equal(explorer.state[name], ds[name].values), name
    assert explorer.state["cld"].dtype == bool and explorer.state["age"].dtype == np.uint16
    assert set(explorer.state) == {"hum", "act", "cld", "ext", "age"}


def _reference_slices(explorer):
    """The lattice view with its slices drawn as slice_mesh draws them (one VTK cell a lattice cell), as RGB."""
    from cavis.analysis.slices import slice_mesh

    view, g = explorer._lattice_view, explorer.geometry
    for axis, textured in view._slices.items():
        textured.actor.SetVisibility(False)
        mesh = slice_mesh(explorer.state, axis, explorer.slices[axis], explorer.variable, spacing=g.spacing,
                          origin=g.origin, t_ext=explorer.scene.lattice.t_ext)
        view.plotter.add_mesh(mesh, scalars="rgb", rgb=True, lighting=False, show_scalar_bar=False,
                              reset_camera=False, name=f"reference-{axis}")
    try:
        return explorer.lattice_image()
    finally:
        for axis, textured in view._slices.items():
            view.plotter.remove_actor(f"reference-{axis}", render=False)
            textured.actor.SetVisibility(True)


def test_the_textured_slices_draw_the_pixels_of_the_slice_meshes(explorer):
    """The fast path (one textured quad a slice) against the straightforward one (slice_mesh's cells)."""
    explorer.set_index(7)
    for variable, y in (("combined", 33), ("age", 70)):
        explorer.set_variable(variable)
        explorer.set_slice("y", y)
        fast, reference = explorer.lattice_image(), _reference_slices(explorer)
        differs = (fast != reference).any(axis=-1)
        assert differs.mean() < 1e-3, differs.sum()  # a cell edge exactly on a pixel center may round either way


def test_the_neighbors_are_read_once_both_views_of_the_step_are_drawn(paper_run, monkeypatch):
    # on 2 cores a read-ahead beside the drawing slowed the step shown (its clouds view) by up to 2x
    from cavis.explore import session

    monkeypatch.setattr(session, "DRAW_WAIT", 60.0)
    with session.Explorer(paper_run, size=(96, 72)) as e:
        read = []
        real = e._read
        monkeypatch.setattr(e, "_read", lambda index, *args: read.append(index) or real(index, *args))
        n = len(e.steps)
        e.lattice_image(), e.clouds_image()  # the first view (the last step): its neighbors are read now
        e.settle()
        assert sorted(read) == sorted({n - 2, 0})
        read.clear()
        e.set_index(3)  # not read ahead: read at once, and its neighbors wait for its views
        time.sleep(0.3)
        assert read == [3]
        e.lattice_image()
        time.sleep(0.3)
        assert read == [3]  # one view drawn, not both
        e.clouds_image()
        concurrent.futures.wait(list(e._ahead.values()), timeout=30)
        assert sorted(read) == [2, 3, 4]
        read.clear()
        e.set_index(4)  # read ahead: its neighbor 5 waits
        time.sleep(0.3)
        assert read == []
        e.settle()  # no views wanted: settle reads them now
        assert read == [5]


def test_a_step_read_ahead_and_wanted_before_the_step_shown_was_drawn_does_not_wait(paper_run, monkeypatch):
    # two steps in a row before the views are drawn (a key held down, play faster than the drawing): the second's
    # read-ahead waited for the first's views, DRAW_WAIT seconds, with the server's event loop stalled meanwhile
    import threading

    from cavis.explore import session

    monkeypatch.setattr(session, "DRAW_WAIT", 120.0)
    with session.Explorer(paper_run, size=(96, 72)) as e:
        e.lattice_image(), e.clouds_image()
        e.settle()
        start = e.index
        e.set_index(start - 1)  # read ahead: shown at once, its neighbor start - 2 waits for its views
        moved = threading.Thread(target=e.set_index, args=(start - 2,), daemon=True)
        moved.start()  # the views of start - 1 never drawn
        moved.join(timeout=60)
        assert not moved.is_alive() and e.index == start - 2
