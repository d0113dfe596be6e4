"""Titles and legends of the analysis panels, and the strips of a panel they keep to.

Each panel leaves a strip at the top for its title and, with a legend, a
strip on the right for the legend, and with axes (the default) margins at the
left and bottom for them, so none of these covers a cell. Fonts scale with
the panel (:func:`panel_font_size`) and shrink further until the text fits.
"""

from __future__ import annotations

import numpy as np

from ._plotter import font_color, panel_pixels, text_extent

#: fractions of a panel kept free: title strip (top), legend strip (right), margin
TITLE_STRIP = 0.12
#: fraction of a panel's width kept free on the right for its legend
LEGEND_STRIP = 0.3
MARGIN = 0.04


def add_title(plotter, text):
    """Write ``text`` at the top left of the current panel (the theme's text color).

    The font scales with the panel and shrinks further until the text fits
    the panel's width. The text is named ``cavis-title``, so a second call
    replaces it.
    """
    width_px, _ = panel_pixels(plotter)
    size = _fitting_font(plotter, [text], panel_font_size(plotter, 11), (1 - MARGIN) * width_px)
    return plotter.add_text(text, position=(MARGIN / 2, 1 - TITLE_STRIP * 0.8), viewport=True,
                            font_size=size, color=font_color(plotter), name="cavis-title")


def _fitting_font(plotter, texts, size, width_px):
    """The largest font size up to ``size`` (PyVista's add_text size: pixels / 2) fitting ``width_px``."""
    while size > 5 and max(text_extent(plotter, t, 2 * size)[0] for t in texts) > width_px:
        size -= 1
    return size


def panel_font_size(plotter, size_at_400):
    """A font size that scales with the panel's width (``size_at_400`` at 400 pixels)."""
    width_px, _ = panel_pixels(plotter)
    return max(5, min(size_at_400, round(size_at_400 * width_px / 400)))


def _legend_geometry(plotter, n_rows):
    """Row height and swatch sides (fractions of the panel) of a legend of ``n_rows``."""
    width_px, height_px = panel_pixels(plotter)
    row = min((1 - TITLE_STRIP - 2 * MARGIN) / n_rows, 22 / height_px)
    side_y = 0.7 * row
    return row, side_y, side_y * height_px / width_px  # square on screen


def legend_strip(plotter, labels):
    """Fraction of the panel's width a legend of ``labels`` needs on the right.

    :data:`~cavis.analysis.annotate.LEGEND_STRIP` unless the labels, at a readable size (the legend's
    font, at least 12 pixels), need more (at most half the panel).
    """
    width_px, _ = panel_pixels(plotter)
    _, _, side_x = _legend_geometry(plotter, len(labels))
    size = max(6, panel_font_size(plotter, 9))
    text_w = max(text_extent(plotter, t, 2 * size)[0] for t in labels)
    needed = MARGIN / 2 + 1.6 * side_x + (text_w + 2) / width_px + MARGIN / 4
    return float(min(0.5, max(LEGEND_STRIP, needed)))


def strip_width(legend):
    """Fraction of the panel's width kept for a legend: ``legend`` is a bool or the fraction itself."""
    if isinstance(legend, (bool, np.bool_)):
        return LEGEND_STRIP if legend else 0.0
    return float(legend)


def add_legend(plotter, entries, strip=LEGEND_STRIP):
    """Draw color swatches with labels in the legend strip of the current panel.

    VTK's legend box colors each label in its entry's color (unreadable for
    light colors) and places itself loosely; this one keeps to the strip.
    The labels are text actors named ``cavis-legend-<row>`` (their text is
    ``actor.GetInput()``).

    Parameters
    ----------
    plotter : pyvista.Plotter
    entries : list of (str, tuple of float)
        Labels and colors (0..1), top to bottom.
    strip : float
        Fraction of the panel's width kept for the legend at its right
        (e.g. from :func:`legend_strip`); the labels' font shrinks to fit it.

    Returns
    -------
    list of vtkTextActor
        The labels, top to bottom.
    """
    import pyvista as pv
    from vtkmodules.vtkRenderingCore import vtkActor2D, vtkCoordinate, vtkPolyDataMapper2D

    width_px, height_px = panel_pixels(plotter)
    x0 = 1 - strip + MARGIN / 2
    row, side_y, side_x = _legend_geometry(plotter, len(entries))
    top = 0.5 + row * len(entries) / 2
    size = _fitting_font(plotter, [label for label, _ in entries], panel_font_size(plotter, 9),
                         (1 - x0 - 1.6 * side_x - MARGIN / 4) * width_px)
    labels = []
    for r, (label, color) in enumerate(entries):
        y = top - (r + 1) * row + (row - side_y) / 2
        corners = [(x0, y, 0), (x0 + side_x, y, 0), (x0 + side_x, y + side_y, 0), (x0, y + side_y, 0)]
        swatch = pv.PolyData(corners, faces=[4, 0, 1, 2, 3])
        border = pv.PolyData(corners, lines=[5, 0, 1, 2, 3, 0])
        for part, poly, rgb in (("swatch", swatch, color), ("border", border, (0.2, 0.2, 0.2))):
            coordinate = vtkCoordinate()
            coordinate.SetCoordinateSystemToNormalizedViewport()
            mapper = vtkPolyDataMapper2D()
            mapper.SetInputData(poly)
            mapper.SetTransformCoordinate(coordinate)
            actor = vtkActor2D()
            actor.SetMapper(mapper)
            actor.GetProperty().SetColor(*rgb)
            plotter.add_actor(actor, reset_camera=False, name=f"cavis-legend-{part}-{r}", pickable=False)
        labels.append(plotter.add_text(label, position=(x0 + 1.6 * side_x, y), viewport=True,
                                       font_size=size, color=font_color(plotter),
                                       name=f"cavis-legend-{r}"))
    return labels
