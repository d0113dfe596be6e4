"""Describe the machine and library versions at the top of every benchmark, and its load at the end.

Two kinds of load slow a run without showing in its own timings: on a
virtual machine the host may run other guests on our cores (*steal* in
``/proc/stat``), and other processes of this machine may run beside it (the
CPUs' busy time less this process's and its waited-for children's).
:func:`describe` notes the counters and :func:`load_line` reports both
shares since, so a reader can tell a quiet run from a busy one.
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


_start = None  # (/proc/stat counters, this process's CPU seconds) when describe() was called
#: shares of the CPU time above which a run is not called quiet: the host's steal, other processes'
BUSY_STEAL, BUSY_OTHERS = 0.05, 0.10


def _cpu_ticks():
    """(steal, total, busy) jiffies of all CPUs from ``/proc/stat``, or None where there is none."""
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            fields = [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    # user nice system idle iowait irq softirq steal [guest guest_nice: already in user]
    fields = (fields + [0] * 8)[:8]
    busy = fields[0] + fields[1] + fields[2] + fields[5] + fields[6]
    return fields[7], sum(fields), busy


def _own_seconds():
    """CPU seconds of this process and of the children it waited for."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def load_line():
    """One line: the shares of CPU time taken by the host and by other processes since :func:`describe` ('' if unknown)."""
    now = _cpu_ticks()
    if _start is None or now is None or _start[0] is None or now[1] <= _start[0][1]:
        return ""
    (steal0, total0, busy0), own0 = _start
    total = now[1] - total0
    steal = (now[0] - steal0) / total
    own = (_own_seconds() - own0) * os.sysconf("SC_CLK_TCK")
    others = min(max((now[2] - busy0 - own) / total, 0.0), 1.0)
    if steal < BUSY_STEAL and others < BUSY_OTHERS:
        note = "a quiet run"
    else:
        note = "a busy machine: timings are slower than on a quiet one"
    return (f"load during the run: host steal {100 * steal:.0f} %, other processes {100 * others:.0f} % "
            f"of the CPU time ({note})")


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
    _start = (_cpu_ticks(), _own_seconds())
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
