"""World-unit axes of the analysis panels: round ticks and upright labels of a fixed pixel size.

Axes span the lattice's bounds (cell faces): a slice's two in-plane axes
(:func:`add_plane_axes`) and three axes of the oblique views (:func:`add_box_axes`), their
labels anchored in world coordinates so they follow the camera (docs/analysis.md, 'Views').
PyVista's own :meth:`pyvista.Plotter.show_bounds` rotates its labels and overlaps them at the
corners of small panels; call it yourself, with ``axes=False``, if you prefer it. Under
vertical exaggeration (:func:`~cavis.analysis.add_slice`) the labels show true world z.
"""

from __future__ import annotations

import numpy as np

from ._plotter import drawn_bounds, font_color, panel_pixels, project, text_extent
from .annotate import MARGIN, panel_font_size, strip_width, title_strip

#: slice axis -> the two in-plane axes (horizontal, vertical) as the slice is seen
PLANE_AXES = {"z": (0, 1), "y": (0, 2), "x": (1, 2)}

#: pixels of the slice axes: tick length, gap between the slice and its axes and between texts
TICK_PX = 4
GAP_PX = 3


#: fewest and most ticks on an axis (where the axis is too short for the fewest, the labels shrink)
MIN_TICKS, MAX_TICKS = 4, 8
#: smallest font of tick labels that shrink to fit a short axis
MIN_FONT = 6
#: the tick steps (times a power of ten) the locator may take
STEPS = (1, 2, 2.5, 5, 10)


def nice_ticks(lo, hi, max_ticks=MAX_TICKS):
    """Round tick values within [lo, hi], by matplotlib's ``matplotlib.ticker.MaxNLocator``.

    Steps of 1, 2, 2.5 or 5 times a power of ten, at least :data:`MIN_TICKS` ticks, the most up
    to ``max_ticks`` (more where no step gives so few: 0 to 255.5 takes 6 ticks of 50 when asked
    for 4). Returns the tick values, ascending, and the decimals that print them exactly.
    """
    from matplotlib.ticker import MaxNLocator

    lo, hi = float(lo), float(hi)
    span = hi - lo
    if not span > 0:
        return np.array([lo]), 3
    values = None
    for nbins in range(max(int(max_ticks), MIN_TICKS) - 1, 0, -1):
        ticks = MaxNLocator(nbins=nbins, steps=list(STEPS), min_n_ticks=MIN_TICKS).tick_values(lo, hi)
        ticks = ticks[(ticks >= lo - 1e-9 * span) & (ticks <= hi + 1e-9 * span)]
        if values is None or len(ticks) < len(values):
            values = ticks
        if len(values) <= max_ticks:
            break
    step = float(np.min(np.diff(values))) if len(values) > 1 else span
    values = np.where(np.abs(values) < 1e-9 * step, 0.0, values)
    decimals = next(d for d in range(10) if abs(round(step * 10**d) - step * 10**d) < 1e-6) if step > 0 else 3
    return values, decimals


def _tick_labels(values, decimals):
    return [f"{v:.{decimals}f}" for v in values]


def _fitting_ticks(plotter, lo, hi, length_px, font_size, *, side_by_side):
    """Ticks on [lo, hi] whose labels fit ``length_px`` pixels: the most of 4 to 8, at the largest font.

    Labels side by side (along a horizontal axis) need their widest width and
    a font size each, labels stacked (along any other) their height and 2
    pixels. Where even :data:`MIN_TICKS` do not fit, the font shrinks (down
    to :data:`MIN_FONT`). Returns the values, their labels and the font size.
    """
    for size in range(int(font_size), MIN_FONT - 1, -1):
        _, line_h = text_extent(plotter, "0.5", size)
        for max_ticks in range(MAX_TICKS, MIN_TICKS - 1, -1):
            values, decimals = nice_ticks(lo, hi, max_ticks)
            labels = _tick_labels(values, decimals)
            if side_by_side:
                need = max(text_extent(plotter, t, size)[0] for t in labels) + size
            else:
                need = line_h + 2
            if len(values) * need <= length_px:
                return values, labels, size
    return values, labels, MIN_FONT


def _axes_font_size(plotter):
    """Font size of the axes' labels and names: the panel's, at least 7."""
    return max(7, panel_font_size(plotter, 12))


