"""``cavis bench NAME``: benchmarks, printed with the machine and versions.

Each benchmark is a module ``cavis.bench.NAME`` exposing ``add_arguments(parser)``
and ``run(args) -> int``; :data:`BENCHMARKS` is the only place that names them.
Their options are taken as text and checked first thing in each ``run`` by the
helpers below, so every bad value is one line and exit code 2 before any work.
"""

from __future__ import annotations

import importlib
import math
import os
from pathlib import Path

from ..atomic import check_output_file, check_output_folder
from ..bench.machine import load_line
from ..errors import CavisError
from ..limits import MAX_FRAMES, check_seed, check_shape, gib
from . import VERBS, simulate
from ._options import integer

#: most repetitions or frames a benchmark's count takes (at a millisecond each, a quarter of an hour)
MAX_COUNT = MAX_FRAMES
#: most Dask workers a local cluster of ``cavis bench scale`` starts, per CPU core of this machine
WORKERS_PER_CORE = 4

#: benchmark name -> one-line description
BENCHMARKS = {
    "ca": "cell-updates per second of the bit-plane automaton",
    "metaball": "center densities and density sampling against SciPy",
    "render": "speed against error of every renderer configuration",
    "frame": "per-stage timings of one animation frame",
    "fill": "what bounds the VTK view pass: fragments, primitives, fixed cost",
    "scale": "frames per second against Dask workers",
    "sun-resolution": "speed against error of the sun-view buffer's resolution",
    "stats": "cloud statistics per step against the automaton's step",
}


def add_parser(sub, words=None):
    """Register ``cavis bench`` and one sub-verb per benchmark.

    ``words`` are the command's words after ``bench`` (None: every
    benchmark's options, as the documentation shows them): only the
    benchmark they name is imported, the others are listed by their line.
    """
    parser = sub.add_parser("bench", help=VERBS["bench"], description=__doc__.splitlines()[0])
    names = parser.add_subparsers(dest="bench", metavar="NAME", required=True)
    for name, help_text in BENCHMARKS.items():
        p = names.add_parser(name, help=help_text, description=help_text)
        if words is None or words[:1] == [name]:
            module = importlib.import_module(f"cavis.bench.{name.replace('-', '_')}")
            module.add_arguments(p)
            p.set_defaults(func=_reporting_load(module.run))


def _reporting_load(run):
    """``run``, then the load over it: the host's steal and other processes' share (:func:`cavis.bench.machine.load_line`)."""

    def wrapped(args):
        code = run(args)
        line = load_line()
        if line:
            print(line)
        return code

    return wrapped


def count(value, option, minimum=1, maximum=MAX_COUNT, why=None):
    """A count option (repetitions, frames, steps) as an int in [``minimum``, ``maximum``].

    Parameters
    ----------
    value : str or int
        The option's text, or its default.
    option : str
        How the message names the option (``"--repeats"``).
    minimum, maximum : int
    why : str, optional
        What ``maximum`` is, for the message (``"the scene's frames"``).

    Returns
    -------
    int

    Raises
    ------
    CavisError
        ``value`` is not an integer or is out of the range.
    """
    number = integer(value, option, minimum)
    if number > maximum:
        raise CavisError(f"{option} must be <= {maximum}{f' ({why})' if why else ''}, got {number}")
    return number


def counts(values, option, minimum=1, maximum=MAX_COUNT, why=None):
    """Each of a list option's values checked by :func:`count`; returns the list of ints."""
    return [count(v, option, minimum, maximum, why) for v in values]


def workers(values, option="--workers"):
    """Dask worker counts, each in [1, :data:`WORKERS_PER_CORE` x the CPU cores]; returns the list of ints."""
    cores = os.cpu_count() or 1
    return counts(values, option, 1, WORKERS_PER_CORE * cores, f"{WORKERS_PER_CORE} per CPU core, {cores} cores")


def seed(value, option="--seed"):
    """A random seed option as an int in [0, :data:`cavis.limits.MAX_SEED`]."""
    return check_seed(integer(value, option, 0), option)


def positive(values, option, maximum):
    """Each of a list option's values as a finite float in (0, ``maximum``]; returns the list of floats.

    Raises
    ------
    CavisError
        A value is not a number, is not finite, or is out of the range.
    """
    out = []
    for text in values:
        try:
            number = float(text)
        except (TypeError, ValueError):
            raise CavisError(f"{option} must be a number, got {text!r}") from None
        if not (math.isfinite(number) and 0 < number <= maximum):
            raise CavisError(f"{option} must be > 0 and <= {maximum:g}, got {text}")
        out.append(number)
    return out


def lattice_sizes(text, option, memory):
    """A comma-separated list of lattice sizes ``NXxNYxNZ``, each a lattice that fits in the memory available.

    Parameters
    ----------
    text : str
        The option's text.
    option : str
        How the message names the option (``"--sizes"``).
    memory : callable
        ``memory(shape)``: bytes the benchmark needs at that lattice size.

    Returns
    -------
    list of tuple of int

    Raises
    ------
    CavisError
        An item is not three integers >= 1 joined by ``x``, or its lattice
        needs more memory than is available now (as ``cavis simulate``
        refuses a lattice).
    """
    shapes = []
    for item in text.split(","):
        try:
            values = [int(v) for v in item.lower().split("x")]
        except ValueError:
            raise CavisError(f"{option}: expected NXxNYxNZ[,...], got {text!r}") from None
        shape = check_shape(values, f"{option} {item!r}")
        need, have = memory(shape), simulate.available_memory()
        if need > have:
            raise CavisError(f"{option}: lattice {'x'.join(map(str, shape))} needs about {gib(need)} of memory, "
                             f"only {gib(have)} available")
        shapes.append(shape)
    return shapes


def output_folder(path, option):
    """An output folder option as a :class:`~pathlib.Path`, refused in one line where a folder cannot be.

    Raises
    ------
    CavisError
        As :func:`cavis.atomic.check_output_folder`: something other than a
        folder is there, a parent is not a folder, or it takes no new file.
    """
    check_output_folder(path, what=option)
    return Path(path)


def output_files(folder, names, option):
    """Refuse, in one line, a file the benchmark would write in ``folder`` (``names``) that cannot be written there."""
    for name in names:
        check_output_file(Path(folder) / name, what=f"{option} file")
