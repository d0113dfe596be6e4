"""Composite views of one state: slice panels, cld voxels and density isosurfaces.

:func:`build_view` lays the panels out on one plotter, :func:`view` renders
it offscreen (and writes a PNG). This is what ``cavis view`` calls.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import CavisError
from . import palette
from ._plotter import new_plotter, screenshot
from .surfaces import METHODS, add_isosurfaces, isosurface
from .slices import add_slice, add_threshold, parse_slice

LAYOUTS = ("combined", "variables")


def _panels(slices, layout, threshold, iso):
    if layout not in LAYOUTS:
        raise CavisError(f"unknown layout {layout!r} (known: {', '.join(LAYOUTS)})")
    panels = []
    for spec in slices:
        axis, index = parse_slice(spec) if isinstance(spec, str) else spec
        variables = ("combined",) if layout == "combined" else palette.STATES
        panels.extend(("slice", axis, index, v) for v in variables)
    if threshold:
        panels.append(("threshold",))
    if len(iso):
        panels.append(("iso",))
    if not panels:
        raise CavisError("nothing to show: give at least one slice, the threshold view or an isosurface level")
    return panels


def build_view(state, *, slices=(), layout="combined", threshold=False, iso=(), metaballs=None,
               radius=2.0, spacing=1.0, origin=(0.0, 0.0, 0.0), iso_method="flying_edges",
               samples_per_cell=2, legend=True, panel_size=(400, 300), columns=None, off_screen=True):
    """Lay out the requested panels of one state on a new plotter.

    Parameters
    ----------
    state : mapping
        Boolean arrays ``hum, act, cld, ext`` shaped (nx, ny, nz).
    slices : sequence of str or (str, int)
        Slices such as ``"z=5"`` or ``("z", 5)``.
    layout : {"combined", "variables"}
        One panel per slice with all four states combined, or four panels
        per slice, one per variable.
    threshold : bool
        Add a panel with the ``cld`` voxels.
    iso : sequence of float
        Density levels for an isosurface panel (empty: none).
    metaballs : cavis.MetaballSet, optional
        The density to contour; by default built from ``state["cld"]``
        with ``radius``, ``spacing`` and ``origin``.
    radius : float
        Effective metaball radius D in world units.
    spacing, origin
        The lattice's geometry.
    iso_method : {"flying_edges", "marching_cubes"}
    samples_per_cell : int
        Density samples per lattice cell along each axis.
    legend : bool
        Legends on the slice panels.
    panel_size : tuple of int
        (width, height) of each panel in pixels.
    columns : int, optional
        Panels per row (default: 4 for the variables layout, else up to 3).
    off_screen : bool

    Returns
    -------
    pyvista.Plotter
    """
    if iso_method not in METHODS:
        raise CavisError(f"unknown isosurface method {iso_method!r} (known: {', '.join(METHODS)})")
    iso = np.atleast_1d(np.asarray(iso, dtype=np.float64))
    panels = _panels(slices, layout, threshold, iso)
    if columns is None:
        columns = 4 if layout == "variables" else min(3, len(panels))
    if columns < 1:
        raise CavisError(f"columns must be >= 1, got {columns}")
    columns = min(columns, len(panels))
    shape = (math.ceil(len(panels) / columns), columns)
    plotter = new_plotter(shape, panel_size, off_screen=off_screen)
    geometry = dict(spacing=spacing, origin=origin)
    for n, panel in enumerate(panels):
        plotter.subplot(*divmod(n, columns))
        if panel[0] == "slice":
            _, axis, index, variable = panel
            add_slice(plotter, state, axis, index, variable, legend=legend, **geometry)
        elif panel[0] == "threshold":
            add_threshold(plotter, state, **geometry)
        else:
            surface = isosurface(_density(state, metaballs, radius, geometry, samples_per_cell), iso,
                                 method=iso_method)
            # the lattice's cells, as outlined in the voxel panel
            lo = np.asarray(origin, dtype=np.float64) - spacing / 2
            hi = lo + spacing * np.asarray(np.shape(state["cld"]), dtype=np.float64)
            add_isosurfaces(plotter, surface, np.ravel(np.column_stack([lo, hi])))
    return plotter


def _density(state, metaballs, radius, geometry, samples_per_cell):
    from ..metaball import MetaballSet
    from .convert import density_image

    if metaballs is None:
        metaballs = MetaballSet.from_lattice(np.asarray(state["cld"], bool), radius, **geometry)
    return density_image(metaballs, samples_per_cell)


def view(state, *, out=None, **options):
    """Render the panels of :func:`build_view` offscreen; optionally write a PNG.

    Parameters
    ----------
    state : mapping
        As in :func:`build_view`.
    out : str or os.PathLike, optional
        PNG to write (atomically).
    **options
        Keywords of :func:`build_view` (``off_screen`` excepted).

    Returns
    -------
    numpy.ndarray
        The picture, uint8 RGB, rows top-down.

    Examples
    --------
    >>> view(state, slices=["z=5"], iso=[0.3], out="view.png")  # doctest: +SKIP
    """
    plotter = build_view(state, off_screen=True, **options)
    try:
        return screenshot(plotter, out)
    finally:
        plotter.close()
