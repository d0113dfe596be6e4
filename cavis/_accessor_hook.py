"""Register ``xarray.Dataset.cavis`` (:mod:`cavis.analysis.accessor`) as soon as both cavis and xarray are imported.

``import cavis`` must not import xarray (about 0.7 s, most of the command
line's start-up, during which it could not yet take over Ctrl-C), yet
``ds.cavis`` must work on any Dataset once cavis is imported. So: if xarray
is already imported, the accessor is registered at once; otherwise a finder
on ``sys.meta_path`` waits for xarray's import and registers it right
after xarray's module has run.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys


def _register():
    partial = sys.modules.get("cavis.analysis.accessor")
    if partial is not None and not hasattr(partial, "register"):
        return  # xarray imported by the accessor module itself, which registers when it ends
    from .analysis.accessor import register  # light: the accessor imports xarray (0.7 s), which import cavis must not

    register()


class _AfterXarray(importlib.abc.MetaPathFinder):
    """Finds nothing itself: wraps the loader of ``xarray`` so that the accessor is registered after it runs."""

    def find_spec(self, name, path=None, target=None):
        if name != "xarray":
            return None
        sys.meta_path.remove(self)  # once: the finders after it find xarray
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        run = spec.loader.exec_module

        def exec_module(module):
            run(module)
            _register()

        spec.loader.exec_module = exec_module
        return spec


def install():
    """Register the accessor now if xarray is imported, else when it is."""
    if "xarray" in sys.modules:
        _register()
    elif not any(isinstance(f, _AfterXarray) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterXarray())
