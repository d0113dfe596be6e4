"""cavis: clouds from a bit-plane cellular automaton, rendered with billboards.

Implements Dobashi, Nishita and Okita, "Animation and Fast Rendering of
Clouds Using Cellular Automaton": the automaton (:class:`CloudAutomaton`),
metaballs giving a continuous density (:class:`MetaballSet`), billboard
renderers (NumPy and VTK) with a ground-truth ray marcher, runs as netCDF
files (:func:`open_run`), and PyVista views and statistics for analysis.

``import cavis`` needs no OpenGL: VTK-backed parts are imported on first use.
"""

from __future__ import annotations

import importlib

from .errors import CavisError
from .scene import Scene, default_scene, load_scene

__version__ = "0.1.0"

# public name -> module that defines it, imported on first access
_LAZY = {
    "CloudAutomaton": "cavis.automaton",
    "MetaballSet": "cavis.metaball",
    "open_run": "cavis.run",
}

__all__ = ["CavisError", "Scene", "default_scene", "load_scene", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cavis' has no attribute {name!r}")
