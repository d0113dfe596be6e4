"""Explore a run interactively: ``cavis explore RUN.nc`` in a browser, :func:`cavis.analysis.explore` in Jupyter.

- :mod:`cavis.explore.session`: :class:`~cavis.explore.session.Explorer`,
  the choices (step, slices, variable, isosurface level, camera) and the
  views they give, drawn offscreen, with no web server;
- :mod:`cavis.explore.app`: :class:`~cavis.explore.app.ExplorerApp`, the
  trame page around an Explorer, served from a shell or a Jupyter kernel
  (needs ``pip install 'cavis[explore]'``);
- :mod:`cavis.explore.browser`: the page driven in headless Chromium (the
  browser tests and ``cavis bench explore``).
"""
