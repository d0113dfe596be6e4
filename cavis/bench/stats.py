"""``cavis bench stats``: cloud statistics per step against the automaton's step.

For each lattice: a scene whose clouds fill it as the paper's scene fills
its 80 x 80 x 10 lattice (the paper scene itself at that size; at 256 x 256
x 64 its six control points spread over the larger lattice, their radii
scaled alike), run past its build-up, then, interleaved so that load changes
hit both alike, the median time of one automaton step (rules and seeding)
and of the statistics of the state it leaves (what
:func:`cavis.analysis.run_statistics` does per recorded step: counting the
bits of the state in the run's (z, y, x) layout, tracking and the per-control-point regions
included).
"""

from __future__ import annotations

import dataclasses
import statistics as stat
import time

import numpy as np

from ..analysis.sources import frame, geometry_of
from ..analysis.stats import _Pass
from ..automaton import CloudAutomaton
from ..cli.bench import count
from ..limits import MAX_STEPS
from ..scene import default_scene
from .machine import describe

SIZES = ((80, 80, 10), (256, 256, 64))


def add_arguments(parser):
    parser.add_argument("--repeats", metavar="N", default=15, help="timed steps per lattice, >= 3 (default: 15)")
    parser.add_argument("--warmup", metavar="N", default=None,
                        help=f"steps run before timing, in [0, {MAX_STEPS}] "
                             "(default: the scene's warm-up, at least 100)")


def scaled_scene(shape):
    """The paper scene spread over a lattice of ``shape`` (its own shape: the paper scene).

    The control points' horizontal positions and radii, and the camera's
    position, focal point and parallel scale, scale with the lattice's width
    (the smaller of the two horizontal ratios), so the clouds fill the larger
    lattice as they fill the paper's and the clouds view frames it as the
    paper's camera frames its own. Used by ``cavis bench stats`` and by
    ``benchmarks/explore.py``'s research sizes.
    """
    scene = default_scene()
    base = scene.lattice.shape
    if tuple(shape) == tuple(base):
        return scene
    s = min(shape[0] / base[0], shape[1] / base[1])
    control = []
    for cp in scene.seeding.control:
        frames = [dataclasses.replace(kf, position=(kf.position[0] * s, kf.position[1] * s, kf.position[2]),
                                      radius=None if kf.radius is None else kf.radius * s)
                  for kf in cp.keyframes]
        control.append(dataclasses.replace(cp, keyframes=tuple(frames)))
    cam = scene.camera
    return scene.replace(**{"lattice.shape": tuple(shape), "seeding.control": tuple(control),
                            "camera.position": tuple(s * v for v in cam.position),
                            "camera.focal_point": tuple(s * v for v in cam.focal_point),
                            "camera.parallel_scale": s * cam.parallel_scale})  # validated, as every Scene made


def run(args):
    """Run the benchmark and print the table."""
    repeats = count(args.repeats, "--repeats", 3)
    warmup = None if args.warmup is None else count(args.warmup, "--warmup", 0, MAX_STEPS)
    print(describe(("numpy", "scipy", "connected-components-3d", "pandas", "xarray", "h5netcdf")))
    print(f"median of {repeats} steps; statistics of each state right after its step")
    print(f"{'lattice':>12} {'cld cells':>9} {'clouds':>6} {'step ms':>8} {'stats ms':>9} {'ratio':>6}")
    for shape in SIZES:
        scene = scaled_scene(shape)
        ca = CloudAutomaton(scene=scene)
        ca.step(warmup if warmup is not None else max(100, int(scene.animation.warmup_steps)))
        geometry = geometry_of(ca.scene, ca.shape)
        work = _Pass(geometry, 2, bool(geometry.control))
        steps, stats, clouds = [], [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            ca.step()
            t1 = time.perf_counter()
            row, *_ = work.measure(*frame(ca.t, ca.state(layout="zyx")))
            t2 = time.perf_counter()
            steps.append(t1 - t0)
            stats.append(t2 - t1)
            clouds.append(row["n_clouds"])
        s, q = stat.median(steps), stat.median(stats)
        print(f"{'x'.join(map(str, shape)):>12} {row['cld']:>9} {int(np.median(clouds)):>6} {s * 1e3:>8.3g} "
              f"{q * 1e3:>9.3g} {q / s:>5.1f}x", flush=True)
    return 0
