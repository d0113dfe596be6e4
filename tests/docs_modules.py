"""The documentation build's own modules (``docs/_*.py``), imported for their tests."""

import importlib
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def docs_module(name):
    """Import ``docs/<name>.py`` (the docs folder is not a package)."""
    sys.path.insert(0, str(DOCS))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(DOCS))
