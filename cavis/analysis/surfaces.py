"""Isosurfaces of the metaball density, by VTK flying edges or scikit-image.

Both methods run marching cubes with linear interpolation along grid edges
on the same samples, so they give the same surface: vertices in world
coordinates (the image's origin and spacing applied), one point array
``level`` holding the isovalue each vertex belongs to. Flying edges
(``vtkFlyingEdges3D``, through :meth:`pyvista.ImageData.contour`) is the
default and the faster; ``"marching_cubes"`` calls
:func:`skimage.measure.marching_cubes` (Lewiner) and shifts its vertices,
which come in array-axis order scaled by spacing, by the origin.
"""

from __future__ import annotations

import numpy as np

from ..errors import CavisError

METHODS = ("flying_edges", "marching_cubes")


def _levels(levels):
    levels = np.atleast_1d(np.asarray(levels, dtype=np.float64))
    if levels.ndim != 1 or levels.size == 0 or not np.all(np.isfinite(levels)):
        raise CavisError(f"isosurface levels must be one or more finite numbers, got {levels.tolist()!r}")
    return levels


def isosurface(image, levels, *, scalars="density", method="flying_edges"):
    """Extract the surfaces where ``image[scalars]`` equals each level.

    Parameters
    ----------
    image : pyvista.ImageData
        With point data ``scalars`` (e.g. from :func:`~cavis.analysis.density_image`).
    levels : float or sequence of float
        Isovalues.
    scalars : str
        Name of the point array.
    method : {"flying_edges", "marching_cubes"}

    Returns
    -------
    pyvista.PolyData
        Triangles of all levels together, point data ``level``. Empty where a
        level lies outside the data's range.

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> image = pv.ImageData(dimensions=(9, 9, 9), spacing=(0.25,) * 3, origin=(-1, -1, -1))
    >>> image.point_data["density"] = 1 - np.linalg.norm(image.points, axis=1)
    >>> surface = isosurface(image, 0.5)
    >>> bool(np.allclose(np.linalg.norm(surface.points, axis=1), 0.5, atol=0.05))
    True
    """
    import pyvista as pv

    levels = _levels(levels)
    if method not in METHODS:
        raise CavisError(f"unknown isosurface method {method!r} (known: {', '.join(METHODS)})")
    if scalars not in image.point_data:
        raise CavisError(f"image has no point array {scalars!r}")
    if method == "flying_edges":
        surface = image.contour(isosurfaces=list(levels), scalars=scalars, method="flying_edges",
                                compute_scalars=True)
        out = pv.PolyData(surface.points, faces=surface.faces) if surface.n_points else pv.PolyData()
        if surface.n_points:
            out.point_data["level"] = np.asarray(surface.point_data[scalars], dtype=np.float64)
        return out
    return _marching_cubes(image, levels, scalars)


def _marching_cubes(image, levels, scalars):
    import pyvista as pv
    from skimage.measure import marching_cubes

    volume = np.asarray(image.point_data[scalars], dtype=np.float64).reshape(image.dimensions, order="F")
    points, faces, values, offset = [], [], [], 0
    lo, hi = volume.min(), volume.max()
    for level in levels:
        if not lo < level < hi:
            continue  # no crossing (skimage refuses such levels)
        verts, tris, _, _ = marching_cubes(volume, level, spacing=tuple(image.spacing), method="lewiner")
        points.append(verts + np.asarray(image.origin))
        faces.append(tris + offset)
        values.append(np.full(len(verts), level))
        offset += len(verts)
    if not points:
        return pv.PolyData()
    tris = np.concatenate(faces)
    cells = np.hstack([np.full((len(tris), 1), 3), tris]).ravel()
    out = pv.PolyData(np.concatenate(points), faces=cells)
    out.point_data["level"] = np.concatenate(values)
    return out


def add_isosurfaces(plotter, surface, bounds, *, title=None, cmap="viridis"):
    """Draw isosurfaces with the lattice outline into the current panel.

    Parameters
    ----------
    plotter : pyvista.Plotter
    surface : pyvista.PolyData
        From :func:`isosurface` (point data ``level``).
    bounds : sequence of float
        The lattice's bounds (xmin, xmax, ymin, ymax, zmin, zmax), drawn as an
        outline for scale.
    title : str, optional
    cmap : str
        Matplotlib color map over the levels. With several levels the
        outer (lower) ones are drawn translucent.
    """
    import pyvista as pv

    from .slices import add_title, view_oblique

    plotter.add_mesh(pv.Box(bounds).outline(), color="black", line_width=1)
    levels = np.unique(surface.point_data["level"]) if surface.n_points else np.zeros(0)
    if levels.size:
        colors = _level_colors(levels, cmap)
        for i, (level, color) in enumerate(zip(levels, colors)):
            part = surface.extract_points(surface.point_data["level"] == level, adjacent_cells=False)
            opacity = 1.0 if i == levels.size - 1 else 0.35
            plotter.add_mesh(part.extract_surface(algorithm="dataset_surface"), color=color, opacity=opacity, smooth_shading=True)
    label = ", ".join(f"{v:g}" for v in levels) if levels.size else "none crossed"
    add_title(plotter, title or f"density isosurfaces: {label}")
    view_oblique(plotter, bounds)


def _level_colors(levels, cmap):
    from matplotlib import colormaps

    t = np.linspace(0.25, 0.9, levels.size) if levels.size > 1 else np.array([0.6])
    return [tuple(c[:3]) for c in colormaps[cmap](t)]
