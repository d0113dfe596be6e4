"""Orthogonal slices of the lattice in categorical state colors, and voxels of cld.

A slice at ``axis = index`` is drawn as flat, unlit cells in the colors of
:mod:`cavis.analysis.palette`, seen along the axis with a parallel
projection: a ``z`` slice is seen from above (x to the right, y up), a ``y``
slice from the -y side (x right, z up), an ``x`` slice from the +x side
(y right, z up). ``variable`` is one of ``hum, act, cld, ext`` (that bit
alone) or ``"combined"`` (all four, :func:`~cavis.analysis.palette.combined_codes`).

A panel has a title and, optionally, a legend (:mod:`cavis.analysis.annotate`)
and world-unit axes (:mod:`cavis.analysis.axes`).

A side slice (``x`` or ``y``) can be drawn with vertical exaggeration: the
panel's renderer scales z by that factor (as :meth:`pyvista.Plotter.set_scale`
does, for every actor in the panel), while the axis labels keep showing true
world z.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from . import palette
from ._plotter import check_exaggeration, compose_title, drawn_bounds, font_color
from .annotate import add_legend, add_title
from .axes import PLANE_AXES, add_box_axes, add_plane_axes, plane_axes_layout
from .framing import frame_slice, view_oblique
from .sources import drawn_state

#: axis name -> array axis
AXES = {"x": 0, "y": 1, "z": 2}
#: what a slice can show: the combined state, or one bit or the age
VARIABLES = ("combined", *palette.STATES)
#: what a slice can show: :data:`~cavis.analysis.slices.VARIABLES` and the cloud age
SLICE_VARIABLES = (*VARIABLES, "age")
#: most rows of an age legend (ages sampled evenly from 0 to T_ext beyond it)
AGE_ROWS = 8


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


def check_index(shape, axis, index):
    """Refuse, in one line, a slice axis other than x, y, z or an index outside a lattice of ``shape``."""
    if axis not in AXES:
        raise CavisError(f"unknown slice axis {axis!r} (known: x, y, z)")
    n = shape[AXES[axis]]
    if not 0 <= index < n:
        raise CavisError(f"slice {axis}={index} is outside the lattice (0 <= {axis} < {n})")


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
        Boolean arrays ``hum, act, cld, ext`` shaped (nx, ny, nz), and an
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
        uint8 array shaped (n_horizontal, n_vertical, 3), indexed by the two
        in-plane cell indices in the order of the module docstring.
    """
    check_variable(variable)
    check_index(np.shape(state["hum"]), axis, index)
    take = lambda a: np.take(np.asarray(a, dtype=bool), index, axis=AXES[axis])  # noqa: E731
    if variable == "age":
        if "age" not in state:
            raise CavisError("this state holds no age: a slice of the age needs a state with one")
        age = np.asarray(state["age"])
        top = int(age.max(initial=0)) if t_ext is None else int(t_ext)
        return palette.age_colors(np.take(age, index, axis=AXES[axis]), take(state["cld"]), top)
    if variable == "combined":
        codes = palette.combined_codes({n: take(state[n]) for n in palette.STATES})
        return palette.code_colors()[codes]
    return palette.bit_colors(take(state[variable]), variable)


def slice_mesh(state, axis, index, variable="combined", *, spacing=1.0, origin=(0.0, 0.0, 0.0), t_ext=None):
    """One slice as a flat ImageData in world coordinates, colored per cell (:func:`~cavis.analysis.slice_colors`).

    Returns
    -------
    pyvista.ImageData
        One point thick along ``axis`` (at the slice's lattice points), one
        cell per lattice cell of the slice, cell data ``rgb`` (uint8).
    """
    import pyvista as pv

    colors = slice_colors(state, axis, index, variable, t_ext=t_ext)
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


def legend_entries(variable, t_ext=None):
    """Legend rows ``[label, (r, g, b) in 0..1]`` for a slice of ``variable`` (``t_ext``: of ``"age"``)."""
    if variable == "age":
        table = palette.age_table(t_ext or 0)
        ages = np.unique(np.round(np.linspace(0, len(table) - 1, min(len(table), AGE_ROWS))).astype(int))
        return [[f"age {a}", tuple(c / 255 for c in table[a])] for a in ages[::-1]] + \
            [["no cloud", tuple(c / 255 for c in palette.NONE)]]
    names = palette.STATES if variable == "combined" else (variable,)
    rows = [[palette.LABELS[n], tuple(c / 255 for c in palette.COLORS[n])] for n in names]
    rows.append(["none", tuple(c / 255 for c in palette.NONE)])
    return rows

