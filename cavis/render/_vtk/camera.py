"""Between ``vtkCamera`` and cavis's cameras: the one home of every conversion.

To VTK: :func:`set_eye` and :func:`set_orthographic` point a ``vtkCamera``
exactly where :mod:`cavis.render.camera` and :mod:`cavis.render.sunview`
say. The view transform is VTK's own look-at from position, focal point and
view up (the same orthonormal frame as the NumPy renderers); the projection
is set explicitly from the NumPy matrices, so VTK's aspect and clipping
heuristics play no part and pixel centers land on the same rays.
:func:`place_scene_camera` leaves VTK its own projection (an interactive
view). The other functions go from a ``vtkCamera`` to cavis.
"""

from __future__ import annotations

import numpy as np
from vtkmodules.vtkCommonMath import vtkMatrix4x4

from ..camera import EyeCamera


def _place(vtk_camera, position, forward, up, projection):
    vtk_camera.SetPosition(*position)
    vtk_camera.SetFocalPoint(*(np.asarray(position) + forward))
    vtk_camera.SetViewUp(*up)
    vtk_camera.SetParallelProjection(False)
    matrix = vtkMatrix4x4()
    matrix.DeepCopy(np.asarray(projection, dtype=np.float64).ravel().tolist())  # row-major, as SetElement(r, c)
    vtk_camera.SetExplicitProjectionTransformMatrix(matrix)
    vtk_camera.UseExplicitProjectionTransformMatrixOn()


def set_eye(vtk_camera, eye, centers, radius):
    """Make ``vtk_camera`` the :class:`~cavis.render.camera.EyeCamera` ``eye``, its far plane beyond every metaball.

    ``centers`` (N, 3) and ``radius`` D are the metaballs'.
    """
    near, far = eye.clipping_range(centers, radius)
    _place(vtk_camera, eye.position, eye.forward, eye.up, eye.projection_matrix(near, far))


def set_orthographic(vtk_camera, frame, centers, radius):
    """Make ``vtk_camera`` look along the sunlight over the square of the sun view ``frame``.

    NDC (-1, -1) is the frame's lower-left corner ``(a0, b0)``, (1, 1) the
    upper right; the camera sits nearer the sun than every billboard of
    ``centers`` (N, 3) and ``radius`` D.
    """
    t = centers @ frame.direction if len(centers) else np.zeros(1)
    a_mid, b_mid = frame.center
    start = float(t.min()) - 2.0 * radius - 1.0
    position = a_mid * frame.right + b_mid * frame.up + start * frame.direction
    depth = float(t.max()) - start + 2.0 * radius + 1.0
    near, far = 0.5, depth
    half = frame.side / 2.0
    m = np.zeros((4, 4))
    m[0, 0] = m[1, 1] = 1.0 / half
    m[2, 2] = -2.0 / (far - near)
    m[2, 3] = -(far + near) / (far - near)
    m[3, 3] = 1.0
    _place(vtk_camera, position, frame.direction, frame.up, m)


def place_scene_camera(vtk_camera, camera):
    """Point ``vtk_camera`` as the scene's :class:`~cavis.scene.Camera` says (position, focal point, up, angle or scale)."""
    vtk_camera.SetPosition(*camera.position)
    vtk_camera.SetFocalPoint(*camera.focal_point)
    vtk_camera.SetViewUp(*camera.up)
    vtk_camera.SetViewAngle(camera.fov)
    vtk_camera.SetParallelProjection(camera.projection == "orthographic")
    vtk_camera.SetParallelScale(camera.parallel_scale)


def eye_of(vtk_camera, width, height):
    """The :class:`~cavis.render.camera.EyeCamera` of a ``vtkCamera`` seen in a ``width`` x ``height`` viewport."""
    return EyeCamera.look_at(
        vtk_camera.GetPosition(), vtk_camera.GetFocalPoint(), vtk_camera.GetViewUp(),
        projection="orthographic" if vtk_camera.GetParallelProjection() else "perspective",
        fov=vtk_camera.GetViewAngle(), parallel_scale=vtk_camera.GetParallelScale(),
        width=width, height=height, near=vtk_camera.GetClippingRange()[0],
    )


def camera_key(vtk_camera, width, height):
    """What a ``vtkCamera``'s view of a ``width`` x ``height`` viewport depends on (equal keys, equal views)."""
    return (vtk_camera.GetPosition(), vtk_camera.GetFocalPoint(), vtk_camera.GetViewUp(),
            vtk_camera.GetViewAngle(), vtk_camera.GetParallelProjection(), vtk_camera.GetParallelScale(),
            vtk_camera.GetClippingRange(), vtk_camera.GetWindowCenter(), width, height)


def composite_projection(vtk_camera, width, height):
    """The camera's world-to-NDC matrix (view and projection) for a ``width`` x ``height`` viewport, (4, 4) float64."""
    m = vtk_camera.GetCompositeProjectionTransformMatrix(width / height, -1.0, 1.0)
    return np.array([[m.GetElement(r, c) for c in range(4)] for r in range(4)])


def inverse_projection(vtk_camera, width, height):
    """The inverse of :func:`composite_projection`: NDC to world (homogeneous)."""
    return np.linalg.inv(composite_projection(vtk_camera, width, height))
