"""Runs of the automaton as self-describing netCDF-4 files.

A run holds the saved states of one automaton run with their steps, times,
world coordinates and the effective scene, as an :class:`xarray.Dataset`
(layout and attribute names: :mod:`cavis.run.schema`).

- :func:`simulate` runs a scene and returns its run as a Dataset in memory
  (or writes and opens it), built by :func:`run_dataset`; :func:`write_run`
  runs an automaton and writes its states, :class:`RunWriter` one by one.
- :func:`open_run` opens a run file lazily (an old ``.npz``, which stores no
  scene, is converted once by :func:`cavis.run.legacy.convert_npz`, ``cavis
  convert``); :func:`state_at` gives a saved state as
  :meth:`~cavis.automaton.CloudAutomaton.state` does, :func:`step_index` where
  a saved step is, :func:`scene_of` the scene; :func:`read_variable` reads a
  variable (a damaged chunk refused in one line), :func:`check_run` every chunk.

Examples
--------
>>> import cavis
>>> from cavis.run import open_run, state_at, write_run
>>> ca = cavis.CloudAutomaton(scene=cavis.default_scene())   # doctest: +SKIP
>>> write_run("run.nc", ca, 40, every=10)                     # doctest: +SKIP
>>> with open_run("run.nc") as ds:                            # doctest: +SKIP
...     cloud = state_at(ds, 30)["cld"]
"""

from .dataset import run_dataset
from .memory import simulate
from .reader import check_run, open_run, read_variable, scene_of, state_at, step_index
from .writer import SEEDED, RunWriter, saved_steps, write_run

__all__ = ["simulate", "run_dataset", "open_run", "RunWriter", "write_run", "saved_steps", "state_at", "step_index", "scene_of", "read_variable", "check_run",
           "SEEDED"]