def _add_axis_lines(plotter, segments):
    """One line actor, ``cavis-axes-line``, of the axes' ``segments`` ((start, end) world points)."""
    import pyvista as pv

    points = np.array([p for segment in segments for p in segment])
    lines = np.array([(2, 2 * i, 2 * i + 1) for i in range(len(segments))]).ravel()
    return plotter.add_mesh(pv.PolyData(points, lines=lines), color=font_color(plotter), line_width=1,
                            lighting=False, reset_camera=False, pickable=False, name="cavis-axes-line")


def plane_axes_layout(plotter, lattice, axis, legend):
    """Ticks, labels and margins of the two in-plane axes of a slice panel.

    Returns
    -------
    dict
        ``ticks`` (h and v: values and labels, 4 to 8 each), ``margins``
        (left, bottom pixels), ``font_size`` (of the axis names) and
        ``tick_fonts`` (h and v: of the tick labels, smaller where a short
        axis needs it).
    """
    h_axis, v_axis = PLANE_AXES[axis]
    b = np.asarray(lattice, dtype=np.float64).reshape(3, 2)
    drawn = np.asarray(drawn_bounds(plotter, lattice)).reshape(3, 2)
    extent = drawn[:, 1] - drawn[:, 0]
    fs = _axes_font_size(plotter)
    width_px, height_px = panel_pixels(plotter)
    _, line_h = text_extent(plotter, "0.5", fs)
    name_w, name_h = text_extent(plotter, "xyz"[v_axis], fs)
    bottom = TICK_PX + GAP_PX + line_h + GAP_PX + name_h + GAP_PX
    left = 4 * fs  # first guess, refined once the vertical labels are known
    for _ in range(2):
        free_w = (1 - 2 * MARGIN - strip_width(legend)) * width_px - left
        free_h = (1 - title_strip(plotter) - 2 * MARGIN) * height_px - bottom
        scale = max(min(free_w / extent[h_axis], free_h / extent[v_axis]), 1e-9)
        v_values, v_labels, v_font = _fitting_ticks(plotter, *b[v_axis], scale * extent[v_axis], fs,
                                                    side_by_side=False)
        label_w = max(text_extent(plotter, t, v_font)[0] for t in v_labels)
        needed = TICK_PX + GAP_PX + label_w + GAP_PX + name_w + GAP_PX
        if needed <= left:
            break
        left = needed
    h_values, h_labels, h_font = _fitting_ticks(plotter, *b[h_axis], scale * extent[h_axis], fs, side_by_side=True)
    return {"ticks": {"h": (h_values, h_labels), "v": (v_values, v_labels)}, "margins": (left, bottom),
            "font_size": fs, "tick_fonts": {"h": h_font, "v": v_font}}


def _world_text(plotter, text, point, offset, *, font_size, justify, name):
    """A text actor of fixed pixel size at world ``point`` shifted by ``offset`` pixels."""
    from vtkmodules.vtkRenderingCore import vtkCoordinate, vtkTextActor

    actor = vtkTextActor()
    actor.SetInput(text)
    prop = actor.GetTextProperty()
    prop.SetFontSize(int(font_size))
    prop.SetColor(*font_color(plotter))
    prop.SetFontFamilyToArial()
    horizontal, vertical = justify
    getattr(prop, f"SetJustificationTo{horizontal}")()
    getattr(prop, f"SetVerticalJustificationTo{vertical}")()
    reference = vtkCoordinate()
    reference.SetCoordinateSystemToWorld()
    reference.SetValue(*(float(v) for v in point))
    position = actor.GetPositionCoordinate()
    position.SetCoordinateSystemToDisplay()
    position.SetReferenceCoordinate(reference)
    position.SetValue(float(offset[0]), float(offset[1]))
    plotter.add_actor(actor, reset_camera=False, name=name, pickable=False)
    return actor


