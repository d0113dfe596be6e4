"""The explorer's state and views, without a web server: :class:`Explorer`.

An :class:`Explorer` holds one run and draws offscreen what the web application
(:mod:`cavis.explore.app`) shows: the lattice view (three slices in the colors of ``cavis view``,
the density isosurface at one level, world-unit axes), the clouds view
(:func:`cavis.render.add_clouds`, through the scene's camera or the lattice view's:
:meth:`Explorer.share_camera`) and the statistics plot. Each setter redraws only what it
changes; the images are the same with or without a browser (docs/explore.md, 'How it is built').

At research sizes (docs/explore.md, 'Speed'): a step reads only the variables its views show
and keeps the last :data:`CACHED_STEPS` read; once both views of a step are drawn (at most
:data:`DRAW_WAIT` later) its neighbors are read ahead in a thread. The slices, textured quads,
show every cell; the isosurface and the clouds draw the cloud bits coarsened, on a lattice of
more than :data:`MAX_VIEW_CELLS` cells, by the smallest factor k per axis that brings it within
that bound (:func:`view_factor`; k = 2 at 256 x 256 x 64; :func:`coarse_metaballs`,
:func:`view_scene`). The density is sampled at 2 points per view cell along each axis where
that grid has at most :data:`MAX_SURFACE_SAMPLES` points, else at 1.
"""

from __future__ import annotations

import collections
import concurrent.futures
import math
import threading
from collections.abc import Mapping

import numpy as np

from ..analysis import palette
from ..analysis._plotter import compose_title, new_plotter
from ..analysis.annotate import add_legend, add_title
from ..analysis.axes import add_box_axes
from ..analysis.framing import view_oblique
from ..analysis.plots import LABELS, new_figure
from ..analysis.slices import ARRAY_AXES, AXES, check_index, check_variable, lattice_bounds, legend_entries, slice_colors
from ..analysis.slices import SLICE_VARIABLES as VARIABLES  # what a slice shows, in the application's order
from ..analysis.sources import run_series
from ..analysis.stats import statistics
from ..analysis.surfaces import isosurface
from ..automaton.io import BITS
from ..errors import CavisError
from ..metaball import MetaballSet
from ..metaball._validate import check_radius
from ..render._vtk.camera import place_scene_camera
from ..render.auto import march_weight
from ..render.lightvolume import scene_light_volume
from ..render.sun import light_direction
from ..render.sunpass import lattice_depth
from ..run import read_variable, scene_of
from ..run.schema import VARIABLES as STATE_VARIABLES

__all__ = ["Explorer", "VARIABLES", "LEVEL", "LEVELS", "MAX_VIEW_CELLS", "MAX_SURFACE_SAMPLES", "CACHED_STEPS",
           "DRAW_WAIT", "view_factor", "view_scene", "coarse_metaballs"]

#: default density isosurface level (the density is 1 at a lone metaball's center for q = 1)
LEVEL = 0.3
#: the levels the application offers: (lowest, highest, step)
LEVELS = (0.05, 1.0, 0.05)
#: color of the isosurface (0..1)
SURFACE_COLOR = (0.93, 0.93, 0.96)
#: most lattice cells whose metaballs the isosurface and the clouds draw; a larger lattice is coarsened
MAX_VIEW_CELLS = 2**20
#: most points of the density grid the isosurface is contoured on
MAX_SURFACE_SAMPLES = 2**21
#: most seconds a read-ahead waits for the step shown to have both views drawn
DRAW_WAIT = 2.0
#: saved steps kept read (their variables, metaballs and density), the current one included
CACHED_STEPS = 4


