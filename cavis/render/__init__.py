"""Renderers: from a :class:`~cavis.metaball.MetaballSet` to a linear RGB image.

Every renderer is built from a :class:`cavis.scene.Scene` and has
``render(metaballs) -> (H, W, 3) float32`` (linear RGB, row 0 at the top);
the billboard renderers also have ``sun_light(metaballs) -> E (N, 3)``.

- :class:`~cavis.render.groundtruth.GroundTruthRenderer`: single-scattering
  ray marcher, the reference for error measurements.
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

from ..errors import CavisError

RENDERERS = {
    "groundtruth": ("cavis.render.groundtruth", "GroundTruthRenderer"),
    "numpy": ("cavis.render.billboard", "NumpyBillboardRenderer"),
    "vtk": ("cavis.render.vtk_billboard", "VTKBillboardRenderer"),
}


def make_renderer(scene):
    """The renderer named by ``scene.render.renderer``, built from ``scene``.

    Parameters
    ----------
    scene : cavis.scene.Scene

    Returns
    -------
    GroundTruthRenderer, NumpyBillboardRenderer or VTKBillboardRenderer

    Raises
    ------
    CavisError
        For an unknown renderer name.

    Examples
    --------
    >>> from cavis.scene import default_scene
    >>> type(make_renderer(default_scene().replace(**{"render.renderer": "numpy"}))).__name__
    'NumpyBillboardRenderer'
    """
    name = scene.render.renderer
    if name not in RENDERERS:
        raise CavisError(f"render.renderer: unknown renderer {name!r} (known: {', '.join(RENDERERS)})")
    module, cls = RENDERERS[name]
    return getattr(importlib.import_module(module), cls)(scene)


#: public names that need OpenGL, imported on first use: name -> module
_LAZY = {
    "add_clouds": "cavis.render._vtk.clouds",
    "CloudActor": "cavis.render._vtk.clouds",
    "VTKBillboardRenderer": "cavis.render.vtk_billboard",
    "NumpyBillboardRenderer": "cavis.render.billboard",
    "GroundTruthRenderer": "cavis.render.groundtruth",
}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["RENDERERS", "make_renderer", *_LAZY]
