"""Camera framing of the analysis panels: a slice seen squarely, a box obliquely.

Both fit the picture into the part of the panel left free by the title and
legend strips (:mod:`cavis.analysis.annotate`) and the margins of the axes
(:mod:`cavis.analysis.axes`).
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError
from ._plotter import drawn_bounds, fit_camera, panel_pixels
from .annotate import MARGIN, strip_width, title_strip
from .axes import PLANE_AXES, box_axes_margins

#: slice axis -> (view direction, view up), so its :data:`~cavis.analysis.axes.PLANE_AXES` run right and up
_VIEW = {
    "z": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "y": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "x": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
}


def frame_slice(plotter, bounds, axis, *, legend=True, margins=(0.0, 0.0)):
    """Point the current panel's camera squarely at a slice and fit it.

    The slice's rectangle, ``bounds`` (xmin, xmax, ..., zmax) as drawn (see
    :func:`~cavis.analysis._plotter.drawn_bounds`), is centered in the panel
    area left free by the title strip, the legend strip (``legend``: whether
    there is one, or its fraction of the width), the margins and the axes'
    ``margins`` (pixels at the left and at the bottom), as large as fits.
    Returns the pixels per (drawn) world unit.
    """
    h_axis, v_axis = PLANE_AXES[axis]
    forward, up = _VIEW[axis]
    bounds = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    center = bounds.mean(axis=1)
    extent = bounds[:, 1] - bounds[:, 0]
    width_px, height_px = panel_pixels(plotter)
    left = MARGIN + margins[0] / width_px
    right = 1 - MARGIN - strip_width(legend)
    bottom, top = MARGIN + margins[1] / height_px, 1 - title_strip(plotter)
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


def view_oblique(plotter, bounds, *, legend=False, axes=True, outer=None):
    """An oblique perspective view of ``bounds`` from the -y side, above (z up).

    The box (or ``outer``, a box containing it) is fitted into the part of
    the panel left free by the title strip, the legend strip (``legend``:
    True for :data:`~cavis.analysis.annotate.LEGEND_STRIP`, or a fraction of
    the panel's width) and, with ``axes``, margins for the labels of
    :func:`~cavis.analysis.axes.add_box_axes`.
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
    left, right, bottom = box_axes_margins(plotter, bounds) if axes else (0.0, 0.0, 0.0)
    box = (MARGIN + left / width_px, 1 - MARGIN - right / width_px - strip_width(legend),
           MARGIN + bottom / height_px, 1 - title_strip(plotter) - MARGIN / 2)
    fit_camera(plotter, drawn_bounds(plotter, b.ravel()), box)
