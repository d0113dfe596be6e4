"""cavis: clouds from a bit-plane cellular automaton, simulated, analyzed and rendered.

Implements Dobashi, Nishita and Okita, "Animation and Fast Rendering of
Clouds Using Cellular Automaton": the automaton (:class:`CloudAutomaton`),
metaballs giving a continuous density (:class:`MetaballSet`), the paper's
billboard renderers (NumPy and VTK), a light-volume ray marcher for thick
clouds, a ground-truth ray marcher and Mitsuba 3's path tracer, runs as netCDF
files (:func:`open_run`, :func:`simulate`), and PyVista views and statistics
(docs/method.md, 'The method'). ``import cavis`` needs no OpenGL: VTK-backed
parts are imported on first use. A run's Dataset has the accessor ``ds.cavis``
(:mod:`cavis.analysis.accessor`) once cavis and xarray are both imported.
"""

from __future__ import annotations

from . import interrupt as _interrupt

if _interrupt.is_command():  # first thing: a Ctrl-C in the command's imports is one line too
    _interrupt.hold_at_start()

import importlib  # noqa: E402

from . import _accessor_hook  # noqa: E402
from .errors import CavisError  # noqa: E402

__version__ = "0.1.0"

# public name -> module that defines it, imported on first access (so that the
# command line starts, and takes over Ctrl-C, before NumPy is imported)
_LAZY = {
    "Scene": "cavis.scene",
    "default_scene": "cavis.scene",
    "load_scene": "cavis.scene",
    "CloudAutomaton": "cavis.automaton",
    "MetaballSet": "cavis.metaball",
    "open_run": "cavis.run",
    "simulate": "cavis.run",
}

__all__ = ["CavisError", *_LAZY]

_accessor_hook.install()


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cavis' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
