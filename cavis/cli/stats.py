"""``cavis stats [RUN.nc ...] --out DIR``: cloud statistics over time, as tables and plots.

With no RUN, runs a scene (``--scene``, default the built-in paper scene) for
``--steps N`` and records every ``--every K`` steps; with one RUN (a run file
of ``cavis simulate``), reads it. DIR gets the tables (:data:`TABLES`, as CSV
and, with pyarrow, Parquet) and the plots (:data:`PLOTS`) of one run, or for
several RUNs their tables stacked with a ``run`` column, ``summary.csv`` (per
group of runs that differ only in their seed) and ``comparison.png``
(docs/analysis.md, 'Statistics as tables', 'Plots and comparisons').

DIR is one result, whole: the files are written into a temporary folder
beside it that then replaces DIR in one step (:func:`cavis.atomic.atomic_folder`),
so DIR holds the old set or the new one, never a mix (a stale
``regions.csv`` of another run, the half of a set a full disk cut short).
DIR is locked for the run: a second ``cavis stats`` into it is refused. DIR
may be a new path, an empty folder or a folder of earlier ``cavis stats``
outputs; a folder holding anything else (a user's notes, a subfolder) is
refused, so nothing of the user's is deleted.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..analysis.compare import combine, group_runs, summarize
from ..analysis.components import CONNECTIVITIES
from ..analysis.files import parquet_available, write_table
from ..analysis.plots import (plot_cloud_heights, plot_comparison, plot_lifetimes, plot_profiles,
                              plot_size_distribution, plot_time_height, plot_timeseries)
from ..analysis.stats import run_statistics
from ..atomic import atomic_folder, check_replaceable_folder
from ..automaton import estimate_bytes
from ..errors import CavisError
from ..limits import check_steps, gib
from ..run import open_run, saved_steps, scene_of, simulate
from ..scene import default_scene, load_scene
from . import VERBS
from . import simulate as simulate_verb  # available_memory looked up when called: cavis simulate's measure
from ._options import shown, step_bar

#: the tables of one run: file stem -> RunStatistics field
TABLES = {"stats": "steps", "clouds": "clouds", "lifetimes": "lifetimes", "regions": "regions",
          "profiles": "profiles", "heights": "heights"}
#: the plots of one run, and of a comparison
PLOTS = ("timeseries.png", "size_distribution.png", "lifetimes.png", "profiles.png", "time_height.png",
         "cloud_heights.png")
COMPARISON = ("summary", "comparison.png")
#: every name a stats folder may hold: the tables in both formats, the plots, the comparison
OWNED = frozenset([f"{stem}{suffix}" for stem in (*TABLES, "summary") for suffix in (".csv", ".parquet")]
                  + [*PLOTS, "comparison.png"])


def add_parser(sub, words=None):
    p = sub.add_parser("stats", help=VERBS["stats"],
                       description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="*", metavar="RUN",
                   help="run files (.nc from cavis simulate); several are compared")
    p.add_argument("--scene", metavar="SCENE.toml",
                   help="scene to run (default: the built-in paper scene; without RUN)")
    p.add_argument("--steps", type=int, default=None, metavar="N", help="automaton steps to run (without RUN)")
    p.add_argument("--every", type=int, default=1, metavar="K", help="record every K steps (default: 1)")
    p.add_argument("--min-size", type=int, default=2, metavar="CELLS",
                   help="smallest cloud; smaller components are counted as specks (default: 2)")
    p.add_argument("--connectivity", type=int, choices=CONNECTIVITIES, default=6, metavar="N",
                   help="cells of one cloud touch by faces (6, the default) or by faces, edges and corners (26)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _label(paths):
    """Short unique labels: the file names (with their folder where two names clash)."""
    names = [shown(Path(p).name) for p in paths]
    if len(set(names)) == len(names):
        return names
    return [shown(Path(p)) for p in paths]


def run(args):
    if args.min_size < 1:
        raise CavisError(f"--min-size must be >= 1, got {args.min_size}")
    out = Path(args.out)
    check_replaceable_folder(out, OWNED, what="--out")
    if args.runs and args.scene:
        raise CavisError("--scene is the scene to run (without RUN); a run file carries its own scene")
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
        return _read_runs(args, out)
    if args.steps is None:
        raise CavisError("give RUN files to read, or --steps N to run a scene")
    check_steps(args.steps, "--steps")
    check_steps(args.every, "--every")
    if args.every < 1:
        raise CavisError(f"--every must be >= 1, got {args.every}")
    return _run_scene(args, out, scene)


def _run_scene(args, out, scene):
    name = shown(Path(args.scene).name) if args.scene else "built-in paper scene"
    scene = scene or default_scene()
    _check_memory(scene, args.steps, args.every)
    with atomic_folder(out, OWNED, what="--out") as folder:
        with step_bar(args.steps, args) as bar:
            run = simulate(scene, args.steps, every=args.every, progress=lambda done, _: bar.update(done - bar.n))
        tables = run_statistics(run, min_size=args.min_size, connectivity=args.connectivity)
        report = _write_one(tables, folder, name)
    print(report.format(out=shown(out)))
    return 0


def _check_memory(scene, steps, every):
    """Refuse, in one line, a run of ``scene`` whose recorded states (held in memory) exceed the memory available."""
    shape = tuple(scene.lattice.shape)
    states = len(saved_steps(0, steps, every))
    need = estimate_bytes(shape, scene.lattice.t_ext) + states * simulate_verb.run_state_bytes(shape)
    have = simulate_verb.available_memory()
    if need > have:
        raise CavisError(f"--steps {steps} --every {every}: {states} states of {'x'.join(map(str, shape))} cells need "
                         f"about {gib(need)} of memory, only {gib(have)} available: write "
                         "the run with cavis simulate --out RUN.nc, then cavis stats RUN.nc")


def _read_runs(args, out):
    datasets = {}
    for label, path in zip(_label(args.runs), args.runs):
        datasets[label] = open_run(path)
    several = len(datasets) > 1
    scenes = {label: scene_of(ds) for label, ds in datasets.items()}
    regions = any(s.seeding.control for s in scenes.values())
    with atomic_folder(out, OWNED, what="--out") as folder:
        results = {}
        for label, ds in datasets.items():
            with step_bar(ds.sizes["step"], args) as bar:
                results[label] = run_statistics(ds, min_size=args.min_size, connectivity=args.connectivity,
                                                callback=lambda _s: bar.update(1))
        if several:
            groups = group_runs(scenes)
            long = {stem: combine({k: getattr(v, field) for k, v in results.items()}, groups)
                    for stem, field in TABLES.items() if regions or stem != "regions"}
            report = _write_several(long, results, folder)
        else:
            (label, tables), = results.items()
            report = _write_one(tables, folder, label)
    print(report.format(out=shown(out)))
    return 0


def _write_tables(tables, folder):
    formats = (".csv", ".parquet") if parquet_available() else (".csv",)
    written = []
    for stem, table in tables.items():
        for suffix in formats:
            write_table(table, folder / f"{stem}{suffix}")
        written.append(f"{stem}.csv")
    return written


def _write_one(tables, folder, name):
    """Write the tables and plots of one run into ``folder``; returns the report, ``{out}`` left to fill."""
    chosen = {stem: getattr(tables, field) for stem, field in TABLES.items()
              if stem != "regions" or len(tables.regions)}
    written = _write_tables(chosen, folder)
    steps = tables.steps
    plot_timeseries(steps, title=name, out=folder / "timeseries.png")
    plot_size_distribution(tables.clouds, len(steps), title=f"cloud-size distribution, {name}",
                           out=folder / "size_distribution.png")
    plot_lifetimes(tables.lifetimes, title=f"cloud lifetimes, {name}", out=folder / "lifetimes.png")
    plot_profiles(tables.profiles, title=f"cloud-fraction profile, {name}", out=folder / "profiles.png")
    plot_time_height(tables.profiles, title=f"cloud fraction against time and height, {name}",
                     out=folder / "time_height.png")
    plot_cloud_heights(tables.heights, title=f"cloud bases and tops, {name}", out=folder / "cloud_heights.png")
    last = steps.iloc[-1]
    return (f"{len(steps)} steps recorded in {{out}}: {', '.join(written + list(PLOTS))} (last step "
            f"{steps.index[-1]}: cover {last['cover']:.3f}, {int(last['n_clouds'])} clouds, "
            f"{steps.attrs['connectivity']}-connected; "
            f"{len(tables.lifetimes)} tracks)")


def _write_several(long, results, folder):
    """Write the stacked tables, the summary and the comparison into ``folder``; returns the report."""
    summary = summarize(long["stats"])
    summary.columns = [f"{q}_{s}" for q, s in summary.columns]
    written = _write_tables({**long, "summary": summary}, folder)
    plot_comparison(long["stats"], title=f"{len(results)} runs", out=folder / "comparison.png")
    groups = long["stats"]["group"].nunique()
    return (f"{len(results)} runs in {groups} group{'s' if groups > 1 else ''} compared in {{out}}: "
            f"{', '.join(written)}, comparison.png")
