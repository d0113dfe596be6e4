"""Analysis of the automaton's dynamics: PyVista views and cloud statistics.

Data functions return PyVista objects (:func:`to_pyvista`, :func:`isosurface`,
:func:`cloud_voxels`) or dicts of NumPy arrays (:func:`statistics`); view
functions draw offscreen and write PNG. Statistics need only NumPy and SciPy;
the PyVista parts are imported on first use, so ``import cavis.analysis``
needs no OpenGL.
"""

from __future__ import annotations

import importlib

# public name -> module that defines it, imported on first access
_LAZY = {
    "to_pyvista": "convert",
    "lattice_grid": "convert",
    "density_image": "convert",
    "slice_colours": "slices",
    "cloud_voxels": "slices",
    "isosurface": "isosurface",
    "statistics": "stats",
    "series_statistics": "stats",
    "frame_statistics": "stats",
    "plane_statistics": "stats",
    "cloud_sizes": "stats",
    "label_clouds": "stats",
    "size_distribution": "stats",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
