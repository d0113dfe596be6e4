"""Speed against error of the sun-view buffer's resolution (``render.sun_resolution``).

Usage: ``cavis bench sun-resolution [SCENE ...] [--cache DIR]`` (scenes of
``cavis bench render``; default: paper back-lit). For each scene, the VTK renderer
with the ``"paper"`` and the ``"slabs"`` sun pass at several buffer sizes: median
frame time (sun pass and view pass, 400x300) and relative RMSE against the
ground truth, which is cached in DIR as by ``cavis bench render``. This is the
evidence behind the default of ``render.sun_resolution`` (BENCHMARKS.md).
"""

from __future__ import annotations

from ..cli.bench import count, output_folder
from ..errors import CavisError
from . import _report
from . import render as br
from .machine import describe

RESOLUTIONS = (64, 96, 128, 192, 256, 384)


def add_arguments(parser):
    parser.add_argument("scenes", nargs="*", default=["paper", "back-lit"], metavar="SCENE",
                        help=f"scenes of cavis bench render ({', '.join(br.SCENES)}; default: paper back-lit)")
    parser.add_argument("--cache", default="cavis-bench-cache", help="ground-truth cache folder")
    parser.add_argument("--frames", metavar="N", default=5, help="timed frames per configuration, >= 1 (default 5)")


def run(args):
    """Print time and error per sun pass and resolution, per scene; returns 0."""
    unknown = [name for name in args.scenes if name not in br.SCENES]
    if unknown:
        raise CavisError(f"SCENE {unknown[0]!r} is not a scene of cavis bench render (known: {', '.join(br.SCENES)})")
    frames = count(args.frames, "--frames")
    cache = output_folder(args.cache, "--cache")
    print(describe())
    for name in args.scenes:
        scene = br.bench_scene(name)
        balls = br.scene_state(scene)
        truth, _ = br.ground_truth(scene, balls, br.GT_STEP.get(name, br.DEFAULT_STEP), cache)
        print(f"{name}: {len(balls)} metaballs; median of {frames} frames, rel. RMSE against the ground truth")
        for sun in ("paper-after", "slabs-8"):
            for res in RESOLUTIONS:
                seconds, image = br.time_config(br.Config("vtk", sun=sun), scene.replace(**{"render.sun_resolution": res}),
                                                balls, frames)
                print(f"  {sun:12s} {res:4d} px: {seconds * 1e3:7.1f} ms  {_report.rel_rmse(image, truth):.4f}", flush=True)
        seconds, image = br.time_config(br.Config("vtk", sun="exact"), scene, balls, frames)
        print(f"  exact (no buffer):  {seconds * 1e3:7.1f} ms  {_report.rel_rmse(image, truth):.4f}")
    return 0
