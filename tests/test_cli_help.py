"""Every ``--help`` text is plain text: no reStructuredText markup from the docstrings it is made of."""

import re

from cavis.cli import build_parser


def _parsers(parser):
    yield parser
    for action in parser._actions:
        if isinstance(getattr(action, "choices", None), dict):
            for sub in action.choices.values():
                yield from _parsers(sub)


def test_help_texts_show_no_markup():
    parsers = list(_parsers(build_parser()))
    assert len(parsers) > 10  # the verbs and the benchmarks
    for parser in parsers:
        text = parser.format_help()
        assert "``" not in text and not re.search(r":\w+:`", text), parser.prog


def test_importing_the_main_module_does_not_run_the_command_line():
    """Tools that import every module (autodoc, test collectors) must not start ``cavis``."""
    import importlib
    import subprocess
    import sys

    importlib.import_module("cavis.__main__")  # would raise SystemExit from argparse
    done = subprocess.run([sys.executable, "-m", "cavis", "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "explore" in done.stdout
