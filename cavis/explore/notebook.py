"""The interactive explorer of a run, inline in Jupyter: :func:`explore` (also ``cavis.explore.explore``).

The application itself is :mod:`cavis.explore.app`; ``cavis explore RUN.nc`` serves the same
page from a shell (docs/explore.md). It lived in ``cavis.analysis`` until issue 29.
"""

from __future__ import annotations

import os

from ..errors import CavisError
from ..run import open_run
from . import require_trame
from .app import LOOPBACK, ExplorerApp
from .session import LEVEL, Explorer

__all__ = ["explore"]


def explore(run, *, host=None, port=None, size=(480, 360), variable="combined", level=None,
            shared_camera=False):
    """Show the explorer of ``run`` in a Jupyter cell (trame, served from the kernel).

    The page of :mod:`cavis.explore.app` (docs/explore.md, 'What the page shows'), whatever
    PyVista's Jupyter backend (``pyvista.set_jupyter_backend``).

    Parameters
    ----------
    run : xarray.Dataset or str or os.PathLike
        A run (:func:`cavis.open_run`) or the path of a run file.
    host : str, optional
        Address the server listens on (default loopback, 127.0.0.1). The
        application has no authentication.
    port : int, optional
        Default: a free port.
    size : (int, int)
        Pixels of each 3D view.
    variable : str
        What the slices show first (combined, hum, act, cld, ext, age).
    level : float, optional
        First isosurface level (default 0.3).
    shared_camera : bool
        See the clouds through the lattice view's camera at first.

    Returns
    -------
    cavis.explore.app.ExplorerApp
        Displayed as the page in an IFrame when it is a cell's value;
        ``app.url()`` is its address, ``await app.ready`` waits until it
        listens, ``await app.stop()`` stops it.

    Raises
    ------
    CavisError
        Outside a running event loop (a plain script: use ``cavis explore``),
        or without the optional dependencies (``pip install 'cavis[explore]'``).

    Examples
    --------
    >>> from cavis.explore import explore                 # doctest: +SKIP
    >>> explore("run.nc")                                 # doctest: +SKIP
    """
    import asyncio

    require_trame("explore")
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        raise CavisError("explore shows the app in Jupyter (a running event loop); from a shell use "
                         "'cavis explore RUN.nc'") from None
    opened = None
    if isinstance(run, (str, os.PathLike)):
        run = opened = open_run(run)
    explorer = app = None
    try:
        explorer = Explorer(run, size=size, variable=variable, level=LEVEL if level is None else level,
                            shared_camera=shared_camera)
        app = ExplorerApp(explorer, title="cavis explore")
        if opened is not None:
            app.own(opened)
        app.start(LOOPBACK if host is None else host, port)
    except BaseException:
        if app is not None:
            app.close()
        elif explorer is not None:
            explorer.close()
        if opened is not None and app is None:
            opened.close()
        raise
    return app