def add_plane_axes(plotter, lattice, axis, plane, *, layout, pixels_per_unit):
    """Draw the two in-plane world axes of a slice along its bottom and left edges.

    The axes span the in-plane ranges of ``lattice``, the lattice's (true)
    world bounds, for the slice at world coordinate ``plane`` along ``axis``,
    with the ``layout`` of :func:`plane_axes_layout` and the
    ``pixels_per_unit`` (drawn) of :func:`~cavis.analysis.framing.frame_slice`.

    Returns
    -------
    dict
        ``lines`` (the actor of the axis lines and ticks, in true world
        coordinates, scaled like the slice), ``labels`` (``{"x": [(value,
        text actor), ...], ...}``, text actors positioned in drawn
        coordinates) and ``ranges`` (``{"x": (lo, hi), ...}``, true world).
        Actors are named ``cavis-axes-line``, ``cavis-axes-label-<axis>-<i>``
        and ``cavis-axes-title-<axis>``.
    """
    h_axis, v_axis = PLANE_AXES[axis]
    a = "xyz".index(axis)
    b = np.asarray(lattice, dtype=np.float64).reshape(3, 2)
    scale = np.asarray(plotter.renderer.scale, dtype=np.float64)
    fs = layout["font_size"]
    unit = 1.0 / (pixels_per_unit * scale)  # true world length of one pixel along each axis

    def point(h, v):
        p = np.empty(3)
        p[h_axis], p[v_axis], p[a] = h, v, plane
        return p

    h_base = b[v_axis, 0] - GAP_PX * unit[v_axis]  # the horizontal axis' line, just below the slice
    v_base = b[h_axis, 0] - GAP_PX * unit[h_axis]  # the vertical axis' line, just left of it
    segments = [(point(b[h_axis, 0], h_base), point(b[h_axis, 1], h_base)),
                (point(v_base, b[v_axis, 0]), point(v_base, b[v_axis, 1]))]
    labels = {"xyz"[h_axis]: [], "xyz"[v_axis]: []}
    h_values, h_texts = layout["ticks"]["h"]
    for i, (value, text) in enumerate(zip(h_values, h_texts)):
        segments.append((point(value, h_base), point(value, h_base - TICK_PX * unit[v_axis])))
        anchor = point(value, h_base) * scale
        actor = _world_text(plotter, text, anchor, (0, -(TICK_PX + GAP_PX)), font_size=layout["tick_fonts"]["h"],
                            justify=("Centered", "Top"), name=f"cavis-axes-label-{'xyz'[h_axis]}-{i}")
        labels["xyz"[h_axis]].append((float(value), actor))
    v_values, v_texts = layout["ticks"]["v"]
    for i, (value, text) in enumerate(zip(v_values, v_texts)):
        segments.append((point(v_base, value), point(v_base - TICK_PX * unit[h_axis], value)))
        anchor = point(v_base, value) * scale
        actor = _world_text(plotter, text, anchor, (-(TICK_PX + GAP_PX), 0), font_size=layout["tick_fonts"]["v"],
                            justify=("Right", "Centered"), name=f"cavis-axes-label-{'xyz'[v_axis]}-{i}")
        labels["xyz"[v_axis]].append((float(value), actor))
    line_actor = _add_axis_lines(plotter, segments)
    # axis names: below the horizontal labels, left of the vertical ones
    _, line_h = text_extent(plotter, "0.5", fs)
    label_w = max((text_extent(plotter, t, layout["tick_fonts"]["v"])[0] for t in v_texts), default=0)
    _world_text(plotter, "xyz"[h_axis], point(b[h_axis].mean(), h_base) * scale,
                (0, -(TICK_PX + 2 * GAP_PX + line_h)), font_size=fs, justify=("Centered", "Top"),
                name=f"cavis-axes-title-{'xyz'[h_axis]}")
    _world_text(plotter, "xyz"[v_axis], point(v_base, b[v_axis].mean()) * scale,
                (-(TICK_PX + 2 * GAP_PX + label_w), 0), font_size=fs, justify=("Right", "Centered"),
                name=f"cavis-axes-title-{'xyz'[v_axis]}")
    ranges = {"xyz"[h_axis]: tuple(b[h_axis]), "xyz"[v_axis]: tuple(b[v_axis])}
    return {"lines": line_actor, "labels": labels, "ranges": ranges}


def _box_edges(plotter, bounds):
    """The three box edges the axes of an oblique view run along, and the direction their ticks point.

    Returns
    -------
    dict
        axis name -> (the edge's fixed coordinates as {array axis: value},
        tick direction as a unit vector): x along the bottom edge nearest the
        camera, y along the bottom edge on the camera's side, z up the
        vertical edge at the box's left.
    """
    b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    center = b.mean(axis=1)
    eye = np.asarray(plotter.camera.position, dtype=np.float64) - center
    near = [int(eye[a] > 0) for a in range(3)]  # index of the bound nearer the camera, per axis
    bottom = 1 - near[2]
    down = np.array([0.0, 0.0, -1.0 if bottom == 0 else 1.0])
    x_side = np.zeros(3)
    x_side[0] = -1.0 if near[0] else 1.0
    return {
        "x": ({1: b[1, near[1]], 2: b[2, bottom]}, down),
        "y": ({0: b[0, near[0]], 2: b[2, bottom]}, down),
        "z": ({0: b[0, 1 - near[0]], 1: b[1, near[1]]}, x_side),
    }


