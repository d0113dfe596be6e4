"""Import colour-science without its side effect on NumPy.

``import colour`` (0.4.x) calls ``np.set_printoptions(legacy="1.13")``, which
changes how every array prints in the user's session. :func:`colour_science`
imports it with the caller's print options restored.
"""

from __future__ import annotations

import numpy as np


def colour_science():
    """Return the ``colour`` module, imported with NumPy's print options kept."""
    saved = np.get_printoptions()
    try:
        import colour
    finally:
        np.set_printoptions(**saved)
    return colour
