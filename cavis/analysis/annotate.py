"""Titles and legends of the analysis panels, and the strips of a panel they keep to.

Each panel leaves a strip at the top for its title and, with a legend, a
strip on the right for the legend, and with axes (the default) margins at the
left and bottom for them, so none of these covers a cell. Fonts scale with
the panel (:func:`panel_font_size`) and shrink further until the text fits.
"""

from __future__ import annotations

import numpy as np

from ._plotter import font_color, panel_pixels, text_extent

#: fractions of a panel kept free: title strip (top; more in a short panel, see :func:`title_strip`),
#: legend strip (right), margin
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
    return plotter.add_text(text, position=(MARGIN / 2, 1 - title_strip(plotter) * 0.8), viewport=True,
                            font_size=size, color=font_color(plotter), name="cavis-title")


def title_strip(plotter):
    """Fraction of the current panel's height kept for the title at its top.

    :data:`TITLE_STRIP`, or in a short panel (a side slice's) what the
    title's line needs.
    """
    _, height_px = panel_pixels(plotter)
    _, line_h = text_extent(plotter, "Ag", 2 * panel_font_size(plotter, 11))
    return max(TITLE_STRIP, (line_h / 0.8 + 2) / height_px)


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
    row = min((1 - title_strip(plotter) - 2 * MARGIN) / n_rows, 22 / height_px)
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

    ``entries`` are (label, color in 0..1) pairs, top to bottom; ``strip`` is
    the fraction of the panel's width kept for the legend at its right (e.g.
    from :func:`legend_strip`), which the labels' font shrinks to fit. VTK's
    legend box colors each label in its entry's color (unreadable for light
    colors) and places itself loosely; this one keeps to the strip. Returns
    the labels, top to bottom: text actors named ``cavis-legend-<row>``
    (their text is ``actor.GetInput()``).
    """
    width_px, _ = panel_pixels(plotter)
    x0 = 1 - strip + MARGIN / 2
    row, side_y, side_x = _legend_geometry(plotter, len(entries))
    top = 0.5 + row * len(entries) / 2
    size = _fitting_font(plotter, [label for label, _ in entries], panel_font_size(plotter, 9),
                         (1 - x0 - 1.6 * side_x - MARGIN / 4) * width_px)
    return [_swatch_row(plotter, r, label, color, x0, top - (r + 1) * row + (row - side_y) / 2, side_x, side_y, size)
            for r, (label, color) in enumerate(entries)]


def _swatch_row(plotter, r, label, color, x0, y, side_x, side_y, size):
    """One legend row: a bordered swatch at (``x0``, ``y``) (panel fractions) and its label; return the label."""
    import pyvista as pv
    from vtkmodules.vtkRenderingCore import vtkActor2D, vtkCoordinate, vtkPolyDataMapper2D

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
    return plotter.add_text(label, position=(x0 + 1.6 * side_x, y), viewport=True, font_size=size,
                            color=font_color(plotter), name=f"cavis-legend-{r}")


def add_color_bar(plotter, colors, lo, hi, title, strip=LEGEND_STRIP, *, below=()):
    """Draw a color bar of a continuous variable in the legend strip of the current panel.

    ``colors`` is the color table, uint8 RGB rows from ``lo`` (the bar's
    bottom) to ``hi`` (its top), the colors the panel's cells are drawn in;
    ``title`` names the variable and its unit; ``strip`` is the fraction of
    the panel's width kept for the bar at the right; ``below`` are legend
    rows (label, color in 0..1) drawn under it (e.g. the color of cells
    without a value). Returns the bar, a ``vtkScalarBarActor`` named
    ``cavis-colorbar`` whose lookup table holds ``colors``.
    """
    from vtkmodules.vtkCommonCore import vtkLookupTable
    from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor

    colors = np.asarray(colors, dtype=np.float64).reshape(-1, 3) / 255
    table = vtkLookupTable()
    table.SetNumberOfTableValues(len(colors))
    for i, c in enumerate(colors):
        table.SetTableValue(i, *c, 1.0)
    table.SetTableRange(float(lo), float(hi) if hi > lo else float(lo) + 1)
    table.Build()
    width_px, height_px = panel_pixels(plotter)
    x0 = 1 - strip + MARGIN / 2
    row, side_y, side_x = _legend_geometry(plotter, 5)
    size = panel_font_size(plotter, 9)
    bottom = MARGIN + (len(below) * row if below else 0.0)
    top = 1 - title_strip(plotter) - MARGIN / 2
    bar = vtkScalarBarActor()
    bar.SetLookupTable(table)
    bar.SetTitle(title)
    bar.SetNumberOfLabels(int(min(6, max(2, hi - lo + 1))))  # every age up to T_ext = 5
    bar.SetLabelFormat("%.0f" if float(hi - lo).is_integer() else "%.3g")
    bar.UnconstrainedFontSizeOn()
    bar.SetMaximumNumberOfColors(len(colors))
    for prop in (bar.GetLabelTextProperty(), bar.GetTitleTextProperty()):
        prop.SetColor(*font_color(plotter))
        prop.SetFontFamilyToArial()
        prop.SetFontSize(int(2 * size))
        prop.BoldOff()
        prop.ItalicOff()
        prop.ShadowOff()
    bar.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
    bar.GetPositionCoordinate().SetValue(x0, bottom)
    bar.SetWidth(1 - x0 - MARGIN / 4)
    bar.SetHeight(top - bottom)
    bar.SetBarRatio(min(0.5, 14 / max(1.0, (1 - x0) * width_px)))
    plotter.add_actor(bar, reset_camera=False, name="cavis-colorbar", pickable=False)
    for r, (label, color) in enumerate(below):
        _swatch_row(plotter, r, label, color, x0, MARGIN + (len(below) - 1 - r) * row + (row - side_y) / 2,
                    side_x, side_y, size)
    return bar
