"""Describe the machine and library versions at the top of every benchmark, and its load at the end.

On a virtual machine the host may run other guests on our cores: that
time, *steal* in ``/proc/stat``, slows a run without showing in our own
timings. :func:`describe` notes the counters and :func:`steal_line` reports
the share stolen since, so a reader can tell a quiet run from a busy one.
"""

from __future__ import annotations

import datetime
import os
import platform
from importlib import metadata


def _cpu_model():
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


_start = None  # /proc/stat counters when describe() was called


def _cpu_ticks():
    """(steal, total) jiffies of all CPUs from ``/proc/stat``, or None where there is none."""
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            fields = [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    # user nice system idle iowait irq softirq steal [guest guest_nice: already in user]
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def steal_line():
    """One line: the share of CPU time taken by the host since :func:`describe` ('' if unknown)."""
    now = _cpu_ticks()
    if _start is None or now is None or now[1] <= _start[1]:
        return ""
    share = (now[0] - _start[0]) / (now[1] - _start[1])
    note = "a quiet run" if share < 0.05 else "the host was busy: timings are slower than on a quiet machine"
    return f"steal time during the run: {100 * share:.0f} % of the CPU time ({note})"


def describe(packages=("numpy", "scipy", "vtk", "pyvista", "scikit-image", "mitsuba")):
    """Return a few lines naming the date, CPU, core count, Python and package versions.

    Parameters
    ----------
    packages : sequence of str
        Distribution names whose versions to include (missing ones are skipped).

    Returns
    -------
    str
    """
    global _start
    _start = _cpu_ticks()
    versions = []
    for name in packages:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            continue
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    return "\n".join(
        [
            f"date: {now}",
            f"machine: {_cpu_model()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}",
            f"python: {platform.python_version()}; " + ", ".join(versions),
        ]
    )
