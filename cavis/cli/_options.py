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


def require_scene(path, scene, option="--scene"):
    """Refuse an ``.npz`` state or series given without its scene, naming the file and ``option``.

    An ``.npz`` stores no scene (its geometry and ``t_ext`` would be
    guessed); a run file (``.nc``) carries its own.

    Parameters
    ----------
    path : str or os.PathLike
        The input file.
    scene : object or None
        What the verb's ``option`` gave.
    option : str or None
        The verb's option for a scene file; None where the verb has none.

    Raises
    ------
    CavisError
    """
    if scene is None and os.fspath(path).lower().endswith(".npz"):
        how = (f"give its scene file with {option} SCENE.toml" if option else
               "give a run file (cavis simulate --out RUN.nc) or a scene file")
        raise CavisError(f"{shown(path)!r} is an .npz, which stores no scene: {how}")
