"""``cavis check RUN.nc``: read every chunk of a run and check its values, in one line."""

from __future__ import annotations

import argparse

from ..run import check_run
from . import VERBS

DESCRIPTION = """\
Read every chunk of every variable of a run file and check its values: hum,
act, cld and ext must be 0 or 1 and age at most the run's lattice.t_ext, at
every saved step. Prints one line: OK (exit code 0), or the first problem,
naming the variable, the saved step and the cell (exit code 2). A file that is
not a cavis run, or one that would make cavis read other files (an external
link, external storage or a virtual dataset), is refused without reading any
of its data.

  cavis check RUN.nc

An old .npz state or series is converted to a run file first (cavis convert).
"""


def add_parser(sub, words=None):
    p = sub.add_parser("check", help=VERBS["check"],
                       description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", metavar="RUN", help="a run file (.nc from cavis simulate)")
    p.set_defaults(func=run)


def run(args):
    print(check_run(args.run))
    return 0
