"""Several runs side by side: one long table, and a mean and spread over the seeds of one scene.

Runs whose scenes differ only in ``seeding.seed`` form a *group*: repeats of
one experiment, summarized per step by their mean, standard deviation, range
and count. Runs of different scenes stay apart.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import CavisError


def same_experiment(a, b):
    """Whether two scenes differ at most in their seed."""

    def unseeded(scene):
        return dataclasses.replace(scene, seeding=dataclasses.replace(scene.seeding, seed=0))

    return unseeded(a) == unseeded(b)


def group_runs(scenes):
    """Group runs by experiment.

    Parameters
    ----------
    scenes : dict
        Run label -> :class:`cavis.Scene`.

    Returns
    -------
    dict
        Run label -> group label: the run's own label for a run alone, else
        ``"LABEL1 + n-1 seeds"`` after the group's first run.

    Raises
    ------
    CavisError
        Two runs of one scene with the same seed (the same run twice).
    """
    labels = list(scenes)
    for i, a in enumerate(labels):
        for b in labels[i + 1:]:
            if scenes[a] == scenes[b]:
                raise CavisError(f"{a} and {b} are runs of one scene with one seed: the same run twice, "
                                 "not two samples of it")
    groups = []  # (representative scene, [labels])
    for label, scene in scenes.items():
        for rep, members in groups:
            if same_experiment(rep, scene):
                members.append(label)
                break
        else:
            groups.append((scene, [label]))
    out = {}
    for _, members in groups:
        name = members[0] if len(members) == 1 else f"{members[0]} + {len(members) - 1} seeds"
        out.update({m: name for m in members})
    return out


def combine(tables, groups=None):
    """Stack the per-step tables of several runs into one long table.

    Parameters
    ----------
    tables : dict
        Run label -> per-step DataFrame (:func:`cavis.analysis.statistics`).
    groups : dict, optional
        Run label -> group label (:func:`group_runs`); default: each run alone.

    Returns
    -------
    pandas.DataFrame
        Columns ``run``, ``group``, the tables' named index (``step``,
        ``track``) if any, and their columns.
    """
    import pandas as pd

    if not tables:
        raise CavisError("no runs to compare")
    parts = []
    for label, table in tables.items():
        named = any(name is not None for name in table.index.names)
        part = table.reset_index() if named else table.reset_index(drop=True)
        part.insert(0, "group", (groups or {}).get(label, label))
        part.insert(0, "run", label)
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def summarize(long, columns=None):
    """Mean and spread per group and step.

    Parameters
    ----------
    long : pandas.DataFrame
        From :func:`combine`.
    columns : sequence of str, optional
        Quantities to summarize (default: every numeric per-step column).

    Returns
    -------
    pandas.DataFrame
        Indexed by (``group``, ``step``); columns (quantity, statistic) with
        statistics ``mean``, ``std`` (NaN for a group of one), ``min``,
        ``max``, ``count``.
    """
    if columns is None:
        columns = [c for c in long.columns if c not in ("run", "group", "step", "time")
                   and np.issubdtype(long[c].dtype, np.number)]
    return long.groupby(["group", "step"])[list(columns)].agg(["mean", "std", "min", "max", "count"])
