"""Offscreen PyVista plotters for the analysis views, and saving their pictures.

Every view draws into a :func:`new_plotter`: OpenGL checked first
(:func:`cavis.gl.require_gl`), multisampling and anti-aliasing off (so flat
colors reach the pixels unchanged and pixel checks hold), white background.
"""

from __future__ import annotations

import copy
import datetime
import os
import re
from pathlib import Path

import numpy as np

from .. import interrupt
from ..atomic import atomic_path
from ..errors import CavisError
from ..gl import check_buffer_size, require_gl
from ..render._vtk.camera import composite_projection
from .palette import BACKGROUND


def new_plotter(shape=(1, 1), panel_size=(400, 300), *, off_screen=True):
    """A plotter of ``shape`` (rows, columns) panels, each ``panel_size`` (width, height) pixels.

    ``off_screen=False`` opens a window (needs a display).
    """
    width, height = (int(v) for v in panel_size)
    if width < 16 or height < 16:
        raise CavisError(f"panel size must be at least 16 x 16 pixels, got {width} x {height}")
    require_gl()
    import pyvista as pv

    rows, cols = shape
    check_buffer_size(cols * width, rows * height, f"a view of {rows} x {cols} panels of {width} x {height}:")
    theme = copy.deepcopy(pv.global_theme)
    theme.multi_samples = 0
    theme.anti_aliasing = None
    theme.background = np.array(BACKGROUND) / 255
    theme.font.color = "black"
    return pv.Plotter(off_screen=off_screen, shape=(rows, cols), window_size=(cols * width, rows * height),
                      border=False, theme=theme)


