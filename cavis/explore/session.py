"""The explorer's state and views, without a web server: :class:`Explorer`.

An :class:`Explorer` holds one run and draws, offscreen, what the web
application (:mod:`cavis.explore.app`) shows for the current choices:

- the **lattice view**: three orthogonal slices (at x, y and z indices) in
  the categorical colors of ``cavis view`` (:mod:`cavis.analysis.slices`),
  with its legend, and the metaball density isosurface at one level, in a
  3D view with world-unit axes;
- the **clouds view**: the step's clouds through the billboard actor
  (:func:`cavis.render.add_clouds`, ``render.renderer`` of the run's scene,
  "auto" by default), seen from the scene's camera or through the lattice
  view's camera (:meth:`Explorer.share_camera`);
- the **statistics plot**: cloud cover and cloud count against time (the
  ``cover`` and ``n_clouds`` columns of :func:`cavis.analysis.statistics`),
  a marker at the current step.

Each setter redraws only what it changes: a step change reads that one
state from the run (lazily) and updates every view, a slice move rebuilds
one slice, a level change one surface. The views are PyVista plotters
(``explorer.lattice``, ``explorer.clouds``) whose render windows a browser
view streams; the images are the same with or without a browser.
"""

from __future__ import annotations

import numpy as np

from ..analysis.slices import AXES, check_index, check_variable
from ..analysis.slices import SLICE_VARIABLES as VARIABLES  # what a slice shows, in the application's order
from ..errors import CavisError

__all__ = ["Explorer", "VARIABLES", "LEVEL", "LEVELS"]

#: default density isosurface level (the density is 1 at a lone metaball's center for q = 1)
LEVEL = 0.3
#: the levels the application offers: (lowest, highest, step)
LEVELS = (0.05, 1.0, 0.05)
#: color of the isosurface (0..1)
SURFACE_COLOR = (0.93, 0.93, 0.96)


