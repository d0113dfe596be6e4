"""Views follow PyVista's conventions: ``plotter=`` in, the plotter (or actors) out, world axes,
level legends, vertical exaggeration, step and time in titles, series of every panel kind."""

from __future__ import annotations

import numpy as np
import pytest

from cavis.analysis import palette
from cavis.analysis.annotate import TITLE_STRIP
from cavis.analysis.slices import lattice_bounds
from cavis.errors import CavisError

from .runs import run_of

STATES = palette.STATES
SPACING, ORIGIN = 0.5, (3.0, -2.0, 1.0)
GEOMETRY = dict(spacing=SPACING, origin=ORIGIN)
SHAPE = (8, 6, 4)


def block_state(shape=SHAPE, cloudy=True, where=(slice(2, 6), slice(1, 5), slice(0, 3))):
    state = {n: np.zeros(shape, bool) for n in STATES}
    state["hum"][:] = True
    if cloudy:
        state["cld"][where] = True
    return state


def texts(plotter, prefix):
    """name -> text of the current panel's text actors whose names start with ``prefix``."""
    out = {}
    for name, actor in plotter.renderer.actors.items():
        if name.startswith(prefix) and hasattr(actor, "GetInput"):
            out[name] = actor.GetInput()
    return out


def axis_labels(plotter, axis):
    """(value, drawn world anchor) of each tick label of one axis in the current panel."""
    out = []
    for name, actor in plotter.renderer.actors.items():
        if name.startswith(f"cavis-axes-label-{axis}-"):
            anchor = actor.GetPositionCoordinate().GetReferenceCoordinate().GetValue()
            out.append((float(actor.GetInput()), np.array(anchor)))
    return sorted(out, key=lambda pair: pair[0])


def meshes(plotter):
    """The PyVista actors (meshes) of the current panel."""
    import pyvista as pv

    return [a for a in plotter.renderer.actors.values() if isinstance(a, pv.Actor)]


def title(plotter):
    return plotter.renderer.actors["cavis-title"].GetInput()


def largest_patch(image, colors):
    """Bounding box (col0, col1, row0, row1) of the largest connected patch of ``colors``."""
    from scipy import ndimage

    mask = np.zeros(image.shape[:2], bool)
    for color in colors:
        mask |= np.all(image == np.asarray(color), axis=-1)
    labels, n = ndimage.label(mask)
    assert n, "no such pixels"
    largest = 1 + int(np.argmax(ndimage.sum(mask, labels, range(1, n + 1))))
    rows, cols = np.nonzero(labels == largest)
    return cols.min(), cols.max() + 1, rows.min(), rows.max() + 1


@pytest.fixture
def plotter():
    from cavis.analysis._plotter import new_plotter

    pl = new_plotter((1, 1), (400, 300))
    yield pl
    pl.close()


# --------------------------------------------------------------------------
# plotter= in, plotter out
# --------------------------------------------------------------------------
@pytest.mark.gl
def test_build_view_draws_into_a_given_plotter_and_keeps_its_mesh():
    import pyvista as pv

    from cavis.analysis.panels import build_view
    from cavis.analysis._plotter import screenshot

    state = block_state()
    pl = pv.Plotter(off_screen=True, shape=(1, 2), window_size=(800, 300))
    try:
        pl.subplot(0, 0)
        center = np.asarray(ORIGIN) + SPACING * np.array([3.5, 2.5, 3.0])  # above the z=1 slice
        sphere = pv.Sphere(radius=0.6, center=center)
        mine = pl.add_mesh(sphere, color="red", lighting=False, name="mine")
        returned = build_view(run_of(state, **GEOMETRY), plotter=pl, slices=["z[1]"], threshold=True)
        assert returned is pl
        pl.subplot(0, 0)
        assert pl.renderer.actors["mine"] is mine and mine.mapper.dataset is sphere
        slices = [a for a in meshes(pl) if "rgb" in a.mapper.dataset.cell_data]
        assert len(slices) == 1
        pl.subplot(0, 1)
        voxels = [a for a in meshes(pl) if isinstance(a.mapper.dataset, pv.UnstructuredGrid)]
        assert [v.mapper.dataset.n_cells for v in voxels] == [int(state["cld"].sum())]
        image = screenshot(pl)
        left = image[:, :400]
        red = np.all(left == (255, 0, 0), axis=-1).sum()
        assert red > 300  # the user's sphere is drawn over the slice
        assert np.all(left == palette.COLORS["hum"], axis=-1).sum() > 2000
    finally:
        pl.close()


