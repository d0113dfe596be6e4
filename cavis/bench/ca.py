"""``cavis bench ca``: cell-updates per second of the bit-plane step.

For each lattice size and T_ext in (5, 0): the full rules (growth,
extinction, lifetime; no seeding) from a realistic random state, then the
step with seeding at p = 1e-3 for hum, act and ext everywhere. Every figure
is the median of several repetitions, all taken in one run, so the ratios
hold even on a busy machine. The comparison against the plain boolean
reference (a test oracle) is ``benchmarks/ca_reference.py`` of a source
checkout, which reuses :func:`realistic_state` and :func:`median_seconds`.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from ..automaton import CloudAutomaton, estimate_bytes
from ..cli.bench import count, lattice_sizes
from ..scene import Lattice, Scene, Seeding
from .machine import describe

SIZES = ((80, 80, 10), (256, 256, 64), (512, 512, 64))
#: most steps a repetition (about 1e8 cell-updates each, but a tiny lattice's step is Python's overhead)
MAX_STEPS_PER_REPEAT = 10_000


def add_arguments(parser):
    parser.add_argument("--quick", action="store_true", help="fewer repetitions, sizes up to 256x256x64")
    parser.add_argument("--repeats", metavar="N", default=None,
                        help="repetitions per figure, >= 1 (default 7, quick 3)")
    parser.add_argument("--sizes", default=None, metavar="NXxNYxNZ[,...]",
                        help="comma-separated lattice sizes (default: 80x80x10,256x256x64,512x512x64)")


def memory_needed(shape):
    """Bytes the benchmark needs at one lattice size, at its peak (an upper bound).

    Two automata of T_ext 5 (:func:`cavis.automaton.estimate_bytes`, each
    with an unpacked state) and 24 bytes a cell: the start state, its
    float64 and int64 random draws, and the temporaries of the boolean
    reference that ``benchmarks/ca_reference.py`` times beside it (the peak
    measured at 256x256x128 is about 30 bytes a cell; this counts 42).
    """
    return 2 * estimate_bytes(shape, 5) + 24 * math.prod(shape)


def realistic_state(shape, t_ext, seed=0):
    """A random state with the densities of a developed cloud field, reachable by the rules."""
    rng = np.random.default_rng(seed)
    state = {
        "hum": rng.random(shape) < 0.4,
        "act": rng.random(shape) < 0.02,
        "cld": rng.random(shape) < 0.15,
        "ext": rng.random(shape) < 0.02,
        "age": rng.integers(0, t_ext + 1, shape).astype(np.uint16),
    }
    locked = state["cld"] & (state["age"] < t_ext)
    for name in ("hum", "act", "ext"):
        state[name] &= ~locked  # a locked cell is a fresh cloud
    return state


def median_seconds(fn, repeats, per):
    """Median over ``repeats`` of the seconds per call of ``fn`` (called ``per`` times a repeat)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(per):
            fn()
        times.append((time.perf_counter() - t0) / per)
    return statistics.median(times)


def steps_per_repeat(shape):
    """Steps a repetition: about 1e8 cell-updates, at most :data:`MAX_STEPS_PER_REPEAT`."""
    return min(MAX_STEPS_PER_REPEAT, max(1, int(1e8 // math.prod(shape))))


def updates_per_second(shape, t_ext, repeats, start=None):
    """Cell-updates per second of the bit-plane step from ``start`` (default :func:`realistic_state`)."""
    ca = CloudAutomaton(shape, t_ext=t_ext)
    ca.set_state(**(realistic_state(shape, t_ext) if start is None else start))
    ca.step(20)  # warm the caches and the compiled runs
    return math.prod(shape) / median_seconds(ca.step, repeats, steps_per_repeat(shape))


def run(args):
    """Run the benchmark and print the table."""
    repeats = count(args.repeats if args.repeats is not None else (3 if args.quick else 7), "--repeats")
    default = ",".join("x".join(map(str, shape)) for shape in (SIZES[:2] if args.quick else SIZES))
    sizes = lattice_sizes(args.sizes if args.sizes is not None else default, "--sizes", memory_needed)
    print(describe())
    print(f"median of {repeats} repetitions; cell-updates per second (cells x steps / s)")
    print(f"{'lattice':>12} {'T_ext':>5} {'bit-plane':>11}")
    for shape in sizes:
        per = steps_per_repeat(shape)
        for t_ext in (5, 0):
            print(f"{'x'.join(map(str, shape)):>12} {t_ext:>5} {updates_per_second(shape, t_ext, repeats):>11.3g}",
                  flush=True)
        # seeding at p = 1e-3 everywhere: the same step with and without it
        p = 1e-3
        scene = Scene(lattice=Lattice(shape=shape, t_ext=5), seeding=Seeding(seed=1, background=(p, p, p)))
        seeded = CloudAutomaton(scene=scene)
        plain = CloudAutomaton(shape, t_ext=5)
        start = realistic_state(shape, 5)
        seeded.set_state(**start)
        plain.set_state(**start)
        seeded.step(20)
        plain.step(20)
        base, extra = [], []
        for _ in range(repeats):  # interleaved, so load changes hit both alike
            base.append(median_seconds(plain.step, 1, per))
            extra.append(median_seconds(seeded.step, 1, per))
        b, s = statistics.median(base), statistics.median(extra)
        print(
            f"{'x'.join(map(str, shape)):>12} seeding p = 1e-3, T_ext 5: step {b * 1e3:.3g} ms, "
            f"with seeding {s * 1e3:.3g} ms ({100 * (s - b) / b:+.0f} % of a step)",
            flush=True,
        )
    return 0
