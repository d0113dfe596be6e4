"""``cavis bench scale``: frames per second against Dask workers.

Renders the first ``--frames`` frames of a scene sequentially (in this
process) and on Dask with each worker count; every configuration first
renders the frames once into a scratch folder (warm-up: worker start,
window creation, imports), then again, timed, into a fresh folder.
``--scheduler`` measures a running cluster instead of local ones.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from ..cli.bench import WORKERS_PER_CORE, count, workers
from ..distributed import DaskExecutor, _import_dask, dask_client, worker_env
from ..pipeline import Timeline, render_animation
from ..render.bounds import check_render
from ..scene import default_scene, load_scene
from .machine import describe


def add_arguments(parser):
    parser.add_argument("--scene", default=None, help="scene file (default: the built-in paper scene)")
    parser.add_argument("--frames", metavar="N", default=48,
                        help="frames per measurement, >= 1 and at most the scene's (default 48)")
    parser.add_argument("--workers", metavar="N", nargs="+", default=[1, 2],
                        help=f"worker counts, each in [1, {WORKERS_PER_CORE} x the CPU cores] (default 1 2)")
    parser.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (tcp://host:8786)")


def _timed(scene, frames, scheduler=None):
    def executor():
        return None if scheduler is None else DaskExecutor(scheduler=scheduler)

    with tempfile.TemporaryDirectory() as tmp:
        render_animation(scene, Path(tmp) / "warm", n_frames=frames, video="none", progress=False, executor=executor())
        t0 = time.perf_counter()
        render_animation(scene, Path(tmp) / "timed", n_frames=frames, video="none", progress=False, executor=executor())
        return time.perf_counter() - t0


def run(args):
    """Run the benchmark and print a table."""
    counts = workers(args.workers)
    scene = load_scene(args.scene) if args.scene else default_scene()
    check_render(scene)
    frames = count(args.frames, "--frames", 1, Timeline.from_scene(scene).n_frames, "the scene's frames")
    _, LocalCluster, _ = _import_dask()
    if args.scheduler:
        with dask_client(scheduler=args.scheduler):
            pass  # a malformed or unreachable address is refused before the sequential run
    print(describe(("numpy", "vtk", "dask", "distributed")))
    print(f"scene: {args.scene or 'built-in paper scene'}, {frames} frames, renderer {scene.render.renderer}")
    print(f"{'configuration':<28} {'seconds':>8} {'frames/s':>9} {'speed-up':>9}")
    base = _timed(scene, frames)
    print(f"{'sequential (no Dask)':<28} {base:8.2f} {frames / base:9.2f} {1.0:9.2f}")
    if args.scheduler:
        t = _timed(scene, frames, scheduler=args.scheduler)
        print(f"{'cluster ' + args.scheduler:<28} {t:8.2f} {frames / t:9.2f} {base / t:9.2f}")
        return 0
    for n in counts:
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                          env=worker_env(n)) as cluster:
            t = _timed(scene, frames, scheduler=cluster.scheduler_address)
        print(f"{f'LocalCluster, {n} worker(s)':<28} {t:8.2f} {frames / t:9.2f} {base / t:9.2f}")
    return 0
