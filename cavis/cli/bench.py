"""``cavis bench NAME``: benchmarks, printed with the machine and versions.

Each benchmark is a module ``cavis.bench.NAME`` exposing
``add_arguments(parser)`` and ``run(args) -> int``; the list below is the
only place that names them.
"""

from __future__ import annotations

import importlib

#: benchmark name -> one-line description
BENCHMARKS = {
    "ca": "cell-updates per second of the bit-plane automaton against the boolean reference",
    "metaball": "center densities and density sampling against SciPy",
    "render": "speed against error of every renderer configuration",
    "frame": "per-stage timings of one animation frame",
    "fill": "what bounds the VTK view pass: fragments, primitives, fixed cost",
    "scale": "frames per second against Dask workers",
    "sun-resolution": "speed against error of the sun-view buffer's resolution",
    "stats": "cloud statistics per step against the automaton's step",
    "explore": "milliseconds per interaction of cavis explore, on the server and in a browser",
}


def add_parser(sub):
    """Register ``cavis bench`` and one sub-verb per available benchmark."""
    parser = sub.add_parser("bench", help="run a benchmark", description=__doc__.splitlines()[0])
    names = parser.add_subparsers(dest="bench", metavar="NAME", required=True)
    for name, help_text in BENCHMARKS.items():
        try:
            module = importlib.import_module(f"cavis.bench.{name.replace('-', '_')}")
        except ModuleNotFoundError as exc:
            if exc.name != f"cavis.bench.{name.replace('-', '_')}":
                raise
            continue  # not written yet
        p = names.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(p)
        p.set_defaults(func=_reporting_load(module.run))


def _reporting_load(run):
    """``run``, then the host's load over it (see :func:`cavis.bench.machine.steal_line`)."""

    def wrapped(args):
        from ..bench.machine import steal_line

        code = run(args)
        line = steal_line()
        if line:
            print(line)
        return code

    return wrapped
