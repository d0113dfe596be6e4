"""``cavis stats --scene SCENE.toml --steps N --out DIR``: cloud statistics over time, as CSV and plots.

Writes ``DIR/stats.csv`` (one row per recorded step, the columns of
:data:`cavis.analysis.stats.FIELDS`), ``DIR/cloud_sizes.csv`` (every cloud's
size with its step), ``DIR/timeseries.png`` (the quantities against the step)
and ``DIR/size_distribution.png`` (cloud sizes on log-log axes). Without
``--scene`` the built-in paper scene runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..atomic import check_output_file, check_output_folder
from ..errors import CavisError
from ..limits import check_steps

#: the files written into DIR
OUTPUTS = ("stats.csv", "cloud_sizes.csv", "timeseries.png", "size_distribution.png")


def add_parser(sub):
    """Register ``cavis stats``."""
    p = sub.add_parser("stats", help="cloud statistics over time, as CSV and plots",
                       description=__doc__.splitlines()[0])
    p.add_argument("--scene", metavar="SCENE.toml", help="scene file (default: the built-in paper scene)")
    p.add_argument("--steps", type=int, default=None, metavar="N", help="automaton steps to run")
    p.add_argument("--every", type=int, default=1, metavar="K", help="record every K steps (default: 1)")
    p.add_argument("--series", metavar="FILE",
                   help="instead of running, read a series saved by cavis simulate --save-every")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args):
    """Run ``cavis stats``."""
    from ..analysis.plots import plot_size_distribution, plot_timeseries
    from ..analysis.stats import series_statistics, statistics, write_csv, write_sizes_csv
    from ..scene import default_scene, load_scene

    out = Path(args.out)
    check_output_folder(out, what="--out")
    for file_name in OUTPUTS:
        check_output_file(out / file_name, what="--out")
    scene = load_scene(args.scene) if args.scene else default_scene()
    geometry = dict(radius=scene.metaball.radius, spacing=scene.lattice.spacing, origin=scene.lattice.origin)
    name = Path(args.scene).name if args.scene else "built-in paper scene"
    if args.series:
        if args.steps is not None:
            raise CavisError("give either --steps (run the scene) or --series (read a saved run), not both")
        from ..automaton.io import load_series

        steps, states = load_series(args.series)
        stats = series_statistics(steps, states, periodic=scene.lattice.boundary == "periodic-xy", **geometry)
        name = Path(args.series).name
    else:
        if args.steps is None or args.steps < 0:
            raise CavisError(f"--steps must be given and >= 0, got {args.steps}")
        check_steps(args.steps, "--steps")
        if args.every < 1:
            raise CavisError(f"--every must be >= 1, got {args.every}")
        from tqdm import tqdm

        from ..automaton import CloudAutomaton

        automaton = CloudAutomaton(scene.lattice.shape, scene=scene)
        with tqdm(total=args.steps, unit="step", disable=args.no_progress or not sys.stderr.isatty()) as bar:
            def advance(step, _automaton):
                bar.update(step - bar.n)

            stats = statistics(automaton, args.steps, every=args.every, callback=advance, **geometry)
    write_csv(stats, out / "stats.csv")
    write_sizes_csv(stats, out / "cloud_sizes.csv")
    plot_timeseries(stats, out / "timeseries.png", title=name)
    plot_size_distribution(stats, out / "size_distribution.png", title=f"cloud-size distribution, {name}")
    last = {k: stats[k][-1] for k in ("step", "cover", "n_clouds")}
    print(f"{len(stats['step'])} steps recorded in {out}: stats.csv, cloud_sizes.csv, timeseries.png, "
          f"size_distribution.png (last step {last['step']}: cover {last['cover']:.3f}, "
          f"{last['n_clouds']} clouds)")
    return 0
