"""The docstring examples of the metaball modules run and print what they claim."""

import doctest
import importlib

import pytest


@pytest.mark.parametrize("name", ["wyvill", "chord", "centre", "set", "texture"])
def test_docstring_examples(name):
    module = importlib.import_module(f"cavis.metaball.{name}")
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0


def test_no_vtk_needed():
    import subprocess
    import sys

    code = "import sys, cavis.metaball; assert not any(m.startswith(('vtk', 'pyvista')) for m in sys.modules)"
    subprocess.run([sys.executable, "-c", code], check=True)
