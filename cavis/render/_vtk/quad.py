"""A screen-filling quad whose fragments run a shader of cavis's own.

The clouds' composite (:mod:`cavis.render._vtk.clouds`) and the light-volume
march (:mod:`cavis.render._vtk.march`) are both one such quad: two
triangles whose vertices carry their own clip position (attribute
``cavisNDC``), so VTK's camera transforms do not move them, plus two
degenerate triangles (no fragments) whose four points, with the quad's
four, are the eight points the prop's bounds come from (the caller sets
them with :func:`set_box`, e.g. to the clouds' box).
"""

from __future__ import annotations

import numpy as np

from ...gl import require_gl
from . import shaders

require_gl()

from vtkmodules.vtkCommonCore import vtkFloatArray, vtkPoints  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkDataObject, vtkPolyData  # noqa: E402
from vtkmodules.vtkRenderingOpenGL2 import vtkOpenGLPolyDataMapper  # noqa: E402


def screen_quad(actor, fragment_dec, fragment_impl):
    """Give the ``vtkActor`` ``actor`` the quad and a mapper whose fragment shader is ours.

    ``fragment_dec`` and ``fragment_impl`` replace ``//VTK::Normal::Dec`` and
    ``//VTK::Light::Impl`` in VTK's polydata fragment shader. Returns the
    quad's ``vtkPolyData``, its eight points on the corners of [-1, 1]^3
    until :func:`set_box` moves them, and the mapper.
    """
    poly = vtkPolyData()
    ndc = vtkFloatArray()
    ndc.SetName("cavisNDC")
    ndc.SetNumberOfComponents(2)
    for x, y in [(-1, -1), (1, -1), (1, 1), (-1, 1)] + [(0, 0)] * 4:
        ndc.InsertNextTuple2(x, y)
    set_box(poly, -np.ones(3), np.ones(3))
    poly.GetPointData().AddArray(ndc)
    cells = vtkCellArray()
    for tri in ((0, 1, 2), (0, 2, 3), (4, 5, 6), (4, 6, 7)):
        cells.InsertNextCell(3, tri)
    poly.SetPolys(cells)
    mapper = vtkOpenGLPolyDataMapper()
    mapper.SetInputData(poly)
    mapper.ScalarVisibilityOff()
    mapper.MapDataArrayToVertexAttribute("cavisNDC", "cavisNDC", vtkDataObject.FIELD_ASSOCIATION_POINTS, -1)
    actor.SetMapper(mapper)
    actor.GetProperty().LightingOff()
    sp = actor.GetShaderProperty()
    sp.AddVertexShaderReplacement("//VTK::Normal::Dec", True, shaders.QUAD_VERTEX_DEC, False)
    sp.AddVertexShaderReplacement("//VTK::CustomEnd::Impl", True, shaders.QUAD_VERTEX_IMPL, False)
    sp.AddFragmentShaderReplacement("//VTK::Normal::Dec", True, fragment_dec, False)
    sp.AddFragmentShaderReplacement("//VTK::Light::Impl", True, fragment_impl, False)
    return poly, mapper


#: Half the extent a box of :func:`set_box` keeps along an axis where it has none.
MIN_HALF_EXTENT = 1e-3


def set_box(poly, lo, hi):
    """Put the eight points of a :func:`screen_quad` on the corners of the box [lo, hi] (its bounds).

    Along an axis where ``lo == hi`` the box is widened by
    :data:`MIN_HALF_EXTENT` each way: VTK 9.5 does not draw a prop whose
    bounds have no extent (9.6 and later do).
    """
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    flat = hi <= lo
    lo, hi = np.where(flat, lo - MIN_HALF_EXTENT, lo), np.where(flat, lo + MIN_HALF_EXTENT, hi)
    points = vtkPoints()
    for k in range(8):
        points.InsertNextPoint([(hi if k >> axis & 1 else lo)[axis] for axis in range(3)])
    poly.SetPoints(points)
    poly.Modified()
