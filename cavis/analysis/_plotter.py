"""Offscreen PyVista plotters for the analysis views, and saving their pictures.

Every view draws into a :func:`new_plotter`: OpenGL checked first
(:func:`cavis.gl.require_gl`), multisampling and anti-aliasing off (so flat
colors reach the pixels unchanged and pixel checks hold), white background.
"""

from __future__ import annotations

import copy

import numpy as np

from ..atomic import atomic_path
from ..errors import CavisError
from ..gl import check_buffer_size, require_gl
from .palette import BACKGROUND


def new_plotter(shape=(1, 1), panel_size=(400, 300), *, off_screen=True):
    """Create a plotter with ``shape`` panels of ``panel_size`` pixels each.

    Parameters
    ----------
    shape : tuple of int
        (rows, columns) of panels.
    panel_size : tuple of int
        (width, height) of one panel in pixels.
    off_screen : bool
        ``False`` opens a window (needs a display).

    Returns
    -------
    pyvista.Plotter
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
    return pv.Plotter(
        off_screen=off_screen,
        shape=(rows, cols),
        window_size=(cols * width, rows * height),
        border=False,
        theme=theme,
    )


def panel_pixels(plotter):
    """Return the (width, height) in pixels of the current panel."""
    x0, y0, x1, y1 = plotter.renderer.GetViewport()
    width, height = plotter.window_size
    return (x1 - x0) * width, (y1 - y0) * height


def screenshot(plotter, out=None):
    """Render, read the window and optionally write it as PNG atomically.

    Parameters
    ----------
    plotter : pyvista.Plotter
    out : str or os.PathLike, optional
        Where to write the PNG.

    Returns
    -------
    numpy.ndarray
        uint8 RGB image, rows top-down.
    """
    plotter.render()
    image = np.asarray(plotter.screenshot(return_img=True))[..., :3]
    if out is not None:
        import imageio.v3 as iio

        with atomic_path(out) as tmp:
            iio.imwrite(tmp, image, extension=".png")
    return image
