"""Slice, threshold and isosurface views, and the PyVista conversion."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from cavis.analysis import palette
from cavis.analysis.convert import lattice_grid
from cavis.analysis.surfaces import isosurface
from cavis.analysis.annotate import LEGEND_STRIP, TITLE_STRIP
from cavis.analysis.slices import add_slice, cloud_voxels, parse_slice
from cavis.errors import CavisError

from .runs import run_of

STATES = palette.STATES


def pattern_state(shape, axis, index):
    """A state whose slice ``axis = index`` shows code (h + 2 v) % 5 at in-plane cell (h, v)."""
    state = {n: np.zeros(shape, bool) for n in STATES}
    a = "xyz".index(axis)
    for cell in np.ndindex(*shape):
        h, v = (c for d, c in enumerate(cell) if d != a)
        code = (h + 2 * v) % 5 if cell[a] == index else (h + v + 1) % 5
        for c in range(1, code + 1):  # set every bit up to the code: combined shows the last
            state[STATES[c - 1]][cell] = True
    return state


def find_rectangle(image, region, colors=None):
    """Bounding box (col0, col1, row0, row1), exclusive ends, of the slice's cells in region.

    The cells are the largest connected patch of pixels in the palette's
    colors (``colors``, default every code color), so axis lines, tick
    labels and a stray anti-aliased text pixel of the same gray are left out.
    """
    from scipy import ndimage

    colors = palette.code_colors() if colors is None else np.asarray(colors)
    r0, r1, c0, c1 = region
    sub = image[r0:r1, c0:c1]
    mask = np.zeros(sub.shape[:2], bool)
    for color in colors:
        mask |= np.all(sub == color, axis=-1)
    labels, n = ndimage.label(mask)
    assert n > 0, "no slice cells in the region"
    largest = 1 + int(np.argmax(ndimage.sum(mask, labels, range(1, n + 1))))
    rows, cols = np.nonzero(labels == largest)
    return c0 + cols.min(), c0 + cols.max() + 1, r0 + rows.min(), r0 + rows.max() + 1


def render_slice(state, axis, index, variable, legend, size=(400, 300), axes=True):
    from cavis.analysis._plotter import new_plotter, screenshot

    plotter = new_plotter((1, 1), size)
    add_slice(plotter, run_of(state, spacing=0.5, origin=(3.0, -2.0, 1.0)), axis, index, variable, legend=legend,
              axes=axes)
    image = screenshot(plotter)
    plotter.close()
    return image


@pytest.mark.gl
@pytest.mark.parametrize("axes", [True, False])
@pytest.mark.parametrize("axis, index, legend", [("z", 1, True), ("y", 2, False), ("x", 0, True)])
def test_slice_shows_state_colors_at_cell_pixels(axis, index, legend, axes):
    shape = (6, 4, 3)
    state = pattern_state(shape, axis, index)
    image = render_slice(state, axis, index, "combined", legend, axes=axes)
    height, width, _ = image.shape
    free = (int(TITLE_STRIP * height) + 1, height, 0, int((1 - LEGEND_STRIP) * width) if legend else width)
    x0, x1, y0, y1 = find_rectangle(image, free)
    nh, nv = [n for d, n in enumerate(shape) if d != "xyz".index(axis)]
    cw, ch = (x1 - x0) / nh, (y1 - y0) / nv
    assert cw == pytest.approx(ch, rel=0.05)  # square cells
    assert cw > 10
    table = palette.code_colors()
    for h in range(nh):
        for v in range(nv):
            col = int(x0 + (h + 0.5) * cw)
            row = int(y1 - (v + 0.5) * ch)  # v points up on screen, rows count down
            assert image[row, col].tolist() == table[(h + 2 * v) % 5].tolist(), (h, v)
    # nothing but the slice's own cells inside its rectangle: the axes stay outside
    inside = image[y0:y1, x0:x1].reshape(-1, 3)
    assert np.all(np.any(np.all(inside[:, None] == table[None], axis=-1), axis=1))
    # with axes, dark pixels (lines, labels) sit left of and below the slice, none without
    dark = np.all(image < 100, axis=-1)
    dark[: int(TITLE_STRIP * height) + 1] = False  # the title
    if legend:
        dark[:, int((1 - LEGEND_STRIP) * width):] = False  # the legend's labels and swatch borders
    if axes:
        assert dark[y1:, x0:x1].sum() > 20 and dark[y0:y1, :x0].sum() > 20
    else:
        assert not dark.any()
    if legend:  # every legend color is drawn in the strip right of the slice
        strip = image[:, x1 + 2:].reshape(-1, 3)
        for color in table:
            assert np.any(np.all(strip == color, axis=1)), color


@pytest.mark.gl
def test_single_variable_slice_shows_only_that_bit():
    shape = (5, 4, 2)
    state = {n: np.zeros(shape, bool) for n in STATES}
    state["cld"][1, 2, 1] = True
    state["hum"][:, :, 1] = True  # must not show in a cld panel
    image = render_slice(state, "z", 1, "cld", legend=False)
    height, width, _ = image.shape
    x0, x1, y0, y1 = find_rectangle(image, (int(TITLE_STRIP * height) + 1, height, 0, width),
                                    colors=[palette.NONE, palette.COLORS["cld"]])
    cw, ch = (x1 - x0) / 5, (y1 - y0) / 4
    for i in range(5):
        for j in range(4):
            pixel = image[int(y1 - (j + 0.5) * ch), int(x0 + (i + 0.5) * cw)]
            expected = palette.COLORS["cld"] if (i, j) == (1, 2) else palette.NONE
            assert tuple(pixel) == expected


def test_parse_slice_and_bad_slices():
    from cavis.analysis.slices import SliceSpec

    assert parse_slice("z=5") == SliceSpec("z", position=5.0) and parse_slice(" X = 0") == SliceSpec("x", position=0.0)
    assert parse_slice("z[3]") == SliceSpec("z", index=3) and parse_slice(("y", 2)) == SliceSpec("y", index=2)
    for bad in ("z5", "w=1", "z=a", "z[1.5]", "z[", "z=nan"):
        with pytest.raises(CavisError, match="slice"):
            parse_slice(bad)
    from cavis.analysis.slices import slice_colors

    state = {n: np.zeros((2, 3, 3), bool) for n in STATES}  # (nz, ny, nx): z index 2 is outside
    with pytest.raises(CavisError, match="outside"):
        slice_colors(state, "z", 2)
    with pytest.raises(CavisError, match="variable"):
        slice_colors(state, "z", 0, "wet")


def test_voxels_are_the_cld_cells_in_world_coordinates():
    rng = np.random.default_rng(3)
    shape = (3, 4, 5)  # (nz, ny, nx)
    state = {n: rng.random(shape) < 0.3 for n in STATES}
    voxels = cloud_voxels(state, spacing=2.0, origin=(1.0, 0.0, -1.0))
    expected = np.argwhere(state["cld"])[:, ::-1] * 2.0 + np.array([1.0, 0.0, -1.0])  # cell [k, j, i] at (i, j, k)
    got = voxels.cell_centers().points
    assert len(got) == state["cld"].sum()
    assert sorted(map(tuple, np.round(got, 9))) == sorted(map(tuple, expected))


def test_lattice_grid_round_trip_through_vti(tmp_path):
    import pyvista as pv

    rng = np.random.default_rng(7)
    shape = (4, 3, 7)  # (nz, ny, nx)
    state = {n: rng.random(shape) < 0.4 for n in STATES}
    state["age"] = rng.integers(0, 6, shape)
    grid = lattice_grid(state, spacing=0.5, origin=(10.0, -3.0, 8.0))
    grid.save(tmp_path / "state.vti")
    back = pv.read(tmp_path / "state.vti")
    assert back.dimensions == (8, 4, 5)
    assert np.allclose(back.spacing, 0.5) and np.allclose(back.origin, (9.75, -3.25, 7.75))
    for name in (*STATES, "age"):
        values = np.asarray(back.cell_data[name]).reshape(shape)  # VTK's cells run x fastest: C order of zyx
        assert np.array_equal(values, np.asarray(state[name], dtype=values.dtype)), name
    # cell [k, j, i] is centered on lattice point origin + spacing * (i, j, k)
    centers = back.cell_centers().points.reshape(shape + (3,))
    assert np.allclose(centers[3, 1, 2], (11.0, -2.5, 9.5))
    # a cell found by VTK at a world point is the array's cell there
    cell = back.find_containing_cell((11.0, -2.5, 9.5))
    assert back.cell_data["age"][cell] == state["age"][3, 1, 2]


def test_lattice_grid_rejects_bad_states():
    good = {n: np.zeros((2, 2, 2), bool) for n in STATES}
    with pytest.raises(CavisError, match="lacks"):
        lattice_grid({k: v for k, v in good.items() if k != "ext"})
    with pytest.raises(CavisError, match="shape"):
        lattice_grid({**good, "cld": np.zeros((2, 2, 3), bool)})
    with pytest.raises(CavisError, match="spacing"):
        lattice_grid(good, spacing=0.0)


# --------------------------------------------------------------------------
# isosurfaces
# --------------------------------------------------------------------------
def wyvill(r, radius):
    """The paper's field function, written out here as the test's own reference."""
    a2 = np.minimum((r / radius) ** 2, 1.0)
    return 1 - 22 / 9 * a2 + 17 / 9 * a2**2 - 4 / 9 * a2**3


def level_radius(level, radius):
    """Distance at which the field equals ``level``: root of a cubic in a^2."""
    roots = np.roots([-4 / 9, 17 / 9, -22 / 9, 1 - level])
    a2 = [r.real for r in roots if abs(r.imag) < 1e-12 and 0 <= r.real <= 1]
    assert len(a2) == 1
    return radius * np.sqrt(a2[0])


def one_metaball_image(center, radius, n=61, origin_shift=(0.0, 0.0, 0.0)):
    import pyvista as pv

    half = 1.1 * radius
    spacing = 2 * half / (n - 1)
    origin = np.asarray(center) - half + np.asarray(origin_shift)
    image = pv.ImageData(dimensions=(n, n, n), spacing=(spacing,) * 3, origin=tuple(origin))
    image.point_data["density"] = wyvill(np.linalg.norm(image.points - np.asarray(center), axis=1), radius)
    return image


@pytest.mark.parametrize("method", ["flying_edges", "marching_cubes"])
@pytest.mark.parametrize("level", [0.1, 0.5, 0.8])
def test_isosurface_of_one_metaball_is_the_level_sphere(method, level):
    center, radius = np.array([12.0, -3.0, 8.5]), 2.0
    surface = isosurface(one_metaball_image(center, radius), level, method=method)
    r = level_radius(level, radius)
    assert surface.area == pytest.approx(4 * np.pi * r**2, rel=0.01)
    distances = np.linalg.norm(surface.points - center, axis=1)
    assert np.allclose(distances, r, rtol=0.01)
    assert np.all(surface.point_data["level"] == level)


def test_both_backends_give_the_same_surface():
    image = one_metaball_image((1.0, 2.0, 3.0), 2.5, n=41, origin_shift=(0.03, -0.05, 0.02))
    image.point_data["density"] += 0.6 * wyvill(np.linalg.norm(image.points - (2.5, 2.0, 3.5), axis=1), 1.5)
    levels = [0.2, 0.55]
    a = isosurface(image, levels, method="flying_edges")
    b = isosurface(image, levels, method="marching_cubes")
    assert a.n_points > 100 and a.area == pytest.approx(b.area, rel=1e-6)
    tol = 1e-5 * image.spacing[0]
    for p, q in ((a, b), (b, a)):
        distance, nearest = cKDTree(q.points).query(p.points)
        assert distance.max() < tol
        assert np.array_equal(p.point_data["level"], q.point_data["level"][nearest])


def test_levels_outside_the_data_give_an_empty_surface():
    image = one_metaball_image((0.0, 0.0, 0.0), 1.0, n=11)
    for method in ("flying_edges", "marching_cubes"):
        assert isosurface(image, [1.5, -0.1], method=method).n_points == 0
        assert isosurface(image, [1.5, 0.5], method=method).n_points > 0
    with pytest.raises(CavisError, match="method"):
        isosurface(image, 0.5, method="dual")
    with pytest.raises(CavisError, match="levels"):
        isosurface(image, [np.nan])


def test_isosurface_of_a_metaball_set_through_density_image():
    from cavis.analysis.convert import density_image
    from cavis.metaball import MetaballSet

    spacing, origin, radius = 0.5, (4.0, -1.0, 8.0), 2.0
    center = np.asarray(origin) + spacing * np.array([3, 4, 2])
    metaballs = MetaballSet([center], [1.0], radius, lattice=((7, 9, 5), spacing, origin))
    image = density_image(metaballs, samples_per_cell=8)
    for method in ("flying_edges", "marching_cubes"):
        surface = isosurface(image, 0.4, method=method)
        r = level_radius(0.4, radius)
        assert surface.area == pytest.approx(4 * np.pi * r**2, rel=0.01)
        assert np.allclose(np.linalg.norm(surface.points - center, axis=1), r, rtol=0.01)


def test_to_pyvista_with_metaballs_carries_q_and_density(tmp_path):
    import pyvista as pv

    from cavis.analysis import to_pyvista
    from cavis.metaball import MetaballSet

    rng = np.random.default_rng(11)
    shape = (6, 5, 3)
    state = {n: rng.random(shape) < 0.3 for n in STATES}
    metaballs = MetaballSet.from_lattice(state["cld"], 1.5, spacing=2.0, origin=(1.0, 1.0, 5.0))
    data = to_pyvista(run_of(state, spacing=2.0, origin=(1.0, 1.0, 5.0), radius=1.5), metaballs, samples_per_cell=2)
    lattice, density = data["lattice"], data["density"]
    assert np.allclose(lattice.cell_centers().points[0], (1.0, 1.0, 5.0))
    q = np.asarray(lattice.cell_data["q"]).reshape(shape, order="F")
    from cavis.metaball import center_density

    assert np.allclose(q, center_density(state["cld"], 1.5 / 2.0))
    probe = density.points[:: max(1, density.n_points // 50)]
    values = np.asarray(density.point_data["density"])[:: max(1, density.n_points // 50)]
    assert np.allclose(values, metaballs.density(probe), atol=1e-12)
    data.save(tmp_path / "both.vtm")
    back = pv.read(tmp_path / "both.vtm")
    assert np.allclose(back["density"].point_data["density"], density.point_data["density"])
    assert np.allclose(back["lattice"].cell_data["q"], lattice.cell_data["q"])
