"""The sun-view frame: the orthographic "eye at the sun" of the sun passes.

The direction ``d``, the basis (``right``, ``up``), the sun depth ``t = p . d`` and the drawing
order are those of docs/method.md ('The sun pass'); the basis is a VTK camera with direction of
projection ``d`` and view-up ``(0, 0, 1)``, or ``(0, 1, 0)`` where ``|d_z| > 1 - 1e-9``. Further
conventions, shared by the NumPy sun passes and the VTK actor:

Extent
    The buffer is *square*: the bounding box of the centers' coordinates
    ``(a, b) = (p . right, p . up)`` grown by D on every side, made square
    (side ``L`` = the longer side) about the box's center. ``resolution`` x
    ``resolution`` pixels of side ``L / resolution``. An empty set gives a
    box of side 2 about the origin.
Pixels
    Pixel ``(i, j)`` (column i along ``right``, row j along ``up``, j = 0 at
    the *bottom*: OpenGL window coordinates, as ``glReadPixels(i, j)``)
    covers ``a0 + [i, i + 1) * pixel`` by ``b0 + [j, j + 1) * pixel``; its
    center is at ``(a0 + (i + 0.5) pixel, b0 + (j + 0.5) pixel)``. The pixel
    containing a center is ``floor((a - a0) / pixel)`` clamped to the buffer.
Billboards
    Sun-facing billboards are squares of side 2D in the plane perpendicular
    to ``d``, their texture s axis along ``right`` and t axis along ``up``.
    A billboard covers the pixels whose centers lie in its square.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def sun_basis(direction):
    """(d, right, up) of the sun view for the light's direction of travel ``direction``."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    ref = np.array([0.0, 1.0, 0.0]) if abs(d[2]) > 1.0 - 1e-9 else np.array([0.0, 0.0, 1.0])
    right = np.cross(d, ref)
    right /= np.linalg.norm(right)
    return d, right, np.cross(right, d)


@dataclass(frozen=True, eq=False)
class SunView:
    """The sun-view orthographic frame and its square pixel buffer.

    Attributes
    ----------
    direction, right, up : numpy.ndarray
        The light's direction of travel ``d`` and the buffer's axes.
    a0, b0 : float
        (right, up) coordinates of the buffer's lower-left corner.
    pixel : float
        Pixel side in world units.
    resolution : int
        Pixels on each side.
    """

    direction: np.ndarray
    right: np.ndarray
    up: np.ndarray
    a0: float
    b0: float
    pixel: float
    resolution: int

    @classmethod
    def from_centers(cls, direction, centers, radius, resolution):
        """The frame that covers every billboard of ``centers`` (N, 3) with radius D."""
        d, right, up = sun_basis(direction)
        centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        if len(centers):
            a, b = centers @ right, centers @ up
            lo = np.array([a.min(), b.min()]) - radius
            hi = np.array([a.max(), b.max()]) + radius
        else:
            lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
        side = float((hi - lo).max())
        mid = 0.5 * (lo + hi)
        return cls(d, right, up, float(mid[0] - side / 2), float(mid[1] - side / 2), side / resolution, int(resolution))

    @property
    def side(self):
        """Side of the square buffer in world units."""
        return self.pixel * self.resolution

    @property
    def center(self):
        """(a, b) of the buffer's center."""
        return self.a0 + self.side / 2, self.b0 + self.side / 2

    def coords(self, points):
        """Sun-view coordinates ``(a, b, t)`` of points (..., 3): along right, up, and the sun depth."""
        p = np.asarray(points, dtype=np.float64)
        return p @ self.right, p @ self.up, p @ self.direction

    def pixel_of(self, points):
        """Pixel ``(i, j)`` (int64 arrays) containing each point's projection, clamped to the buffer."""
        a, b, _ = self.coords(points)
        last = self.resolution - 1
        i = np.clip(np.floor((a - self.a0) / self.pixel), 0, last).astype(np.int64)
        j = np.clip(np.floor((b - self.b0) / self.pixel), 0, last).astype(np.int64)
        return i, j

    def pixel_center(self, i, j):
        """(a, b) of the centers of pixels ``(i, j)``."""
        return self.a0 + (np.asarray(i) + 0.5) * self.pixel, self.b0 + (np.asarray(j) + 0.5) * self.pixel

    def order(self, centers):
        """Sun-pass drawing order: nearest the sun (smallest t) first, stable. Indices (int64)."""
        t = np.asarray(centers, dtype=np.float64).reshape(-1, 3) @ self.direction
        return np.argsort(t, kind="stable")
