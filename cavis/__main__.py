"""``python -m cavis`` runs the command line."""

import sys

from .cli import main

if __name__ == "__main__":  # not when a tool imports the module (the documentation's autodoc)
    sys.exit(main())
