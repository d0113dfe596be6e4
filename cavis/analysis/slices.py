"""Orthogonal slices of the lattice in categorical state colors, and voxels of cld.

A slice is asked for by a world position (``z=12.5``: the nearest lattice plane) or a lattice
index (``z[3]``), see :func:`parse_slice` and docs/analysis.md, 'Views'. It is drawn as flat,
unlit cells in the colors of :mod:`cavis.analysis.palette`, seen along the axis with a parallel
projection: a ``z`` slice from above (x to the right, y up), a ``y`` slice from the -y side
(x right, z up), an ``x`` slice from the +x side (y right, z up). ``variable`` is one bit of
``hum, act, cld, ext``, ``"combined"`` (:func:`~cavis.analysis.palette.combined_codes`) or
``"age"``. States are shaped (nz, ny, nx), ``shape`` arguments (nx, ny, nz).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import CavisError
from . import palette
from ._plotter import check_exaggeration, compose_title, drawn_bounds, font_color, panel_pixels, text_extent
from .annotate import LEGEND_STRIP, MARGIN, TITLE_STRIP, add_color_bar, add_legend, add_title
from .axes import GAP_PX, PLANE_AXES, TICK_PX, add_box_axes, add_plane_axes, plane_axes_layout
from .framing import frame_slice, view_oblique
from .sources import one_step, opened

#: axis name -> its world axis: its place in (x, y, z) points, origins and (nx, ny, nz) lattice shapes
AXES = {"x": 0, "y": 1, "z": 2}
#: axis name -> its axis in a state's (nz, ny, nx) arrays
ARRAY_AXES = {"x": 2, "y": 1, "z": 0}
#: what a slice can show: the combined state, or one bit or the age
VARIABLES = ("combined", *palette.STATES)
#: what a slice can show: :data:`~cavis.analysis.slices.VARIABLES` and the cloud age
SLICE_VARIABLES = (*VARIABLES, "age")
#: most rows of an age legend (ages sampled evenly from 0 to T_ext beyond it)
AGE_ROWS = 8


@dataclasses.dataclass(frozen=True)
class SliceSpec:
    """A slice as asked for: the plane of lattice ``index`` along ``axis``, or the one nearest world ``position``.

    Exactly one of ``index`` and ``position`` is set. Written ``z[3]`` (an
    index, counted from the first plane of the data drawn) and ``z=12.5``
    (a world position), as :func:`parse_slice` reads them.
    """

    axis: str
    index: int | None = None
    position: float | None = None

    def __str__(self):
        return f"{self.axis}[{self.index}]" if self.position is None else f"{self.axis}={self.position:g}"


def parse_slice(text):
    """Read a slice's spelling: ``"z=12.5"`` (a world position) or ``"z[3]"`` (a lattice index).

    ``text`` may also be a :class:`SliceSpec` or a pair ``(axis, index)``; neither spelling, an
    axis other than x, y, z, or a non-integer index raises CavisError.
    """
    if isinstance(text, SliceSpec):
        return text
    if isinstance(text, tuple):
        axis, index = text
        check_axis(axis)
        return SliceSpec(axis, index=int(index))
    spelled = str(text).strip()
    axis, sep, rest = spelled.partition("=")
    axis = axis.strip().lower()
    if sep:
        try:
            position = float(rest)
        except ValueError:
            position = None
        if axis in AXES and position is not None and np.isfinite(position):
            return SliceSpec(axis, position=position)
    else:
        axis, sep, rest = spelled.partition("[")
        axis = axis.strip().lower()
        if sep and rest.endswith("]") and axis in AXES:
            try:
                return SliceSpec(axis, index=int(rest[:-1]))
            except ValueError:
                pass
    raise CavisError(f"slice must look like z=12.5 (a world position: the nearest lattice plane) or z[3] "
                     f"(a lattice index), axis x, y or z; got {text!r}")


def check_axis(axis):
    """Refuse, in one line, a slice axis other than x, y, z."""
    if axis not in AXES:
        raise CavisError(f"unknown slice axis {axis!r} (known: x, y, z)")


def nearest_plane(shape, axis, position, *, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """The lattice index of the plane nearest world ``position`` along ``axis`` of a lattice of ``shape`` (nx, ny, nz).

    Positions within a lattice cell belong to its plane (a position halfway
    between two planes takes the upper one); one outside the lattice's cells
    along ``axis`` raises CavisError.
    """
    a = AXES[axis]
    n = shape[a]
    first = float(origin[a])
    last = first + spacing * (n - 1)
    lo, hi = first - spacing / 2, last + spacing / 2
    if not lo <= position <= hi:
        raise CavisError(f"slice {axis}={position:g} is outside the lattice: its {axis} runs from {lo:g} to "
                         f"{hi:g} (planes {axis} = {first:g} to {last:g})")
    return int(min(n - 1, np.floor((position - first) / spacing + 0.5)))


def check_index(shape, axis, index):
    """Refuse, in one line, a slice axis other than x, y, z or an index outside a lattice of ``shape`` (nx, ny, nz)."""
    check_axis(axis)
    n = shape[AXES[axis]]
    if not 0 <= index < n:
        raise CavisError(f"slice {axis}[{index}] is outside the lattice (0 <= index < {n} along {axis})")


def lattice_shape(array):
    """The lattice's (nx, ny, nz) of a state's array shaped (nz, ny, nx)."""
    nz, ny, nx = np.shape(array)
    return nx, ny, nz


def check_variable(variable):
    """Refuse, in one line, a variable a slice cannot show (:data:`SLICE_VARIABLES`); return it."""
    if variable not in SLICE_VARIABLES:
        raise CavisError(f"unknown variable {variable!r} (known: {', '.join(SLICE_VARIABLES)})")
    return variable


def slice_colors(state, axis, index, variable="combined", *, t_ext=None):
    """Colors of the cells of one slice.

    Parameters
    ----------
    state : mapping
        Boolean arrays ``hum, act, cld, ext`` shaped (nz, ny, nx), and an
        integer array ``age`` for ``variable="age"``.
    axis : {"x", "y", "z"}
    index : int
        Cell index along ``axis``.
    variable : str
        ``"combined"``, one of ``hum, act, cld, ext``, or ``"age"``
        (:func:`~cavis.analysis.palette.age_colors`).
    t_ext : int, optional
        The cloud lifetime, top of the age colors (default: the state's
        largest age); ``variable="age"`` only.

    Returns
    -------
    numpy.ndarray
        uint8 array shaped (n_vertical, n_horizontal, 3), indexed by the
        two in-plane cell indices, the vertical one first, in the directions
        of the module docstring: a ``z`` slice is (ny, nx, 3), a ``y`` slice
        (nz, nx, 3), an ``x`` slice (nz, ny, 3).
    """
    check_variable(variable)
    check_index(lattice_shape(state["hum"]), axis, index)
    take = lambda a: np.take(np.asarray(a, dtype=bool), index, axis=ARRAY_AXES[axis])  # noqa: E731
    if variable == "age":
        if "age" not in state:
            raise CavisError("this state holds no age: a slice of the age needs a state with one")
        age = np.asarray(state["age"])
        top = int(age.max(initial=0)) if t_ext is None else int(t_ext)
        return palette.age_colors(np.take(age, index, axis=ARRAY_AXES[axis]), take(state["cld"]), top)
    if variable == "combined":
        codes = palette.combined_codes({n: take(state[n]) for n in palette.STATES})
        return palette.code_colors()[codes]
    return palette.bit_colors(take(state[variable]), variable)


def slice_mesh(state, axis, index, variable="combined", *, spacing=1.0, origin=(0.0, 0.0, 0.0), t_ext=None):
    """One slice as a flat ImageData in world coordinates, colored per cell (:func:`~cavis.analysis.slice_colors`).

    Parameters
    ----------
    state, axis, index, variable, t_ext
        As :func:`~cavis.analysis.slice_colors` takes them.
    spacing, origin
        As :func:`~cavis.analysis.cloud_voxels` takes them.

    Returns
    -------
    pyvista.ImageData
        One point thick along ``axis`` (at the slice's lattice points), one
        cell per lattice cell of the slice, cell data ``rgb`` (uint8).
    """
    import pyvista as pv

    colors = slice_colors(state, axis, index, variable, t_ext=t_ext)
    a = AXES[axis]
    dims = [n + 1 for n in lattice_shape(state["hum"])]
    dims[a] = 1
    corner = np.asarray(origin, dtype=np.float64) - spacing / 2
    corner[a] = origin[a] + spacing * index
    mesh = pv.ImageData(dimensions=dims, spacing=(spacing,) * 3, origin=tuple(corner))
    # VTK's cell order runs x fastest: the C order of the (vertical, horizontal) colors
    mesh.cell_data["rgb"] = colors.reshape(-1, 3)
    return mesh


def lattice_bounds(shape, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """World bounds (xmin, xmax, ymin, ymax, zmin, zmax) of a lattice's cells.

    ``shape`` is the lattice's (nx, ny, nz). Lattice point (i, j, k) at ``origin + spacing * (i, j, k)`` is the center
    of its cell, so the bounds reach half a cell beyond the outermost points.
    """
    lo = np.asarray(origin, dtype=np.float64) - spacing / 2
    hi = lo + spacing * np.asarray(shape[:3], dtype=np.float64)
    return tuple(float(v) for v in np.ravel(np.column_stack([lo, hi])))


def legend_entries(variable, t_ext=None):
    """Legend rows ``[label, (r, g, b) in 0..1]`` for a slice of ``variable`` (``t_ext``: of ``"age"``)."""
    if variable == "age":
        table = palette.age_table(t_ext or 0)
        ages = np.unique(np.round(np.linspace(0, len(table) - 1, min(len(table), AGE_ROWS))).astype(int))
        return [[f"age {a}", tuple(c / 255 for c in table[a])] for a in ages[::-1]] + \
            [["no cloud", tuple(c / 255 for c in palette.NONE)]]
    names = palette.STATES if variable == "combined" else (variable,)
    rows = [[n, tuple(c / 255 for c in palette.COLORS[n])] for n in names]
    rows.append(["none", tuple(c / 255 for c in palette.NONE)])
    return rows

def _t_ext(ds):
    """The cloud lifetime T_ext of a run (its ``t_ext`` attribute)."""
    return int(ds.attrs["t_ext"])


def add_slice(plotter, source, axis, index=None, variable="combined", *, position=None, exaggeration=1.0,
              legend=True, title=None, axes=True, step=None, t_ext=None):
    """Draw one slice into the current panel of ``plotter``.

    Parameters
    ----------
    plotter : pyvista.Plotter
        Select the panel first (``plotter.subplot(row, col)``). What the
        panel already shows stays; its camera is pointed at the slice.
    source : xarray.Dataset, str or os.PathLike
        A run or any selection of one (its coordinates place it in the world:
        ``run.isel(step=2, z=slice(2, None))`` is drawn where those lattice points are), or a
        run file's path.
    axis : {"x", "y", "z"}
    index : int, optional
        The plane's lattice index along ``axis``, counted from the first
        plane of ``source`` (of a selection: its own first plane).
    variable : str
        As in :func:`~cavis.analysis.slice_colors`.
    position : float, optional
        Or a world coordinate along ``axis``: the plane nearest it is drawn
        (:func:`~cavis.analysis.slices.nearest_plane`) and the title says which. Give ``index`` or
        ``position``, not both; a position outside the lattice raises CavisError.
    exaggeration : float
        Vertical exaggeration of a side slice (axis ``x`` or ``y``): the
        panel's renderer scales z by it (``plotter.renderer.set_scale``, so
        every actor of the panel is stretched alike), the axes still label
        true world z. Setting it for a z slice, or a non-finite or
        non-positive value, raises CavisError.
    legend : bool
        Draw a legend of the colors in the right strip; of the age, a color
        bar from 0 to T_ext with a swatch of the cells without cloud.
    title : str, optional
        Defaults to the slice, ``"z = 12.5 (nearest plane z = 12.5, index
        4)"`` for a position and ``"z index 4 (plane z = 12.5)"`` for an index, after
        the variable unless it is ``"combined"``.
    axes : bool
        Draw the two in-plane world axes (see :func:`~cavis.analysis.axes.add_plane_axes`).
    step : int, optional
        The saved step to draw (default the last); it and its model time
        are appended to the title as ``"step 120, t = 30.0 s"``.
    t_ext : int, optional
        Top of the age colors (``variable="age"``); default the run's T_ext.

    Returns
    -------
    pyvista.Actor
        The slice's actor, as :meth:`pyvista.Plotter.add_mesh` returns it;
        its mesh (``actor.mapper.dataset``) is the :class:`pyvista.ImageData`
        of :func:`~cavis.analysis.slices.slice_mesh` in true world coordinates (change its ``rgb``
        cell data in place to recolor).
    """
    with opened(source) as ds:
        picked = one_step(ds, step=step)
        t_ext = _t_ext(ds) if t_ext is None else int(t_ext)
    g = picked.geometry
    return _draw_slice(plotter, picked.state, axis, index, variable, spacing=g.spacing, origin=g.origin,
                       position=position, exaggeration=exaggeration, legend=legend, title=title, axes=axes,
                       step=picked.step, time=picked.time, t_ext=t_ext)


def _draw_slice(plotter, state, axis, index, variable, *, spacing, origin, position=None, exaggeration=1.0,
                legend=True, title=None, axes=True, step=None, time=None, t_ext=None):
    """:func:`add_slice` of a state read from a run (arrays shaped (nz, ny, nx)) and its lattice's place."""
    exaggeration = check_exaggeration(exaggeration)
    check_axis(axis)
    check_variable(variable)
    if (index is None) == (position is None):
        raise CavisError(f"give the slice's index or its world position, one of them "
                         f"(got index={index!r}, position={position!r})")
    shape = lattice_shape(state["hum"])
    if position is not None:
        index = nearest_plane(shape, axis, float(position), spacing=spacing, origin=origin)
    check_index(shape, axis, index)
    if axis == "z" and exaggeration != 1.0:
        raise CavisError(f"vertical exaggeration stretches z, which a z slice does not show: "
                         f"give it for x or y slices only (got {exaggeration:g})")
    if variable == "age" and t_ext is None and "age" in state:
        t_ext = int(np.max(state["age"], initial=0))
    mesh = slice_mesh(state, axis, index, variable, spacing=spacing, origin=origin, t_ext=t_ext)
    if axis != "z":
        plotter.renderer.set_scale(zscale=exaggeration, reset_camera=False, render=False)
    actor = plotter.add_mesh(mesh, scalars="rgb", rgb=True, lighting=False, show_scalar_bar=False,
                             reset_camera=False)
    # the legend's strip: LEGEND_STRIP of a panel up to 400 pixels wide, the same pixels beyond
    strip = LEGEND_STRIP * min(1.0, 400.0 / panel_pixels(plotter)[0]) if legend else 0.0
    if legend and variable == "age":
        add_color_bar(plotter, palette.age_table(t_ext), 0, t_ext, "age (steps)", strip,
                      below=[("no cloud", tuple(c / 255 for c in palette.NONE))])
    elif legend:
        add_legend(plotter, legend_entries(variable), strip)
    h_axis, v_axis = PLANE_AXES[axis]
    plane = float(np.asarray(origin, dtype=np.float64)[AXES[axis]] + spacing * index)
    if position is None:
        base = f"{axis} index {index} (plane {axis} = {plane:g})"  # the font draws [ ] as ( )
    else:
        base = f"{axis} = {float(position):g} (nearest plane {axis} = {plane:g}, index {index})"
    if variable != "combined":  # the combined state's legend names its four variables
        base = f"{variable}  {base}"
    if not axes:
        base += f"   ({'xyz'[h_axis]} right, {'xyz'[v_axis]} up)"
    if axis != "z" and exaggeration != 1.0:
        base += f"  (z \u00d7{exaggeration:g})"
    add_title(plotter, compose_title(title or base, step, time))
    lattice = lattice_bounds(shape, spacing, origin)
    layout = plane_axes_layout(plotter, lattice, axis, strip) if axes else None
    pixels = frame_slice(plotter, drawn_bounds(plotter, mesh.bounds), axis, legend=strip,
                         margins=layout["margins"] if axes else (0.0, 0.0))
    if axes:
        add_plane_axes(plotter, lattice, axis, plane, layout=layout, pixels_per_unit=pixels)
    return actor


