"""The ``cavis`` command: a thin dispatcher, every verb a call into the library.

Each verb lives in its own module of this package and exposes
``add_parser(subparsers)`` (which registers the verb and sets ``func``) and
the function it registers, ``run(args) -> int``.

Exit codes: bad input raises :class:`cavis.errors.CavisError`, which
:func:`main` prints as one line on stderr (``cavis: error: ...``) with exit
code 2. Any other exception is a failure of the program or the system (a
full disk, a GL failure, a bug): one line ``cavis: failed: ...`` with the
hint to rerun with ``--debug``, exit code 1; with ``--debug`` the traceback
is printed instead. Ctrl-C exits with 130.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys

from ..errors import CavisError

#: verb modules, in the order ``cavis --help`` lists them
VERBS = ("simulate", "render", "demo", "view", "stats", "explore", "bench")


def build_parser():
    """Return the top-level :class:`argparse.ArgumentParser` with every verb."""
    parser = argparse.ArgumentParser(
        prog="cavis",
        description="Cloud simulation with a cellular automaton, and its visualization.",
    )
    parser.add_argument("--debug", action="store_true",
                        help="on a failure, print the traceback instead of a one-line summary")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for name in VERBS:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            continue  # verb not written yet
        module.add_parser(sub)
    _plain_help(parser)
    return parser


def _plain(text):
    """``text`` without reStructuredText markup (``literal``, :role:`target`), for a terminal."""
    if not text:
        return text
    text = re.sub(r":\w+:`~?([^`]+)`", r"\1", text)
    return text.replace("``", "")


def _plain_help(parser):
    """Strip the markup of the docstrings that verbs use as help texts, in every (sub)parser."""
    parser.description = _plain(parser.description)
    parser.epilog = _plain(parser.epilog)
    for action in parser._actions:
        action.help = _plain(action.help)
        for sub in getattr(action, "choices", None) or ():
            if isinstance(action.choices, dict):
                _plain_help(action.choices[sub])
        for choice in getattr(action, "_choices_actions", ()):
            choice.help = _plain(choice.help)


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
        print(f"cavis: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cavis: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        print(f"cavis: failed: {type(exc).__name__}: {_one_line(exc)} "
              f"(rerun with 'cavis --debug {args.verb} ...' for the traceback)", file=sys.stderr)
        return 1


def _one_line(exc):
    """The exception's message on one line."""
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
