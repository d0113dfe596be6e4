"""Views as ParaView and PyVista users expect them (issue 28): world-position slices, side slices that fill
their panels, 4 to 8 ticks on any lattice, a color bar of the age, isosurface colors that are the legend's,
paged montages, PDF and SVG views."""

from __future__ import annotations

import colorsys
import time

import numpy as np
import pytest

from cavis.analysis import palette
from cavis.errors import CavisError

from .test_view_runs import run, run_file  # noqa: F401  (fixtures)
from .runs import run_of

STATES = palette.STATES


def state_of(shape, t_ext=None):
    rng = np.random.default_rng(1)
    state = {n: rng.random(shape) < 0.3 for n in STATES}
    if t_ext is not None:
        state["age"] = np.where(state["cld"], rng.integers(0, t_ext + 1, shape), 0)
    return state


def title(plotter):
    return plotter.renderer.actors["cavis-title"].GetInput()


def tick_counts(plotter):
    """axis name -> number of tick labels in the current panel."""
    counts = {}
    for name in plotter.renderer.actors:
        if name.startswith("cavis-axes-label-"):
            axis = name.split("-")[3]
            counts[axis] = counts.get(axis, 0) + 1
    return counts


@pytest.fixture
def plotter():
    from cavis.analysis._plotter import new_plotter

    pl = new_plotter((1, 1), (400, 300))
    yield pl
    pl.close()


# --------------------------------------------------------------------------
# world positions and indices
# --------------------------------------------------------------------------
@pytest.mark.gl
@pytest.mark.parametrize("axis, position", [("z", 8.2), ("z", 7.0), ("x", 12.74), ("y", -2.2)])
def test_a_world_position_takes_the_nearest_plane_of_the_run(run, axis, position):
    from cavis.analysis.panels import build_view

    coords = run[axis].values
    nearest = int(np.argmin(np.abs(coords - position)))
    pl = build_view(run, slices=[f"{axis}={position}"], panel_size=(400, 300))
    try:
        mesh = next(a for a in pl.renderer.actors.values() if hasattr(a, "mapper") and a.mapper is not None
                    and a.mapper.dataset is not None and a.mapper.dataset.n_cells and "rgb" in a.mapper.dataset.cell_data)
        plane = mesh.mapper.dataset.bounds["xyz".index(axis) * 2]
        assert plane == pytest.approx(coords[nearest])
        assert title(pl).startswith(f"{axis} = {position:g} (nearest plane {axis} = {coords[nearest]:g}, "
                                    f"index {nearest})")
    finally:
        pl.close()


@pytest.mark.gl
def test_an_index_has_its_own_spelling_and_title(run):
    from cavis.analysis.panels import build_view

    pl = build_view(run, slices=["z[3]"])
    try:
        assert title(pl).startswith(f"z index 3 (plane z = {run.z.values[3]:g})")
    finally:
        pl.close()


def test_a_position_outside_the_lattice_is_one_line(run):
    from cavis.analysis.panels import build_view

    with pytest.raises(CavisError, match=r"^slice z=20 is outside the lattice: its z runs from 6.75 to 9.75") as err:
        build_view(run, slices=["z=20"])
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------
# side slices fill their panels; ticks
# --------------------------------------------------------------------------
@pytest.mark.gl
@pytest.mark.parametrize("shape, spec", [((80, 80, 10), "y[40]"), ((256, 256, 64), "x[100]")])
def test_a_side_slice_fills_its_panel(shape, spec):
    from cavis.analysis.panels import view

    from .test_analysis_views import find_rectangle

    image = view(run_of(state_of(shape)), slices=[spec], panel_size=(400, 300))
    height, width, _ = image.shape
    x0, x1, y0, y1 = find_rectangle(image, (0, height, 0, width))
    assert height < 300  # a shorter panel, in the slice's aspect
    assert (y1 - y0) / height > 0.4 and (x1 - x0) / width > 0.55, (x0, x1, y0, y1, image.shape)
    h, v = (shape[0], shape[2]) if spec[0] == "y" else (shape[1], shape[2])
    assert (x1 - x0) / (y1 - y0) == pytest.approx(h / v, rel=0.06)  # square cells


@pytest.mark.gl
@pytest.mark.parametrize("shape", [(80, 80, 10), (256, 256, 64)])
def test_every_axis_has_4_to_8_ticks(shape):
    from cavis.analysis.panels import build_view

    pl = build_view(run_of(state_of(shape)), slices=["z[1]", "y[3]", "x[2]"], threshold=True, columns=4)
    try:
        for n, want in enumerate(("xy", "xz", "yz", "xyz")):
            pl.subplot(0, n)
            counts = tick_counts(pl)
            assert sorted(counts) == list(want)
            assert all(4 <= c <= 8 for c in counts.values()), (n, counts)
    finally:
        pl.close()


