"""Private modules of the VTK renderers; the public faces are :mod:`cavis.render.vtk_billboard` and :mod:`cavis.render.vtk_march`.

- :mod:`.blending` -- the two blend modes as data;
- :mod:`.shaders` -- the GLSL snippets;
- :mod:`.framebuffer` -- an offscreen window with a float or 8-bit color buffer and readback;
- :mod:`.camera` -- VTK cameras to and from the NumPy eye, sun view and scene camera;
- :mod:`.actor` -- the billboard ``vtkActor``;
- :mod:`.sunpass` -- the GPU sun passes;
- :mod:`.renderer` -- ``VTKBillboardRenderer``;
- :mod:`.quad` -- a screen-filling quad with a shader of cavis's own (composite, march);
- :mod:`.march` -- the light-volume march: ``MarchActor``, ``VTKMarchRenderer``;
- :mod:`.clouds` -- the clouds in a PyVista scene, billboards or march (``add_clouds``).
"""