def view_factor(shape):
    """The coarsening k of the 3-D views: the smallest k >= 1 with at most :data:`MAX_VIEW_CELLS` blocks of k^3 cells.

    Parameters
    ----------
    shape : sequence of int
        The lattice (nx, ny, nz).

    Returns
    -------
    int
        1 where the lattice has at most :data:`MAX_VIEW_CELLS` cells (the
        paper lattice); 2 at 256 x 256 x 64.
    """
    k = 1
    while math.prod(-(-n // k) for n in shape) > MAX_VIEW_CELLS:
        k += 1
    return k


def view_scene(scene, k):
    """The scene the views draw with: the run's, with a light volume of one point a view cell where ``k`` > 1.

    On a coarsened lattice (:func:`view_factor`) the clouds' light volume samples each block
    of k^3 cells once (``render.volume_samples`` at most D / spacing), where the scene asks
    more (docs/explore.md, 'Reading ahead after drawing, a light-volume point per view cell').
    ``k`` = 1 keeps the scene.
    """
    if k == 1:
        return scene
    per_cell = max(1, round(scene.metaball.radius / scene.lattice.spacing))
    return scene.replace(**{"render.volume_samples": min(scene.render.volume_samples, per_cell)})


def coarse_metaballs(cld, k, geometry):
    """The metaballs of the cloud bits ``cld`` coarsened by ``k`` per axis.

    Parameters
    ----------
    cld : numpy.ndarray
        Bool cloud bits in the file's layout, shaped (nz, ny, nx).
    k : int
        Cells per block along each axis (1: the lattice itself).
    geometry : cavis.metaball.LatticeGeometry
        The lattice's spacing and origin; ``radius`` its metaball radius D.

    Returns
    -------
    cavis.metaball.MetaballSet
        For k = 1, :meth:`~cavis.metaball.MetaballSet.from_lattice` of ``cld`` (a transposed
        view). Else the set of the block lattice (``ceil(n / k)`` blocks per axis, the last
        padded with clear cells): a block is cloud where at least half of its k^3 cells are,
        its point sits at the center of its cells, spacing and radius are k times the lattice's.
    """
    g = geometry
    if k == 1:
        return MetaballSet.from_lattice(cld.T, g.radius, spacing=g.spacing, origin=g.origin)
    blocks = [-(-n // k) for n in cld.shape]
    count = np.zeros(blocks, dtype=np.int32)
    for offset in np.ndindex(k, k, k):  # cell (offset) of every block at once: k^3 strided adds
        part = cld[tuple(slice(o, None, k) for o in offset)]
        count[tuple(slice(0, n) for n in part.shape)] += part
    origin = np.asarray(g.origin, dtype=np.float64) + g.spacing * (k - 1) / 2
    return MetaballSet.from_lattice((2 * count >= k**3).T, k * g.radius, spacing=k * g.spacing, origin=origin)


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
    coarsening : int
        The 3-D views' coarsening k (:func:`view_factor`; 1 on the paper lattice).
    samples_per_cell : int
        Density samples of the isosurface per view cell along each axis (2,
        or 1 where 2 would exceed :data:`MAX_SURFACE_SAMPLES` points).
    """

    def __init__(self, run, *, size=(480, 360), plot_size=(480, 220), variable="combined", level=LEVEL,
                 shared_camera=False):
        self.geometry, self.steps, times, _ = run_series(run)
        self._run = run
        self._cache = collections.OrderedDict()  # index -> _Step, least recently shown first
        self._ahead = {}  # index -> Future of its _Step, read ahead by the worker
        self._worker = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="cavis-explore")
        self._drawn = threading.Event()  # set once both views of the step shown have been drawn (or settle())
        self._drawn_views = set()
        self._direction = -1  # the first view is the last step: the way on is back
        self.coarsening = view_factor(self.geometry.shape)
        if times is None:
            times = [float(self.geometry.time(s)) for s in self.steps]
        self.times = times
        self.scene = view_scene(scene_of(run), self.coarsening)
        self.size = tuple(int(v) for v in size)
        self.table = statistics(run)
        self._index = len(self.steps) - 1
        nx, ny, nz = self.geometry.shape
        self.slices = {"x": nx // 2, "y": ny // 2, "z": nz // 2}
        self.variable = check_variable(variable)
        self.level = _check_level(level)
        self._shared = bool(shared_camera)
        self.samples_per_cell = _samples_per_cell(self.geometry, self.coarsening)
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
        """The current state: bool ``hum, act, cld, ext`` and uint16 ``age`` in the file's layout, shaped (nz, ny, nx).

        Each variable is read when first used (a Mapping), and is the
        array the slices draw: index it ``[z, y, x]``.
        """
        return self._step_data.state

    @property
    def metaballs(self):
        """The current step's metaballs as the 3-D views draw them (coarsened by ``coarsening``)."""
        return self._step_data.metaballs

    @property
    def density(self):
        """The current step's density grid (pyvista.ImageData, point data ``density``), None without clouds."""
        return self._step_data.image(self.samples_per_cell)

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
        """Make the current step's data current (cached, read ahead, else read now), then read its neighbors ahead."""
        i = self._index
        if i in self._cache:
            self._cache.move_to_end(i)
        else:
            ahead = self._ahead.pop(i, None)
            if ahead is not None:
                self._drawn.set()  # wanted now (a step before this one may never be drawn: keys pressed fast)
            self._cache[i] = ahead.result() if ahead is not None else self._read(i, self.variable)
            while len(self._cache) > CACHED_STEPS:
                self._cache.popitem(last=False)
        self._step_data = self._cache[i]
        self._drawn.clear()
        self._drawn_views = set()
        n = len(self.steps)
        wanted = [j % n for j in (i + self._direction, i - self._direction)]
        for j in list(self._ahead):
            if j not in wanted:
                self._ahead.pop(j).cancel()  # one that runs already finishes, unused
        for j in wanted:
            if j not in self._cache and j not in self._ahead:
                self._ahead[j] = self._worker.submit(self._read_after_drawing, j, self.variable, dict(self.slices))

    def _read_after_drawing(self, index, variable, slices):
        """:meth:`_read`, once the step shown has both views drawn, or it is itself wanted, or :data:`DRAW_WAIT` s on.

        On 2 cores the reading (NumPy, HDF5) would share the CPU with the drawing (llvmpipe's
        threads): the clouds view of a 256 x 256 x 64 run took 300-600 ms instead of 250-320.
        """
        self._drawn.wait(DRAW_WAIT)
        return self._read(index, variable, slices)

    def _read(self, index, variable, slices=None):
        """The ``index``-th step's data, with what its views need made: the worker's task, or a step not read ahead.

        Reads the variables ``variable``'s slices show, makes the views' metaballs, their
        density grid, their optical depth toward the sun (cached with the set by
        :func:`cavis.render.sunpass.lattice_depth`) and, where the clouds view marches them,
        their light volume (cached by :func:`cavis.render.lightvolume.scene_light_volume`);
        read ahead (``slices`` given) it also colors the three slices. NumPy and HDF5 only:
        VTK objects, the surface's contour included, are made in the thread that draws.
        """
        state = _StepState(self._run.isel(step=index) if "step" in self._run.dims else self._run)
        for name in _SHOWN[variable]:
            state[name]  # read now, in this thread
        step = _Step(state, coarse_metaballs(state["cld"], self.coarsening, self.geometry))
        if len(step.metaballs):
            step.grid = step.metaballs.density_grid(self.samples_per_cell)
            lattice_depth(step.metaballs, light_direction(self.scene.sun))
            if march_weight(self.scene, step.metaballs) > 0:  # the clouds view marches it: its light volume too
                scene_light_volume(step.metaballs, self.scene).texture_fields  # noqa: B018 - made here, in this thread
        if slices is not None:
            for axis, at in slices.items():
                step.colors[axis, at, variable] = self._slice_colors(state, axis, at, variable)
        return step

    def _slice_colors(self, state, axis, index, variable):
        """The colors (vertical, horizontal, 3) of the slice normal to ``axis`` at ``index`` of ``state``."""
        # the slice's plane of each variable it shows, in the file's layout, as a lattice one cell thick (views:
        # no whole-array copy)
        plane = (slice(None),) * ARRAY_AXES[axis] + (slice(index, index + 1),)
        shown = {name: state[name][plane] for name in _SHOWN[variable]}
        return slice_colors(shown, axis, 0, variable, t_ext=self.scene.lattice.t_ext)

    def settle(self):
        """Wait until the steps being read ahead are read (benchmarks time an interaction from an idle Explorer)."""
        self._drawn.set()  # no view to wait for
        concurrent.futures.wait(list(self._ahead.values()))

    def _mark_drawn(self, view):
        self._drawn_views.add(view)
        if self._drawn_views >= {"lattice", "clouds"}:
            self._drawn.set()

    # ---------------------------------------------------------------- setters
    def set_index(self, index):
        """Show the ``index``-th saved step (every view changes)."""
        index = int(index)
        if not -len(self.steps) <= index < len(self.steps):
            raise CavisError(f"step index {index} is out of range: the run saved {len(self.steps)} steps")
        index %= len(self.steps)
        if index == self._index:
            return
        self._direction = 1 if (index - self._index) % len(self.steps) <= len(self.steps) // 2 else -1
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
        """Stop reading ahead, close both plotters and release the clouds' GL objects."""
        self._drawn.set()  # a read ahead that waits for a view begins, and is cancelled or finishes
        self._worker.shutdown(wait=True, cancel_futures=True)
        self._ahead.clear()
        self._clouds_view.close()
        self._lattice_view.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _Step:
    """One saved step's data: its state (:class:`_StepState`), the views' metaballs, and their density once made.

    ``grid`` is the (values, origin, spacing) of :meth:`~cavis.metaball.MetaballSet.density_grid`,
    ``image(samples_per_cell)`` the same as a pyvista.ImageData; each made once.
    """

    def __init__(self, state, metaballs):
        self.state = state
        self.metaballs = metaballs
        self.grid = None
        self._image = None
        self.colors = {}  # (axis, index, variable) -> slice colors made ahead
        self._surface = (None, None)  # (level, surface) made last

    def surface(self, samples_per_cell, level):
        """The isosurface of the density at ``level`` (pyvista.PolyData), None without metaballs; the last one kept."""
        if self._surface[0] != level:
            image = self.image(samples_per_cell)
            self._surface = (level, isosurface(image, level) if image is not None else None)
        return self._surface[1]

    def image(self, samples_per_cell):
        """The density as a pyvista.ImageData (point data ``density``), None without metaballs."""
        import pyvista as pv

        if self._image is None and len(self.metaballs):
            if self.grid is None:
                self.grid = self.metaballs.density_grid(samples_per_cell)
            values, origin, spacing = self.grid
            self._image = pv.ImageData(dimensions=values.shape, spacing=(float(spacing),) * 3,
                                       origin=tuple(np.asarray(origin, dtype=np.float64)))
            self._image.point_data["density"] = np.asarray(values, dtype=np.float64).ravel(order="F")
        return self._image


class _StepState(Mapping):
    """One saved step's variables, each read whole when first asked for: (nz, ny, nx), bits bool, age uint16."""

    def __init__(self, part):
        self._part = part
        self._names = tuple(n for n in STATE_VARIABLES if n in part.data_vars)
        self._arrays = {}

    def __getitem__(self, name):
        if name not in self._names:
            raise KeyError(name)
        if name not in self._arrays:
            zyx = read_variable(self._part, name, dims=("z", "y", "x"))
            self._arrays[name] = zyx != 0 if name in BITS else zyx.astype(np.uint16, copy=False)
        return self._arrays[name]

    def __iter__(self):
        return iter(self._names)

    def __len__(self):
        return len(self._names)


#: variable of the slices -> the state's variables it reads ("hum" always: its shape is the lattice's)
_SHOWN = {"combined": ("hum", "act", "cld", "ext"), "age": ("hum", "age", "cld"),
          **{name: tuple(dict.fromkeys(("hum", name))) for name in ("hum", "act", "cld", "ext")}}


def _samples_per_cell(geometry, k):
    """2, or 1 where 2 density samples per view cell would exceed :data:`MAX_SURFACE_SAMPLES` grid points.

    The grid of :meth:`~cavis.metaball.MetaballSet.density_grid` for the view lattice (``ceil(n / k)``
    cells of spacing k h, radius k D).
    """
    reach = math.ceil(geometry.radius / geometry.spacing)  # in view cells: k D / (k h)
    blocks = [-(-n // k) for n in geometry.shape]
    points = math.prod((n - 1 + 2 * reach) * 2 + 1 for n in blocks)
    return 2 if points <= MAX_SURFACE_SAMPLES else 1


def _check_level(level):
    return check_radius(level, "isosurface level")  # a finite number > 0, like a radius


def _image(plotter):
    """The plotter's window, rendered now, as uint8 RGB (height, width, 3): its back buffer, as a browser reads it."""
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

    Its props are made once and changed in place; PyVista's render on every change is
    suppressed: the window renders once, when an image is taken.
    """

    def __init__(self, explorer):
        import pyvista as pv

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
        self._surface_actor = p.add_mesh(pv.Sphere(), color=SURFACE_COLOR, smooth_shading=True, opacity=0.55,
                                         reset_camera=False, name="cavis-surface")
        self._title = None

    def draw_all(self):
        self.draw_slices()
        self.draw_surface()

    def draw_slice(self, axis):
        """Draw the slice normal to ``axis``: one quad textured with its cells' colors.

        The colors are :func:`cavis.analysis.slices.slice_colors` of the step's plane, one
        texel per cell, no interpolation, on the quad spanning the cells' faces: the pixels of
        :func:`~cavis.analysis.slices.slice_mesh` (docs/explore.md, "The slices as textures, the
        step's work read ahead").
        """
        e, g = self.explorer, self.explorer.geometry
        index = e.slices[axis]
        made = e._step_data.colors.get((axis, index, e.variable))  # made ahead with the step
        colors = made if made is not None else e._slice_colors(e.state, axis, index, e.variable)
        slice_ = self._slices.get(axis)
        if slice_ is None:
            slice_ = self._slices[axis] = _TexturedSlice(self.plotter, f"cavis-slice-{axis}")
        slice_.set(colors, _slice_corners(g, axis, index))

    def draw_slices(self):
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
        e = self.explorer
        surface = e._step_data.surface(e.samples_per_cell, e.level)  # made once a level: a change re-contours
        shown = surface is not None and surface.n_points > 0
        if shown:
            self._surface_actor.mapper.SetInputData(surface)
        self._surface_actor.SetVisibility(shown)

    def image(self):
        e = self.explorer
        title = compose_title(f"{e.variable} slices, density = {e.level:g}", e.step, e.time)
        if title != self._title:
            add_title(self.plotter, title)
            self._title = title
        image = _image(self.plotter)
        e._mark_drawn("lattice")
        return image

    def close(self):
        self.plotter.close()


def _slice_corners(geometry, axis, index):
    """World corners (origin, along the horizontal, along the vertical) of the slice at ``index``: its cells' faces."""
    g = geometry
    a = AXES[axis]
    horizontal, vertical = [b for b in range(3) if b != a]  # x, y for z; x, z for y; y, z for x
    corner = np.asarray(g.origin, dtype=np.float64) - g.spacing / 2
    corner[a] = g.origin[a] + g.spacing * index
    sides = np.diag(g.spacing * np.asarray(g.shape, dtype=np.float64))  # row b: the lattice's extent along axis b
    return corner, corner + sides[horizontal], corner + sides[vertical]


class _TexturedSlice:
    """A slice drawn as one quad with a texture of its cells' colors (uint8 RGB, one texel a cell, no interpolation).

    ``colors`` is the (vertical, horizontal, 3) image of :func:`cavis.analysis.slices.slice_colors`;
    texel (0, 0) is the cell at the quad's origin corner. ``image`` (the texture's vtkImageData)
    and ``actor`` are made once and changed in place.
    """

    def __init__(self, plotter, name):
        import pyvista as pv
        from vtkmodules.vtkFiltersSources import vtkPlaneSource
        from vtkmodules.vtkRenderingCore import vtkTexture

        self.source = vtkPlaneSource()
        self.source.SetResolution(1, 1)
        self.image = pv.ImageData(dimensions=(1, 1, 1))
        self.texture = vtkTexture()
        self.texture.SetInputData(self.image)
        self.texture.InterpolateOff()
        self.texture.RepeatOff()
        self.texture.EdgeClampOn()
        self.texture.SetColorModeToDirectScalars()
        self.texture.MipmapOff()
        self.source.Update()
        self.mesh = pv.wrap(self.source.GetOutput())
        self.actor = plotter.add_mesh(self.mesh, texture=pv.Texture(self.texture), color="white", lighting=False,
                                      show_scalar_bar=False, reset_camera=False, name=name)
        self.actor.mapper.SetInputConnection(self.source.GetOutputPort())

    def set(self, colors, corners):
        rows, cols, _ = colors.shape
        origin, horizontal, vertical = corners
        self.source.SetOrigin(*origin)
        self.source.SetPoint1(*horizontal)
        self.source.SetPoint2(*vertical)
        if tuple(self.image.dimensions) != (cols, rows, 1):
            self.image.dimensions = (cols, rows, 1)
        self.image.point_data["rgb"] = np.ascontiguousarray(colors).reshape(-1, 3)  # horizontal fastest
        self.image.point_data.active_scalars_name = "rgb"
        self.image.Modified()
        self.texture.Modified()

    @property
    def colors(self):
        """The texture as (vertical, horizontal, 3) uint8: what is drawn."""
        cols, rows, _ = self.image.dimensions
        return np.asarray(self.image.point_data["rgb"]).reshape(rows, cols, 3)


class _CloudsView:
    """The clouds of the current step through the billboard actor, over the scene's sky."""

    def __init__(self, explorer):
        from ..render import add_clouds  # pyvista/VTK: cavis.render._vtk.clouds imports VTK's OpenGL classes

        self.explorer = e = explorer
        self.plotter = p = new_plotter(panel_size=e.size)
        p.suppress_rendering = True
        self.interactor = _interactor(p)
        self.actor = add_clouds(p, e.metaballs, e.scene, sky=True)
        self.own = p.renderer.GetActiveCamera()
        place_scene_camera(self.own, e.scene.camera)

    def use_camera(self, camera):
        """Draw through ``camera`` (a vtkCamera), or this view's own one (None)."""
        self.plotter.renderer.SetActiveCamera(camera if camera is not None else self.own)

    def draw(self):
        self.actor.update(self.explorer.metaballs)

    def image(self):
        image = _image(self.plotter)
        self.explorer._mark_drawn("clouds")
        return image

    def close(self):
        self.actor.close()
        self.plotter.close()


def _interactor(plotter):
    """A new trackball interactor (``vtkGenericRenderWindowInteractor``: no windowing system) for a browser to drive."""
    from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera
    from vtkmodules.vtkRenderingUI import vtkGenericRenderWindowInteractor

    interactor = vtkGenericRenderWindowInteractor()
    interactor.SetRenderWindow(plotter.render_window)
    interactor.SetInteractorStyle(vtkInteractorStyleTrackballCamera())
    interactor.EnableRenderOff()
    return interactor


class _StatisticsPlot:
    """Cloud cover and cloud count against time, with a marker at the current step.

    The curves are drawn once; a new step restores that background and draws only the marker
    (matplotlib blitting), then encodes the PNG.
    """

    def __init__(self, table, size):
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
