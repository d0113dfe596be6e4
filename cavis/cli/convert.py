"""``cavis convert OLD.npz RUN.nc``: an old state or series file as a run file."""

from __future__ import annotations

import argparse

from ..atomic import check_output_file
from ..errors import CavisError
from ..run.legacy import convert_npz, is_npz
from ._options import shown
from . import VERBS

DESCRIPTION = """\
Write an old .npz state (cavis simulate --out S.npz) or series
(S.series.npz, --save-every) as a run file: the netCDF-4 file that cavis
simulate --out RUN.nc writes, with the same variables, coordinates and CF
attributes. An .npz stores no scene: --scene gives the one it was run
with (its lattice shape must be the states'), which the run file then
carries, so every later command reads the run alone.

  cavis convert S.series.npz --scene SCENE.toml RUN.nc

The run file's attribute initial_state names the .npz; its history is this
command line. RUN.nc is written whole or not at all.
"""


def add_parser(sub, words=None):
    p = sub.add_parser("convert", help=VERBS["convert"],
                       description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", metavar="OLD.npz", help="a state or series file of an older cavis")
    p.add_argument("out", metavar="RUN.nc", help="the run file to write")
    p.add_argument("--scene", metavar="SCENE.toml", help="the scene the states were run with (required)")
    p.set_defaults(func=run)


def run(args):
    import shlex

    if not is_npz(args.source):
        raise CavisError(f"{shown(args.source)!r}: cavis convert reads an .npz state or series; "
                         "a run file needs no conversion")
    if args.scene is None:
        raise CavisError(f"{shown(args.source)!r} is an .npz, which stores no scene: "
                         "give the scene it was run with, --scene SCENE.toml")
    check_output_file(args.out, suffixes=(".nc",), what="RUN.nc")
    history = shlex.join(["cavis", "convert", shown(args.source), "--scene", shown(args.scene), shown(args.out)])
    written = convert_npz(args.source, args.scene, args.out, history=history,
                          initial_state=f"converted from {shown(args.source)!r}")
    print(f"wrote {written} states to {shown(args.out)}")
    return 0
