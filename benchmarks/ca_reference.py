"""The bit-plane automaton against the plain boolean reference, and this project's goals for ``cavis bench ca``.

The boolean reference (``tests/automaton/reference.py``: one bool per cell,
slicing and bitwise operators) is a test oracle of the checkout, not part of
the package, so ``cavis bench ca`` times cavis's own step only; this script
times both on the same realistic states and judges the goal of issues 2 and
5: at 256x256x64, T_ext 5, the bit-plane step at least 15x the reference's
cell updates per second (one process).

Usage::

    python benchmarks/ca_reference.py [--quick] [--repeats N] [--sizes 80x80x10,256x256x64]

Exit status 0 when the goal is met (or its size was not run), 1 when missed.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np

from cavis.bench.ca import SIZES, median_seconds, realistic_state, steps_per_repeat, updates_per_second
from cavis.bench.machine import describe

REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "automaton" / "reference.py"
#: the goal: (lattice, T_ext) -> the least ratio of the bit-plane step's cell updates per second to the reference's
GOALS = {((256, 256, 64), 5): 15.0}


def load_reference(path=REFERENCE):
    """The module ``tests/automaton/reference.py`` of this checkout."""
    spec = importlib.util.spec_from_file_location("cavis_boolean_reference", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def reference_updates_per_second(reference, shape, t_ext, repeats):
    """Cell-updates per second of the boolean reference from :func:`cavis.bench.ca.realistic_state`."""
    state = dict(realistic_state(shape, t_ext))
    per = max(1, steps_per_repeat(shape) // 20)
    return int(np.prod(shape)) / median_seconds(lambda: reference.step(state, t_ext, "zero"),
                                                max(3, repeats // 2), per)


def verdicts(ratios):
    """``(shape, t_ext, ratio, least, met)`` for each goal among ``ratios`` ({(shape, t_ext): ratio})."""
    return [(shape, t_ext, ratios[shape, t_ext], least, ratios[shape, t_ext] >= least)
            for (shape, t_ext), least in GOALS.items() if (shape, t_ext) in ratios]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 repetitions, sizes up to 256x256x64")
    parser.add_argument("--repeats", type=int, default=None, help="repetitions per figure (default 7, quick 3)")
    parser.add_argument("--sizes", default=None, help="comma-separated NXxNYxNZ")
    args = parser.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    sizes = (SIZES[:2] if args.quick else SIZES) if args.sizes is None else [
        tuple(int(n) for n in s.split("x")) for s in args.sizes.split(",")]
    reference = load_reference()
    print(describe())
    print(f"median of {repeats} repetitions; cell-updates per second (cells x steps / s)")
    print(f"{'lattice':>12} {'T_ext':>5} {'bit-plane':>11} {'reference':>11} {'ratio':>7}")
    ratios = {}
    for shape in sizes:
        for t_ext in (5, 0):
            fast = updates_per_second(shape, t_ext, repeats)
            slow = reference_updates_per_second(reference, shape, t_ext, repeats)
            ratios[shape, t_ext] = fast / slow
            print(f"{'x'.join(map(str, shape)):>12} {t_ext:>5} {fast:>11.3g} {slow:>11.3g} {fast / slow:>6.1f}x",
                  flush=True)
    judged = verdicts(ratios)
    for shape, t_ext, ratio, least, met in judged:
        print(f"goal: {'x'.join(map(str, shape))} T_ext {t_ext} >= {least:g}x the reference: {ratio:.1f}x "
              f"{'met' if met else 'missed'}")
    print("goal: seeding at p = 1e-3 <= +50 % of a step: see `cavis bench ca`'s seeding lines")
    return 0 if all(met for *_, met in judged) else 1


if __name__ == "__main__":
    sys.exit(main())
