"""A sequence of states (e.g. from ``cavis simulate --save-every``) over time.

:func:`~cavis.analysis.montage` draws one panel per saved state into one picture (paged:
docs/analysis.md, 'Views'); :func:`~cavis.analysis.animate` draws the same panel frame after
frame into a GIF or MP4. A panel is a slice, the voxels of one variable or isosurfaces of the
metaball density of each state's ``cld``, titled with its step and model time. The saved
states are read one at a time.
"""

from __future__ import annotations

import math

from ..atomic import atomic_path, atomic_set
from ..errors import CavisError
from ..video import write_mp4
from ._plotter import check_exaggeration, check_picture, new_plotter, panel_locations, screenshot
from .slices import _draw_slice, _draw_voxels, _t_ext, lattice_bounds, slice_panel_size
from .sources import lattice_metaballs, opened, run_series
from .surfaces import METHODS, _levels, add_isosurface

ANIMATION_SUFFIXES = (".gif", ".mp4")
KINDS = ("slice", "voxels", "isosurface")


def _series(ds, kind, *, axis, index, position, variable, levels, exaggeration, legend, axes, method,
            samples_per_cell):
    """The run's geometry, steps, times and states, and a function drawing one kind of panel (its options checked)."""
    geometry, steps, times, states = run_series(ds)
    times = [None] * len(states) if times is None else times
    index = 0 if index is None and position is None else index  # (a slice's; the other kinds have none)
    t_ext = _t_ext(ds)
    series = geometry, steps, times, states
    if kind not in KINDS:
        raise CavisError(f"unknown panel kind {kind!r} (known: {', '.join(KINDS)})")
    exaggeration = check_exaggeration(exaggeration)
    place = dict(spacing=geometry.spacing, origin=geometry.origin)
    if kind == "slice":
        variable = "combined" if variable is None else variable

        def draw(plotter, state, **labels):
            return _draw_slice(plotter, state, axis, index if position is None else None, variable,
                               position=position, exaggeration=exaggeration, legend=legend, axes=axes, t_ext=t_ext,
                               **place, **labels)

        return (*series, draw)
    if exaggeration != 1.0:
        raise CavisError(f"exaggeration applies to slice series (x or y), not to {kind} panels")
    if kind == "voxels":
        variable = "cld" if variable is None else variable

        def draw(plotter, state, **labels):
            return _draw_voxels(plotter, state, variable, axes=axes, **place, **labels)

        return (*series, draw)
    if levels is None:
        raise CavisError("an isosurface series needs levels, e.g. levels=[0.3]")
    levels = _levels(levels)
    if method not in METHODS:
        raise CavisError(f"unknown isosurface method {method!r} (known: {', '.join(METHODS)})")
    if variable not in (None, "cld"):
        raise CavisError(f"isosurfaces are of the density of cld, not of {variable!r}")

    def draw(plotter, state, **labels):
        return add_isosurface(plotter, lattice_metaballs(state["cld"], geometry), levels, method=method,
                              legend=legend, axes=axes, samples_per_cell=samples_per_cell,
                              bounds=lattice_bounds(geometry.shape, **place), **labels)

    return (*series, draw)


#: panels on one page of a montage, by default
PER_PAGE = 12


def page_paths(out, n_pages):
    """The files of a montage of ``n_pages`` pages: ``out`` itself for one, else ``m-001.png``, ``m-002.png``, ..."""
    from pathlib import Path

    out = Path(out)
    if n_pages == 1:
        return [out]
    digits = max(3, len(str(n_pages)))
    return [out.with_name(f"{out.stem}-{k:0{digits}d}{out.suffix}") for k in range(1, n_pages + 1)]


