"""The bit-plane cloud automaton (docs/method.md, 'The automaton').

Pure NumPy (no VTK). The public face:

- :class:`CloudAutomaton`: state, rules, seeding from control points.
- :mod:`.bitplane`: :func:`pack` / :func:`unpack` between boolean lattices
  ``(nx, ny, nz)`` and packed ``uint64`` words ``(nz, ny, ceil(nx / 64))``.
- :mod:`.io`: :func:`load_state` / :func:`save_state`, :func:`load_series` /
  :func:`save_series`.
- :mod:`.control` (probability fields from control points with keyframes)
  and :mod:`.seeding` (sparse random draws).
"""

from .automaton import CloudAutomaton, estimate_bytes
from .bitplane import pack, unpack
from .io import load_series, load_state, save_series, save_state

__all__ = [
    "CloudAutomaton",
    "estimate_bytes",
    "pack",
    "unpack",
    "load_state",
    "save_state",
    "load_series",
    "save_series",
]
