"""Where ``cavis.analysis.explore`` was: the explorer in Jupyter is now :func:`cavis.explore.explore`.

The explorer (a trame application) sits a layer above the analysis, so the
analysis cannot open it without importing upward (issue 29). This name
stays only to say where the function went.
"""

from __future__ import annotations

from ..errors import CavisError


def explore(run, **options):
    """Moved: use ``from cavis.explore import explore`` (same arguments).

    Raises
    ------
    CavisError
        Always, naming the new place.
    """
    raise CavisError("cavis.analysis.explore moved to cavis.explore.explore (issue 29): "
                     "from cavis.explore import explore; explore(run)")