class Explorer:
    """One run, with the choices of the explorer and the three views they give.

    Parameters
    ----------
    run : xarray.Dataset
        A run (:func:`cavis.open_run`) with at least one saved step.
    size : (int, int)
        Width and height in pixels of the lattice and the clouds views.
    plot_size : (int, int)
        Width and height in pixels of the statistics plot.
    variable : str
        First variable of the slices (one of :data:`VARIABLES`).
    level : float
        First isosurface level.
    shared_camera : bool
        Whether the clouds are seen through the lattice view's camera (else
        the scene's camera, which the clouds view's own interaction moves).

    Attributes
    ----------
    steps, times : list
        The run's saved steps and their times in seconds.
    table : pandas.DataFrame
        Statistics of every saved step (:func:`cavis.analysis.statistics`).
    lattice, clouds : pyvista.Plotter
        The two 3D views (offscreen).
    """

    def __init__(self, run, *, size=(480, 360), plot_size=(480, 220), variable="combined", level=LEVEL,
                 shared_camera=False):
        from ..analysis import statistics
        from ..analysis.sources import run_series
        from ..run import scene_of

        self.geometry, self.steps, times, self._states = run_series(run)
        if times is None:
            times = [float(self.geometry.time(s)) for s in self.steps]
        self.times = times
        self.scene = scene_of(run)
        self.size = tuple(int(v) for v in size)
        self.table = statistics(run)
        self._state = None
        self._index = len(self.steps) - 1
        nx, ny, nz = self.geometry.shape
        self.slices = {"x": nx // 2, "y": ny // 2, "z": nz // 2}
        self.variable = check_variable(variable)
        self.level = _check_level(level)
        self._shared = bool(shared_camera)
        self._load()
        self._lattice_view = _LatticeView(self)
        self._clouds_view = _CloudsView(self)
        self._plot = _StatisticsPlot(self.table, plot_size)
        self._lattice_view.draw_all()
        self.share_camera(self._shared)

    # ------------------------------------------------------------------ state
    @property
    def index(self):
        """Index of the current step in ``steps``."""
        return self._index

    @property
    def step(self):
        """The current step."""
        return self.steps[self._index]

    @property
    def time(self):
        """Model time of the current step, seconds."""
        return self.times[self._index]

    @property
    def state(self):
        """The current state: bool ``hum, act, cld, ext`` and ``age``, shaped (nx, ny, nz)."""
        return self._state

    @property
    def metaballs(self):
        """The current step's metaballs."""
        return self._metaballs

    @property
    def lattice(self):
        """The lattice view's plotter."""
        return self._lattice_view.plotter

    @property
    def clouds(self):
        """The clouds view's plotter."""
        return self._clouds_view.plotter

    def view(self, name):
        """The view ``"lattice"`` or ``"clouds"``: its ``plotter``, ``interactor`` and ``image()``."""
        return {"lattice": self._lattice_view, "clouds": self._clouds_view}[name]

    @property
    def plot_size(self):
        """Width and height of the statistics plot in pixels."""
        return self._plot.size

    @property
    def shared_camera(self):
        """Whether the clouds are seen through the lattice view's camera."""
        return self._shared

    def _load(self):
        from ..metaball import MetaballSet

        g = self.geometry
        self._state = self._states[self._index]
        self._metaballs = MetaballSet.from_lattice(self._state["cld"], g.radius, spacing=g.spacing,
                                                   origin=g.origin)

    # ---------------------------------------------------------------- setters
    def set_index(self, index):
        """Show the ``index``-th saved step (every view changes)."""
        index = int(index)
        if not -len(self.steps) <= index < len(self.steps):
            raise CavisError(f"step index {index} is out of range: the run saved {len(self.steps)} steps")
        index %= len(self.steps)
        if index == self._index:
            return
        self._index = index
        self._load()
        self._lattice_view.draw_all()
        self._clouds_view.draw()

    def set_step(self, step):
        """Show the saved step ``step``."""
        if step not in self.steps:
            raise CavisError(f"step {step} was not saved (saved: {self.steps[0]} to {self.steps[-1]}, "
                             f"{len(self.steps)} steps)")
        self.set_index(self.steps.index(step))

    def set_slice(self, axis, index):
        """Move the slice normal to ``axis`` to cell ``index``."""
        index = int(index)
        check_index(self.geometry.shape, axis, index)
        if index != self.slices[axis]:
            self.slices[axis] = index
            self._lattice_view.draw_slice(axis)

    def set_variable(self, variable):
        """Color the slices by ``variable`` (one of :data:`VARIABLES`)."""
        variable = check_variable(variable)
        if variable != self.variable:
            self.variable = variable
            self._lattice_view.draw_slices()

    def set_level(self, level):
        """Draw the density isosurface at ``level``."""
        level = _check_level(level)
        if level != self.level:
            self.level = level
            self._lattice_view.draw_surface()

    def share_camera(self, shared=True):
        """See the clouds through the lattice view's camera (True) or the scene's camera (False)."""
        self._shared = bool(shared)
        self._clouds_view.use_camera(self.lattice.camera if self._shared else None)

    # ----------------------------------------------------------------- images
    def lattice_image(self):
        """The lattice view as uint8 RGB (height, width, 3)."""
        return self._lattice_view.image()

    def clouds_image(self):
        """The clouds view as uint8 RGB (height, width, 3)."""
        return self._clouds_view.image()

    def plot_png(self):
        """The statistics plot with the marker at the current step, as PNG bytes."""
        return self._plot.png(self.step)

    def close(self):
        """Close both plotters and release the clouds' GL objects."""
        self._clouds_view.close()
        self._lattice_view.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _check_level(level):
    from ..metaball._validate import check_radius  # a finite number > 0, like a radius

    return check_radius(level, "isosurface level")


def _image(plotter):
    """The plotter's window, rendered now, as uint8 RGB (height, width, 3).

    Read back as a browser view reads it (:mod:`cavis.explore.app`): the
    window renders, then its back buffer is copied.
    """
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter

    plotter.renderer.ResetCameraClippingRange()
    window = plotter.render_window
    window.Render()
    grab = vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.ReadFrontBufferOff()
    grab.ShouldRerenderOff()
    grab.SetInputBufferTypeToRGB()
    grab.Update()
    out = grab.GetOutput()
    cols, rows, _ = out.GetDimensions()
    return vtk_to_numpy(out.GetPointData().GetScalars()).reshape(rows, cols, 3)[::-1].copy()


class _LatticeView:
    """Slices, isosurface, legend, title and axes in one 3D plotter.

    Its props are made once and changed in place (a slice's colors and
    position, the surface's mesh), and PyVista's render on every change is
    suppressed: the window renders once, when an image is taken.
    """

    def __init__(self, explorer):
        import pyvista as pv

        from ..analysis._plotter import new_plotter
        from ..analysis.axes import add_box_axes
        from ..analysis.framing import view_oblique
        from ..analysis.slices import lattice_bounds

        self.explorer = e = explorer
        g = e.geometry
        self.plotter = p = new_plotter(panel_size=e.size)
        p.suppress_rendering = True
        self.interactor = _interactor(p)
        self.bounds = lattice_bounds(g.shape, g.spacing, g.origin)
        p.add_mesh(pv.Box(self.bounds).outline(), color="black", line_width=1, name="cavis-outline",
                   reset_camera=False)
        view_oblique(p, self.bounds, legend=True)
        add_box_axes(p, self.bounds)  # world units, on the box's outer edges as first seen
        self._slices = {}
        self._legend = None
        self._density = None  # (metaballs, density image) of the step shown: a level change re-contours it
        self._surface_actor = p.add_mesh(pv.Sphere(), color=SURFACE_COLOR, smooth_shading=True, opacity=0.55,
                                         reset_camera=False, name="cavis-surface")
        self._title = None

    def draw_all(self):
        self.draw_slices()
        self.draw_surface()

    def draw_slice(self, axis):
        from ..analysis.slices import slice_mesh

        e, g = self.explorer, self.explorer.geometry
        mesh = slice_mesh(e.state, axis, e.slices[axis], e.variable, spacing=g.spacing, origin=g.origin,
                          t_ext=e.scene.lattice.t_ext)
        if axis in self._slices:
            self._slices[axis].mapper.SetInputData(mesh)
        else:
            self._slices[axis] = self.plotter.add_mesh(mesh, scalars="rgb", rgb=True, lighting=False,
                                                       show_scalar_bar=False, reset_camera=False,
                                                       name=f"cavis-slice-{axis}")

    def draw_slices(self):
        from ..analysis.annotate import add_legend
        from ..analysis.slices import legend_entries

        for axis in AXES:
            self.draw_slice(axis)
        entries = legend_entries(self.explorer.variable, self.explorer.scene.lattice.t_ext)
        if entries == self._legend:
            return
        for r in range(len(entries), len(self._legend or ())):  # rows the new legend does not reuse
            for part in ("swatch-", "border-", ""):
                self.plotter.remove_actor(f"cavis-legend-{part}{r}", render=False)
        add_legend(self.plotter, entries)
        self._legend = entries

    def draw_surface(self):
        from ..analysis.convert import density_image
        from ..analysis.surfaces import isosurface

        e = self.explorer
        if self._density is None or self._density[0] is not e.metaballs:
            self._density = (e.metaballs, density_image(e.metaballs) if len(e.metaballs) else None)
        image = self._density[1]
        surface = isosurface(image, e.level) if image is not None else None
        shown = surface is not None and surface.n_points > 0
        if shown:
            self._surface_actor.mapper.SetInputData(surface)
        self._surface_actor.SetVisibility(shown)

    def image(self):
        from ..analysis._plotter import compose_title
        from ..analysis.annotate import add_title

        e = self.explorer
        title = compose_title(f"{e.variable} slices, density = {e.level:g}", e.step, e.time)
        if title != self._title:
            add_title(self.plotter, title)
            self._title = title
        return _image(self.plotter)

    def close(self):
        self.plotter.close()


class _CloudsView:
    """The clouds of the current step through the billboard actor, over the scene's sky."""

    def __init__(self, explorer):
        from ..analysis._plotter import new_plotter
        from ..render import add_clouds

        self.explorer = e = explorer
        self.plotter = p = new_plotter(panel_size=e.size)
        p.suppress_rendering = True
        self.interactor = _interactor(p)
        self.actor = add_clouds(p, e.metaballs, e.scene, sky=True)
        self.own = p.renderer.GetActiveCamera()
        _place_scene_camera(self.own, e.scene.camera)

    def use_camera(self, camera):
        """Draw through ``camera`` (a vtkCamera), or this view's own one (None)."""
        self.plotter.renderer.SetActiveCamera(camera if camera is not None else self.own)

    def draw(self):
        self.actor.update(self.explorer.metaballs)

    def image(self):
        return _image(self.plotter)

    def close(self):
        self.actor.close()
        self.plotter.close()


def _place_scene_camera(vtk_camera, camera):
    """Point ``vtk_camera`` as the scene's camera (position, focal point, up, angle or scale)."""
    vtk_camera.SetPosition(*camera.position)
    vtk_camera.SetFocalPoint(*camera.focal_point)
    vtk_camera.SetViewUp(*camera.up)
    vtk_camera.SetViewAngle(camera.fov)
    vtk_camera.SetParallelProjection(camera.projection == "orthographic")
    vtk_camera.SetParallelScale(camera.parallel_scale)


def _interactor(plotter):
    """Return a new interactor (trackball camera) of an offscreen plotter's window, for a browser to drive.

    No windowing system is involved (``vtkGenericRenderWindowInteractor``):
    a browser view forwards its mouse events to it.
    """
    from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera
    from vtkmodules.vtkRenderingUI import vtkGenericRenderWindowInteractor

    interactor = vtkGenericRenderWindowInteractor()
    interactor.SetRenderWindow(plotter.render_window)
    interactor.SetInteractorStyle(vtkInteractorStyleTrackballCamera())
    interactor.EnableRenderOff()
    return interactor


class _StatisticsPlot:
    """Cloud cover and cloud count against time, with a marker at the current step.

    The curves are drawn once; a new step restores that background and draws
    only the marker (matplotlib blitting), then encodes the PNG.
    """

    def __init__(self, table, size):
        from ..analysis import palette
        from ..analysis.plots import LABELS, new_figure

        self.size = width, height = tuple(int(v) for v in size)
        self.figure = fig = new_figure(width / 100, height / 100)
        cover = fig.add_subplot()
        count = cover.twinx()
        time = np.asarray(table["time"], dtype=np.float64)
        lines = cover.plot(time, 100 * np.asarray(table["cover"]), color="k", label="cloud cover")
        lines += count.plot(time, table["n_clouds"], color=np.array(palette.COLORS["ext"]) / 255,
                            label=LABELS["n_clouds"])
        cover.set(xlabel="time (s)", ylabel="cloud cover (%)",
                  ylim=(0, max(1.0, 105 * np.nanmax(table["cover"], initial=0))))
        count.set(ylabel="clouds", ylim=(0, max(1, 1.05 * np.nanmax(table["n_clouds"], initial=0))))
        cover.legend(handles=lines, fontsize="small", loc="lower right")
        self._times = dict(zip(table.index, time))
        self.marker = cover.axvline(time[-1], color=np.array(palette.COLORS["cld"]) / 255, lw=1.5, animated=True)
        fig.canvas.draw()
        fig.set_layout_engine("none")  # laid out once: the marker does not move the axes
        self._background = fig.canvas.copy_from_bbox(fig.bbox)
        self._step = None
        self._png = None

    def png(self, step):
        import io

        from PIL import Image

        if step != self._step:
            canvas = self.figure.canvas
            canvas.restore_region(self._background)
            t = self._times[step]
            self.marker.set_xdata([t, t])
            self.marker.axes.draw_artist(self.marker)
            out = io.BytesIO()
            Image.fromarray(np.asarray(canvas.buffer_rgba())[:, :, :3]).save(out, format="png")
            self._step, self._png = step, out.getvalue()
        return self._png
