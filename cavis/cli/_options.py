"""Option values the verbs share: checked here, so every bad one is the same one-line error."""

from __future__ import annotations

import os
import sys

from ..errors import CavisError


def integer(text, option, minimum=None):
    """``text`` as an int of at least ``minimum``, or CavisError naming ``option``."""
    try:
        value = int(text)
    except (TypeError, ValueError):
        raise CavisError(f"{option} must be an integer, got {text!r}") from None
    if minimum is not None and value < minimum:
        raise CavisError(f"{option} must be >= {minimum}, got {value}")
    return value


def step_bar(total, args, desc=None):
    """A tqdm bar over ``total`` steps on stderr: off with ``--no-progress`` or when stderr is no terminal."""
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc=desc, disable=args.no_progress or not sys.stderr.isatty())


def shown(path):
    """``path`` as a terminal can print it: a name that is not UTF-8 (bytes kept by surrogateescape) with U+FFFD.

    The file is written under its real name; only what is printed changes.
    """
    return os.fsencode(path).decode("utf-8", errors="replace")
