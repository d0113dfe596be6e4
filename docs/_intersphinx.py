"""Cross-links to NumPy, xarray, pandas, PyVista, VTK and scikit-image, with no download at build time.

Intersphinx normally fetches each project's ``objects.inv`` from its site;
the documentation must build on a machine that reaches only the package
registries. So the inventories ship with the build: :data:`TARGETS` lists
every outside object the documentation refers to, with its page, and
:func:`write` turns it into one inventory file per project, in Sphinx's
format, for ``intersphinx_mapping`` to read.

A reference to an outside object missing here is a broken reference, which
the build (nitpicky, warnings as errors) refuses: add the object below.
"""

from __future__ import annotations

import zlib
from pathlib import Path

#: project -> (its documentation's root, {object name: (domain:role, page relative to the root)})
TARGETS = {
    "python": ("https://docs.python.org/3/", {
        "argparse.ArgumentParser": ("py:class", "library/argparse.html"),
        "collections.abc.Mapping": ("py:class", "library/collections.abc.html"),
        "pathlib.Path": ("py:class", "library/pathlib.html"),
    }),
    "numpy": ("https://numpy.org/doc/stable/", {
        "numpy.ndarray": ("py:class", "reference/generated/numpy.ndarray.html"),
        "numpy.random.Generator": ("py:class", "reference/random/generator.html"),
        "numpy.dtype": ("py:class", "reference/generated/numpy.dtype.html"),
    }),
    "xarray": ("https://docs.xarray.dev/en/stable/", {
        "xarray.Dataset": ("py:class", "generated/xarray.Dataset.html"),
        "xarray.DataArray": ("py:class", "generated/xarray.DataArray.html"),
        "xarray.open_dataset": ("py:function", "generated/xarray.open_dataset.html"),
    }),
    "pandas": ("https://pandas.pydata.org/docs/", {
        "pandas.DataFrame": ("py:class", "reference/api/pandas.DataFrame.html"),
    }),
    "pyvista": ("https://docs.pyvista.org/", {
        "pyvista.Plotter": ("py:class", "api/plotting/_autosummary/pyvista.Plotter.html"),
        "pyvista.Plotter.add_mesh": ("py:method", "api/plotting/_autosummary/pyvista.Plotter.add_mesh.html"),
        "pyvista.Plotter.add_actor": ("py:method", "api/plotting/_autosummary/pyvista.Plotter.add_actor.html"),
        "pyvista.Plotter.set_scale": ("py:method", "api/plotting/_autosummary/pyvista.Plotter.set_scale.html"),
        "pyvista.Plotter.show_bounds": ("py:method", "api/plotting/_autosummary/pyvista.Plotter.show_bounds.html"),
        "pyvista.Plotter.subplot": ("py:method", "api/plotting/_autosummary/pyvista.Plotter.subplot.html"),
        "pyvista.ImageData": ("py:class", "api/core/_autosummary/pyvista.ImageData.html"),
        "pyvista.ImageData.contour": ("py:method", "api/core/_autosummary/pyvista.ImageData.contour.html"),
        "pyvista.PolyData": ("py:class", "api/core/_autosummary/pyvista.PolyData.html"),
        "pyvista.UnstructuredGrid": ("py:class", "api/core/_autosummary/pyvista.UnstructuredGrid.html"),
    }),
    # VTK's C++ reference (its Python classes are the same, one module per kit)
    "vtk": ("https://vtk.org/doc/nightly/html/", {
        "vtkmodules.vtkRenderingCore.vtkActor": ("py:class", "classvtkActor.html"),
        "vtkmodules.vtkRenderingCore.vtkRenderer": ("py:class", "classvtkRenderer.html"),
        "vtkmodules.vtkRenderingCore.vtkRenderWindow": ("py:class", "classvtkRenderWindow.html"),
    }),
    "skimage": ("https://scikit-image.org/docs/stable/", {
        "skimage.measure.marching_cubes": ("py:function", "api/skimage.measure.html#skimage.measure.marching_cubes"),
    }),
}


def inventory(project, objects):
    """The bytes of a Sphinx inventory (version 2) of ``objects`` (see :data:`TARGETS`)."""
    head = f"# Sphinx inventory version 2\n# Project: {project}\n# Version: \n" \
           "# The remainder of this file is compressed using zlib.\n"
    rows = []
    for name, (role, page) in sorted(objects.items()):
        anchor = "" if "#" in page or project == "vtk" else f"#{name}"
        rows.append(f"{name} {role} 1 {page}{anchor} -\n")
    return head.encode() + zlib.compress("".join(rows).encode())


def write(folder):
    """Write one inventory per project into ``folder``; return ``intersphinx_mapping`` reading them."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mapping = {}
    for project, (root, objects) in TARGETS.items():
        path = folder / f"{project}.inv"
        data = inventory(project, objects)
        if not path.exists() or path.read_bytes() != data:
            path.write_bytes(data)
        mapping[project] = (root, str(path))
    return mapping