@pytest.mark.gl
def test_a_plotter_with_too_few_subplots_is_refused_in_one_line():
    import pyvista as pv

    from cavis.analysis.panels import build_view

    pl = pv.Plotter(off_screen=True, shape=(1, 2))
    try:
        with pytest.raises(CavisError, match="2 subplots") as error:
            build_view(run_of(block_state(), **GEOMETRY), plotter=pl, slices=["z[1]", "y[2]"], threshold=True)
        assert "\n" not in str(error.value) and "needs 3" in str(error.value)
        with pytest.raises(CavisError, match="columns"):
            build_view(run_of(block_state(), **GEOMETRY), plotter=pl, slices=["z[1]", "y[2]"], columns=1)
    finally:
        pl.close()


@pytest.mark.gl
def test_view_with_a_plotter_returns_its_picture_and_leaves_it_open(tmp_path):
    import imageio.v3 as iio

    from cavis.analysis._plotter import new_plotter, screenshot
    from cavis.analysis.panels import view

    pl = new_plotter((2, 1), (300, 200))
    try:
        image = view(run_of(block_state(), **GEOMETRY), plotter=pl, slices=["z[1]"], threshold=True,
                     out=tmp_path / "v.png", columns=1)
        assert image.shape == (400, 300, 3)
        assert np.array_equal(iio.imread(tmp_path / "v.png"), image)
        assert np.array_equal(screenshot(pl), image)  # still open, still showing the panels
    finally:
        pl.close()


# --------------------------------------------------------------------------
# world axes
# --------------------------------------------------------------------------
@pytest.mark.gl
@pytest.mark.parametrize("axis, index", [("z", 1), ("y", 2), ("x", 0)])
def test_slice_axes_span_the_lattice_in_world_units(plotter, axis, index):
    from cavis.analysis.slices import add_slice

    add_slice(plotter, run_of(block_state(), **GEOMETRY), axis, index)
    bounds = np.reshape(lattice_bounds(SHAPE, **GEOMETRY), (3, 2))
    in_plane = [a for a in range(3) if a != "xyz".index(axis)]
    line = plotter.renderer.actors["cavis-axes-line"].mapper.dataset
    line_b = np.reshape(line.bounds, (3, 2))
    for a in in_plane:
        name = "xyz"[a]
        assert texts(plotter, f"cavis-axes-title-{name}") == {f"cavis-axes-title-{name}": name}
        labels = axis_labels(plotter, name)
        assert len(labels) >= 2
        values = [v for v, _ in labels]
        assert bounds[a, 0] <= min(values) and max(values) <= bounds[a, 1]
        for value, anchor in labels:
            assert anchor[a] == pytest.approx(value)  # each label sits at its world position
        # the axis line runs over the lattice's range (ticks and the gap reach a little below it)
        assert line_b[a, 1] == pytest.approx(bounds[a, 1])
        assert bounds[a, 0] - 0.2 * np.ptp(bounds[a]) < line_b[a, 0] < bounds[a, 0]
    assert not axis_labels(plotter, axis)  # nothing along the view direction


