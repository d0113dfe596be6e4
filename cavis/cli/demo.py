"""``cavis demo``: render a built-in scene (the paper's: 80 x 80 x 10, 400 x 300, 15 s) into ./cavis-demo/."""

from __future__ import annotations

from ..scene import BUILT_IN_SCENES, default_scene
from .render import add_common_render_options, render_and_report
from . import VERBS


def add_parser(sub, words=None):
    p = sub.add_parser("demo", help=VERBS["demo"],
                       description=__doc__.splitlines()[0])
    p.add_argument("--scene", default=BUILT_IN_SCENES[0], choices=BUILT_IN_SCENES,
                   help="the built-in scene: the paper's model (default), or the realistic one (every "
                        "scattering order, the physical sky lighting the clouds, metered exposure, filmic curve)")
    p.add_argument("--out", default="cavis-demo", metavar="DIR",
                   help="output folder (default: ./cavis-demo)")
    add_common_render_options(p)
    p.set_defaults(func=run)


def run(args):
    return render_and_report(default_scene(args.scene), args.out, args)
