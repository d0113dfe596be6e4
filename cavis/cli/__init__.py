"""The ``cavis`` command: a thin dispatcher, every verb a call into the library.

Each verb lives in its own module of this package and exposes
``add_parser(subparsers, words)`` (which registers the verb and sets
``func``; ``words``, the command's words after the verb, matter to ``bench``
alone) and the function it registers, ``run(args) -> int``. The command
imports the module of the verb it runs and no other (:func:`build_parser`):
``cavis --help`` and a verb's start-up import none of the others'
libraries (the renderers, the analysis, VTK).

Exit codes and messages (docs/guide/cli.md, 'Command line'): bad input raises
:class:`cavis.errors.CavisError`, which :func:`main` prints as one line with
exit code 2, as it does a command line argparse rejects (:class:`Parser`); any
other exception is a failure, exit code 1; a stop signal exits with 128 + its
number and replaces no output (:mod:`cavis.interrupt`).
"""

from __future__ import annotations

import argparse
import importlib
import re
import signal
import sys
import warnings

from .. import __version__, interrupt
from ..errors import CavisError, CavisFailure, CavisWarning, one_line

#: verb -> its line in ``cavis --help``; the module ``cavis.cli.VERB`` adds its parser with it
VERBS = {
    "simulate": "run the cloud automaton and save its state",
    "render": "render an animation of a scene",
    "demo": "render a built-in scene (the paper's, or --scene realistic)",
    "view": "slice, voxel and isosurface views of a run (one step, or a series of steps)",
    "stats": "cloud statistics over time, as tables and plots",
    "explore": "explore a run interactively in a web browser (trame)",
    "check": "read every chunk of a run and check its values",
    "convert": "write an old .npz state or series as a run file",
    "bench": "run a benchmark",
}


class Parser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose rejections are :class:`~cavis.errors.CavisError`.

    argparse prints a usage block and exits; every other bad input of cavis is
    one line and exit code 2, and so are these (the parser's name says which
    verb, ``--help`` shows the usage).
    """

    def error(self, message):
        """Raise :class:`~cavis.errors.CavisError` with argparse's ``message`` and where the usage is."""
        raise CavisError(f"{message} (see '{self.prog} --help')")

    def parse_args(self, args=None, namespace=None):
        """As argparse's, with unknown options named against the verb that got them."""
        args, extras = self.parse_known_args(args, namespace)
        if extras:
            words = [self.prog, getattr(args, "verb", None), getattr(args, "bench", None)]
            prog = " ".join(w for w in words if isinstance(w, str))
            raise CavisError(f"unrecognized arguments: {' '.join(extras)} (see '{prog} --help')")
        return args


def build_parser(words=None):
    """Return the top-level :class:`Parser` (subparsers are of the same class).

    ``words`` are the command's words that are not options (None: every
    verb's parser, as the documentation shows them); only the verb that
    ``words`` name gets its full parser, and its module is the only verb
    module imported. The others are listed by their line of :data:`VERBS`.
    """
    parser = Parser(
        prog="cavis",
        description="Cloud simulation with a cellular automaton, and its visualization.",
    )
    parser.add_argument("--debug", action="store_true",
                        help="on a failure, print the traceback instead of a one-line summary")
    parser.add_argument("--version", action="version", version=f"cavis {__version__}",
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for name, help_text in VERBS.items():
        if words is None or words[:1] == [name]:
            importlib.import_module(f"{__name__}.{name}").add_parser(sub, None if words is None else words[1:])
        else:
            sub.add_parser(name, help=help_text)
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
        if isinstance(getattr(action, "choices", None), dict):  # a verb's subparsers
            for sub in action.choices.values():
                _plain_help(sub)
        for choice in getattr(action, "_choices_actions", ()):
            choice.help = _plain(choice.help)


def main(argv=None):
    """Run the ``cavis`` command line; return the exit code.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).
    """
    interrupt.handle_stop_signals()
    notes = []
    with warnings.catch_warnings():
        warnings.showwarning = _noting(notes, warnings.showwarning)
        code = _run(argv)
    if code == 0:  # a failed command says one line, its error
        for note in notes:
            print(f"cavis: warning: {note}", file=sys.stderr)
    return code


def _run(argv):
    """:func:`main` with its stop signals and warnings taken over."""
    debug, verb = False, "VERB"
    try:
        interrupt.check()  # a signal recorded while the command started (cavis.interrupt.hold_at_start)
        argv = sys.argv[1:] if argv is None else list(argv)
        args = build_parser([word for word in argv if not word.startswith("-")]).parse_args(argv)
        debug, verb = args.debug, args.verb
        code = int(args.func(args) or 0)
        _settled()
        interrupt.check()  # a signal whose exception a finalizer swallowed still stops the command
        return code
    except KeyboardInterrupt as exc:
        _settled()
        return _interrupted(getattr(exc, "signum", interrupt.received() or signal.SIGINT))
    except Exception as exc:
        _settled()
        if interrupt.received() is not None:
            # what a stop signal turned into on its way up: numpy's import says ImportError, a
            # library's cleanup something else; the command was stopped all the same
            return _interrupted(interrupt.received())
        if isinstance(exc, CavisError):
            print(f"cavis: error: {one_line(exc)}", file=sys.stderr)
            return 2
        if debug:
            raise
        kind = "" if isinstance(exc, CavisFailure) else f"{type(exc).__name__}: "
        print(f"cavis: failed: {kind}{one_line(exc)} "
              f"(rerun with 'cavis --debug {verb} ...' for the traceback)", file=sys.stderr)
        return 1


def _noting(notes, others):
    """A ``warnings.showwarning`` that keeps each :class:`~cavis.errors.CavisWarning` in ``notes`` (once), passing others on.

    :func:`main` prints the notes as ``cavis: warning: ...`` lines after a
    command that succeeded.
    """

    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, CavisWarning):
            return others(message, category, filename, lineno, file, line)
        text = one_line(message)
        if text not in notes:
            notes.append(text)

    return show


def _settled():
    """The command's outcome is decided: in the ``cavis`` process, hold off the stop signals until it exits.

    A signal after this is not an interruption of the work (which is done,
    or failed); delivered later it would be a traceback here, or, in the
    interpreter's teardown (which restores the default handlers), a death
    by the signal after a complete run. So the signals are blocked in this
    thread and then ignored by the process: a thread of a library (pyarrow's
    pool, an HDF5 or BLAS thread) does not block them, and the teardown
    leaves an ignored signal ignored. A caller of :func:`main` in its own
    process keeps its signals.
    """
    if not interrupt.is_command():
        return
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, interrupt.STOP_SIGNALS)
    for signum in interrupt.STOP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)


def _interrupted(signum):
    """Say that the command was stopped by ``signum``; return its exit code (128 + the number)."""
    print(f"cavis: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
    return interrupt.exit_code(signum)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