#: fewest pixels of a side slice's height in a panel sized by :func:`slice_panel_size` (room for 4 ticks)
MIN_SLICE_PX = 64
#: most a side slice's panel widens beyond the panel width asked for, to keep :data:`MIN_SLICE_PX`
MAX_WIDENING = 3.0


def slice_panel_size(shape, axis, panel_size=(400, 300), *, exaggeration=1.0, legend=True, axes=True):
    """The (width, height) in pixels of a panel that a side slice of a lattice of ``shape`` (nx, ny, nz) fills.

    The slice, with its vertical ``exaggeration``, spans the panel's free width (inside the
    title, and the legend strip and axes where ``legend`` and ``axes`` say; a legend needs the
    height of 5 rows) and the panel is as tall as that makes it, plus the strips. A slice under
    :data:`MIN_SLICE_PX` tall widens its panel instead (up to :data:`MAX_WIDENING` times the
    width asked for). No panel grows taller than ``panel_size`` (width, height), and a ``z``
    slice keeps it (docs/analysis.md, 'Views').
    """
    check_axis(axis)
    width, height = (int(v) for v in panel_size)
    if axis == "z":
        return width, height
    h_axis, v_axis = PLANE_AXES[axis]
    ratio = shape[v_axis] * float(exaggeration) / shape[h_axis]  # slice height / width
    fs = max(7, min(12, round(12 * width / 400)))
    _, line_h = text_extent(None, "0.5", fs)
    _, title_h = text_extent(None, "Ag", 2 * max(5, min(11, round(11 * width / 400))))
    bottom = TICK_PX + 3 * GAP_PX + 2 * line_h + GAP_PX if axes else 0
    left = TICK_PX + 4 * GAP_PX + 5 * fs if axes else 0  # a label of about 4 digits and the axis name
    strip_px = LEGEND_STRIP * min(width, 400) if legend else 0.0
    free_w = (1 - 2 * MARGIN) * width - strip_px - left
    if free_w * ratio < MIN_SLICE_PX:
        free_w = min(MIN_SLICE_PX / ratio, (1 - 2 * MARGIN) * MAX_WIDENING * width - strip_px - left)
        width = int(np.ceil((free_w + strip_px + left) / (1 - 2 * MARGIN)))
    title_px = max(title_h / 0.8 + 2, TITLE_STRIP * height)
    need = (free_w * ratio + bottom + title_px) / (1 - 2 * MARGIN)
    legend_need = (5 * 22 + title_px) / (1 - 2 * MARGIN) if legend else 0.0
    return width, int(min(height, np.ceil(max(need, legend_need))))


