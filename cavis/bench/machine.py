"""Describe the machine and library versions at the top of every benchmark."""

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


def describe(packages=("numpy", "scipy", "vtk", "pyvista", "scikit-image")):
    """Return a few lines naming the date, CPU, core count, Python and package versions.

    Parameters
    ----------
    packages : sequence of str
        Distribution names whose versions to include (missing ones are skipped).

    Returns
    -------
    str
    """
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
