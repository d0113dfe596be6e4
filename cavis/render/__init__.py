"""Renderers: from a :class:`~cavis.metaball.MetaballSet` to a linear RGB image.

Every renderer is built from a :class:`cavis.scene.Scene` and has
``render(metaballs) -> (H, W, 3) float32`` (a :class:`numpy.ndarray` of linear RGB, row 0 at the top);
the billboard renderers also have ``sun_light(metaballs) -> E (N, 3)``.

- :class:`~cavis.render.auto.AutoRenderer` (``"auto"``, the default): per
  frame the billboards or the light-volume marcher, by the clouds' optical
  thickness and the phase function's peak (:mod:`cavis.render.auto`).
- :class:`~cavis.render.groundtruth.GroundTruthRenderer`: single-scattering
  ray marcher, the reference for error measurements.
- :class:`~cavis.render.mitsuba.MitsubaRenderer` (``"mitsuba"``, with
  ``pip install 'cavis[mitsuba]'``): Mitsuba 3's volumetric path tracer,
  every order of scattering, the reference for ``optics.scattering =
  "multiple"``.
- :class:`~cavis.render.march.NumpyMarchRenderer`: the light-volume ray
  marcher (:mod:`cavis.render.lightvolume`) in NumPy, the reference for
  :class:`~cavis.render.vtk_march.VTKMarchRenderer`, the same on OpenGL.
- :class:`~cavis.render.billboard.NumpyBillboardRenderer`: the paper's
  billboard passes in NumPy, the reference for the VTK actor.
- :class:`~cavis.render.vtk_billboard.VTKBillboardRenderer`: the same on OpenGL
  (imported only when asked for, so ``import cavis.render`` needs no GL).
- :func:`add_clouds`: the clouds as one prop of a PyVista plotter, following
  its camera (:mod:`cavis.render._vtk.clouds`).

Shared conventions live in :mod:`~cavis.render.camera` (eye),
:mod:`~cavis.render.sunview` (sun view), :mod:`~cavis.render.texture`
(billboard R and A), :mod:`~cavis.render.optics` (phase functions),
:mod:`~cavis.render.sun` and :mod:`~cavis.render.background`;
:mod:`~cavis.render.image` writes sRGB PNGs.
"""

from __future__ import annotations

import importlib

from ..scene import RENDERERS, SINGLE_SCATTERING_ONLY


def make_renderer(scene):
    """The renderer named by ``scene.render.renderer``, built from ``scene``.

    Parameters
    ----------
    scene : cavis.scene.Scene

    Returns
    -------
    One of the classes of :data:`RENDERERS`.

    Raises
    ------
    CavisError
        For a render it could not do (:func:`cavis.render.bounds.check_render`);
        a bad value of a scene is refused when the scene is made.

    Examples
    --------
    >>> from cavis.scene import default_scene
    >>> type(make_renderer(default_scene().replace(**{"render.renderer": "numpy"}))).__name__
    'NumpyBillboardRenderer'
    """
    from .bounds import check_render  # light: bounds imports the marcher and SciPy (0.5 s); import cavis.render does not

    check_render(scene)
    module, cls = RENDERERS[scene.render.renderer]
    return getattr(importlib.import_module(module), cls)(scene)


#: public names that need OpenGL, imported on first use: name -> module
_LAZY = {
    "add_clouds": "cavis.render._vtk.clouds",
    "CloudActor": "cavis.render._vtk.clouds",
    "VTKBillboardRenderer": "cavis.render.vtk_billboard",
    "NumpyBillboardRenderer": "cavis.render.billboard",
    "GroundTruthRenderer": "cavis.render.groundtruth",
    "NumpyMarchRenderer": "cavis.render.march",
    "VTKMarchRenderer": "cavis.render.vtk_march",
    "AutoRenderer": "cavis.render.auto",
    "MitsubaRenderer": "cavis.render.mitsuba",
}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["RENDERERS", "SINGLE_SCATTERING_ONLY", "make_renderer", *_LAZY]
