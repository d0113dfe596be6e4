"""Analysis of the automaton's dynamics: PyVista views and cloud statistics.

Data functions return PyVista objects (:func:`to_pyvista`, :func:`isosurface`,
:func:`cloud_voxels`) or dicts of NumPy arrays (:func:`statistics`); view
functions (:func:`view`, :func:`montage`, :func:`animate`, the plots) draw
offscreen and write PNG. Modules are named apart from the functions they
export, so importing one never hides a public function. Statistics need only NumPy and SciPy;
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
    "slice_colors": "slices",
    "cloud_voxels": "slices",
    "isosurface": "surfaces",
    "view": "panels",
    "build_view": "panels",
    "montage": "series",
    "animate": "series",
    "statistics": "stats",
    "series_statistics": "stats",
    "frame_statistics": "stats",
    "plane_statistics": "stats",
    "cloud_sizes": "stats",
    "label_clouds": "stats",
    "size_distribution": "stats",
    "write_csv": "stats",
    "plot_timeseries": "plots",
    "plot_size_distribution": "plots",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
