"""Explore a run interactively: ``cavis explore RUN.nc`` in a browser, ``cavis.explore.explore`` in Jupyter.

- :mod:`cavis.explore.session`: :class:`~cavis.explore.session.Explorer`,
  the choices (step, slices, variable, isosurface level, camera) and the
  views they give, drawn offscreen, with no web server;
- :mod:`cavis.explore.app`: :class:`~cavis.explore.app.ExplorerApp`, the
  trame page around an Explorer, served from a shell or a Jupyter kernel
  (needs ``pip install 'cavis[explore]'``);
- :mod:`cavis.explore.notebook`: :func:`~cavis.explore.notebook.explore`,
  the page inline in a Jupyter cell (also ``cavis.explore.explore``,
  imported on first use).
"""

from __future__ import annotations

import importlib
import importlib.util

from ..errors import CavisError

#: the modules of the optional extra ``cavis[explore]`` that the application imports
NEEDS = ("trame", "trame_vuetify", "trame_rca")


def require_trame(what="cavis explore"):
    """Refuse, in one line, to go on without the optional dependencies of the application.

    Raises
    ------
    CavisError
        Naming the missing module and ``pip install 'cavis[explore]'``.
    """
    for module in NEEDS:
        if importlib.util.find_spec(module) is None:
            raise CavisError(f"{what} needs the optional dependencies ({module} is missing): "
                             "pip install 'cavis[explore]'")


def __getattr__(name):
    if name == "explore":  # the notebook entry point, imported on first use: no trame at import
        return importlib.import_module(f"{__name__}.notebook").explore
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
