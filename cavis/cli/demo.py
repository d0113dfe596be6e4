"""``cavis demo``: render the built-in paper scene (80 x 80 x 10, 400 x 300, 15 s) into ./cavis-demo/."""

from __future__ import annotations

from ..scene import default_scene
from .render import add_common_render_options, render_and_report


def add_parser(sub):
    """Register ``cavis demo``."""
    p = sub.add_parser("demo", help="render the built-in paper scene",
                       description=__doc__.splitlines()[0])
    p.add_argument("--out", default="cavis-demo", metavar="DIR",
                   help="output folder (default: ./cavis-demo)")
    add_common_render_options(p)
    p.set_defaults(func=run)


def run(args):
    """Run ``cavis demo``."""
    return render_and_report(default_scene(), args.out, args)
