"""The eye camera: the one definition of pixels, rays and projection.

Every renderer (NumPy billboards, the ground-truth ray marcher, the VTK
actor) uses these conventions, so they are fixed here once:

Frame
    ``forward = normalize(focal_point - position)``,
    ``right = normalize(forward x up)``, ``up' = right x forward`` (the given
    up made orthogonal; VTK's ``OrthogonalizeViewUp`` gives the same).
Pixels
    The image is ``height`` rows by ``width`` columns, row 0 at the *top*.
    Pixel (r, c) has its center at normalized device coordinates
    ``x = 2 (c + 0.5) / W - 1`` (right is +x) and ``y = 1 - 2 (r + 0.5) / H``
    (up is +y).
Perspective
    Vertical field of view ``fov`` (VTK's default view angle);
    ``t = tan(fov / 2)``, aspect ``a = W / H``. The ray of a pixel starts at
    ``position`` with direction ``normalize(forward + x a t right + y t up')``.
Orthographic
    ``parallel_scale`` is half the image height in world units (VTK's
    meaning). The ray of a pixel starts at
    ``position + x a s right + y s up'`` and runs along ``forward``.
Depth and clipping
    Depth is ``(p - position) . forward``. The near plane is at
    ``near = NEAR_FRACTION * |focal_point - position|`` for both projections;
    the far plane (:meth:`EyeCamera.clipping_range`) lies beyond every
    metaball so it never clips. A metaball whose center has depth <= 0 is
    behind the camera and is skipped; a billboard crossing the near plane is
    clipped there per pixel (only pixel rays that meet the billboard plane at
    depth >= near are drawn), exactly what OpenGL does with the same
    clipping range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NEAR_FRACTION = 1e-3
"""Near plane distance as a fraction of the position-to-focal-point distance."""


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


@dataclass(frozen=True, eq=False)
class EyeCamera:
    """The eye: position, orthonormal frame, projection and image size.

    Build it with :meth:`from_scene`. All vectors are float64 arrays of shape (3,).

    Attributes
    ----------
    position, forward, right, up : numpy.ndarray
        Eye position and its orthonormal frame (``up`` is orthogonalised).
    projection : str
        ``"perspective"`` or ``"orthographic"``.
    tan_half_fov : float
        ``tan(fov / 2)`` of the vertical field of view (perspective).
    parallel_scale : float
        Half the image height in world units (orthographic).
    width, height : int
        Image size in pixels.
    near : float
        Near plane depth.
    """

    position: np.ndarray
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    projection: str
    tan_half_fov: float
    parallel_scale: float
    width: int
    height: int
    near: float

    @classmethod
    def from_scene(cls, camera):
        """Build from a :class:`cavis.scene.Camera` (already validated)."""
        return cls.look_at(camera.position, camera.focal_point, camera.up, projection=camera.projection,
                           fov=camera.fov, parallel_scale=camera.parallel_scale,
                           width=camera.width, height=camera.height)

    @classmethod
    def look_at(cls, position, focal_point, up, *, projection, fov, parallel_scale, width, height, near=None):
        """Build from a look-at description (as a ``vtkCamera`` holds it).

        Parameters
        ----------
        position, focal_point, up : array_like
            (3,) each; ``up`` need not be orthogonal to the view direction.
        projection : {"perspective", "orthographic"}
        fov : float
            Vertical field of view in degrees (perspective).
        parallel_scale : float
            Half the image height in world units (orthographic).
        width, height : int
            Image size in pixels.
        near : float, optional
            Near plane depth; default ``NEAR_FRACTION * |focal_point - position|``.
        """
        position = np.asarray(position, dtype=np.float64)
        offset = np.asarray(focal_point, dtype=np.float64) - position
        forward = _unit(offset)
        right = _unit(np.cross(forward, up))
        return cls(
            position=position,
            forward=forward,
            right=right,
            up=np.cross(right, forward),
            projection=projection,
            tan_half_fov=float(np.tan(np.radians(fov) / 2.0)),
            parallel_scale=float(parallel_scale),
            width=int(width),
            height=int(height),
            near=NEAR_FRACTION * float(np.linalg.norm(offset)) if near is None else float(near),
        )

    @property
    def perspective(self):
        """True for a perspective camera."""
        return self.projection == "perspective"

    @property
    def aspect(self):
        """Width over height."""
        return self.width / self.height

    @property
    def half_extent(self):
        """(half width, half height) of the image at unit depth (perspective) or in world units (orthographic)."""
        h = self.tan_half_fov if self.perspective else self.parallel_scale
        return h * self.aspect, h

    def in_view(self, centers, radius):
        """Whether the sphere of radius ``radius`` about each center reaches into the view.

        The frustum's four side planes (through the eye for perspective,
        parallel for orthographic) and the near plane: a sphere entirely
        beyond one of them covers no pixel, so neither does a billboard of
        side ``2 radius`` facing the eye (its disc, where R > 0, lies in the
        sphere). Conservative: a kept sphere may still miss the image near
        a corner of the frustum.

        Parameters
        ----------
        centers : numpy.ndarray
            (N, 3) world positions.
        radius : float

        Returns
        -------
        numpy.ndarray
            (N,) bool.
        """
        rel = np.asarray(centers, dtype=np.float64).reshape(-1, 3) - self.position
        x, y, z = rel @ self.right, rel @ self.up, rel @ self.forward
        hx, hy = self.half_extent
        keep = z >= self.near - radius
        if self.perspective:
            for coord, h in ((x, hx), (y, hy)):
                # signed distance to the plane coord = h z, outward positive
                keep &= (np.abs(coord) - h * z) <= radius * np.sqrt(1.0 + h * h)
        else:
            keep &= (np.abs(x) <= hx + radius) & (np.abs(y) <= hy + radius)
        return keep

    def pixel_ndc(self):
        """NDC of the pixel centers: ``x`` of each column (W,), ``y`` of each row (H,)."""
        x = 2.0 * (np.arange(self.width) + 0.5) / self.width - 1.0
        y = 1.0 - 2.0 * (np.arange(self.height) + 0.5) / self.height
        return x, y

    def rays(self):
        """Origins and unit directions of every pixel's ray.

        Returns
        -------
        origins, directions : numpy.ndarray
            Shape (H, W, 3), float64. Perspective origins are all the eye.
        """
        x, y = self.pixel_ndc()
        hx, hy = self.half_extent
        offset = (x * hx)[None, :, None] * self.right + (y * hy)[:, None, None] * self.up
        if self.perspective:
            d = self.forward + offset
            d /= np.linalg.norm(d, axis=-1, keepdims=True)
            o = np.broadcast_to(self.position, d.shape)
        else:
            o = self.position + offset
            d = np.broadcast_to(self.forward, o.shape)
        return np.ascontiguousarray(o), np.ascontiguousarray(d)

    def depth(self, points):
        """Depth ``(p - position) . forward`` of points (..., 3)."""
        return (np.asarray(points, dtype=np.float64) - self.position) @ self.forward

    def project(self, points):
        """Continuous pixel coordinates of points in front of the eye.

        Parameters
        ----------
        points : array_like
            Shape (..., 3).

        Returns
        -------
        col, row, depth : numpy.ndarray
            Shape (...). Integer values of ``col``/``row`` are pixel centers
            (pixel (r, c) is centerd at col = c, row = r). Meaningful only
            where ``depth > 0`` for a perspective camera.
        """
        v = np.asarray(points, dtype=np.float64) - self.position
        z = v @ self.forward
        hx, hy = self.half_extent
        if self.perspective:
            with np.errstate(divide="ignore", invalid="ignore"):
                x = (v @ self.right) / (z * hx)
                y = (v @ self.up) / (z * hy)
        else:
            x = (v @ self.right) / hx
            y = (v @ self.up) / hy
        col = (x + 1.0) * (0.5 * self.width) - 0.5
        row = (1.0 - y) * (0.5 * self.height) - 0.5
        return col, row, z

    def clipping_range(self, centers, radius):
        """(near, far) for an OpenGL camera: ``far`` lies beyond every billboard.

        Parameters
        ----------
        centers : numpy.ndarray
            Metaball centers (N, 3).
        radius : float
            Metaball radius D.
        """
        far = self.near * 2.0
        if len(centers):
            far = max(far, float(self.depth(centers).max()) + 2.0 * radius + 1.0)
        return self.near, far

    def view_matrix(self):
        """The 4x4 OpenGL view matrix (world -> eye; the eye looks down -z)."""
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = self.right, self.up, -self.forward
        m[:3, 3] = -m[:3, :3] @ self.position
        return m

    def projection_matrix(self, near, far):
        """The 4x4 OpenGL projection matrix for this camera and clipping range."""
        hx, hy = self.half_extent
        m = np.zeros((4, 4))
        if self.perspective:
            m[0, 0], m[1, 1] = 1.0 / hx, 1.0 / hy
            m[2, 2] = -(far + near) / (far - near)
            m[2, 3] = -2.0 * far * near / (far - near)
            m[3, 2] = -1.0
        else:
            m[0, 0], m[1, 1] = 1.0 / hx, 1.0 / hy
            m[2, 2] = -2.0 / (far - near)
            m[2, 3] = -(far + near) / (far - near)
            m[3, 3] = 1.0
        return m

    def billboard_frames(self, centers):
        """Orientation of the eye-facing billboards of the view pass.

        A billboard is the square of side 2D centerd on its metaball in the
        plane through the center perpendicular to ``n`` = the unit vector from
        the center to the eye (for an orthographic camera ``n = -forward``
        for all). Its in-plane axes are ``u = normalize(up x n)`` (texture s
        coordinate, = ``right`` for a billboard straight ahead) and
        ``v = n x u`` (texture t coordinate, = ``up``); where ``up x n``
        vanishes (only for centers beside the eye, never visible) ``u = right``.

        Returns
        -------
        n, u, v : numpy.ndarray
            Each (N, 3), float64, unit.
        """
        centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        if self.perspective:
            n = self.position - centers
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        else:
            n = np.broadcast_to(-self.forward, centers.shape).copy()
        u = np.cross(self.up, n)
        norm = np.linalg.norm(u, axis=1, keepdims=True)
        bad = norm[:, 0] < 1e-9
        u = np.where(bad[:, None], self.right, u / np.where(bad[:, None], 1.0, norm))
        v = np.cross(n, u)
        return n, u, v

    def view_order(self, centers):
        """Drawing order of the view pass: farthest from the eye first.

        Distance is ``|c - position|`` (perspective) or the depth
        (orthographic); ties keep the metaballs' own order (stable sort).

        Returns
        -------
        numpy.ndarray
            Indices into ``centers`` (int64).
        """
        centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        if self.perspective:
            key = np.linalg.norm(centers - self.position, axis=1)
        else:
            key = self.depth(centers)
        return np.argsort(-key, kind="stable")
