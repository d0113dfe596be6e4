"""The command-line reference, written from the ``cavis`` parser itself at build time.

Each verb's ``--help`` text, the one the terminal prints, so the page
cannot drift from the options the commands accept.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

#: the page part written at build time (included by guide/cli.md; ignored by git)
OUT = Path(__file__).resolve().parent / "guide" / "_cli_help.md"
#: the width the help texts are wrapped to
COLUMNS = 96


def _subcommands(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices
    return {}


def _sections(parser, prefix, level):
    out = [f"{'#' * level} `{prefix}`", "", "```text", parser.format_help().rstrip(), "```", ""]
    for name, sub in _subcommands(parser).items():
        out += _sections(sub, f"{prefix} {name}", level + 1)
    return out


def markdown():
    """Every verb's help, as Markdown sections (``cavis``, then ``cavis VERB``, then sub-verbs)."""
    from cavis.cli import build_parser

    before = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(COLUMNS)  # argparse wraps to the terminal's width
    try:
        return "\n".join(_sections(build_parser(), "cavis", 2))
    finally:
        if before is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = before


def write(app=None):
    """Write :data:`OUT` (the ``builder-inited`` hook of ``conf.py``), leaving it alone if unchanged."""
    text = markdown()
    if not OUT.exists() or OUT.read_text() != text:
        OUT.write_text(text)
