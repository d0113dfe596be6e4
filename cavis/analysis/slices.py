"""Orthogonal slices of the lattice in categorical state colors, and voxels of cld.

A slice at ``axis = index`` is drawn as flat, unlit cells in the colors of
:mod:`cavis.analysis.palette`, seen along the axis with a parallel
projection: a ``z`` slice is seen from above (x to the right, y up), a ``y``
slice from the -y side (x right, z up), an ``x`` slice from the +x side
(y right, z up). ``variable`` is one of ``hum, act, cld, ext`` (that bit
alone) or ``"combined"`` (all four, :func:`~cavis.analysis.palette.combined_codes`).

Each panel leaves a strip at the top for its title and, with a legend, a
strip on the right for the legend, so neither covers a cell.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from . import palette
from ._plotter import panel_pixels

#: axis name -> array axis
AXES = {"x": 0, "y": 1, "z": 2}
#: slice axis -> (the two in-plane axes (horizontal, vertical), view direction, view up)
_VIEW = {
    "z": ((0, 1), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "y": ((0, 2), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "x": ((1, 2), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
}
VARIABLES = ("combined", *palette.STATES)

#: fractions of a panel kept free: title strip (top), legend strip (right), margin
TITLE_STRIP = 0.12
LEGEND_STRIP = 0.3
MARGIN = 0.04


def parse_slice(text):
    """Parse ``"z=5"`` into ``("z", 5)``.

    Raises
    ------
    CavisError
        Not of the form AXIS=INDEX with AXIS in x, y, z and an integer index.
    """
    axis, sep, index = str(text).partition("=")
    axis = axis.strip().lower()
    try:
        value = int(index)
    except ValueError:
        value = None
    if not sep or axis not in AXES or value is None:
        raise CavisError(f"slice must look like z=5 (axis x, y or z, an integer index), got {text!r}")
    return axis, value


def _check_index(shape, axis, index):
    n = shape[AXES[axis]]
    if not 0 <= index < n:
        raise CavisError(f"slice {axis}={index} is outside the lattice (0 <= {axis} < {n})")


def slice_colors(state, axis, index, variable="combined"):
    """Colors of the cells of one slice.

    Parameters
    ----------
    state : mapping
        Boolean arrays ``hum, act, cld, ext`` shaped (nx, ny, nz).
    axis : {"x", "y", "z"}
    index : int
        Cell index along ``axis``.
    variable : str
        ``"combined"`` or one of ``hum, act, cld, ext``.

    Returns
    -------
    numpy.ndarray
        uint8 array shaped (n_horizontal, n_vertical, 3), indexed by the two
        in-plane cell indices in the order of the module docstring.
    """
    if axis not in AXES:
        raise CavisError(f"unknown slice axis {axis!r} (known: x, y, z)")
    if variable not in VARIABLES:
        raise CavisError(f"unknown variable {variable!r} (known: {', '.join(VARIABLES)})")
    _check_index(np.shape(state["hum"]), axis, index)
    take = lambda a: np.take(np.asarray(a, dtype=bool), index, axis=AXES[axis])  # noqa: E731
    if variable == "combined":
        codes = palette.combined_codes({n: take(state[n]) for n in palette.STATES})
        return palette.code_colors()[codes]
    return palette.bit_colors(take(state[variable]), variable)


def slice_mesh(state, axis, index, variable="combined", *, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """One slice as a flat ImageData in world coordinates, colored per cell.

    Returns
    -------
    pyvista.ImageData
        One point thick along ``axis`` (at the slice's lattice points), one
        cell per lattice cell of the slice, cell data ``rgb`` (uint8).
    """
    import pyvista as pv

    colors = slice_colors(state, axis, index, variable)
    a = AXES[axis]
    shape = np.shape(state["hum"])
    dims = [n + 1 for n in shape]
    dims[a] = 1
    corner = np.asarray(origin, dtype=np.float64) - spacing / 2
    corner[a] = origin[a] + spacing * index
    mesh = pv.ImageData(dimensions=dims, spacing=(spacing,) * 3, origin=tuple(corner))
    mesh.cell_data["rgb"] = colors.reshape(-1, 3, order="F")
    return mesh


def legend_entries(variable):
    """Legend rows ``[label, (r, g, b) in 0..1]`` for a slice of ``variable``."""
    names = palette.STATES if variable == "combined" else (variable,)
    rows = [[palette.LABELS[n], tuple(c / 255 for c in palette.COLOURS[n])] for n in names]
    rows.append(["none", tuple(c / 255 for c in palette.NONE)])
    return rows


def add_title(plotter, text):
    """Write ``text`` at the top left of the current panel (fixed size, black)."""
    return plotter.add_text(text, position=(MARGIN / 2, 1 - TITLE_STRIP * 0.8), viewport=True,
                            font_size=_font_size(plotter, 11), color="black", name=f"title-{id(plotter.renderer)}")


def _font_size(plotter, size_at_400):
    """A font size that scales with the panel's width (``size_at_400`` at 400 pixels)."""
    width_px, _ = panel_pixels(plotter)
    return max(5, min(size_at_400, round(size_at_400 * width_px / 400)))


def add_legend(plotter, entries):
    """Draw color swatches with labels in the legend strip of the current panel.

    VTK's legend box colors each label in its entry's color (unreadable for
    light colors) and places itself loosely; this one keeps to the strip.

    Parameters
    ----------
    plotter : pyvista.Plotter
    entries : list of (str, tuple of float)
        Labels and colors (0..1), top to bottom.
    """
    import pyvista as pv
    from vtkmodules.vtkRenderingCore import vtkActor2D, vtkCoordinate, vtkPolyDataMapper2D

    width_px, height_px = panel_pixels(plotter)
    x0 = 1 - LEGEND_STRIP + MARGIN / 2
    row = min((1 - TITLE_STRIP - 2 * MARGIN) / len(entries), 22 / height_px)
    side_y = 0.7 * row
    side_x = side_y * height_px / width_px  # square on screen
    top = 0.5 + row * len(entries) / 2
    for r, (label, color) in enumerate(entries):
        y = top - (r + 1) * row + (row - side_y) / 2
        corners = [(x0, y, 0), (x0 + side_x, y, 0), (x0 + side_x, y + side_y, 0), (x0, y + side_y, 0)]
        swatch = pv.PolyData(corners, faces=[4, 0, 1, 2, 3])
        border = pv.PolyData(corners, lines=[5, 0, 1, 2, 3, 0])
        for poly, rgb in ((swatch, color), (border, (0.2, 0.2, 0.2))):
            coordinate = vtkCoordinate()
            coordinate.SetCoordinateSystemToNormalizedViewport()
            mapper = vtkPolyDataMapper2D()
            mapper.SetInputData(poly)
            mapper.SetTransformCoordinate(coordinate)
            actor = vtkActor2D()
            actor.SetMapper(mapper)
            actor.GetProperty().SetColor(*rgb)
            plotter.add_actor(actor, reset_camera=False)
        plotter.add_text(label, position=(x0 + 1.6 * side_x, y), viewport=True, font_size=_font_size(plotter, 9),
                         color="black")


def frame_slice(plotter, bounds, axis, *, legend=True):
    """Point the current panel's camera squarely at a slice and fit it.

    The slice's rectangle is centerd in the panel area left free by the title
    strip, the legend strip (if any) and the margins, as large as fits.

    Parameters
    ----------
    plotter : pyvista.Plotter
    bounds : sequence of float
        (xmin, xmax, ymin, ymax, zmin, zmax) of the slice.
    axis : {"x", "y", "z"}
    legend : bool
        Whether the right strip is reserved for a legend.
    """
    (h_axis, v_axis), forward, up = _VIEW[axis]
    bounds = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    center = bounds.mean(axis=1)
    extent = bounds[:, 1] - bounds[:, 0]
    width_px, height_px = panel_pixels(plotter)
    left, right = MARGIN, 1 - MARGIN - (LEGEND_STRIP if legend else 0.0)
    bottom, top = MARGIN, 1 - TITLE_STRIP
    free_w, free_h = (right - left) * width_px, (top - bottom) * height_px
    scale = min(free_w / extent[h_axis], free_h / extent[v_axis])  # pixels per world unit
    forward, up = np.asarray(forward), np.asarray(up)
    right_vec = np.cross(forward, up)
    # world point that must sit at the panel's center so the slice is centerd in the free area
    dx = ((left + right) / 2 - 0.5) * width_px / scale
    dy = ((bottom + top) / 2 - 0.5) * height_px / scale
    focal = center - dx * right_vec - dy * up
    camera = plotter.camera
    camera.parallel_projection = True
    camera.focal_point = tuple(focal)
    camera.position = tuple(focal - forward * (extent.max() + 10.0))
    camera.up = tuple(up)
    camera.parallel_scale = height_px / (2 * scale)
    plotter.renderer.ResetCameraClippingRange()


def add_slice(plotter, state, axis, index, variable="combined", *, spacing=1.0, origin=(0.0, 0.0, 0.0),
              legend=True, title=None):
    """Draw one slice into the current panel of ``plotter``.

    Parameters
    ----------
    plotter : pyvista.Plotter
        Select the panel first (``plotter.subplot(row, col)``).
    state, axis, index, variable
        As in :func:`slice_colors`.
    spacing, origin
        The lattice's geometry.
    legend : bool
        Draw a legend of the colors in the right strip.
    title : str, optional
        Defaults to the variable, the slice and the in-plane axes.

    Returns
    -------
    pyvista.ImageData
        The drawn mesh; change its ``rgb`` cell data in place to animate.
    """
    mesh = slice_mesh(state, axis, index, variable, spacing=spacing, origin=origin)
    plotter.add_mesh(mesh, scalars="rgb", rgb=True, lighting=False, show_scalar_bar=False)
    if legend:
        add_legend(plotter, legend_entries(variable))
    (h_axis, v_axis), _, _ = _VIEW[axis]
    add_title(plotter, title or f"{variable}  {axis}={index}   ({'xyz'[h_axis]} right, {'xyz'[v_axis]} up)")
    frame_slice(plotter, mesh.bounds, axis, legend=legend)
    return mesh


def cloud_voxels(state, variable="cld", *, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """The cells where ``variable`` is set, as voxels (a threshold of the lattice).

    Returns
    -------
    pyvista.UnstructuredGrid
        One hexahedron per set cell, with the lattice's cell data.
    """
    from .convert import lattice_grid

    if variable not in palette.STATES:
        raise CavisError(f"unknown variable {variable!r} (known: {', '.join(palette.STATES)})")
    grid = lattice_grid(state, spacing=spacing, origin=origin)
    return grid.threshold(0.5, scalars=variable, preference="cell")


def add_threshold(plotter, state, variable="cld", *, spacing=1.0, origin=(0.0, 0.0, 0.0), title=None):
    """Draw the voxels of ``variable`` with the lattice outline into the current panel.

    Returns
    -------
    pyvista.UnstructuredGrid
        The voxels drawn.
    """
    from .convert import lattice_grid

    voxels = cloud_voxels(state, variable, spacing=spacing, origin=origin)
    outline = lattice_grid(state, spacing=spacing, origin=origin).outline()
    plotter.add_mesh(outline, color="black", line_width=1)
    if voxels.n_cells:
        # edges separate a few voxels; for many they would darken the whole cloud
        plotter.add_mesh(voxels, color=np.array(palette.COLOURS[variable]) / 255,
                         show_edges=voxels.n_cells <= 1000, edge_color=(0.2, 0.2, 0.2), line_width=0.5)
    add_title(plotter, title or f"{variable} voxels ({voxels.n_cells} cells)")
    view_oblique(plotter, outline.bounds)
    return voxels


def view_oblique(plotter, bounds):
    """An oblique perspective view of ``bounds`` from the -y side, above (z up)."""
    b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    center = b.mean(axis=1)
    size = np.linalg.norm(b[:, 1] - b[:, 0])
    camera = plotter.camera
    camera.parallel_projection = False
    camera.focal_point = tuple(center)
    camera.position = tuple(center + size * np.array([0.35, -0.9, 0.6]))
    camera.up = (0.0, 0.0, 1.0)
    plotter.reset_camera(bounds=tuple(b.ravel()))
    camera.zoom(1.2)  # reset_camera fits the bounding sphere, which leaves a wide margin
