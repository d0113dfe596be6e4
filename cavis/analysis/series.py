"""A sequence of states (e.g. from ``cavis simulate --save-every``) as slices over time.

:func:`montage` draws one slice panel per saved state into one picture;
:func:`animate` draws the same slice frame after frame into a GIF or MP4,
re-coloring one mesh in place.
"""

from __future__ import annotations

import math

from ..atomic import atomic_path
from ..errors import CavisError
from ._plotter import new_plotter, screenshot
from .slices import add_slice, add_title, slice_colors

ANIMATION_SUFFIXES = (".gif", ".mp4")


def _check(steps, states):
    steps = list(steps)
    if not states:
        raise CavisError("the series holds no states")
    if len(steps) != len(states):
        raise CavisError(f"{len(steps)} step numbers for {len(states)} states")
    return steps


def montage(steps, states, *, axis="z", index=0, variable="combined", columns=4, panel_size=(320, 240),
            spacing=1.0, origin=(0.0, 0.0, 0.0), out=None):
    """One slice panel per state, titled with its step.

    Parameters
    ----------
    steps : sequence of int
        Step number of each state.
    states : sequence of mapping
        Boolean arrays ``hum, act, cld, ext`` shaped (nx, ny, nz).
    axis, index, variable
        The slice (as in :func:`cavis.analysis.slices.slice_colors`).
    columns : int
        Panels per row.
    panel_size : tuple of int
        (width, height) of each panel.
    spacing, origin
        The lattice's geometry.
    out : str or os.PathLike, optional
        PNG to write.

    Returns
    -------
    numpy.ndarray
        The picture, uint8 RGB.
    """
    steps = _check(steps, states)
    if columns < 1:
        raise CavisError(f"columns must be >= 1, got {columns}")
    columns = min(columns, len(states))
    plotter = new_plotter((math.ceil(len(states) / columns), columns), panel_size)
    try:
        for n, (step, state) in enumerate(zip(steps, states)):
            plotter.subplot(*divmod(n, columns))
            add_slice(plotter, state, axis, index, variable, spacing=spacing, origin=origin,
                      title=f"step {step}  {variable} {axis}={index}")
        return screenshot(plotter, out)
    finally:
        plotter.close()


def animate(steps, states, out, *, axis="z", index=0, variable="combined", fps=4, panel_size=(400, 300),
            spacing=1.0, origin=(0.0, 0.0, 0.0)):
    """Write an animation of one slice through the series, one frame per state.

    Parameters
    ----------
    steps, states, axis, index, variable, panel_size, spacing, origin
        As in :func:`montage`.
    out : str or os.PathLike
        ``.gif`` or ``.mp4`` (written atomically).
    fps : float
        Frames per second.

    Returns
    -------
    int
        Number of frames written.
    """
    import imageio.v2 as imageio

    steps = _check(steps, states)
    suffix = str(out)[-4:].lower()
    if suffix not in ANIMATION_SUFFIXES:
        raise CavisError(f"animation must be .gif or .mp4, got {str(out)!r}")
    if not fps > 0:
        raise CavisError(f"fps must be > 0, got {fps!r}")
    # even sizes: the H.264 encoder works on 2 x 2 chroma blocks
    width, height = (2 * math.ceil(v / 2) for v in panel_size)
    plotter = new_plotter((1, 1), (width, height))
    try:
        mesh = add_slice(plotter, states[0], axis, index, variable, spacing=spacing, origin=origin)
        frames = []
        for step, state in zip(steps, states):
            mesh.cell_data["rgb"] = slice_colors(state, axis, index, variable).reshape(-1, 3, order="F")
            add_title(plotter, f"step {step}  {variable} {axis}={index}")
            frames.append(screenshot(plotter))
    finally:
        plotter.close()
    with atomic_path(out) as tmp:
        if suffix == ".gif":
            imageio.mimwrite(tmp, frames, format="GIF", duration=1000 / fps, loop=0)
        else:
            imageio.mimwrite(tmp, frames, format="FFMPEG", fps=fps, macro_block_size=2)
    return len(frames)
