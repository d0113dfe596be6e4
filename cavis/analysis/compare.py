"""Several runs side by side: one long table, and a mean and spread over the seeds of one scene.

Runs whose scenes differ only in ``seeding.seed`` form a *group*: repeats of
one experiment, summarized per step by their mean, standard deviation, a
confidence interval of the mean (:func:`~cavis.analysis.confidence_interval`), range and
count. Runs of different scenes stay apart.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import CavisError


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
    groups = []  # (the scene with seed 0, [labels]): scenes that differ at most in their seed
    for label, scene in scenes.items():
        unseeded = dataclasses.replace(scene, seeding=dataclasses.replace(scene.seeding, seed=0))
        for rep, members in groups:
            if rep == unseeded:
                members.append(label)
                break
        else:
            groups.append((unseeded, [label]))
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


#: confidence level of the intervals of :func:`~cavis.analysis.summarize` and the bands of :func:`~cavis.analysis.plot_comparison`
LEVEL = 0.95
#: the statistics of each quantity in :func:`~cavis.analysis.summarize`, in order
SUMMARY = ("mean", "std", "ci_low", "ci_high", "min", "max", "count")


def confidence_interval(mean, std, count, level=LEVEL):
    """Confidence interval of a mean over ``count`` independent samples, by Student's t.

    ``mean -/+ t * std / sqrt(count)``, where ``t`` is the ``(1 + level) / 2``
    quantile of Student's t distribution with ``count - 1`` degrees of
    freedom (``scipy.stats.t``) and ``std`` the samples' standard
    deviation (ddof 1). It assumes the seeds' values scatter about normally,
    or that there are enough of them.

    Parameters
    ----------
    mean, std, count : array_like
        Per group: the mean, standard deviation and number of samples.
    level : float
        Confidence level, in (0, 1).

    Returns
    -------
    low, high : numpy.ndarray
        The interval's bounds; NaN with fewer than two samples.
    """
    from scipy.stats import t

    if not 0 < level < 1:
        raise CavisError(f"level must be between 0 and 1, got {level!r}")
    mean, std, count = (np.asarray(v, np.float64) for v in (mean, std, count))
    with np.errstate(invalid="ignore", divide="ignore"):
        half = np.where(count >= 2, t.ppf((1 + level) / 2, count - 1), np.nan) * std / np.sqrt(count)
    return mean - half, mean + half


def summarize(long, columns=None, level=LEVEL):
    """Mean, spread and confidence interval of the mean per group and step.

    Parameters
    ----------
    long : pandas.DataFrame
        From :func:`combine`.
    columns : sequence of str, optional
        Quantities to summarize (default: every numeric per-step column).
    level : float
        Confidence level of ``ci_low``, ``ci_high``.

    Returns
    -------
    pandas.DataFrame
        Indexed by (``group``, ``step``); columns (quantity, statistic) with
        the statistics of :data:`~cavis.analysis.compare.SUMMARY`: ``mean``, ``std`` (NaN for a group
        of one), ``ci_low`` and ``ci_high`` (the :func:`~cavis.analysis.confidence_interval`
        of the mean over the group's runs: NaN for a group of one), ``min``,
        ``max``, ``count``.
    """
    import pandas as pd

    if columns is None:
        columns = [c for c in long.columns if c not in ("run", "group", "step", "time")
                   and np.issubdtype(long[c].dtype, np.number)]
    table = long.groupby(["group", "step"])[list(columns)].agg(["mean", "std", "min", "max", "count"])
    for column in columns:
        low, high = confidence_interval(table[column, "mean"], table[column, "std"], table[column, "count"], level)
        table[column, "ci_low"], table[column, "ci_high"] = low, high
    return table[pd.MultiIndex.from_product([list(columns), SUMMARY])]