@pytest.mark.gl
@pytest.mark.parametrize("kind", ["voxels", "isosurface"])
def test_3d_panels_have_world_axes_over_the_lattice(plotter, kind):
    from cavis.analysis.slices import add_voxels
    from cavis.analysis.surfaces import add_isosurface
    from cavis.metaball import MetaballSet

    state = block_state()
    if kind == "voxels":
        add_voxels(plotter, run_of(state, **GEOMETRY))
    else:
        add_isosurface(plotter, MetaballSet.from_lattice(state["cld"], 1.0, **GEOMETRY), [0.3])
    bounds = np.reshape(lattice_bounds(SHAPE, **GEOMETRY), (3, 2))
    for a, name in enumerate("xyz"):
        labels = axis_labels(plotter, name)
        assert len(labels) >= (2 if name == "x" else 1), name  # as many as fit the edge on screen
        values = [v for v, _ in labels]
        assert bounds[a, 0] <= min(values) and max(values) <= bounds[a, 1], name
        assert all(anchor[a] == pytest.approx(v) for v, anchor in labels)
        assert texts(plotter, f"cavis-axes-title-{name}")[f"cavis-axes-title-{name}"] == name
    outline = plotter.renderer.actors["cavis-outline"].mapper.dataset
    assert np.allclose(outline.bounds, bounds.ravel())


@pytest.mark.gl
def test_axes_switch_off(plotter):
    from cavis.analysis._plotter import screenshot
    from cavis.analysis.slices import add_slice

    add_slice(plotter, run_of(block_state(), **GEOMETRY), "y", 2, legend=False, axes=False)
    assert not [n for n in plotter.renderer.actors if n.startswith("cavis-axes")]
    image = screenshot(plotter)
    body = image[int(TITLE_STRIP * image.shape[0]) + 1:]
    assert not np.all(body < 100, axis=-1).any()  # no dark axis lines or labels


