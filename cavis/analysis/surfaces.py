"""Isosurfaces of the metaball density, by VTK flying edges or scikit-image.

Both methods run marching cubes with linear interpolation along grid edges on the same samples,
so they give the same surface: vertices in world coordinates, a point array ``level`` holding
each vertex's isovalue. Flying edges (``vtkFlyingEdges3D``, through
:meth:`pyvista.ImageData.contour`) is the default and the faster; ``"marching_cubes"`` calls
:func:`skimage.measure.marching_cubes` (Lewiner) and shifts its vertices by the origin.
:func:`~cavis.analysis.add_isosurface` draws them into a panel (docs/analysis.md, 'Views').
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import CavisError
from ..metaball import MetaballSet
from ._plotter import compose_title, font_color
from .annotate import add_legend, add_title, legend_strip
from .axes import add_box_axes
from .framing import view_oblique
from .slices import lattice_bounds
from .sources import step_metaballs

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


def level_label(level):
    """Legend text of an isosurface level: ``"density = 0.3"``."""
    return f"density = {float(level):g}"


#: colors of the isosurface levels, lowest first (Okabe-Ito: distinct hues, also under color-vision deficiencies)
LEVEL_COLORS = ((0, 114, 178), (230, 159, 0), (0, 158, 115), (204, 121, 167), (213, 94, 0), (86, 180, 233),
                (240, 228, 66))


def level_colors(levels, cmap=None):
    """Colors (r, g, b in 0..1) of sorted ``levels``.

    By default :data:`~cavis.analysis.surfaces.LEVEL_COLORS` in turn (they repeat after 7 levels);
    with ``cmap``, spread over that matplotlib color map.
    """
    n = len(levels)
    if cmap is None:
        return [tuple(c / 255 for c in LEVEL_COLORS[i % len(LEVEL_COLORS)]) for i in range(n)]
    from matplotlib import colormaps

    t = np.linspace(0.25, 0.9, n) if n > 1 else np.array([0.6])
    return [tuple(float(v) for v in c[:3]) for c in colormaps[cmap](t)]


def _density_source(source, samples_per_cell):
    """The density image and the lattice bounds (or None) of an image or a MetaballSet."""
    import pyvista as pv

    from .convert import density_image  # pyvista/VTK: convert imports pyvista, which this module imports only when drawing

    if isinstance(source, MetaballSet):
        if source.lattice is None:
            raise CavisError("the metaballs record no lattice to sample their density on "
                             "(build them with MetaballSet.from_lattice)")
        lat = source.lattice
        return density_image(source, samples_per_cell), lattice_bounds(lat.shape, lat.spacing, lat.origin)
    if isinstance(source, pv.ImageData):
        return source, None
    raise CavisError(f"isosurfaces need a run, a density ImageData or a MetaballSet, "
                     f"got {type(source).__name__}")


def add_isosurface(plotter, source, levels, *, method="flying_edges", legend=True,
                   title=None, axes=True, bounds=None, samples_per_cell=2, cmap=None, step=None,
                   time=None):
    """Draw density isosurfaces, one opaque color per level, into the current panel.

    Parameters
    ----------
    plotter : pyvista.Plotter
        Select the panel first; what it already shows stays, its camera is
        pointed obliquely at ``bounds``.
    source : xarray.Dataset, str, os.PathLike, pyvista.ImageData or cavis.MetaballSet
        A run or any selection of one, or a run file's path (``step`` picks
        the saved step, default the last; its metaballs sit where its
        coordinates say: :func:`~cavis.analysis.sources.step_metaballs`),
        an image with point data ``density``
        (:func:`~cavis.analysis.density_image`), or metaballs on a lattice.
        Metaballs are sampled with ``samples_per_cell``.
    levels : float or sequence of float
        Isovalues, each opaque in its own color; all but the highest level crossed are drawn
        with their front faces culled, so the levels inside them stay in view
        (docs/analysis.md, 'Views').
    method : {"flying_edges", "marching_cubes"}
    legend : bool
        Swatches labeled ``density = <level>`` for every level, in the right strip.
    title : str, optional
        Defaults to "isosurfaces", naming the levels not crossed.
    axes : bool
        World-unit axes over ``bounds`` (:func:`~cavis.analysis.axes.add_box_axes`).
    bounds : sequence of float, optional
        (xmin, xmax, ..., zmax) of the box outlined and labeled by the axes; by default the
        metaballs' lattice cells, or an image's own bounds. The panel fits this box and the
        image's (the density reaches the metaball radius beyond the lattice), axes outside both.
    samples_per_cell : int
        Density samples per lattice cell and axis (metaballs only).
    cmap : str, optional
        A matplotlib color map over the levels instead of the distinct
        colors of :data:`~cavis.analysis.surfaces.LEVEL_COLORS` (nearby levels then get nearby colors).
    step, time : optional
        Appended to the title (``"step 120, t = 30.0 s"``). Of a run,
        ``step`` picks the saved step and ``time`` is its own (giving it
        raises CavisError).

    Returns
    -------
    dict of float to pyvista.Actor or None
        For each level (ascending), the actor of its surface (its mesh, a
        :class:`pyvista.PolyData` in world coordinates, is ``actor.mapper.dataset``), or None
        where the density does not cross the level. The actors carry the legend text as their
        ``label``, so ``plotter.add_legend()`` lists them too.
    """
    levels = np.unique(_levels(levels))
    if method not in METHODS:
        raise CavisError(f"unknown isosurface method {method!r} (known: {', '.join(METHODS)})")
    if isinstance(source, (str, os.PathLike)) or hasattr(source, "data_vars"):
        if time is not None:
            raise CavisError("time is the run's own (its time coordinate): give step= to pick the state")
        source, picked = step_metaballs(source, step=step)
        step, time = picked.step, picked.time
    image, lattice = _density_source(source, samples_per_cell)
    if bounds is None:
        bounds = lattice if lattice is not None else tuple(image.bounds)
    bounds = tuple(float(v) for v in np.asarray(bounds, dtype=np.float64).ravel())
    if len(bounds) != 6 or not np.all(np.isfinite(bounds)):
        raise CavisError(f"bounds must be 6 finite numbers (xmin, xmax, ..., zmax), got {bounds!r}")
    import pyvista as pv

    plotter.add_mesh(pv.Box(bounds).outline(), color=font_color(plotter), line_width=1, reset_camera=False,
                     name="cavis-outline")
    colors = level_colors(levels, cmap)
    surfaces = [isosurface(image, level, method=method) for level in levels]
    innermost = max((i for i, surface in enumerate(surfaces) if surface.n_points), default=-1)
    actors = {}
    for i, (level, color, surface) in enumerate(zip(levels, colors, surfaces)):
        if not surface.n_points:
            actors[float(level)] = None
            continue
        actors[float(level)] = plotter.add_mesh(surface, color=color, smooth_shading=True,
                                                culling=None if i == innermost else "front",
                                                reset_camera=False, label=level_label(level),
                                                name=f"cavis-isosurface-{i}")
    strip = 0.0
    if legend:
        entries = [(level_label(level), color) for level, color in zip(levels, colors)]
        strip = legend_strip(plotter, [label for label, _ in entries])
        add_legend(plotter, entries, strip)
    missing = [f"{level:g}" for level, actor in actors.items() if actor is None]
    if not missing:
        base = "isosurfaces"
    elif len(missing) == len(levels):
        base = "isosurfaces (none crossed)"
    else:
        base = f"isosurfaces ({', '.join(missing)} not crossed)"
    add_title(plotter, compose_title(title or base, step, time))
    # the surfaces reach out of the lattice, up to the metaball radius: fit the whole sampled density
    # (the same box for every state of a lattice, so series keep their framing) and keep the axes'
    # labels outside it
    inner, image_box = np.reshape(bounds, (3, 2)), np.reshape(image.bounds, (3, 2))
    outer = np.column_stack([np.minimum(inner[:, 0], image_box[:, 0]), np.maximum(inner[:, 1], image_box[:, 1])])
    view_oblique(plotter, bounds, legend=strip, axes=axes, outer=outer.ravel())
    if axes:
        add_box_axes(plotter, bounds, outer=outer.ravel())
    return actors
