"""The ``cavis`` command: a thin dispatcher, every verb a call into the library.

Each verb lives in its own module of this package and exposes
``add_parser(subparsers)`` (which registers the verb and sets ``func``) and
the function it registers, ``run(args) -> int``. Bad input raises
:class:`cavis.errors.CavisError`; :func:`main` prints it as one line on stderr
and exits with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import CavisError

#: verb modules, in the order ``cavis --help`` lists them
VERBS = ("simulate", "render", "demo", "view", "stats", "bench")


def build_parser():
    """Return the top-level :class:`argparse.ArgumentParser` with every verb."""
    parser = argparse.ArgumentParser(
        prog="cavis",
        description="Cloud simulation with a cellular automaton, and its visualisation.",
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for name in VERBS:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            continue  # verb not written yet
        module.add_parser(sub)
    return parser


def main(argv=None):
    """Run the ``cavis`` command line; return the exit code.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CavisError as exc:
        print(f"cavis: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the system refused: full disk, a file where a folder should be, ...
        print(f"cavis: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("cavis: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
