"""``cavis bench ca``: cell-updates per second of the bit-plane step and of the boolean reference.

For each lattice size and T_ext in (5, 0): the full rules (growth,
extinction, lifetime; no seeding) from a realistic random state, then the
step with seeding at p = 1e-3 for hum, act and ext everywhere. Every figure
is the median of several repetitions, all taken in one run, so the ratios
hold even on a busy machine. The boolean reference is
``tests/automaton/reference.py`` of a source checkout (one bool per cell,
slicing and bitwise operators).
"""

from __future__ import annotations

import importlib.util
import math
import statistics
import time
from pathlib import Path

import numpy as np

from ..cli.bench import count, lattice_sizes
from .machine import describe

SIZES = ((80, 80, 10), (256, 256, 64), (512, 512, 64))
#: most steps a repetition (about 1e8 cell-updates each, but a tiny lattice's step is Python's overhead)
MAX_STEPS_PER_REPEAT = 10_000
TARGETS = (
    "targets (one process): 256x256x64 T_ext 5 >= 15x the reference; seeding at p = 1e-3 <= +50 % of a step"
)


def add_arguments(parser):
    """Options of ``cavis bench ca``."""
    parser.add_argument("--quick", action="store_true", help="fewer repetitions, sizes up to 256x256x64")
    parser.add_argument("--repeats", metavar="N", default=None,
                        help="repetitions per figure, >= 1 (default 7, quick 3)")
    parser.add_argument("--sizes", default=None, metavar="NXxNYxNZ[,...]",
                        help="comma-separated lattice sizes (default: 80x80x10,256x256x64,512x512x64)")
    parser.add_argument("--no-reference", action="store_true", help="skip the boolean reference")


def _load_reference():
    path = Path(__file__).resolve().parents[2] / "tests" / "automaton" / "reference.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location("cavis_bench_reference", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def memory_needed(shape):
    """Bytes the benchmark needs at one lattice size, at its peak (an upper bound).

    Two automata of T_ext 5 (:func:`cavis.automaton.estimate_bytes`, each
    with an unpacked state) and 24 bytes a cell: the start state, its
    float64 and int64 random draws, the boolean reference's temporaries
    (the peak measured at 256x256x128 is about 30 bytes a cell; this counts 42).
    """
    from ..automaton import estimate_bytes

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


def _median_seconds(fn, repeats, per):
    """Median over ``repeats`` of the seconds per call of ``fn`` (called ``per`` times a repeat)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(per):
            fn()
        times.append((time.perf_counter() - t0) / per)
    return statistics.median(times)


def run(args):
    """Run the benchmark and print the table."""
    from ..automaton import CloudAutomaton
    from ..scene import Lattice, Scene, Seeding

    repeats = count(args.repeats if args.repeats is not None else (3 if args.quick else 7), "--repeats")
    default = ",".join("x".join(map(str, shape)) for shape in (SIZES[:2] if args.quick else SIZES))
    sizes = lattice_sizes(args.sizes if args.sizes is not None else default, "--sizes", memory_needed)
    print(describe())
    reference = None if args.no_reference else _load_reference()
    if reference is None and not args.no_reference:
        print("boolean reference not found (needs a source checkout with tests/); bit-plane figures only")
    print(f"median of {repeats} repetitions; cell-updates per second (cells x steps / s)")
    print(f"{'lattice':>12} {'T_ext':>5} {'bit-plane':>11} {'reference':>11} {'ratio':>7}")
    for shape in sizes:
        cells = int(np.prod(shape))
        per = min(MAX_STEPS_PER_REPEAT, max(1, int(1e8 // cells)))  # steps a repetition
        for t_ext in (5, 0):
            start = realistic_state(shape, t_ext)
            ca = CloudAutomaton(shape, t_ext=t_ext)
            ca.set_state(**start)
            ca.step(20)  # warm the caches and the compiled runs
            fast = cells / _median_seconds(ca.step, repeats, per)
            line = f"{'x'.join(map(str, shape)):>12} {t_ext:>5} {fast:>11.3g}"
            if reference is not None:
                ref_state = dict(start)
                slow = cells / _median_seconds(
                    lambda: reference.step(ref_state, t_ext, "zero"), max(3, repeats // 2), max(1, per // 20)
                )
                line += f" {slow:>11.3g} {fast / slow:>6.1f}x"
            print(line, flush=True)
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
            base.append(_median_seconds(plain.step, 1, per))
            extra.append(_median_seconds(seeded.step, 1, per))
        b, s = statistics.median(base), statistics.median(extra)
        print(
            f"{'x'.join(map(str, shape)):>12} seeding p = 1e-3, T_ext 5: step {b * 1e3:.3g} ms, "
            f"with seeding {s * 1e3:.3g} ms ({100 * (s - b) / b:+.0f} % of a step)",
            flush=True,
        )
    print(TARGETS)
    return 0
