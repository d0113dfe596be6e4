"""The scripts of ``benchmarks/multiple`` as modules, for the tests of the evaluation and of the fit."""

import importlib.util
import sys
from pathlib import Path

FOLDER = Path(__file__).resolve().parents[1] / "benchmarks" / "multiple"


def load_script(name):
    """The script ``benchmarks/multiple/<name>.py`` as the module ``name`` (the scripts import scenes so)."""
    held = sys.modules.get(name)
    if held is not None and Path(getattr(held, "__file__", "")).resolve() == FOLDER / f"{name}.py":
        return held
    spec = importlib.util.spec_from_file_location(name, FOLDER / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while it runs
    spec.loader.exec_module(module)
    return module
