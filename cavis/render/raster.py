"""Which pixels a square in the scene may cover: screen boxes and fragment lists.

Used by the NumPy billboard view pass (eye-facing billboards) and the ground
truth (the squares that bound each metaball's silhouette). A square is
given by its center, in-plane unit axes (u, v) and half-side h. Its screen
box is the bounding box of the projections of its corners after clipping
the square against the camera's near plane (a square entirely behind the
near plane gets an empty box), so a billboard that crosses the near plane
keeps the part in front of it. Boxes are in whole pixels (pixel centers
inside the projected bound) and clipped to the image.
"""

from __future__ import annotations

import numpy as np


def screen_boxes(camera, centers, u, v, half):
    """Pixel boxes ``(c0, c1, r0, r1)`` (inclusive, int64) covering each square's projection.

    Parameters
    ----------
    camera : cavis.render.camera.EyeCamera
    centers, u, v : numpy.ndarray
        (N, 3) square centers and in-plane unit axes.
    half : numpy.ndarray or float
        Half-sides (N,) or one for all.

    Returns
    -------
    c0, c1, r0, r1 : numpy.ndarray
        Empty boxes have ``c1 < c0`` or ``r1 < r0``.
    """
    half = np.broadcast_to(np.asarray(half, dtype=np.float64), (len(centers),))[:, None, None]
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)  # around the square
    corners = centers[:, None, :] + half * (signs[None, :, 0:1] * u[:, None, :] + signs[None, :, 1:2] * v[:, None, :])
    z = camera.depth(corners) - camera.near  # >= 0: in front of the near plane
    nxt = np.roll(np.arange(4), -1)
    z1, p1 = z[:, nxt], corners[:, nxt]
    # Sutherland-Hodgman against the near plane: kept corners and edge crossings
    with np.errstate(divide="ignore", invalid="ignore"):
        w = z / (z - z1)
    crossing = (z >= 0) != (z1 >= 0)
    cross_pts = corners + np.where(crossing, w, 0.0)[..., None] * (p1 - corners)
    pts = np.concatenate([corners, cross_pts], axis=1)  # (N, 8, 3)
    valid = np.concatenate([z >= 0, crossing], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        col, row, _ = camera.project(pts)
    cmin = np.where(valid, col, np.inf).min(axis=1)
    cmax = np.where(valid, col, -np.inf).max(axis=1)
    rmin = np.where(valid, row, np.inf).min(axis=1)
    rmax = np.where(valid, row, -np.inf).max(axis=1)
    # pixel centers are at integer col/row; a square wholly behind the near
    # plane has min = inf > max = -inf, an empty box
    c0 = np.clip(np.ceil(cmin), 0, camera.width).astype(np.int64)
    c1 = np.clip(np.floor(cmax), -1, camera.width - 1).astype(np.int64)
    r0 = np.clip(np.ceil(rmin), 0, camera.height).astype(np.int64)
    r1 = np.clip(np.floor(rmax), -1, camera.height - 1).astype(np.int64)
    return c0, c1, r0, r1


def fragments(boxes):
    """Every (square, pixel) pair of the boxes, squares in the given order.

    Parameters
    ----------
    boxes : tuple of numpy.ndarray
        ``(c0, c1, r0, r1)`` from :func:`screen_boxes`.

    Returns
    -------
    square, row, col : numpy.ndarray
        int64 arrays of equal length; pairs of one square are contiguous,
        row-major within it.
    """
    c0, c1, r0, r1 = boxes
    w = np.maximum(c1 - c0 + 1, 0)
    h = np.where(w > 0, np.maximum(r1 - r0 + 1, 0), 0)
    # one entry per (square, row), then one per pixel of that row
    row_square = np.repeat(np.arange(len(h)), h)
    row = r0[row_square] + (np.arange(len(row_square)) - np.repeat(np.cumsum(h) - h, h))
    width = w[row_square]
    square = np.repeat(row_square, width)
    col = np.arange(len(square)) - np.repeat(np.cumsum(width) - width - c0[row_square], width)
    return square, np.repeat(row, width), col
