"""Point a ``vtkCamera`` exactly where :mod:`cavis.render.camera` and :mod:`cavis.render.sunview` say.

The view transform is VTK's own look-at from position, focal point and view
up (the same orthonormal frame as the NumPy renderers); the projection is set
explicitly from the NumPy matrices, so VTK's aspect and clipping heuristics
play no part and pixel centers land on the same rays.
"""

from __future__ import annotations

import numpy as np
from vtkmodules.vtkCommonMath import vtkMatrix4x4


def _matrix(m):
    out = vtkMatrix4x4()
    for r in range(4):
        for c in range(4):
            out.SetElement(r, c, float(m[r, c]))
    return out


def _place(vtk_camera, position, forward, up, projection):
    vtk_camera.SetPosition(*position)
    vtk_camera.SetFocalPoint(*(np.asarray(position) + forward))
    vtk_camera.SetViewUp(*up)
    vtk_camera.SetParallelProjection(False)
    vtk_camera.SetExplicitProjectionTransformMatrix(_matrix(projection))
    vtk_camera.UseExplicitProjectionTransformMatrixOn()


def set_eye(vtk_camera, eye, centers, radius):
    """Make ``vtk_camera`` the :class:`~cavis.render.camera.EyeCamera` ``eye``.

    Parameters
    ----------
    vtk_camera : vtkCamera
    eye : cavis.render.camera.EyeCamera
    centers : numpy.ndarray
        (N, 3) metaball centers: the far plane lies beyond all of them.
    radius : float
        D.
    """
    near, far = eye.clipping_range(centers, radius)
    _place(vtk_camera, eye.position, eye.forward, eye.up, eye.projection_matrix(near, far))


def set_orthographic(vtk_camera, frame, centers, radius):
    """Make ``vtk_camera`` look along the sunlight over the square of a sun-view frame.

    Parameters
    ----------
    vtk_camera : vtkCamera
    frame : cavis.render.sunview.SunView
        NDC (-1, -1) is the lower-left corner ``(a0, b0)``; (1, 1) the upper right.
    centers : numpy.ndarray
        (N, 3): the camera sits nearer the sun than every billboard.
    radius : float
        D.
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
