"""Where the notebook entry point lives (issue 29): in cavis.explore, above the analysis layer."""

from __future__ import annotations

import subprocess
import sys


def test_the_notebook_entry_point_is_in_the_explore_layer():
    import cavis.explore
    from cavis.explore.notebook import explore

    assert cavis.explore.explore is explore
    assert "cavis.explore" in explore.__module__


def test_the_analysis_layer_imports_no_explorer():
    code = ("import sys, cavis.analysis as a; [getattr(a, n) for n in a.__all__]; "
            "print(sorted(m for m in sys.modules if m.startswith('cavis.explore')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_importing_the_explore_package_imports_no_trame():
    code = "import sys, cavis.explore; print(sorted(m for m in sys.modules if m.startswith(('trame', 'cavis.explore.'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