# --------------------------------------------------------------------------
# isosurface legend
# --------------------------------------------------------------------------
@pytest.mark.gl
def test_isosurface_legend_names_each_level_in_its_color(plotter):
    from cavis.analysis._plotter import screenshot
    from cavis.analysis.surfaces import add_isosurface
    from cavis.metaball import MetaballSet

    metaballs = MetaballSet.from_lattice(block_state()["cld"], 1.0, **GEOMETRY)
    actors = add_isosurface(plotter, metaballs, [0.5, 0.2, 9.0], step=3, time=1.5, samples_per_cell=6)
    assert list(actors) == [0.2, 0.5, 9.0]
    assert actors[9.0] is None  # above the density's maximum
    legend = texts(plotter, "cavis-legend-")
    assert [legend[f"cavis-legend-{r}"] for r in range(3)] == ["density = 0.2", "density = 0.5", "density = 9"]
    for r, level in enumerate((0.2, 0.5)):
        swatch = plotter.renderer.actors[f"cavis-legend-swatch-{r}"].GetProperty().GetColor()
        assert np.allclose(actors[level].prop.color.float_rgb, swatch, atol=1 / 255)
        # opaque (no blend of two levels' colors); the lower level shows its far side around the higher
        assert actors[level].GetProperty().GetOpacity() == 1.0
        assert actors[level].GetProperty().GetFrontfaceCulling() == (level == 0.2)
        # the surface is the level set of the density
        points = actors[level].mapper.dataset.points
        assert np.allclose(metaballs.density(points), level, atol=0.02)
    heading = title(plotter)
    assert "9 not crossed" in heading and heading.endswith("step 3, t = 1.5 s")
    image = screenshot(plotter)
    strip = image[:, image.shape[1] // 2:]  # the legend strip: the labels need more than LEGEND_STRIP here
    for r in range(3):  # every swatch reaches the pixels unblended
        color = np.round(np.array(plotter.renderer.actors[f"cavis-legend-swatch-{r}"].GetProperty().GetColor()) * 255)
        assert np.all(np.abs(strip.astype(int) - color) <= 1, axis=-1).sum() > 50


def test_isosurface_refuses_what_it_cannot_contour():
    from cavis.analysis.surfaces import add_isosurface
    from cavis.metaball import MetaballSet

    with pytest.raises(CavisError, match="ImageData or a MetaballSet"):
        add_isosurface(None, np.zeros((3, 3, 3)), [0.3])
    with pytest.raises(CavisError, match="no lattice"):
        add_isosurface(None, MetaballSet([[0.0, 0.0, 0.0]], [1.0], 1.0), [0.3])
    with pytest.raises(CavisError, match="levels"):
        add_isosurface(None, MetaballSet([[0.0, 0.0, 0.0]], [1.0], 1.0), [])


# --------------------------------------------------------------------------
# vertical exaggeration
# --------------------------------------------------------------------------
@pytest.mark.gl
@pytest.mark.parametrize("axis", ["y", "x"])
def test_exaggeration_stretches_z_and_the_axes_keep_true_z(plotter, axis):
    from cavis.analysis._plotter import screenshot
    from cavis.analysis.slices import add_slice

    e = 3.0
    actor = add_slice(plotter, run_of(block_state(), **GEOMETRY), axis, 1, exaggeration=e, legend=False)
    mesh = actor.mapper.dataset
    true_z = np.reshape(lattice_bounds(SHAPE, **GEOMETRY), (3, 2))[2]
    assert np.allclose(mesh.bounds[4:], true_z)  # the mesh stays in world coordinates
    drawn = actor.GetBounds()
    assert drawn[5] - drawn[4] == pytest.approx(e * (true_z[1] - true_z[0]))
    labels = axis_labels(plotter, "z")
    assert len(labels) >= 2
    for value, anchor in labels:  # true z in the labels, drawn where the stretched slice has it
        assert true_z[0] <= value <= true_z[1]
        assert anchor[2] == pytest.approx(e * value)
    # on screen the cells are e times as high as wide
    image = screenshot(plotter)
    x0, x1, y0, y1 = largest_patch(image, [palette.COLORS["hum"], palette.COLORS["cld"]])
    nh = SHAPE[0] if axis == "y" else SHAPE[1]
    assert ((y1 - y0) / SHAPE[2]) / ((x1 - x0) / nh) == pytest.approx(e, rel=0.05)
    assert "\u00d73" in title(plotter)


def test_exaggeration_is_refused_for_z_slices_and_bad_values():
    from cavis.analysis.slices import add_slice

    state = run_of(block_state())
    with pytest.raises(CavisError, match="z slice"):
        add_slice(None, state, "z", 1, exaggeration=2.0)
    for bad in (0.0, -1.0, np.nan, np.inf, "tall"):
        with pytest.raises(CavisError, match="exaggeration"):
            add_slice(None, state, "y", 1, exaggeration=bad)


@pytest.mark.gl
def test_build_view_exaggerates_side_slices_only():
    from cavis.analysis.panels import build_view

    run = run_of(block_state(), steps=[120], **GEOMETRY)  # 4 steps per second: step 120 is at 30 s
    pl = build_view(run, slices=["z[1]", "y[2]"], exaggeration=2.5, step=120)
    try:
        pl.subplot(0, 0)
        assert list(pl.renderer.scale) == [1.0, 1.0, 1.0]
        assert title(pl).endswith("step 120, t = 30.0 s")
        pl.subplot(0, 1)
        assert list(pl.renderer.scale) == [1.0, 1.0, 2.5]
    finally:
        pl.close()
    with pytest.raises(CavisError, match="exaggeration"):
        build_view(run, slices=["y[1]"], exaggeration=-2)


def test_title_suffix_reads_step_and_time():
    from cavis.analysis._plotter import compose_title, title_suffix

    assert title_suffix(120, 30.0) == "step 120, t = 30.0 s"
    assert title_suffix(120) == "step 120" and title_suffix(time=2.25) == "t = 2.25 s"
    assert title_suffix(None, 30) == "t = 30.0 s"
    assert compose_title("cld voxels") == "cld voxels"
    with pytest.raises(CavisError, match="time"):
        title_suffix(1, float("nan"))


# --------------------------------------------------------------------------
# series of voxels and isosurfaces
# --------------------------------------------------------------------------
def _below_titles(panel):
    return panel[int(TITLE_STRIP * panel.shape[0]) + 1:]


@pytest.mark.gl
@pytest.mark.parametrize("kind, options", [("voxels", {}), ("isosurface", {"levels": [0.3, 0.6]})])
def test_montage_of_3d_panels_shows_each_state(kind, options):
    from cavis.analysis.series import montage

    far = (slice(0, 2), slice(4, 6), slice(2, 4))
    states = [block_state(cloudy=False), block_state(), block_state(where=far), block_state()]
    (image,) = montage(run_of(states, radius=1.0, **GEOMETRY), kind=kind, columns=2, panel_size=(240, 180),
                       **options)
    assert image.shape == (360, 480, 3)
    panels = [_below_titles(image[r * 180:(r + 1) * 180, c * 240:(c + 1) * 240]) for r in range(2) for c in range(2)]
    same = np.abs(panels[1].astype(int) - panels[3])
    assert same.max() <= 2 and np.count_nonzero(same) < 40  # the same state, the same panel (but rounding)
    for a, b in ((0, 1), (1, 2), (0, 2)):  # different states, different panels
        assert np.count_nonzero(np.any(panels[a] != panels[b], axis=-1)) > 200, (a, b)


def test_series_refuse_bad_kinds_and_missing_levels(tmp_path):
    from cavis.analysis.series import animate, montage

    run = run_of(block_state())
    with pytest.raises(CavisError, match="kind"):
        montage(run, kind="volume")
    with pytest.raises(CavisError, match="levels"):
        montage(run, kind="isosurface")
    with pytest.raises(CavisError, match="exaggeration"):
        animate(run, tmp_path / "a.gif", kind="voxels", exaggeration=2.0)
    with pytest.raises(CavisError, match="cannot analyze a list"):  # states reach the views through a run
        montage([block_state()])


@pytest.mark.gl
@pytest.mark.parametrize("kind, options", [("isosurface", {"levels": [0.3]}), ("voxels", {}),
                                           ("slice", {"axis": "y", "index": 2, "exaggeration": 2.0})])
def test_animation_of_each_kind_keeps_its_camera(tmp_path, monkeypatch, kind, options):
    import imageio.v3 as iio

    from cavis.analysis import series

    cameras = []
    real = series.screenshot

    def recording(plotter, out=None):
        c = plotter.camera
        cameras.append((c.position, c.focal_point, c.up, c.view_angle, c.GetWindowCenter(), c.parallel_scale))
        return real(plotter, out)

    monkeypatch.setattr(series, "screenshot", recording)
    states = [block_state(), block_state(cloudy=False), block_state()]
    out = tmp_path / f"{kind}.gif"
    n = series.animate(run_of(states, radius=1.0, **GEOMETRY), out, kind=kind, panel_size=(200, 150), **options)
    assert n == 3 and len(cameras) == 3
    assert all(np.allclose(np.hstack(c), np.hstack(cameras[0])) for c in cameras)
    frames = iio.imread(out, index=None)[..., :3].astype(int)
    assert frames.shape == (3, 150, 200, 3)
    body = [_below_titles(f) for f in frames]
    assert np.abs(body[0] - body[2]).max() <= 8  # the same state again: nothing left over from frame 1
    assert np.count_nonzero(np.abs(body[0] - body[1]).sum(axis=-1) > 30) > 100


@pytest.mark.gl
def test_animation_into_a_given_plotter_keeps_the_users_mesh(tmp_path):
    import pyvista as pv

    from cavis.analysis._plotter import new_plotter
    from cavis.analysis.series import animate

    counts = []
    for n in (1, 3):
        pl = new_plotter((1, 1), (200, 150))
        try:
            mine = pl.add_mesh(pv.Sphere(center=(5.0, 0.0, 3.0)), name="mine")
            assert animate(run_of([block_state()] * n, **GEOMETRY), tmp_path / f"{n}.gif", kind="voxels",
                           plotter=pl) == n
            assert pl.renderer.actors["mine"] is mine
            counts.append(len(pl.renderer.actors))
        finally:
            pl.close()
    assert counts[0] == counts[1]  # each frame replaced the previous frame's actors, nothing piled up


@pytest.mark.parametrize("bad", [0, -1, float("inf"), float("nan"), 1e308, "tall"])
def test_exaggeration_bounds(bad):
    from cavis.analysis._plotter import MAX_EXAGGERATION, check_exaggeration

    with pytest.raises(CavisError, match="exaggeration"):
        check_exaggeration(bad)
    assert check_exaggeration(MAX_EXAGGERATION) == MAX_EXAGGERATION