# --------------------------------------------------------------------------
# the age's color bar; isosurface colors
# --------------------------------------------------------------------------
@pytest.mark.gl
def test_the_age_has_a_color_bar_from_0_to_t_ext(plotter):
    from cavis.analysis.slices import add_slice

    add_slice(plotter, run_of(state_of((10, 8, 4), t_ext=6)), "z", 1, "age", t_ext=6)
    bar = plotter.renderer.actors["cavis-colorbar"]
    assert bar.GetLookupTable().GetRange() == (0.0, 6.0)
    assert bar.GetLookupTable().GetNumberOfTableValues() == 7
    assert bar.GetTitle() == "age (steps)"
    labels = [a.GetInput() for n, a in plotter.renderer.actors.items() if n.startswith("cavis-legend-")
              and hasattr(a, "GetInput")]
    assert labels == ["no cloud"]


def _hue(rgb):
    return colorsys.rgb_to_hsv(*(np.asarray(rgb, dtype=float) / 255))


@pytest.mark.gl
def test_isosurface_pixels_are_the_legend_colors(plotter):
    from cavis.analysis._plotter import screenshot
    from cavis.analysis.surfaces import LEVEL_COLORS, add_isosurface
    from cavis.metaball import MetaballSet

    cld = np.zeros((12, 12, 8), bool)
    cld[3:9, 3:9, 2:6] = True
    add_isosurface(plotter, MetaballSet.from_lattice(cld, 1.5), [0.2, 1.0], axes=False, samples_per_cell=3)
    image = screenshot(plotter)
    legend_hues = [_hue(c)[0] for c in LEVEL_COLORS[:2]]
    drawn = image[:, : int(0.7 * image.shape[1])].reshape(-1, 3)
    hsv = np.array([_hue(p) for p in np.unique(drawn, axis=0)])
    colored = hsv[(hsv[:, 1] > 0.5) & (hsv[:, 2] > 0.25)]  # the shaded surfaces, not the outline or background
    assert len(colored) > 50
    distance = np.abs(colored[:, :1] - np.array(legend_hues)[None])
    distance = np.minimum(distance, 1 - distance).min(axis=1)
    assert np.mean(distance < 0.04) > 0.97  # every surface pixel has a legend color's hue: no blend of two
    for h in legend_hues:  # both levels are seen
        d = np.minimum(np.abs(colored[:, 0] - h), 1 - np.abs(colored[:, 0] - h))
        assert np.count_nonzero(d < 0.04) > 10


# --------------------------------------------------------------------------
# paged montages; PDF and SVG
# --------------------------------------------------------------------------
@pytest.mark.gl
def test_a_long_montage_is_paged(tmp_path):
    from cavis.analysis.series import montage

    states = [state_of((8, 6, 4)) for _ in range(10)]
    pages = montage(run_of(states), per_page=4, panel_size=(160, 120), out=tmp_path / "m.png")
    assert len(pages) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m-001.png", "m-002.png", "m-003.png"]
    assert [p.shape for p in pages] == [(120, 640, 3), (120, 640, 3), (120, 320, 3)]
    (one,) = montage(run_of(states[:2]), panel_size=(160, 120), out=tmp_path / "one.png")
    assert (tmp_path / "one.png").exists()


@pytest.mark.gl
@pytest.mark.parametrize("ext, magic", [(".pdf", b"%PDF-"), (".svg", b"<?xml")])
def test_a_view_is_written_as_pdf_or_svg(tmp_path, ext, magic):
    from cavis.analysis.panels import view

    out, again = tmp_path / f"v{ext}", tmp_path / f"w{ext}"
    view(run_of(state_of((8, 6, 4))), slices=["z[1]"], iso=[0.3], out=out)
    data = out.read_bytes()
    assert data.startswith(magic)
    assert b"z index 1" in data  # the title as vector text
    time.sleep(1.1)  # GL2PS writes the time to the second
    view(run_of(state_of((8, 6, 4))), slices=["z[1]"], iso=[0.3], out=again)
    assert again.read_bytes() == data  # the same view, the same bytes: GL2PS's date is fixed
    assert b"CreationDate: Sat Jan  1 00:00:00 2000" in data or b"/CreationDate (D:20000101000000)" in data
    with pytest.raises(CavisError, match=r"a view is written as \.png, \.pdf, \.svg"):
        view(run_of(state_of((8, 6, 4))), slices=["z[1]"], out=tmp_path / "v.jpg")