def box_axes_margins(plotter, bounds):
    """Pixels (left, right, bottom) the box axes' labels need beside the fitted box."""
    fs = _axes_font_size(plotter)
    b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    _, line_h = text_extent(plotter, "0.5", fs)
    z_w, y_w = (max(text_extent(plotter, t, fs)[0] for t in _tick_labels(*nice_ticks(*b[a]))) for a in (2, 1))
    return (2 * GAP_PX + z_w + text_extent(plotter, "z", fs)[0] + 2 * GAP_PX,
            GAP_PX + y_w + GAP_PX,
            2 * (GAP_PX + line_h) + GAP_PX)


def add_box_axes(plotter, bounds, *, outer=None):
    """World-unit axes along three edges of ``bounds`` in the current (oblique) panel.

    Call it once the camera is set (:func:`~cavis.analysis.framing.view_oblique`):
    the edges are the outer ones as seen from the camera. Tick labels sit at
    round world values, upright and of a fixed pixel size, anchored in world
    coordinates (they follow the camera), each pushed outward from the box on
    screen.

    ``outer`` (bounds containing ``bounds``, e.g. with surfaces reaching out
    of the lattice) moves the edges out to that box, so the labels do not
    cover what is drawn there; the ticks still span ``bounds``.

    Returns
    -------
    dict
        ``lines`` (the actor of the ticks, true world coordinates),
        ``labels`` (``{"x": [(value, text actor), ...], ...}``), ``ranges``
        (``{"x": (lo, hi), ...}``, the bounds). Actors are named
        ``cavis-axes-line``, ``cavis-axes-label-<axis>-<i>`` and
        ``cavis-axes-title-<axis>``.
    """
    b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
    o = b if outer is None else np.asarray(outer, dtype=np.float64).reshape(3, 2)
    scale = np.asarray(plotter.renderer.scale, dtype=np.float64)
    fs = _axes_font_size(plotter)
    _, line_h = text_extent(plotter, "0.5", fs)
    center_px = project(plotter, o.mean(axis=1) * scale)[0]
    tick_len = 0.03 * float(np.max(b[:, 1] - b[:, 0]))
    segments, labels = [], {}

    def outward(anchor):
        """Unit screen direction from the box's projected center to ``anchor`` (world, drawn)."""
        d = project(plotter, anchor)[0] - center_px
        n = np.linalg.norm(d)
        return d / n if n > 0 else np.array([0.0, -1.0])

    def justify(direction):
        horizontal = "Left" if direction[0] > 0.5 else "Right" if direction[0] < -0.5 else "Centered"
        vertical = "Bottom" if direction[1] > 0.5 else "Top" if direction[1] < -0.5 else "Centered"
        return horizontal, vertical

    for name, (fixed, tick_dir) in _box_edges(plotter, o).items():
        a = "xyz".index(name)
        # as many ticks as fit the edge's length on screen
        ends = [np.array([value if k == a else fixed[k] for k in range(3)], dtype=np.float64) for value in b[a]]
        length_px = float(np.linalg.norm(np.subtract(*project(plotter, np.array(ends) * scale))))
        values, texts, tick_fs = _fitting_ticks(plotter, *b[a], length_px, fs, side_by_side=name == "x")
        labels[name] = []
        segments.append(tuple(ends))  # the axis line, over the lattice's range (on the outline unless moved out)
        for i, (value, text) in enumerate(zip(values, texts)):
            p = ends[0].copy()
            p[a] = value
            q = p + tick_len * tick_dir
            segments.append((p, q))
            direction = outward(q * scale)
            actor = _world_text(plotter, text, q * scale, GAP_PX * direction, font_size=tick_fs,
                                justify=justify(direction), name=f"cavis-axes-label-{name}-{i}")
            labels[name].append((float(value), actor))
        middle = (ends[0] + ends[1]) / 2 + tick_len * tick_dir
        direction = outward(middle * scale)
        label_w = max(text_extent(plotter, t, tick_fs)[0] for t in texts)
        offset = GAP_PX + (label_w if abs(direction[0]) > 0.5 else line_h) + 2 * GAP_PX
        _world_text(plotter, name, middle * scale, offset * direction, font_size=fs, justify=justify(direction),
                    name=f"cavis-axes-title-{name}")
    line_actor = _add_axis_lines(plotter, segments)
    return {"lines": line_actor, "labels": labels, "ranges": {n: tuple(b[a]) for a, n in enumerate("xyz")}}
