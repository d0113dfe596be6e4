"""Analysis of the automaton's dynamics: PyVista views and cloud statistics.

Data functions return PyVista objects or pandas DataFrames of a run's Dataset, the one input
(docs/analysis.md, 'The Dataset is the one input'; :mod:`cavis.analysis.sources`), also reached
as ``ds.cavis`` (:mod:`cavis.analysis.accessor`). View functions draw into a given plotter or
Axes, or a new offscreen one, and return it (``out=`` writes a PNG). Modules are named apart from
the functions they export, so importing one never hides a public function. Statistics need no
OpenGL; the PyVista parts are imported on first use, so ``import cavis.analysis`` needs none.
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
