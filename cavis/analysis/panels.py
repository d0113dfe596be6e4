"""Composite views of one state: slice panels, cld voxels and density isosurfaces.

:func:`~cavis.analysis.build_view` lays the panels out on a plotter (a new one, or one you
give, as PyVista's own functions take ``plotter=``) and returns it;
:func:`~cavis.analysis.view` renders it offscreen and returns the picture (and writes a PNG
when given ``out``). This is what ``cavis view`` calls.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from . import palette
from ._plotter import check_exaggeration, panel_grid, panel_locations, screenshot
from .sources import lattice_metaballs, one_step, opened
from .slices import _draw_slice, _draw_voxels, _t_ext, lattice_bounds, parse_slice, slice_panel_size
from .surfaces import METHODS, add_isosurface

LAYOUTS = ("combined", "variables")


def _panels(slices, layout, threshold, iso):
    if layout not in LAYOUTS:
        raise CavisError(f"unknown layout {layout!r} (known: {', '.join(LAYOUTS)})")
    panels = []
    for spec in slices:
        spec = parse_slice(spec)
        variables = ("combined",) if layout == "combined" else palette.STATES
        panels.extend(("slice", spec, v) for v in variables)
    if threshold:
        panels.append(("voxels",))
    if len(iso):
        panels.append(("iso",))
    if not panels:
        raise CavisError("nothing to show: give at least one slice, the threshold view or an isosurface level")
    return panels


def build_view(source, *, plotter=None, slices=(), layout="combined", threshold=False, iso=(), metaballs=None,
               iso_method="flying_edges", samples_per_cell=2, legend=True, axes=True, exaggeration=1.0, step=None,
               panel_size=(400, 300), columns=None, off_screen=True):
    """Lay out the requested panels of one state on a plotter.

    Parameters
    ----------
    source : xarray.Dataset, str or os.PathLike
        A run or any selection of one (``step`` picks the saved step, default the last;
        ``run.sel(step=N)`` is one step), or a run file's path, opened and closed here.
    plotter : pyvista.Plotter, optional
        Draw into this plotter's subplots, in index order (row by row; with
        ``columns``, ``columns`` per row), adding to what they show. It
        must have a subplot per panel (CavisError otherwise); its window
        size and theme are kept (``panel_size`` and ``off_screen`` then do
        nothing). By default a new offscreen plotter sized by
        ``panel_size``.
    slices : sequence of str, SliceSpec or (str, int)
        Slices: ``"z=12.5"`` (the lattice plane nearest world z 12.5, the
        title says which), ``"z[3]"`` or ``("z", 3)`` (lattice index 3), see
        :func:`~cavis.analysis.slices.parse_slice`.
    layout : {"combined", "variables"}
        One panel per slice with all four states combined, or four panels
        per slice, one per variable.
    threshold : bool
        Add a panel with the ``cld`` voxels (:func:`~cavis.analysis.add_voxels`).
    iso : sequence of float
        Density levels for an isosurface panel (empty: none).
    metaballs : cavis.MetaballSet, optional
        The density to contour; by default built from the state's ``cld``
        with the run's metaball radius, where its coordinates put it.
    iso_method : {"flying_edges", "marching_cubes"}
    samples_per_cell : int
        Density samples per lattice cell along each axis.
    legend : bool
        Legends on the slice and isosurface panels.
    axes : bool
        World-unit axes over the lattice's bounds on every panel.
    exaggeration : float
        Vertical exaggeration of the side (x and y) slices; z slices and the
        3-d panels are drawn true.
    step : int, optional
        The saved step to show (default the last). Added to every panel's
        title with its time, as ``"step 120, t = 30.0 s"``.
    panel_size : tuple of int
        (width, height) of each panel in pixels (new plotters only). A side
        slice's panel takes the slice's aspect ratio instead
        (:func:`~cavis.analysis.slices.slice_panel_size`: shorter, or wider
        for a very flat slice), so the slice fills it; then the panels are
        laid out row by row, each in its own size, top-aligned (one subplot
        per panel, ``plotter.shape`` is (1, number of panels)).
    columns : int, optional
        Panels per row (default: 4 for the variables layout, else up to 3;
        with a given plotter, its own layout).
    off_screen : bool
        For a new plotter: ``False`` opens a window (needs a display).

    Returns
    -------
    pyvista.Plotter
        ``plotter`` itself when given, else the new one (close it when done).
    """
    if iso_method not in METHODS:
        raise CavisError(f"unknown isosurface method {iso_method!r} (known: {', '.join(METHODS)})")
    exaggeration = check_exaggeration(exaggeration)
    with opened(source) as ds:
        picked = one_step(ds, step=step)
        t_ext = _t_ext(ds)
    state, g = picked.state, picked.geometry
    iso = np.atleast_1d(np.asarray(iso, dtype=np.float64))
    panels = _panels(slices, layout, threshold, iso)
    if columns is not None and columns < 1:
        raise CavisError(f"columns must be >= 1, got {columns}")
    if plotter is None:
        if columns is None:
            columns = 4 if layout == "variables" else min(3, len(panels))
        columns = min(columns, len(panels))
        # a side slice's panel takes the slice's aspect (slice_panel_size keeps panel_size for a z slice)
        sizes = [slice_panel_size(g.shape, panel[1].axis, panel_size, exaggeration=exaggeration, legend=legend,
                                  axes=axes) if panel[0] == "slice" else tuple(int(v) for v in panel_size)
                 for panel in panels]
        target, locations = panel_grid(sizes, columns, off_screen=off_screen)
    else:
        target = plotter
        locations = panel_locations(plotter, len(panels), columns)
    geometry = dict(spacing=g.spacing, origin=g.origin)
    labels = dict(step=picked.step, time=picked.time)
    try:
        for panel, location in zip(panels, locations):
            target.subplot(*location)
            if panel[0] == "slice":
                _, spec, variable = panel
                _draw_slice(target, state, spec.axis, spec.index, variable, position=spec.position, legend=legend,
                            axes=axes, exaggeration=exaggeration if spec.axis != "z" else 1.0, t_ext=t_ext,
                            **geometry, **labels)
            elif panel[0] == "voxels":
                _draw_voxels(target, state, axes=axes, **geometry, **labels)
            else:
                density = metaballs if metaballs is not None else lattice_metaballs(state["cld"], g)
                add_isosurface(target, density, iso, method=iso_method, legend=legend, axes=axes,
                               samples_per_cell=samples_per_cell, **labels,
                               # the lattice's cells, as outlined in the voxel panel
                               bounds=lattice_bounds(g.shape, g.spacing, g.origin))
    except BaseException:
        if plotter is None:
            target.close()
        raise
    return target


def view(source, *, plotter=None, out=None, **options):
    """Render the panels of :func:`~cavis.analysis.build_view`; optionally write a PNG.

    Parameters
    ----------
    source : xarray.Dataset, str or os.PathLike
        As in :func:`~cavis.analysis.build_view` (a run, a selection of one, or a run file's path).
    plotter : pyvista.Plotter, optional
        Draw into it (as :func:`~cavis.analysis.build_view` does) and leave it open; by
        default a new offscreen plotter, closed before returning.
    out : str or os.PathLike, optional
        PNG to write (atomically); by default nothing is written.
    **options
        Keywords of :func:`~cavis.analysis.build_view` (``off_screen`` excepted).

    Returns
    -------
    numpy.ndarray
        The picture of the whole plotter window, uint8 RGB, rows top-down
        (a picture rather than the plotter: pass ``plotter=`` to keep one).

    Examples
    --------
    >>> view(cavis.simulate(scene, 40), slices=["z=5"], iso=[0.3], out="view.png")  # doctest: +SKIP
    >>> with cavis.open_run("run.nc") as run:                   # doctest: +SKIP
    ...     view(run, step=40, slices=["y=8"], exaggeration=2, out="side.png")
    """
    if "off_screen" in options:
        raise CavisError("view draws offscreen; use build_view(..., off_screen=False) for a window")
    target = build_view(source, plotter=plotter, off_screen=True, **options)
    try:
        return screenshot(target, out)
    finally:
        if plotter is None:
            target.close()
