"""Private modules of the VTK billboard renderer; the public face is :mod:`cavis.render.vtk_billboard`.

- :mod:`.blending` -- the two blend modes as data;
- :mod:`.shaders` -- the GLSL snippets;
- :mod:`.framebuffer` -- an offscreen window with a float or 8-bit color buffer and readback;
- :mod:`.camera` -- VTK cameras matching the NumPy eye and sun view;
- :mod:`.actor` -- the billboard ``vtkActor``;
- :mod:`.sunpass` -- the GPU sun passes;
- :mod:`.renderer` -- ``VTKBillboardRenderer``.
"""
