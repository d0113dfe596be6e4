"""The VTK billboard renderer and actor (needs OpenGL; see :mod:`cavis.gl`).

Public face of :mod:`cavis.render._vtk`:

- :class:`VTKBillboardRenderer` -- the ``"vtk"`` renderer, with the interface
  every renderer has (``render(metaballs) -> linear RGB``), plus
  ``sun_light(metaballs)`` and ``close()``;
- :class:`BillboardActor` -- the ``vtkActor`` drawing billboards with float
  per-billboard attributes and a custom shader, usable in a PyVista plotter;
- :data:`BLEND_MODES` -- the passes' GL blend functions, as data;
- :class:`GPUSunPass` -- the ``"paper"`` and ``"slabs"`` sun passes on the GPU.
"""

from __future__ import annotations

from ._vtk.actor import BillboardActor
from ._vtk.blending import BLEND_MODES
from ._vtk.renderer import VTKBillboardRenderer
from ._vtk.sunpass import GPUSunPass

__all__ = ["BLEND_MODES", "BillboardActor", "GPUSunPass", "VTKBillboardRenderer"]