def cloud_voxels(state, variable="cld", *, spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """The cells where ``variable`` is set, as voxels (a threshold of the lattice).

    Parameters
    ----------
    state : mapping
        Arrays shaped (nz, ny, nx), as :func:`~cavis.analysis.lattice_grid` takes them.
    variable : str
        One of ``hum, act, cld, ext``.
    spacing : float
        Cell spacing in world units.
    origin : sequence of float
        World (x, y, z) of lattice point (0, 0, 0).

    Returns
    -------
    pyvista.UnstructuredGrid
        One hexahedron per set cell, with the lattice's cell data.
    """
    from .convert import lattice_grid  # pyvista/VTK: convert imports pyvista, which this module imports only when drawing

    if variable not in palette.STATES:
        raise CavisError(f"unknown variable {variable!r} (known: {', '.join(palette.STATES)})")
    grid = lattice_grid(state, spacing=spacing, origin=origin)
    return grid.threshold(0.5, scalars=variable, preference="cell")


def add_voxels(plotter, source, variable="cld", *, title=None, axes=True, step=None):
    """Draw the voxels of ``variable`` with the lattice outline into the current panel.

    Parameters
    ----------
    plotter : pyvista.Plotter
        Select the panel first; what it already shows stays, its camera is
        pointed obliquely at the lattice.
    source : xarray.Dataset, str or os.PathLike
        A run or any selection of one (placed by its coordinates), or a run
        file's path, as :func:`add_slice` takes it.
    variable : str
        One of ``hum, act, cld, ext``.
    title : str, optional
        Defaults to the variable and the number of cells.
    axes : bool
        World-unit axes over the lattice's bounds (:func:`~cavis.analysis.axes.add_box_axes`).
    step : int, optional
        The saved step to draw (default the last); it and its time are
        appended to the title (``"step 120, t = 30.0 s"``).

    Returns
    -------
    pyvista.Actor or None
        The voxels' actor (its mesh, ``actor.mapper.dataset``, is the
        :class:`pyvista.UnstructuredGrid` of :func:`cloud_voxels`); None when
        no cell has the variable set (then only the outline is drawn).
    """
    picked = one_step(source, step=step)
    g = picked.geometry
    return _draw_voxels(plotter, picked.state, variable, spacing=g.spacing, origin=g.origin, title=title, axes=axes,
                        step=picked.step, time=picked.time)


def _draw_voxels(plotter, state, variable="cld", *, spacing, origin, title=None, axes=True, step=None, time=None):
    """:func:`add_voxels` of a state read from a run (arrays shaped (nz, ny, nx)) and its lattice's place."""
    from .convert import lattice_grid  # pyvista/VTK: convert imports pyvista, which this module imports only when drawing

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
    bounds = lattice_bounds(lattice_shape(state[variable]), spacing, origin)
    view_oblique(plotter, bounds, axes=axes)
    if axes:
        add_box_axes(plotter, bounds)
    return actor
