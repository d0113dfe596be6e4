"""The light-volume ray marcher on OpenGL (needs OpenGL; see :mod:`cavis.gl`).

Public face of :mod:`cavis.render._vtk.march`: :class:`VTKMarchRenderer`, the
``"vtk-march"`` renderer (``render(metaballs) -> linear RGB``, plus
``light_volume(metaballs)`` and ``close()``), and :class:`MarchActor`, the
``vtkActor`` whose fragments march a :class:`~cavis.render.lightvolume.LightVolume`.
"""

from __future__ import annotations

from ._vtk.march import MarchActor, VTKMarchRenderer

__all__ = ["MarchActor", "VTKMarchRenderer"]