def montage(source, *, kind="slice", axis="z", index=None, position=None, variable=None, levels=None, columns=None,
            per_page=PER_PAGE, panel_size=(320, 240), exaggeration=1.0, legend=True, axes=True,
            method="flying_edges", samples_per_cell=2, plotter=None, out=None):
    """One panel per saved state, titled with its step and time, on pages of at most ``per_page`` panels.

    Parameters
    ----------
    source : xarray.Dataset, str or os.PathLike
        A run or a selection of one (``run.sel(step=slice(a, b))``), or a run file's path:
        its saved steps, times and geometry.
    kind : {"slice", "voxels", "isosurface"}
        What each panel shows.
    axis, index : str, int
        The slice (``kind="slice"``), as in :func:`~cavis.analysis.add_slice`
        (default index 0).
    position : float, optional
        Or the slice's world position along ``axis`` (the nearest plane).
    variable : str, optional
        The slice's variable (default ``"combined"``) or the voxels' (default ``"cld"``).
    levels : float or sequence of float
        Density levels (``kind="isosurface"``, required there; the density
        has the run's metaball radius).
    columns : int, optional
        Panels per row (default 4; with ``plotter``, its own layout).
    per_page : int or None
        Most panels on one page (default :data:`~cavis.analysis.series.PER_PAGE`); None puts every
        panel on one page. A montage of more panels is paged: ``out``
        ``m.png`` becomes ``m-001.png``, ``m-002.png``, ... (see
        :func:`~cavis.analysis.series.page_paths`), written together; a montage that fits one page
        is ``out`` itself.
    panel_size : tuple of int
        (width, height) of each panel (a new plotter only); a side slice's
        panel takes the slice's aspect instead
        (:func:`~cavis.analysis.slices.slice_panel_size`).
    exaggeration : float
        Vertical exaggeration of side slices (``kind="slice"``, axis x or y).
    legend, axes : bool
        Legends (slices, isosurfaces) and world-unit axes on the panels.
    method : {"flying_edges", "marching_cubes"}
        Isosurface method.
    samples_per_cell : int
        Density samples per lattice cell and axis.
    plotter : pyvista.Plotter, optional
        Draw the panels into its subplots (one per state, as
        :func:`~cavis.analysis.build_view` does) and leave it open;
        by default a new offscreen plotter, closed before returning.
    out : str or os.PathLike, optional
        The picture to write: ``.png``, ``.pdf`` or ``.svg`` (all pages
        atomically together).

    Returns
    -------
    list of numpy.ndarray
        The pictures of the pages, uint8 RGB (one page with ``plotter``).
    """
    with opened(source) as ds:
        g, steps, times, states, draw = _series(ds, kind, axis=axis, index=index, position=position,
                                                variable=variable, levels=levels, exaggeration=exaggeration,
                                                legend=legend, axes=axes, method=method,
                                                samples_per_cell=samples_per_cell)
        if columns is not None and columns < 1:
            raise CavisError(f"columns must be >= 1, got {columns}")
        if per_page is not None and per_page < 1:
            raise CavisError(f"per_page must be >= 1 (None: one page), got {per_page}")
        if out is not None:
            check_picture(out)
        if plotter is not None:
            locations = panel_locations(plotter, len(states), columns)
            for location, step, time, state in zip(locations, steps, times, states):
                plotter.subplot(*location)
                draw(plotter, state, step=step, time=time)
            return [screenshot(plotter, out)]
        if kind == "slice":
            panel_size = slice_panel_size(g.shape, axis, panel_size, exaggeration=exaggeration, legend=legend,
                                          axes=axes)
        per_page = len(states) if per_page is None else per_page
        starts = range(0, len(states), per_page)
        paths = page_paths(out, len(starts)) if out is not None else [None] * len(starts)
        pages = []
        with atomic_set():  # every page, or none of them
            for start, path in zip(starts, paths):
                n = min(per_page, len(states) - start)
                cols = min(4 if columns is None else columns, n)
                target = new_plotter((math.ceil(n / cols), cols), panel_size)
                try:
                    for k in range(n):  # a run's states are read one at a time
                        target.subplot(*divmod(k, cols))
                        draw(target, states[start + k], step=steps[start + k], time=times[start + k])
                    pages.append(screenshot(target, path))
                finally:
                    target.close()
        return pages


def animate(source, out, *, kind="slice", axis="z", index=None, position=None, variable=None, levels=None, fps=4,
            panel_size=(400, 300), exaggeration=1.0, legend=True, axes=True, method="flying_edges",
            samples_per_cell=2, plotter=None):
    """Write an animation of one panel through the series, one frame per state.

    The camera is set for the first state and kept for every frame, so the
    frames differ only where the states do (and in the titles, which carry
    the step and time).

    Parameters
    ----------
    source, kind, axis, index, position, variable, levels
        As in :func:`~cavis.analysis.montage`: a run or a selection of one
        (``animate(run, "a.gif")``), or a run file's path.
    exaggeration, legend, axes, method, samples_per_cell
        As in :func:`~cavis.analysis.montage`.
    out : str or os.PathLike
        ``.gif`` or ``.mp4`` (written atomically).
    fps : float
        Frames per second.
    panel_size : tuple of int
        (width, height) of a new plotter's one panel (rounded up to even
        sizes, which the H.264 encoder needs).
    plotter : pyvista.Plotter, optional
        Draw into its active subplot; each frame is its whole window. What
        the plotter showed stays (only the panel's own actors are replaced
        from frame to frame), and it is left open.

    Returns
    -------
    int
        Number of frames written.
    """
    suffix = str(out)[-4:].lower()
    if suffix not in ANIMATION_SUFFIXES:
        raise CavisError(f"animation must be .gif or .mp4, got {str(out)!r}")
    if not fps > 0:
        raise CavisError(f"fps must be > 0, got {fps!r}")
    import imageio.v2 as imageio

    with opened(source) as ds:
        _, steps, times, states, draw = _series(ds, kind, axis=axis, index=index, position=position,
                                                variable=variable, levels=levels, exaggeration=exaggeration,
                                                legend=legend, axes=axes, method=method,
                                                samples_per_cell=samples_per_cell)
        if plotter is None:
            # even sizes: the H.264 encoder works on 2 x 2 chroma blocks
            width, height = (2 * math.ceil(v / 2) for v in panel_size)
            target = new_plotter((1, 1), (width, height))
        else:
            target = plotter
        try:
            frames = _frames(target, draw, steps, times, states)
        finally:
            if plotter is None:
                target.close()
        with atomic_path(out) as tmp:
            if suffix == ".gif":
                imageio.mimwrite(tmp, frames, format="GIF", duration=1000 / fps, loop=0)
            else:  # ffmpeg's failure (a full disk) raised, its words kept off the terminal
                write_mp4(tmp, frames, fps, quality=5)
        return len(frames)


def _frames(plotter, draw, steps, times, states):
    """Draw each state into the active panel in turn (camera of the first kept); return the pictures."""
    from vtkmodules.vtkRenderingCore import vtkCamera

    renderer = plotter.renderer
    camera = None
    added = []
    frames = []
    for step, time, state in zip(steps, times, states):
        for name in added:  # the previous frame's actors; the user's stay
            renderer.remove_actor(name, reset_camera=False, render=False)
        before = set(renderer.actors)
        draw(plotter, state, step=step, time=time)
        added = [name for name in renderer.actors if name not in before]
        if camera is None:
            camera = vtkCamera()
            camera.DeepCopy(renderer.GetActiveCamera())
        else:
            renderer.GetActiveCamera().DeepCopy(camera)
            renderer.ResetCameraClippingRange()
        frames.append(screenshot(plotter))
    return frames
