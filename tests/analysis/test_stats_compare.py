"""Confidence intervals of ensemble means against the definition: t table values, coverage, edge cases."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cavis.analysis.compare import SUMMARY, confidence_interval, summarize
from cavis.errors import CavisError

#: two-sided 95 % critical values of Student's t by degrees of freedom, from printed tables
T_975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 9: 2.262, 19: 2.093, 29: 2.045}


def reference_interval(values):
    """mean -/+ t * s / sqrt(n) of one group's values, with s the sample standard deviation."""
    n = len(values)
    mean = sum(values) / n
    s = (sum((v - mean) ** 2 for v in values) / (n - 1)) ** 0.5
    half = T_975[n - 1] * s / n**0.5
    return mean - half, mean + half


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=6).filter(lambda v: len(v) - 1 in T_975),
                min_size=1, max_size=4))
def test_summary_intervals_match_the_t_table(groups):
    long = pd.DataFrame([dict(run=f"r{i}", group=f"g{g}", step=0, q=v) for g, values in enumerate(groups)
                         for i, v in enumerate(values)])
    summary = summarize(long, ["q"])
    assert list(summary.columns) == [("q", s) for s in SUMMARY]
    for g, values in enumerate(groups):
        row = summary.loc[(f"g{g}", 0), "q"]
        low, high = reference_interval(values)
        spread = max(values) - min(values)
        assert row["ci_low"] == pytest.approx(low, rel=2e-4, abs=2e-4 * spread + 1e-9)
        assert row["ci_high"] == pytest.approx(high, rel=2e-4, abs=2e-4 * spread + 1e-9)
        assert row["count"] == len(values) and row["mean"] == pytest.approx(np.mean(values), abs=1e-9)


def test_the_interval_covers_the_true_mean_95_percent_of_the_time():
    rng = np.random.default_rng(28)
    for n in (2, 3, 5, 10):
        samples = rng.normal(3.0, 2.0, size=(20000, n))
        low, high = confidence_interval(samples.mean(1), samples.std(1, ddof=1), np.full(20000, n))
        covered = np.mean((low <= 3.0) & (3.0 <= high))
        assert covered == pytest.approx(0.95, abs=0.006), n


def test_one_run_has_no_interval_and_equal_runs_a_point():
    long = pd.DataFrame(dict(run=["a", "b", "c", "d"], group=["one", "same", "same", "same"], step=[0] * 4,
                             q=[1.0, 2.0, 2.0, 2.0]))
    summary = summarize(long, ["q"])
    assert summary.loc[("one", 0), "q"][["std", "ci_low", "ci_high"]].isna().all()
    assert summary.loc[("same", 0), "q"][["ci_low", "ci_high"]].tolist() == [2.0, 2.0]
    wider = summarize(long.assign(q=[1.0, 1.0, 2.0, 3.0]), ["q"], level=0.99).loc[("same", 0), "q"]
    narrower = summarize(long.assign(q=[1.0, 1.0, 2.0, 3.0]), ["q"], level=0.5).loc[("same", 0), "q"]
    assert wider["ci_low"] < narrower["ci_low"] < 2.0 < narrower["ci_high"] < wider["ci_high"]
    for bad in (0, 1, 1.5, float("nan")):
        with pytest.raises(CavisError, match="level"):
            confidence_interval(1.0, 1.0, 3, level=bad)
