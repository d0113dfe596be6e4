"""``cavis bench metaball``: center densities against SciPy, and density sampling.

1. :func:`cavis.metaball.center_density` against ``scipy.ndimage.convolve``
   with the same ball kernel on a random 256x256x64 lattice at radius 2 (the
   speed-up), and against the whole ndimage recipe (two convolutions and a
   division), which computes the same q.
2. Larger radii: the run-sum and FFT methods (and ndimage where it is quick).
3. :meth:`~cavis.metaball.MetaballSet.density_grid` on an 80x80x10 lattice at 4 samples per
   cell, for random blobs and a dense random worst case; then ``density`` at random points.

Timings are medians over ``--repeat`` runs, the methods interleaved so that
load from other processes affects them alike.
"""

from __future__ import annotations

import time

import numpy as np
from scipy import ndimage

from ..cli.bench import count, positive, seed
from ..limits import MAX_RADIUS_CELLS
from ..metaball import MetaballSet, center_density
from ..metaball.center import ball_kernel
from .machine import describe


def add_arguments(parser):
    parser.add_argument("--repeat", metavar="N", default=5, help="runs per timing, >= 1 (median reported; default 5)")
    parser.add_argument("--seed", default=0, help="seed of the random lattices, >= 0 (default 0)")
    parser.add_argument("--radii", metavar="R", nargs="+", default=[3.0, 5.0, 8.0, 12.0],
                        help=f"larger radii in cells, in (0, {MAX_RADIUS_CELLS}] (default 3 5 8 12)")


def _medians(functions, repeat):
    """Median seconds of each function, run interleaved ``repeat`` times."""
    times = {name: [] for name in functions}
    for _ in range(repeat):
        for name, fn in functions.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: float(np.median(t)) for name, t in times.items()}


def _ndimage_mean(cld, radius):
    kernel = ball_kernel(radius)
    sums = ndimage.convolve(cld.astype(np.float64), kernel, mode="constant")
    counts = ndimage.convolve(np.ones(cld.shape), kernel, mode="constant")
    return sums / counts


def _blobs(shape, count, rng):
    """A lattice of ``count`` random solid spheres (cloud-like cld)."""
    grid = np.indices(shape).reshape(3, -1).T
    cld = np.zeros(int(np.prod(shape)), bool)
    for _ in range(count):
        center = rng.uniform(0, shape)
        radius = rng.uniform(2, 6)
        cld |= np.sum((grid - center) ** 2, axis=1) < radius**2
    return cld.reshape(shape)


def run(args):
    """Run the benchmark and print a table; returns 0."""
    repeat = count(args.repeat, "--repeat")
    radii = positive(args.radii, "--radii", MAX_RADIUS_CELLS)
    rng = np.random.default_rng(seed(args.seed))
    print(describe())
    print("timings: medians of", repeat, "interleaved runs; other processes may share the CPU")

    cld = rng.random((256, 256, 64)) < 0.3
    kernel = ball_kernel(2.0)
    assert np.array_equal(center_density(cld, 2.0), _ndimage_mean(cld, 2.0))
    t = _medians(
        {
            "center_density": lambda: center_density(cld, 2.0),
            "ndimage.convolve": lambda: ndimage.convolve(cld.astype(np.float64), kernel, mode="constant"),
            "convolve (uint8 in)": lambda: ndimage.convolve(
                cld.view(np.uint8), kernel, output=np.float64, mode="constant"
            ),
            "ndimage mean": lambda: _ndimage_mean(cld, 2.0),
        },
        repeat,
    )
    print("\ncenter_density, 256x256x64, radius 2 (27-point ball), results identical to the ndimage mean")
    for name, sec in t.items():
        print(f"  {name:20s} {sec * 1e3:9.1f} ms")
    ratio = t["ndimage.convolve"] / t["center_density"]
    print(f"  speed-up vs one convolve: {ratio:.1f}x")
    print(f"  speed-up vs convolve with uint8 input, float64 output: {t['convolve (uint8 in)'] / t['center_density']:.1f}x")
    print(f"  speed-up vs ndimage mean: {t['ndimage mean'] / t['center_density']:.1f}x")

    print("\ncenter_density at larger radii, 256x256x64 (ms)")
    print(f"  {'radius':>6s} {'runs':>9s} {'fft':>9s} {'auto':>9s} {'convolve':>9s}")
    for radius in radii:
        fns = {m: (lambda m=m: center_density(cld, radius, method=m)) for m in ("runs", "fft", "auto")}
        if radius <= 5:
            k = ball_kernel(radius)
            fns["convolve"] = lambda k=k: ndimage.convolve(cld.astype(np.float64), k, mode="constant")
        t = _medians(fns, max(1, repeat // 2))
        cells = " ".join(f"{t[n] * 1e3:9.1f}" if n in t else f"{'-':>9s}" for n in ("runs", "fft", "auto", "convolve"))
        print(f"  {radius:6.1f} {cells}")

    print("\ndensity_grid, 80x80x10 lattice, radius 2 cells, 4 samples per cell")
    for label, lattice in (("blobs", _blobs((80, 80, 10), 40, rng)), ("30% random", rng.random((80, 80, 10)) < 0.3)):
        mset = MetaballSet.from_lattice(lattice, 2.0)
        values, _, _ = mset.density_grid(4)
        sec = _medians({"grid": lambda: mset.density_grid(4)}, repeat)["grid"]
        print(f"  {label:11s} {len(mset):6d} metaballs -> {values.shape} samples: {sec * 1e3:7.1f} ms")

    points = rng.uniform(mset.bounds()[0], mset.bounds()[1], (100_000, 3))
    sec = _medians({"points": lambda: mset.density(points)}, max(1, repeat // 2))["points"]
    print(f"\ndensity at 100000 random points ({len(mset)} metaballs): {sec * 1e3:.1f} ms ({1e5 / sec / 1e6:.2f} M points/s)")
    return 0