def panel_grid(sizes, columns, *, off_screen=True):
    """A new plotter for panels of the given sizes, ``columns`` per row, and where each panel is.

    ``sizes`` are each panel's (width, height), in order. Panels of one size make a grid of
    subplots; panels of several sizes (:func:`~cavis.analysis.slices.slice_panel_size`) are one
    subplot each of a row (``shape`` (1, n)), placed by their viewports row by row, each row as
    tall as its tallest panel, top-aligned. Returns the plotter and the
    ``plotter.subplot(*location)`` of each panel.
    """
    sizes = [tuple(int(v) for v in size) for size in sizes]
    rows = [sizes[i:i + columns] for i in range(0, len(sizes), columns)]
    if len(set(sizes)) == 1:
        plotter = new_plotter((len(rows), columns), sizes[0], off_screen=off_screen)
        return plotter, [divmod(n, columns) for n in range(len(sizes))]
    width = max(sum(w for w, _ in row) for row in rows)
    heights = [max(h for _, h in row) for row in rows]
    plotter = new_plotter((1, len(sizes)), (width // len(sizes) + 1, sum(heights)), off_screen=off_screen)
    plotter.window_size = (width, sum(heights))
    top, n = sum(heights), 0
    for row, row_height in zip(rows, heights):
        left = 0
        for w, h in row:
            plotter.renderers[n].viewport = (left / width, (top - h) / sum(heights), (left + w) / width,
                                             top / sum(heights))
            left += w
            n += 1
        top -= row_height
    _add_backdrop(plotter)
    return plotter, [(0, n) for n in range(len(sizes))]


def _add_backdrop(plotter):
    """Paint the window's background where no panel's viewport reaches (a renderer under all, drawn first)."""
    from vtkmodules.vtkRenderingCore import vtkRenderer

    backdrop = vtkRenderer()
    backdrop.SetBackground(*(np.array(BACKGROUND) / 255))
    backdrop.SetViewport(0.0, 0.0, 1.0, 1.0)
    backdrop.InteractiveOff()
    window = plotter.render_window
    panels = list(plotter.renderers)
    for renderer in panels:
        window.RemoveRenderer(renderer)
    window.AddRenderer(backdrop)
    for renderer in panels:
        window.AddRenderer(renderer)
    plotter._cavis_backdrop = backdrop  # kept alive with the plotter


def panel_pixels(plotter):
    """Return the (width, height) in pixels of the current panel."""
    x0, y0, x1, y1 = plotter.renderer.GetViewport()
    width, height = plotter.window_size
    return (x1 - x0) * width, (y1 - y0) * height


#: what a view is written as, by the extension of its file
PICTURE_SUFFIXES = (".png", ".pdf", ".svg")


def screenshot(plotter, out=None):
    """Render, read the window and optionally write it atomically, in the format of its extension.

    A ``.png`` is the window's pixels, a ``.pdf`` or ``.svg`` goes through
    ``pyvista.Plotter.save_graphic`` (docs/analysis.md, 'Views'). Another extension of ``out``
    raises CavisError before anything is drawn or written.

    Returns the uint8 RGB image, rows top-down.
    """
    suffix = None if out is None else check_picture(out)
    with interrupt.deferred():  # a stop signal must not land in a Python observer of the render
        plotter.render()
        image = np.asarray(plotter.screenshot(return_img=True))[..., :3]
    if suffix == ".png":
        import imageio.v3 as iio

        data = iio.imwrite("<bytes>", image, extension=".png")  # imageio's file, failing, raises again in __del__
        with atomic_path(out) as tmp, open(tmp, "wb") as fh:
            fh.write(data)
    elif suffix is not None:
        with atomic_path(out) as tmp:
            with interrupt.deferred():
                plotter.save_graphic(str(tmp), title="cavis view", raster=True, painter=True)
            _fix_creation_date(tmp)
    return image


#: GL2PS's creation dates, and how each is written: a PDF's Info entry, an SVG's comment (C's ctime)
_CREATION_DATES = (
    (re.compile(rb"/CreationDate \(D:\d{14}\)"), lambda t: f"/CreationDate (D:{t:%Y%m%d%H%M%S})"),
    (re.compile(rb"CreationDate: \w{3} \w{3} [ \d]\d \d\d:\d\d:\d\d \d{4}"),
     lambda t: f"CreationDate: {t:%a %b} {t.day:2d} {t:%H:%M:%S %Y}"),
)


def _fix_creation_date(path):
    """Write GL2PS's creation date as ``SOURCE_DATE_EPOCH`` (default 2000-01-01 UTC): the same view, the same bytes.

    A replacement has the length of the date it replaces (so a PDF's
    cross-reference offsets stay right); a date it cannot write so is kept.
    """
    when = datetime.datetime(2000, 1, 1, tzinfo=datetime.timezone.utc)
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if epoch.isdigit():
        try:
            when = datetime.datetime.fromtimestamp(int(epoch), datetime.timezone.utc)
        except (OverflowError, ValueError, OSError):
            pass
    data = Path(path).read_bytes()
    for pattern, form in _CREATION_DATES:
        stamp = form(when).encode("ascii")
        data = pattern.sub(lambda m, stamp=stamp: stamp if len(stamp) == len(m.group(0)) else m.group(0), data)
    Path(path).write_bytes(data)


def check_picture(out):
    """The extension of a view's file, one of :data:`PICTURE_SUFFIXES`; refuse others in one line."""
    suffix = os.path.splitext(os.fspath(out))[1].lower()
    if suffix not in PICTURE_SUFFIXES:
        raise CavisError(f"a view is written as {', '.join(PICTURE_SUFFIXES)} (by its extension), "
                         f"got {os.fspath(out)!r}")
    return suffix


def panel_locations(plotter, n_panels, columns=None):
    """The ``plotter.subplot(*location)`` of ``n_panels`` panels in ``plotter``, row by row.

    ``columns`` panels per row, by default the plotter's own layout (its subplots in index
    order). CavisError where the plotter has too few subplots (or columns) for the panels.
    """
    shape = tuple(plotter.shape)
    available = len(plotter.renderers)
    if columns is None or len(shape) == 1:
        if n_panels > available:
            raise CavisError(f"the plotter has {available} subplot{'s' * (available != 1)} "
                             f"{'x'.join(map(str, shape))}, the view needs {n_panels}")
        return [tuple(int(v) for v in np.atleast_1d(plotter.renderers.index_to_loc(n))) for n in range(n_panels)]
    rows = -(-n_panels // columns)
    if columns > shape[1] or rows > shape[0]:
        raise CavisError(f"the plotter's {shape[0]} x {shape[1]} subplots cannot hold {n_panels} panels "
                         f"in {columns} columns ({rows} x {columns} needed)")
    return [divmod(n, columns) for n in range(n_panels)]


def title_suffix(step=None, time=None):
    """``"step 120, t = 30.0 s"`` (either part alone when the other is None, ``""`` without both)."""
    parts = []
    if step is not None:
        parts.append(f"step {int(step)}")
    if time is not None:
        time = float(time)
        if not np.isfinite(time):
            raise CavisError(f"time must be finite, got {time!r}")
        text = f"{time:.5g}"
        if not any(c in text for c in ".en"):
            text += ".0"  # 30 s reads as 30.0 s: a time, not a count
        parts.append(f"t = {text} s")
    return ", ".join(parts)


def compose_title(base, step=None, time=None):
    """``base`` followed by :func:`title_suffix` (three spaces apart) when step or time is given."""
    suffix = title_suffix(step, time)
    return f"{base}   {suffix}" if suffix else base


#: largest vertical exaggeration: a side slice 1000 times taller than wide is no longer a view
MAX_EXAGGERATION = 1000.0


def check_exaggeration(value):
    """Return a vertical exaggeration as a float; refuse non-finite, non-positive and huge values."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise CavisError(f"exaggeration must be a number, got {value!r}") from None
    if not (np.isfinite(value) and 0 < value <= MAX_EXAGGERATION):
        raise CavisError(f"exaggeration must be > 0 and <= {MAX_EXAGGERATION:g}, got {value!r}")
    return value


def font_color(plotter):
    """The plotter theme's text color as (r, g, b) in 0..1 (black on the views' own plotters)."""
    import pyvista as pv

    return pv.Color(plotter.theme.font.color).float_rgb


def text_extent(plotter, text, font_size):
    """(width, height) in pixels of ``text`` at ``font_size`` in the plotter's default font (``plotter`` None: at 72 dpi)."""
    import vtkmodules.vtkRenderingFreeType  # noqa: F401  (registers the text renderer)
    from vtkmodules.vtkRenderingCore import vtkTextProperty, vtkTextRenderer

    prop = vtkTextProperty()
    prop.SetFontSize(int(font_size))
    bbox = [0, 0, 0, 0]
    window = None if plotter is None else plotter.render_window
    dpi = window.GetDPI() if window is not None else 72
    vtkTextRenderer.GetInstance().GetBoundingBox(prop, str(text), bbox, dpi)
    return bbox[1] - bbox[0] + 1, bbox[3] - bbox[2] + 1


def project(plotter, points):
    """Pixel positions (x right, y up, from the panel's lower left) of world ``points`` in the current panel."""
    camera = plotter.camera
    width_px, height_px = panel_pixels(plotter)
    m = composite_projection(camera, width_px, height_px)
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    projected = np.column_stack([points, np.ones(len(points))]) @ m.T
    ndc = projected[:, :2] / projected[:, 3:4]
    return (ndc + 1) / 2 * np.array([width_px, height_px])


def drawn_bounds(plotter, bounds):
    """``bounds`` as drawn in the current panel: multiplied by its renderer's scale."""
    scale = np.repeat(np.asarray(plotter.renderer.scale, dtype=np.float64), 2)
    return tuple(float(v) for v in np.asarray(bounds, dtype=np.float64) * scale)


def fit_camera(plotter, bounds, box):
    """Zoom and shift the current panel's camera so ``bounds`` fill ``box`` of the panel.

    The view direction is kept; the projected corners of ``bounds`` are fitted (as large as
    fits, centered) into ``box`` = (left, right, bottom, top) in fractions of the panel, by the
    view angle (or parallel scale) and the camera's window center.
    """
    camera = plotter.camera
    b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    corners = np.array([[x, y, z] for x in b[0] for y in b[1] for z in b[2]])
    width_px, height_px = panel_pixels(plotter)
    camera.SetWindowCenter(0.0, 0.0)
    ndc = project(plotter, corners) / np.array([width_px, height_px]) * 2 - 1
    lo, hi = ndc.min(axis=0), ndc.max(axis=0)
    left, right, bottom, top = (2 * np.asarray(box, dtype=np.float64) - 1)
    factor = min((right - left) / max(hi[0] - lo[0], 1e-12), (top - bottom) / max(hi[1] - lo[1], 1e-12))
    if camera.parallel_projection:
        camera.parallel_scale = camera.parallel_scale / factor
    else:
        half = np.radians(camera.view_angle) / 2
        camera.view_angle = float(np.degrees(2 * np.arctan(np.tan(half) / factor)))
    center = factor * (lo + hi) / 2  # where the corners' center lands after the zoom
    target = np.array([(left + right) / 2, (bottom + top) / 2])
    # VTK shifts the picture by the window center: a point at NDC c is drawn at c - window center
    camera.SetWindowCenter(*(center - target))
    plotter.renderer.ResetCameraClippingRange()
