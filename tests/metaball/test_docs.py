"""The docstring examples of the metaball modules run and print what they claim."""

import doctest
import importlib

import numpy as np
import pytest


DEFAULT_PRINT = dict(precision=8, threshold=1000, edgeitems=3, linewidth=75, suppress=False,
                     nanstr="nan", infstr="inf", sign="-", floatmode="maxprec", legacy=False)


@pytest.mark.parametrize("name", ["wyvill", "chord", "center", "set", "texture"])
def test_docstring_examples(name):
    module = importlib.import_module(f"cavis.metaball.{name}")
    # other libraries loaded in the same session may change numpy's print options
    with np.printoptions(**DEFAULT_PRINT):
        result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0


def test_no_vtk_needed():
    import subprocess
    import sys

    code = "import sys, cavis.metaball; assert not any(m.startswith(('vtk', 'pyvista')) for m in sys.modules)"
    subprocess.run([sys.executable, "-c", code], check=True)