def add_slice(plotter, source, axis, index, variable="combined", *, spacing=None, origin=None,
              exaggeration=1.0, legend=True, title=None, axes=True, step=None, time=None):
    """Draw one slice into the current panel of ``plotter``.

    Parameters
    ----------
    plotter : pyvista.Plotter
        Select the panel first (``plotter.subplot(row, col)``). What the
        panel already shows stays; its camera is pointed at the slice.
    source : xarray.Dataset, cavis.CloudAutomaton or mapping
        A run or any selection of one (its coordinates place it in the
        world: ``run.isel(step=2, z=slice(2, None))`` is drawn where those
        lattice points are), an automaton, or a state as in
        :func:`~cavis.analysis.slice_colors` (see
        :func:`~cavis.analysis.sources.drawn_state`).
    axis, index, variable
        As in :func:`~cavis.analysis.slice_colors`; ``index`` counts the
        planes of ``source`` (of a selection: from its first plane).
    spacing, origin
        The geometry of a state: point (i, j, k) at ``origin + spacing * (i, j, k)``
        (default 1 and 0); refused with a run or an automaton.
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
        Draw the two in-plane world axes (see :func:`~cavis.analysis.axes.add_plane_axes`).
    step, time : optional
        Step number and model time (seconds), appended to the title as
        ``"step 120, t = 30.0 s"``. Of a run, ``step`` picks the saved step
        (default the last) and both default to the run's.

    Returns
    -------
    pyvista.Actor
        The slice's actor, as :meth:`pyvista.Plotter.add_mesh` returns it;
        its mesh (``actor.mapper.dataset``) is the :class:`pyvista.ImageData`
        of :func:`~cavis.analysis.slices.slice_mesh` in true world coordinates (change its ``rgb``
        cell data in place to recolor).
    """
    exaggeration = check_exaggeration(exaggeration)
    if axis not in AXES:
        raise CavisError(f"unknown slice axis {axis!r} (known: x, y, z)")
    state, spacing, origin, step, time = drawn_state(source, spacing=spacing, origin=origin, step=step, time=time)
    check_index(np.shape(state["hum"]), axis, index)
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
    h_axis, v_axis = PLANE_AXES[axis]
    world = origin[AXES[axis]] + spacing * index
    base = f"{variable}  {axis}={index} ({axis} = {world:g})"
    if not axes:
        base += f"   ({'xyz'[h_axis]} right, {'xyz'[v_axis]} up)"
    if axis != "z" and exaggeration != 1.0:
        base += f"  (z \u00d7{exaggeration:g})"
    add_title(plotter, compose_title(title or base, step, time))
    lattice = lattice_bounds(np.shape(state["hum"]), spacing, origin)
    layout = plane_axes_layout(plotter, lattice, axis, legend) if axes else None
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


def add_voxels(plotter, source, variable="cld", *, spacing=None, origin=None, title=None, axes=True,
               step=None, time=None):
    """Draw the voxels of ``variable`` with the lattice outline into the current panel.

    Parameters
    ----------
    plotter : pyvista.Plotter
        Select the panel first; what it already shows stays, its camera is
        pointed obliquely at the lattice.
    source : xarray.Dataset, cavis.CloudAutomaton or mapping
        A run or any selection of one (placed by its coordinates), an
        automaton, or a state: boolean arrays ``hum, act, cld, ext`` shaped
        (nx, ny, nz) (see :func:`~cavis.analysis.sources.drawn_state`).
    variable : str
        One of ``hum, act, cld, ext``.
    spacing, origin
        The geometry of a state (default 1 and 0); refused with a run or an automaton.
    title : str, optional
        Defaults to the variable and the number of cells.
    axes : bool
        World-unit axes over the lattice's bounds (:func:`~cavis.analysis.axes.add_box_axes`).
    step, time : optional
        Appended to the title (``"step 120, t = 30.0 s"``). Of a run,
        ``step`` picks the saved step (default the last).

    Returns
    -------
    pyvista.Actor or None
        The voxels' actor (its mesh, ``actor.mapper.dataset``, is the
        :class:`pyvista.UnstructuredGrid` of :func:`cloud_voxels`); None when
        no cell has the variable set (then only the outline is drawn).
    """
    from .convert import lattice_grid
    state, spacing, origin, step, time = drawn_state(source, spacing=spacing, origin=origin, step=step, time=time)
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
