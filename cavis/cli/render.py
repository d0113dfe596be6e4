"""``cavis render SCENE.toml --out DIR``: the frames of an animation and its video."""

from __future__ import annotations

from ..distributed import DaskExecutor
from ..errors import CavisError
from ..pipeline import VIDEO_FORMATS, SequentialExecutor, render_animation
from ..render import RENDERERS
from ..render.sunpass import SUN_PASSES
from ..scene import AUTO_EXPOSURE, load_scene
from . import VERBS
from ._options import shown


def add_common_render_options(parser):
    """Options shared by ``render`` and ``demo``."""
    parser.add_argument("--frames", type=int, default=None, metavar="N",
                        help="render only the first N frames")
    parser.add_argument("--renderer", choices=tuple(RENDERERS), default=None,
                        help="override the scene's renderer")
    parser.add_argument("--sun-pass", choices=SUN_PASSES, default=None,
                        help="override the scene's sun pass")
    parser.add_argument("--video", choices=VIDEO_FORMATS, default="mp4",
                        help="video assembled from the frames (default: mp4)")
    parser.add_argument("--linear", action="store_true",
                        help="also write each frame's linear radiance, before exposure and tone map, as "
                             "frames/frame_NNNNN.npy (float32, height x width x 3, row 0 at the top)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace frames of another scene found in DIR")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="render frames in parallel on a Dask LocalCluster of N processes "
                             "(needs: pip install 'cavis[dask]')")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="render on a running Dask cluster, e.g. tcp://host:8786")


def apply_overrides(scene, args):
    """Return ``scene`` with the command-line overrides applied."""
    changes = {f"render.{name}": value for name in ("renderer", "sun_pass") if (value := getattr(args, name))}
    return scene.replace(**changes) if changes else scene


def render_and_report(scene, out, args):
    """Render, print one summary line, return 0."""
    if args.frames is not None and args.frames < 1:
        raise CavisError(f"--frames must be >= 1, got {args.frames}")
    executor = SequentialExecutor()
    if args.workers is not None or args.scheduler is not None:
        executor = DaskExecutor(workers=args.workers, scheduler=args.scheduler)
    result = render_animation(
        apply_overrides(scene, args), out, n_frames=args.frames, video=args.video,
        progress=not args.no_progress, overwrite=args.overwrite, executor=executor, linear=args.linear,
    )
    n = len(result["frames"])
    skipped = n - result["rendered"]
    video = f", video {shown(result['video'])}" if result["video"] else ""
    metered = scene.render.exposure == AUTO_EXPOSURE and result["exposure"] is not None
    exposure = f", exposure {result['exposure']:.4g} (metered on frame 0)" if metered else ""
    print(f"{n} frames in {shown(out)}/frames ({result['rendered']} rendered, {skipped} already complete)"
          f"{exposure}{video}")
    return 0


def add_parser(sub, words=None):
    p = sub.add_parser("render", help=VERBS["render"],
                       description=__doc__.splitlines()[0])
    p.add_argument("scene", metavar="SCENE.toml", help="scene file")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_common_render_options(p)
    p.set_defaults(func=run)


def run(args):
    return render_and_report(load_scene(args.scene), args.out, args)
