"""The scripts of ``benchmarks/`` as modules, for their tests (goals, outputs, the multiple-scattering fit and evaluation)."""

import importlib.util
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
FOLDER = BENCHMARKS / "multiple"


def load_script(name, folder=FOLDER):
    """The script ``<folder>/<name>.py`` (default ``benchmarks/multiple``) as the module ``name``.

    The scripts of ``benchmarks/multiple`` import ``scenes`` by that name, and
    dataclasses look their module up while it runs: the module is registered in
    ``sys.modules`` under ``name``, and a second call returns it.
    """
    path = Path(folder) / f"{name}.py"
    held = sys.modules.get(name)
    if held is not None and Path(getattr(held, "__file__", "")).resolve() == path:
        return held
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
