"""This project's goals for ``cavis bench render``, judged met or missed on one of its reports.

The bench itself reports numbers only (times, errors, ratios, the machine):
whoever runs it on their own scenes judges them by their own needs. These
are the goals this project set itself (issues 7, 10 and 25; BENCHMARKS.md
gives the runs they were judged on). A script of the checkout, not part of
the package.

Usage::

    python benchmarks/goals.py DIR            # judge DIR/results.json, written by `cavis bench render --out DIR`
    python benchmarks/goals.py DIR --run ...  # run `cavis bench render --out DIR ...` first

Exit status 0 when every goal judged is met, 1 when one is missed.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

#: scenes where the default was within 0.05 before "auto" and must stay so (the others: within ERROR)
ACCURATE_BEFORE = ("paper", "low-sun", "large")
ACCURATE, ERROR = 0.05, 0.10
#: scenes where the default's time is at most BILLBOARDS_RATIO x the billboards' (the default before "auto")
THIN = ("paper", "large")
BILLBOARDS_RATIO = 1.10
#: optically thick scenes, whose frames may take at most THICK_MS at their full size (THICK_SIZE)
THICK = ("dense", "solid", "solid-back-lit")
THICK_MS = 1000.0
THICK_SIZE = (400, 300)
#: the goals of multiple scattering: relative RMSE against Mitsuba's every order (its noise taken out),
#: and time against single scattering
MULTIPLE_RMSE = 0.15
MULTIPLE_TIME = 2.0
#: a 1 % cloud's frame at most this fraction of a 50 % cloud's (model only what a scene needs)
SCALING = 0.1

#: the goals of the other benches, which print their numbers only: judged by reading their output
OTHER_GOALS = {
    "cavis bench ca": "256x256x64, T_ext 5: >= 15x the boolean reference's cell updates per second "
                      "(benchmarks/ca_reference.py); seeding at p = 1e-3 <= +50 % of a step",
    "cavis bench stats": "statistics at 256x256x64 at most 3x the automaton's step",
    "cavis bench frame": "the median end-to-end frame (and the animation's mean frame): paper <= 40 ms, "
                         "paper-sun <= 0.2 s, big <= 1 s",
    "cavis bench metaball": "density grid >= 5x one convolve; 80x80x10, radius 2 cells, 4 samples per cell <= 0.5 s",
    "python benchmarks/explore.py": "every interaction within 500 ms",
}


def without_noise(error, noise):
    """``sqrt(e^2 - noise^2)``: the error against a noisy reference with its noise taken out."""
    return math.sqrt(max(error * error - noise * noise, 0.0))


def verdicts(report):
    """``(scene, goal, value, met)`` for every goal the report has the numbers of.

    ``report``: the dict of ``results.json``.
    """
    out = []
    default, billboards = report["default"], report["billboards"]
    rows = {}
    for r in report["rows"]:
        rows.setdefault(r["scene"], {})[r["config"]] = r
    multiple = report.get("scattering") == "multiple"
    for name, info in report["scenes"].items():
        by = rows.get(name, {})
        d = by.get(default)
        if d is None:
            continue
        if multiple:
            s = by.get(f"{default} (single)")
            error = without_noise(d["rel_rmse"], info.get("noise", 0.0))
            out.append((name, f"relative RMSE without the reference's noise <= {MULTIPLE_RMSE:g}", error,
                        error <= MULTIPLE_RMSE))
            if s is not None:
                ratio = d["time_ms"] / s["time_ms"]
                out.append((name, f"time <= {MULTIPLE_TIME:g}x single scattering's", ratio, ratio <= MULTIPLE_TIME))
            continue
        cap = ACCURATE if name in ACCURATE_BEFORE else ERROR
        out.append((name, f"relative RMSE <= {cap:g}", d["rel_rmse"], d["rel_rmse"] <= cap))
        b = by.get(billboards)
        if b is not None and name in THIN:
            ratio = d["time_ms"] / b["time_ms"]
            out.append((name, f"time <= {BILLBOARDS_RATIO:g}x the billboards'", ratio, ratio <= BILLBOARDS_RATIO))
        if name in THICK and (info["width"], info["height"]) == THICK_SIZE:
            out.append((name, f"time <= {THICK_MS:g} ms", d["time_ms"], d["time_ms"] <= THICK_MS))
    scaling = report.get("scaling")
    if scaling:
        fractions = scaling["fractions"]
        if 0.01 in fractions and 0.5 in fractions:
            i, j = fractions.index(0.01), fractions.index(0.5)
            for config, ms in scaling["fraction_ms"].items():
                ratio = ms[i] / ms[j]
                out.append((f"scaling, {config}", f"1 % cloud / 50 % cloud <= {SCALING:g}", ratio, ratio <= SCALING))
    return out


def lines(report):
    """The verdicts as text, one line each."""
    return [f"{scene}: {goal}: {value:.4g} {'met' if met else 'missed'}" for scene, goal, value, met in verdicts(report)]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="the report's folder (cavis bench render --out)")
    parser.add_argument("--run", nargs=argparse.REMAINDER,
                        help="run `cavis bench render --out FOLDER` with these options first")
    args = parser.parse_args(argv)
    if args.run is not None:
        subprocess.run([sys.executable, "-m", "cavis", "bench", "render", "--out", str(args.folder), *args.run],
                       check=True)
    report = json.loads((args.folder / "results.json").read_text(encoding="utf-8"))
    print(report.get("machine", ""))
    for line in lines(report):
        print(line)
    print("\nthe other benches' goals (judged on their output):")
    for bench, goal in OTHER_GOALS.items():
        print(f"  {bench}: {goal}")
    return 0 if all(met for *_, met in verdicts(report)) else 1


if __name__ == "__main__":
    sys.exit(main())
