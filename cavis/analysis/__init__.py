"""Analysis of the automaton's dynamics: PyVista views and cloud statistics.

Data functions return PyVista objects (:func:`to_pyvista`, :func:`isosurface`,
:func:`cloud_voxels`) or pandas DataFrames (:func:`statistics`,
:func:`run_statistics`) of a run's Dataset, the one input (:func:`cavis.open_run`,
:func:`cavis.simulate`, or a selection of one; a run file's path is opened as
one), whose coordinates give the geometry (:mod:`cavis.analysis.sources`);
``ds.cavis`` (:mod:`cavis.analysis.accessor`) reaches them from the Dataset. View functions draw into
a given PyVista plotter or matplotlib Axes, or a new offscreen one, and
return it (``out=`` also writes a PNG). Modules are named apart from the functions they
export, so importing one never hides a public function. Statistics need no OpenGL;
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
    "add_slice": "slices",
    "add_voxels": "slices",
    "lattice_bounds": "slices",
    "add_isosurface": "surfaces",
    "isosurface": "surfaces",
    "view": "panels",
    "build_view": "panels",
    "montage": "series",
    "animate": "series",
    "statistics": "stats",
    "run_statistics": "stats",
    "RunStatistics": "stats",
    "size_distribution": "stats",
    "mean_profile": "stats",
    "cloud_sizes": "components",
    "label_clouds": "components",
    "combine": "compare",
    "summarize": "compare",
    "confidence_interval": "compare",
    "group_runs": "compare",
    "write_table": "files",
    "write_vti": "files",
    "plot_timeseries": "plots",
    "plot_size_distribution": "plots",
    "plot_lifetimes": "plots",
    "plot_profiles": "plots",
    "plot_time_height": "plots",
    "plot_cloud_heights": "plots",
    "plot_comparison": "plots",
}

__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
