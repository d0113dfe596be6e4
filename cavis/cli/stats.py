"""``cavis stats [RUN.nc ...] --out DIR``: cloud statistics over time, as tables and plots.

With no RUN, runs a scene (``--scene``, default the built-in paper scene) for
``--steps N`` and records every ``--every K`` steps. With one RUN (a run file
of ``cavis simulate``, or an old ``.npz`` series, whose geometry comes from
``--scene``), reads it. Either way DIR gets ``stats.csv`` (one row per
recorded step), ``clouds.csv`` (every cloud: step, cloud, size, track),
``lifetimes.csv`` (one row per track), ``regions.csv`` (per control point,
when the scene has some), the same as ``.parquet`` when pyarrow is
installed, and ``timeseries.png``, ``size_distribution.png``,
``lifetimes.png``. With several RUNs, DIR gets the runs' tables stacked
with a ``run`` column, ``summary.csv`` (mean, standard deviation, range
per step of each group of runs that differ only in their seed) and
``comparison.png``.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..atomic import check_output_file, check_output_folder
from ..errors import CavisError
from ._options import step_bar
from ..limits import check_steps

#: the tables of one run: file stem -> RunStatistics field
TABLES = {"stats": "steps", "clouds": "clouds", "lifetimes": "lifetimes", "regions": "regions"}
#: the plots of one run, and of a comparison
PLOTS = ("timeseries.png", "size_distribution.png", "lifetimes.png")
COMPARISON = ("summary", "comparison.png")


def add_parser(sub):
    """Register ``cavis stats``."""
    p = sub.add_parser("stats", help="cloud statistics over time, as tables and plots",
                       description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="*", metavar="RUN",
                   help="run files (.nc from cavis simulate; an old .npz series with --scene); "
                        "several are compared")
    p.add_argument("--scene", metavar="SCENE.toml",
                   help="scene to run (default: the built-in paper scene), or the geometry of a .npz series")
    p.add_argument("--steps", type=int, default=None, metavar="N", help="automaton steps to run (without RUN)")
    p.add_argument("--every", type=int, default=1, metavar="K", help="record every K steps (default: 1)")
    p.add_argument("--min-size", type=int, default=2, metavar="CELLS",
                   help="smallest cloud; smaller components are counted as specks (default: 2)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _formats():
    from ..analysis.files import parquet_available

    return (".csv", ".parquet") if parquet_available() else (".csv",)


def _outputs(out, several, regions):
    stems = [s for s in TABLES if regions or s != "regions"]
    if several:
        stems.append("summary")
    files = [out / f"{stem}{suffix}" for stem in stems for suffix in _formats()]
    return files + [out / name for name in (("comparison.png",) if several else PLOTS)]


def _label(paths):
    """Short unique labels: the file names (with their folder where two names clash)."""
    names = [Path(p).name for p in paths]
    if len(set(names)) == len(names):
        return names
    return [str(Path(p)) for p in paths]


def run(args):
    """Run ``cavis stats``."""
    from ..scene import load_scene

    if args.min_size < 1:
        raise CavisError(f"--min-size must be >= 1, got {args.min_size}")
    out = Path(args.out)
    check_output_folder(out, what="--out")
    scene = load_scene(args.scene) if args.scene else None
    if args.runs:
        if args.steps is not None:
            raise CavisError("give either --steps (run a scene) or RUN files (read saved runs), not both")
        if args.every != 1:
            raise CavisError("--every is for running a scene; a RUN has its saved steps already")
        seen = {}
        for path in args.runs:
            key = os.path.realpath(path)
            if key in seen:
                raise CavisError(f"RUN {path!r} is given twice (as {seen[key]!r} too)")
            seen[key] = path
        if scene is not None and any(Path(p).suffix.lower() == ".nc" for p in args.runs):
            raise CavisError("--scene is the geometry of an .npz series; a .nc run carries its own scene")
        return _read_runs(args, out, scene)
    if args.steps is None:
        raise CavisError("give RUN files to read, or --steps N to run a scene")
    check_steps(args.steps, "--steps")
    if args.every < 1:
        raise CavisError(f"--every must be >= 1, got {args.every}")
    return _run_scene(args, out, scene)


def _run_scene(args, out, scene):
    from ..analysis.stats import run_statistics
    from ..automaton import CloudAutomaton
    from ..scene import default_scene

    name = Path(args.scene).name if args.scene else "built-in paper scene"
    scene = scene or default_scene()
    outputs = _outputs(out, False, bool(scene.seeding.control))
    for path in outputs:
        check_output_file(path, what="--out")
    automaton = CloudAutomaton(scene=scene)
    with step_bar(args.steps, args) as bar:
        tables = run_statistics(automaton, args.steps, every=args.every, min_size=args.min_size,
                                callback=lambda step: bar.update(step - bar.n))
    return _write_one(tables, out, name)


def _read_runs(args, out, scene):
    from ..analysis.compare import combine, group_runs
    from ..analysis.stats import run_statistics
    from ..run import open_run, scene_of

    datasets = {}
    for label, path in zip(_label(args.runs), args.runs):
        datasets[label] = open_run(path, scene=scene)
    several = len(datasets) > 1
    scenes = {label: scene_of(ds) for label, ds in datasets.items()}
    regions = any(s.seeding.control for s in scenes.values())
    for path in _outputs(out, several, regions):
        check_output_file(path, what="--out")
    results = {}
    for label, ds in datasets.items():
        with step_bar(ds.sizes["step"], args) as bar:
            results[label] = run_statistics(ds, min_size=args.min_size, callback=lambda _s: bar.update(1))
    if not several:
        (label, tables), = results.items()
        return _write_one(tables, out, label)
    groups = group_runs(scenes)
    long = {stem: combine({k: getattr(v, field) for k, v in results.items()}, groups)
            for stem, field in TABLES.items() if regions or stem != "regions"}
    return _write_several(long, results, out)


def _write_tables(tables, out):
    from ..analysis.files import write_table

    written = []
    for stem, table in tables.items():
        for suffix in _formats():
            write_table(table, out / f"{stem}{suffix}")
        written.append(f"{stem}.csv")
    return written


def _write_one(tables, out, name):
    from ..analysis.plots import plot_lifetimes, plot_size_distribution, plot_timeseries

    out.mkdir(parents=True, exist_ok=True)
    chosen = {stem: getattr(tables, field) for stem, field in TABLES.items()
              if stem != "regions" or len(tables.regions)}
    written = _write_tables(chosen, out)
    steps = tables.steps
    plot_timeseries(steps, title=name, out=out / "timeseries.png")
    plot_size_distribution(tables.clouds, len(steps), title=f"cloud-size distribution, {name}",
                           out=out / "size_distribution.png")
    plot_lifetimes(tables.lifetimes, title=f"cloud lifetimes, {name}", out=out / "lifetimes.png")
    last = steps.iloc[-1]
    print(f"{len(steps)} steps recorded in {out}: {', '.join(written + list(PLOTS))} (last step "
          f"{steps.index[-1]}: cover {last['cover']:.3f}, {int(last['n_clouds'])} clouds; "
          f"{len(tables.lifetimes)} tracks)")
    return 0


def _write_several(long, results, out):
    from ..analysis.compare import summarize
    from ..analysis.plots import plot_comparison

    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(long["stats"])
    summary.columns = [f"{q}_{s}" for q, s in summary.columns]
    written = _write_tables({**long, "summary": summary}, out)
    plot_comparison(long["stats"], title=f"{len(results)} runs", out=out / "comparison.png")
    groups = long["stats"]["group"].nunique()
    print(f"{len(results)} runs in {groups} group{'s' if groups > 1 else ''} compared in {out}: "
          f"{', '.join(written)}, comparison.png")
    return 0
