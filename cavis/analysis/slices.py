"""Orthogonal slices of the lattice in categorical state colors, and voxels of cld.

A slice at ``axis = index`` is drawn as flat, unlit cells in the colors of
:mod:`cavis.analysis.palette`, seen along the axis with a parallel
projection: a ``z`` slice is seen from above (x to the right, y up), a ``y``
slice from the -y side (x right, z up), an ``x`` slice from the +x side
(y right, z up). ``variable`` is one of ``hum, act, cld, ext`` (that bit
alone) or ``"combined"`` (all four, :func:`~cavis.analysis.palette.combined_codes`).

Each panel leaves a strip at the top for its title and, with a legend, a
strip on the right for the legend, and with axes (the default) margins at the
left and bottom for them, so none of these covers a cell.

Axes are in world units, over the lattice's bounds (cell faces, half a cell
beyond the outermost lattice points): a slice's two in-plane axes
(:func:`add_plane_axes`) and the three axes of the oblique voxel and
isosurface views (:func:`add_box_axes`) have ticks at round world values and
upright labels of a fixed pixel size, anchored in world coordinates so they
follow the camera. (PyVista's own bounds axes, :meth:`pyvista.Plotter.show_bounds`,
draw their labels along the axes at a size set by the world extent: rotated,
and overlapping at the corners in small panels. Call it yourself, with
``axes=False``, if you prefer them.)

A side slice (``x`` or ``y``) can be drawn with vertical exaggeration: the
panel's renderer scales z by that factor (as :meth:`pyvista.Plotter.set_scale`
does, for every actor in the panel), while the axis labels keep showing true
world z.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from . import palette
from ._plotter import (
    check_exaggeration,
    compose_title,
    fit_camera,
    font_color,
    panel_pixels,
    text_extent,
)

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

#: pixels of the slice axes: tick length, gap between the slice and its axes and between texts
TICK_PX = 4
GAP_PX = 3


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


def lattice_bounds(shape, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """World bounds (xmin, xmax, ymin, ymax, zmin, zmax) of a lattice's cells.

    Lattice point (i, j, k) at ``origin + spacing * (i, j, k)`` is the center
    of its cell, so the bounds reach half a cell beyond the outermost points.
    """
    lo = np.asarray(origin, dtype=np.float64) - spacing / 2
    hi = lo + spacing * np.asarray(shape[:3], dtype=np.float64)
    return tuple(float(v) for v in np.ravel(np.column_stack([lo, hi])))


def legend_entries(variable):
    """Legend rows ``[label, (r, g, b) in 0..1]`` for a slice of ``variable``."""
    names = palette.STATES if variable == "combined" else (variable,)
    rows = [[palette.LABELS[n], tuple(c / 255 for c in palette.COLORS[n])] for n in names]
    rows.append(["none", tuple(c / 255 for c in palette.NONE)])
    return rows


def add_title(plotter, text):
    """Write ``text`` at the top left of the current panel (the theme's text color).

    The font scales with the panel and shrinks further until the text fits
    the panel's width. The text is named ``cavis-title``, so a second call
    replaces it.
    """
    width_px, _ = panel_pixels(plotter)
    size = _fitting_font(plotter, [text], _font_size(plotter, 11), (1 - MARGIN) * width_px)
    return plotter.add_text(text, position=(MARGIN / 2, 1 - TITLE_STRIP * 0.8), viewport=True,
                            font_size=size, color=font_color(plotter), name="cavis-title")


def _fitting_font(plotter, texts, size, width_px):
    """The largest font size up to ``size`` (PyVista's add_text size: pixels / 2) fitting ``width_px``."""
    while size > 5 and max(text_extent(plotter, t, 2 * size)[0] for t in texts) > width_px:
        size -= 1
    return size


def _font_size(plotter, size_at_400):
    """A font size that scales with the panel's width (``size_at_400`` at 400 pixels)."""
    width_px, _ = panel_pixels(plotter)
    return max(5, min(size_at_400, round(size_at_400 * width_px / 400)))


def _legend_geometry(plotter, n_rows):
    """Row height and swatch sides (fractions of the panel) of a legend of ``n_rows``."""
    width_px, height_px = panel_pixels(plotter)
    row = min((1 - TITLE_STRIP - 2 * MARGIN) / n_rows, 22 / height_px)
    side_y = 0.7 * row
    return row, side_y, side_y * height_px / width_px  # square on screen


def legend_strip(plotter, labels):
    """Fraction of the panel's width a legend of ``labels`` needs on the right.

    :data:`LEGEND_STRIP` unless the labels, at a readable size (the legend's
    font, at least 12 pixels), need more (at most half the panel).
    """
    width_px, _ = panel_pixels(plotter)
    _, _, side_x = _legend_geometry(plotter, len(labels))
    size = max(6, _font_size(plotter, 9))
    text_w = max(text_extent(plotter, t, 2 * size)[0] for t in labels)
    needed = MARGIN / 2 + 1.6 * side_x + (text_w + 2) / width_px + MARGIN / 4
    return float(min(0.5, max(LEGEND_STRIP, needed)))


def add_legend(plotter, entries, strip=LEGEND_STRIP):
    """Draw color swatches with labels in the legend strip of the current panel.

    VTK's legend box colors each label in its entry's color (unreadable for
    light colors) and places itself loosely; this one keeps to the strip.
    The labels are text actors named ``cavis-legend-<row>`` (their text is
    ``actor.GetInput()``).

    Parameters
    ----------
    plotter : pyvista.Plotter
    entries : list of (str, tuple of float)
        Labels and colors (0..1), top to bottom.
    strip : float
        Fraction of the panel's width kept for the legend at its right
        (e.g. from :func:`legend_strip`); the labels' font shrinks to fit it.

    Returns
    -------
    list of vtkTextActor
        The labels, top to bottom.
    """
    import pyvista as pv
    from vtkmodules.vtkRenderingCore import vtkActor2D, vtkCoordinate, vtkPolyDataMapper2D

    width_px, height_px = panel_pixels(plotter)
    x0 = 1 - strip + MARGIN / 2
    row, side_y, side_x = _legend_geometry(plotter, len(entries))
    top = 0.5 + row * len(entries) / 2
    size = _fitting_font(plotter, [label for label, _ in entries], _font_size(plotter, 9),
                         (1 - x0 - 1.6 * side_x - MARGIN / 4) * width_px)
    labels = []
    for r, (label, color) in enumerate(entries):
        y = top - (r + 1) * row + (row - side_y) / 2
        corners = [(x0, y, 0), (x0 + side_x, y, 0), (x0 + side_x, y + side_y, 0), (x0, y + side_y, 0)]
        swatch = pv.PolyData(corners, faces=[4, 0, 1, 2, 3])
        border = pv.PolyData(corners, lines=[5, 0, 1, 2, 3, 0])
        for part, poly, rgb in (("swatch", swatch, color), ("border", border, (0.2, 0.2, 0.2))):
            coordinate = vtkCoordinate()
            coordinate.SetCoordinateSystemToNormalizedViewport()
            mapper = vtkPolyDataMapper2D()
            mapper.SetInputData(poly)
            mapper.SetTransformCoordinate(coordinate)
            actor = vtkActor2D()
            actor.SetMapper(mapper)
            actor.GetProperty().SetColor(*rgb)
            plotter.add_actor(actor, reset_camera=False, name=f"cavis-legend-{part}-{r}", pickable=False)
        labels.append(plotter.add_text(label, position=(x0 + 1.6 * side_x, y), viewport=True,
                                       font_size=size, color=font_color(plotter),
                                       name=f"cavis-legend-{r}"))
    return labels


def drawn_bounds(plotter, bounds):
    """``bounds`` as drawn in the current panel: multiplied by its renderer's scale."""
    scale = np.repeat(np.asarray(plotter.renderer.scale, dtype=np.float64), 2)
    return tuple(float(v) for v in np.asarray(bounds, dtype=np.float64) * scale)


def frame_slice(plotter, bounds, axis, *, legend=True, margins=(0.0, 0.0)):
    """Point the current panel's camera squarely at a slice and fit it.

    The slice's rectangle is centered in the panel area left free by the
    title strip, the legend strip (if any), the margins and the axes
    ``margins``, as large as fits.

    Parameters
    ----------
    plotter : pyvista.Plotter
    bounds : sequence of float
        (xmin, xmax, ymin, ymax, zmin, zmax) of the slice as drawn (see
        :func:`drawn_bounds`).
    axis : {"x", "y", "z"}
    legend : bool or float
        Whether the right strip is reserved for a legend (or its fraction of the width).
    margins : (float, float)
        Further pixels kept free at the left and at the bottom (the axes).

    Returns
    -------
    float
        Pixels per (drawn) world unit.
    """
    (h_axis, v_axis), forward, up = _VIEW[axis]
    bounds = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    center = bounds.mean(axis=1)
    extent = bounds[:, 1] - bounds[:, 0]
    width_px, height_px = panel_pixels(plotter)
    left = MARGIN + margins[0] / width_px
    right = 1 - MARGIN - _strip(legend)
    bottom, top = MARGIN + margins[1] / height_px, 1 - TITLE_STRIP
    free_w, free_h = (right - left) * width_px, (top - bottom) * height_px
    if free_w < 4 or free_h < 4:
        raise CavisError(f"a panel of {width_px:.0f} x {height_px:.0f} pixels leaves no room for the slice "
                         "beside its title, legend and axes: enlarge the panel or drop the legend or axes")
    scale = min(free_w / extent[h_axis], free_h / extent[v_axis])  # pixels per world unit
    forward, up = np.asarray(forward), np.asarray(up)
    right_vec = np.cross(forward, up)
    # world point that must sit at the panel's center so the slice is centered in the free area
    dx = ((left + right) / 2 - 0.5) * width_px / scale
    dy = ((bottom + top) / 2 - 0.5) * height_px / scale
    focal = center - dx * right_vec - dy * up
    camera = plotter.camera
    camera.SetWindowCenter(0.0, 0.0)
    camera.parallel_projection = True
    camera.focal_point = tuple(focal)
    camera.position = tuple(focal - forward * (extent.max() + 10.0))
    camera.up = tuple(up)
    camera.parallel_scale = height_px / (2 * scale)
    plotter.renderer.ResetCameraClippingRange()
    return scale


# --------------------------------------------------------------------------
# axes
# --------------------------------------------------------------------------
def nice_ticks(lo, hi, max_ticks=5):
    """Round values (multiples of 1, 2 or 5 times a power of ten) within [lo, hi].

    Returns
    -------
    values : numpy.ndarray
        At most ``max_ticks`` (and, where the range allows, at least 2 when
        ``max_ticks`` >= 2) tick values.
    decimals : int
        Decimals that print them exactly.
    """
    span = float(hi) - float(lo)
    if not span > 0:
        return np.array([float(lo)]), 3
    chosen = None
    for exponent in range(int(np.floor(np.log10(span))) + 1, int(np.floor(np.log10(span))) - 3, -1):
        for mantissa in (5, 2, 1):
            step = mantissa * 10.0**exponent
            first, last = np.ceil(lo / step - 1e-9), np.floor(hi / step + 1e-9)
            count = int(last - first) + 1
            if count > max_ticks:
                break
            chosen = (first, count, step, exponent)
        else:
            continue
        break
    if chosen is None:
        return np.array([float(lo), float(hi)]), 3
    first, count, step, exponent = chosen
    values = (first + np.arange(count)) * step
    values[np.abs(values) < 1e-12 * step] = 0.0
    return values, max(0, -exponent)


def _tick_labels(values, decimals):
    return [f"{v:.{decimals}f}" for v in values]


def _plane_ticks(plotter, lo, hi, length_px, spacing_of):
    """The most ticks (up to 6, down to 1) on [lo, hi] whose labels fit ``length_px`` pixels.

    ``spacing_of(labels)`` gives the pixels one label needs along the axis.
    """
    for max_ticks in (6, 5, 4, 3, 2, 1):
        values, decimals = nice_ticks(lo, hi, max_ticks)
        labels = _tick_labels(values, decimals)
        if len(values) * spacing_of(labels) <= length_px:
            return values, labels
    return values, labels


def _plane_axes_layout(plotter, lattice, axis, legend):
    """Ticks, labels and margins of the two in-plane axes of a slice panel.

    Returns
    -------
    dict
        ``ticks`` (h and v: values and labels), ``margins`` (left, bottom
        pixels) and ``font_size``.
    """
    (h_axis, v_axis), _, _ = _VIEW[axis]
    b = np.asarray(lattice, dtype=np.float64).reshape(3, 2)
    drawn = np.asarray(drawn_bounds(plotter, lattice)).reshape(3, 2)
    extent = drawn[:, 1] - drawn[:, 0]
    fs = max(7, _font_size(plotter, 12))
    width_px, height_px = panel_pixels(plotter)
    _, line_h = text_extent(plotter, "0.5", fs)
    name_w, name_h = text_extent(plotter, "xyz"[v_axis], fs)
    bottom = TICK_PX + GAP_PX + line_h + GAP_PX + name_h + GAP_PX
    left = 4 * fs  # first guess, refined once the vertical labels are known
    for _ in range(2):
        free_w = (1 - 2 * MARGIN - _strip(legend)) * width_px - left
        free_h = (1 - TITLE_STRIP - 2 * MARGIN) * height_px - bottom
        scale = max(min(free_w / extent[h_axis], free_h / extent[v_axis]), 1e-9)
        v_values, v_labels = _plane_ticks(plotter, *b[v_axis], scale * extent[v_axis], lambda _: 2 * line_h)
        label_w = max(text_extent(plotter, t, fs)[0] for t in v_labels)
        needed = TICK_PX + GAP_PX + label_w + GAP_PX + name_w + GAP_PX
        if needed <= left:
            break
        left = needed
    h_values, h_labels = _plane_ticks(
        plotter, *b[h_axis], scale * extent[h_axis],
        lambda labels: max(text_extent(plotter, t, fs)[0] for t in labels) + fs,
    )
    return {"ticks": {"h": (h_values, h_labels), "v": (v_values, v_labels)}, "margins": (left, bottom),
            "font_size": fs}


def _world_text(plotter, text, point, offset, *, font_size, justify, name):
    """A text actor of fixed pixel size at world ``point`` shifted by ``offset`` pixels."""
    from vtkmodules.vtkRenderingCore import vtkCoordinate, vtkTextActor

    actor = vtkTextActor()
    actor.SetInput(text)
    prop = actor.GetTextProperty()
    prop.SetFontSize(int(font_size))
    prop.SetColor(*font_color(plotter))
    prop.SetFontFamilyToArial()
    horizontal, vertical = justify
    getattr(prop, f"SetJustificationTo{horizontal}")()
    getattr(prop, f"SetVerticalJustificationTo{vertical}")()
    reference = vtkCoordinate()
    reference.SetCoordinateSystemToWorld()
    reference.SetValue(*(float(v) for v in point))
    position = actor.GetPositionCoordinate()
    position.SetCoordinateSystemToDisplay()
    position.SetReferenceCoordinate(reference)
    position.SetValue(float(offset[0]), float(offset[1]))
    plotter.add_actor(actor, reset_camera=False, name=name, pickable=False)
    return actor


def add_plane_axes(plotter, lattice, axis, plane, *, layout, pixels_per_unit):
    """Draw the two in-plane world axes of a slice along its bottom and left edges.

    Parameters
    ----------
    plotter : pyvista.Plotter
    lattice : sequence of float
        The lattice's (true) world bounds; the axes span its in-plane ranges.
    axis : {"x", "y", "z"}
        The slice axis.
    plane : float
        World coordinate of the slice along ``axis``.
    layout : dict
        From :func:`_plane_axes_layout`.
    pixels_per_unit : float
        Pixels per drawn world unit (from :func:`frame_slice`).

    Returns
    -------
    dict
        ``lines`` (the actor of the axis lines and ticks, in true world
        coordinates, scaled like the slice), ``labels`` (``{"x": [(value,
        text actor), ...], ...}``, text actors positioned in drawn
        coordinates) and ``ranges`` (``{"x": (lo, hi), ...}``, true world).
        Actors are named ``cavis-axes-line``, ``cavis-axes-label-<axis>-<i>``
        and ``cavis-axes-title-<axis>``.
    """
    import pyvista as pv

    (h_axis, v_axis), _, _ = _VIEW[axis]
    a = AXES[axis]
    b = np.asarray(lattice, dtype=np.float64).reshape(3, 2)
    scale = np.asarray(plotter.renderer.scale, dtype=np.float64)
    fs = layout["font_size"]
    unit = 1.0 / (pixels_per_unit * scale)  # true world length of one pixel along each axis

    def point(h, v):
        p = np.empty(3)
        p[h_axis], p[v_axis], p[a] = h, v, plane
        return p

    h_base = b[v_axis, 0] - GAP_PX * unit[v_axis]  # the horizontal axis' line, just below the slice
    v_base = b[h_axis, 0] - GAP_PX * unit[h_axis]  # the vertical axis' line, just left of it
    points, lines = [], []

    def segment(p, q):
        points.extend([p, q])
        lines.extend([2, len(points) - 2, len(points) - 1])

    segment(point(b[h_axis, 0], h_base), point(b[h_axis, 1], h_base))
    segment(point(v_base, b[v_axis, 0]), point(v_base, b[v_axis, 1]))
    labels = {"xyz"[h_axis]: [], "xyz"[v_axis]: []}
    h_values, h_texts = layout["ticks"]["h"]
    for i, (value, text) in enumerate(zip(h_values, h_texts)):
        segment(point(value, h_base), point(value, h_base - TICK_PX * unit[v_axis]))
        anchor = point(value, h_base) * scale
        actor = _world_text(plotter, text, anchor, (0, -(TICK_PX + GAP_PX)), font_size=fs,
                            justify=("Centered", "Top"), name=f"cavis-axes-label-{'xyz'[h_axis]}-{i}")
        labels["xyz"[h_axis]].append((float(value), actor))
    v_values, v_texts = layout["ticks"]["v"]
    for i, (value, text) in enumerate(zip(v_values, v_texts)):
        segment(point(v_base, value), point(v_base - TICK_PX * unit[h_axis], value))
        anchor = point(v_base, value) * scale
        actor = _world_text(plotter, text, anchor, (-(TICK_PX + GAP_PX), 0), font_size=fs,
                            justify=("Right", "Centered"), name=f"cavis-axes-label-{'xyz'[v_axis]}-{i}")
        labels["xyz"[v_axis]].append((float(value), actor))
    mesh = pv.PolyData(np.array(points), lines=np.array(lines))
    line_actor = plotter.add_mesh(mesh, color=font_color(plotter), line_width=1, lighting=False,
                                  reset_camera=False, pickable=False, name="cavis-axes-line")
    # axis names: below the horizontal labels, left of the vertical ones
    _, line_h = text_extent(plotter, "0.5", fs)
    label_w = max((text_extent(plotter, t, fs)[0] for t in v_texts), default=0)
    _world_text(plotter, "xyz"[h_axis], point(b[h_axis].mean(), h_base) * scale,
                (0, -(TICK_PX + 2 * GAP_PX + line_h)), font_size=fs, justify=("Centered", "Top"),
                name=f"cavis-axes-title-{'xyz'[h_axis]}")
    _world_text(plotter, "xyz"[v_axis], point(v_base, b[v_axis].mean()) * scale,
                (-(TICK_PX + 2 * GAP_PX + label_w), 0), font_size=fs, justify=("Right", "Centered"),
                name=f"cavis-axes-title-{'xyz'[v_axis]}")
    ranges = {"xyz"[h_axis]: tuple(b[h_axis]), "xyz"[v_axis]: tuple(b[v_axis])}
    return {"lines": line_actor, "labels": labels, "ranges": ranges}


def _box_edges(plotter, bounds):
    """The three box edges the axes of an oblique view run along, and the direction their ticks point.

    Returns
    -------
    dict
        axis name -> (the edge's fixed coordinates as {array axis: value},
        tick direction as a unit vector): x along the bottom edge nearest the
        camera, y along the bottom edge on the camera's side, z up the
        vertical edge at the box's left.
    """
    b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    center = b.mean(axis=1)
    eye = np.asarray(plotter.camera.position, dtype=np.float64) - center
    near = [int(eye[a] > 0) for a in range(3)]  # index of the bound nearer the camera, per axis
    bottom = 1 - near[2]
    down = np.array([0.0, 0.0, -1.0 if bottom == 0 else 1.0])
    x_side = np.zeros(3)
    x_side[0] = -1.0 if near[0] else 1.0
    return {
        "x": ({1: b[1, near[1]], 2: b[2, bottom]}, down),
        "y": ({0: b[0, near[0]], 2: b[2, bottom]}, down),
        "z": ({0: b[0, 1 - near[0]], 1: b[1, near[1]]}, x_side),
    }


def _box_axes_ticks(plotter, bounds, max_ticks=(4, 4, 4)):
    b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    ticks = {}
    for a, name in enumerate("xyz"):
        values, decimals = nice_ticks(*b[a], max_ticks[a])
        ticks[name] = (values, _tick_labels(values, decimals))
    return ticks


def _box_axes_margins(plotter, bounds):
    """Pixels (left, right, bottom) the box axes' labels need beside the fitted box."""
    fs = max(7, _font_size(plotter, 12))
    ticks = _box_axes_ticks(plotter, bounds)
    _, line_h = text_extent(plotter, "0.5", fs)
    z_w = max(text_extent(plotter, t, fs)[0] for t in ticks["z"][1])
    y_w = max(text_extent(plotter, t, fs)[0] for t in ticks["y"][1])
    return (2 * GAP_PX + z_w + text_extent(plotter, "z", fs)[0] + 2 * GAP_PX,
            GAP_PX + y_w + GAP_PX,
            2 * (GAP_PX + line_h) + GAP_PX)


def add_box_axes(plotter, bounds, *, outer=None):
    """World-unit axes along three edges of ``bounds`` in the current (oblique) panel.

    Call it once the camera is set (:func:`view_oblique`): the edges are the
    outer ones as seen from the camera. Tick labels sit at round world values,
    upright and of a fixed pixel size, anchored in world coordinates (they
    follow the camera), each pushed outward from the box on screen.

    ``outer`` (bounds containing ``bounds``, e.g. with surfaces reaching out
    of the lattice) moves the edges out to that box, so the labels do not
    cover what is drawn there; the ticks still span ``bounds``.

    Returns
    -------
    dict
        ``lines`` (the actor of the ticks, true world coordinates),
        ``labels`` (``{"x": [(value, text actor), ...], ...}``), ``ranges``
        (``{"x": (lo, hi), ...}``, the bounds). Actors are named
        ``cavis-axes-line``, ``cavis-axes-label-<axis>-<i>`` and
        ``cavis-axes-title-<axis>``.
    """
    import pyvista as pv

    from ._plotter import project

    b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    o = b if outer is None else np.asarray(outer, dtype=np.float64).reshape(3, 2)
    scale = np.asarray(plotter.renderer.scale, dtype=np.float64)
    fs = max(7, _font_size(plotter, 12))
    _, line_h = text_extent(plotter, "0.5", fs)
    center_px = project(plotter, o.mean(axis=1) * scale)[0]
    tick_len = 0.03 * float(np.max(b[:, 1] - b[:, 0]))
    points, lines, labels = [], [], {}

    def outward(anchor):
        """Unit screen direction from the box's projected center to ``anchor`` (world, drawn)."""
        d = project(plotter, anchor)[0] - center_px
        n = np.linalg.norm(d)
        return d / n if n > 0 else np.array([0.0, -1.0])

    def justify(direction):
        horizontal = "Left" if direction[0] > 0.5 else "Right" if direction[0] < -0.5 else "Centered"
        vertical = "Bottom" if direction[1] > 0.5 else "Top" if direction[1] < -0.5 else "Centered"
        return horizontal, vertical

    for name, (fixed, tick_dir) in _box_edges(plotter, o).items():
        a = "xyz".index(name)
        # as many ticks as fit the edge's length on screen
        ends = []
        for value in b[a]:
            p = np.empty(3)
            p[a] = value
            for k, v in fixed.items():
                p[k] = v
            ends.append(p)
        length_px = float(np.linalg.norm(np.subtract(*project(plotter, np.array(ends) * scale))))
        for max_ticks in (5, 4, 3, 2, 1):
            values, decimals = nice_ticks(*b[a], max_ticks)
            texts = _tick_labels(values, decimals)
            need = max(text_extent(plotter, t, fs)[0] for t in texts) + fs if name == "x" else 2 * line_h
            if len(values) * need <= length_px:
                break
        labels[name] = []
        points.extend(ends)  # the axis line, over the lattice's range (on the outline unless moved out)
        lines.extend([2, len(points) - 2, len(points) - 1])
        for i, (value, text) in enumerate(zip(values, texts)):
            p = ends[0].copy()
            p[a] = value
            q = p + tick_len * tick_dir
            points.extend([p, q])
            lines.extend([2, len(points) - 2, len(points) - 1])
            direction = outward(q * scale)
            actor = _world_text(plotter, text, q * scale, GAP_PX * direction, font_size=fs,
                                justify=justify(direction), name=f"cavis-axes-label-{name}-{i}")
            labels[name].append((float(value), actor))
        middle = (ends[0] + ends[1]) / 2 + tick_len * tick_dir
        direction = outward(middle * scale)
        label_w = max(text_extent(plotter, t, fs)[0] for t in texts)
        offset = GAP_PX + (label_w if abs(direction[0]) > 0.5 else line_h) + 2 * GAP_PX
        _world_text(plotter, name, middle * scale, offset * direction, font_size=fs, justify=justify(direction),
                    name=f"cavis-axes-title-{name}")
    mesh = pv.PolyData(np.array(points), lines=np.array(lines))
    line_actor = plotter.add_mesh(mesh, color=font_color(plotter), line_width=1, lighting=False,
                                  reset_camera=False, pickable=False, name="cavis-axes-line")
    return {"lines": line_actor, "labels": labels, "ranges": {n: tuple(b[a]) for a, n in enumerate("xyz")}}


# --------------------------------------------------------------------------
# panels
# --------------------------------------------------------------------------
def add_slice(plotter, state, axis, index, variable="combined", *, spacing=1.0, origin=(0.0, 0.0, 0.0),
              exaggeration=1.0, legend=True, title=None, axes=True, step=None, time=None):
    """Draw one slice into the current panel of ``plotter``.

    Parameters
    ----------
    plotter : pyvista.Plotter
        Select the panel first (``plotter.subplot(row, col)``). What the
        panel already shows stays; its camera is pointed at the slice.
    state, axis, index, variable
        As in :func:`slice_colors`.
    spacing, origin
        The lattice's geometry: point (i, j, k) at ``origin + spacing * (i, j, k)``.
    exaggeration : float
        Vertical exaggeration of a side slice (axis ``x`` or ``y``): the
        panel's renderer scales z by it (``plotter.renderer.set_scale``, so
        every actor of the panel is stretched alike), the axes still label
        true world z. Setting it for a z slice, or a non-finite or
        non-positive value, raises CavisError.
    legend : bool
        Draw a legend of the colors in the right strip.
    title : str, optional
        Defaults to the variable and the slice.
    axes : bool
        Draw the two in-plane world axes (see :func:`add_plane_axes`).
    step, time : optional
        Step number and model time (seconds), appended to the title as
        ``"step 120, t = 30.0 s"``.

    Returns
    -------
    pyvista.Actor
        The slice's actor, as :meth:`pyvista.Plotter.add_mesh` returns it;
        its mesh (``actor.mapper.dataset``) is the :class:`pyvista.ImageData`
        of :func:`slice_mesh` in true world coordinates (change its ``rgb``
        cell data in place to recolor).
    """
    exaggeration = check_exaggeration(exaggeration)
    if axis not in AXES:
        raise CavisError(f"unknown slice axis {axis!r} (known: x, y, z)")
    if axis == "z" and exaggeration != 1.0:
        raise CavisError(f"vertical exaggeration stretches z, which a z slice does not show: "
                         f"give it for x or y slices only (got {exaggeration:g})")
    mesh = slice_mesh(state, axis, index, variable, spacing=spacing, origin=origin)
    if axis != "z":
        plotter.renderer.set_scale(zscale=exaggeration, reset_camera=False, render=False)
    actor = plotter.add_mesh(mesh, scalars="rgb", rgb=True, lighting=False, show_scalar_bar=False,
                             reset_camera=False)
    if legend:
        add_legend(plotter, legend_entries(variable))
    (h_axis, v_axis), _, _ = _VIEW[axis]
    base = f"{variable}  {axis}={index}"
    if not axes:
        base += f"   ({'xyz'[h_axis]} right, {'xyz'[v_axis]} up)"
    if axis != "z" and exaggeration != 1.0:
        base += f"  (z \u00d7{exaggeration:g})"
    add_title(plotter, compose_title(title or base, step, time))
    lattice = lattice_bounds(np.shape(state["hum"]), spacing, origin)
    layout = _plane_axes_layout(plotter, lattice, axis, legend) if axes else None
    pixels = frame_slice(plotter, drawn_bounds(plotter, mesh.bounds), axis, legend=legend,
                         margins=layout["margins"] if axes else (0.0, 0.0))
    if axes:
        plane = float(np.asarray(origin, dtype=np.float64)[AXES[axis]] + spacing * index)
        add_plane_axes(plotter, lattice, axis, plane, layout=layout, pixels_per_unit=pixels)
    return actor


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


def add_voxels(plotter, state, variable="cld", *, spacing=1.0, origin=(0.0, 0.0, 0.0), title=None, axes=True,
               step=None, time=None):
    """Draw the voxels of ``variable`` with the lattice outline into the current panel.

    Parameters
    ----------
    plotter : pyvista.Plotter
        Select the panel first; what it already shows stays, its camera is
        pointed obliquely at the lattice.
    state : mapping
        Boolean arrays ``hum, act, cld, ext`` shaped (nx, ny, nz).
    variable : str
        One of ``hum, act, cld, ext``.
    spacing, origin
        The lattice's geometry.
    title : str, optional
        Defaults to the variable and the number of cells.
    axes : bool
        World-unit axes over the lattice's bounds (:func:`add_box_axes`).
    step, time : optional
        Appended to the title (``"step 120, t = 30.0 s"``).

    Returns
    -------
    pyvista.Actor or None
        The voxels' actor (its mesh, ``actor.mapper.dataset``, is the
        :class:`pyvista.UnstructuredGrid` of :func:`cloud_voxels`); None when
        no cell has the variable set (then only the outline is drawn).
    """
    from .convert import lattice_grid

    voxels = cloud_voxels(state, variable, spacing=spacing, origin=origin)
    outline = lattice_grid(state, spacing=spacing, origin=origin).outline()
    plotter.add_mesh(outline, color=font_color(plotter), line_width=1, reset_camera=False, name="cavis-outline")
    actor = None
    if voxels.n_cells:
        # edges separate a few voxels; for many they would darken the whole cloud
        actor = plotter.add_mesh(voxels, color=np.array(palette.COLORS[variable]) / 255,
                                 show_edges=voxels.n_cells <= 1000, edge_color=(0.2, 0.2, 0.2), line_width=0.5,
                                 reset_camera=False, label=variable)
    add_title(plotter, compose_title(title or f"{variable} voxels ({voxels.n_cells} cells)", step, time))
    bounds = lattice_bounds(np.shape(state[variable]), spacing, origin)
    view_oblique(plotter, bounds, axes=axes)
    if axes:
        add_box_axes(plotter, bounds)
    return actor


def view_oblique(plotter, bounds, *, legend=False, axes=True, outer=None):
    """An oblique perspective view of ``bounds`` from the -y side, above (z up).

    The box (or ``outer``, a box containing it) is fitted into the part of
    the panel left free by the title strip, the legend strip (``legend``:
    True for :data:`LEGEND_STRIP`, or a fraction of the panel's width) and,
    with ``axes``, margins for the labels of :func:`add_box_axes`.
    """
    b = np.asarray(bounds if outer is None else outer, dtype=np.float64).reshape(3, 2)
    center = b.mean(axis=1)
    size = np.linalg.norm(b[:, 1] - b[:, 0])
    camera = plotter.camera
    camera.SetWindowCenter(0.0, 0.0)
    camera.parallel_projection = False
    camera.view_angle = 30.0
    camera.focal_point = tuple(center)
    direction = np.array([0.35, -0.9, 0.6])
    camera.position = tuple(center + 2.5 * size * direction / np.linalg.norm(direction))
    camera.up = (0.0, 0.0, 1.0)
    width_px, height_px = panel_pixels(plotter)
    left, right, bottom = _box_axes_margins(plotter, bounds) if axes else (0.0, 0.0, 0.0)
    box = (MARGIN + left / width_px, 1 - MARGIN - right / width_px - _strip(legend),
           MARGIN + bottom / height_px, 1 - TITLE_STRIP - MARGIN / 2)
    fit_camera(plotter, drawn_bounds(plotter, b.ravel()), box)


def _strip(legend):
    """Fraction of the panel's width kept for a legend: ``legend`` is a bool or the fraction itself."""
    if isinstance(legend, (bool, np.bool_)):
        return LEGEND_STRIP if legend else 0.0
    return float(legend)
