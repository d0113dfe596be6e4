"""Where the notebook entry point lives (issue 29): in cavis.explore, the analysis layer only pointing at it."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_the_notebook_entry_point_is_in_the_explore_layer():
    import cavis.explore
    from cavis.explore.notebook import explore

    assert cavis.explore.explore is explore
    assert "cavis.explore" in explore.__module__


def test_the_old_name_says_where_it_went_without_importing_the_explorer():
    from cavis import analysis
    from cavis.errors import CavisError

    with pytest.raises(CavisError, match="from cavis.explore import explore"):
        analysis.explore("run.nc")
    code = ("import sys, cavis.analysis as a; a.explore; "
            "print(sorted(m for m in sys.modules if m.startswith('cavis.explore')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_importing_the_explore_package_imports_no_trame():
    code = "import sys, cavis.explore; print(sorted(m for m in sys.modules if m.startswith(('trame', 'cavis.explore.'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
