"""Plots follow matplotlib's conventions: ``ax=``, the Figure or Axes returned, ``out`` optional."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest

import cavis
from cavis.analysis import plot_cloud_heights, plot_comparison, plot_lifetimes, plot_profiles, plot_size_distribution
from cavis.analysis import plot_time_height, plot_timeseries
from cavis.analysis import run_statistics
from cavis.analysis.compare import combine, group_runs, summarize
from cavis.analysis.plots import PANELS, fit_power_law, new_figure
from cavis.analysis.stats import mean_profile, size_distribution
from cavis.errors import CavisError


@pytest.fixture(scope="module")
def tables():
    return run_statistics(cavis.simulate(cavis.default_scene(), 40, every=2))


def test_timeseries_on_given_axes_draws_the_table(tables):
    fig = new_figure(8, 3)
    axes = fig.subplots(1, 2)
    got = plot_timeseries(tables.steps, ["cover", "clouds"], ax=axes)
    assert got is fig and not (fig.axes[0].get_title() == "")
    cover = {line.get_label(): line for line in axes[0].lines}
    x, y = cover["cloud cover (columns)"].get_data()
    assert np.array_equal(x, tables.steps.index) and np.allclose(y, tables.steps["cover"])
    with pytest.raises(CavisError, match="as many Axes"):
        plot_timeseries(tables.steps, ["cover"], ax=axes)
    with pytest.raises(CavisError, match="unknown panel"):
        plot_timeseries(tables.steps, ["nope"])


def test_the_ceiling_is_flagged_where_tops_touch_it(tables):
    steps = tables.steps.copy()
    steps["at_ceiling"] = False
    steps.loc[steps.index[5:9], "at_ceiling"] = True
    ax = new_figure().subplots()
    plot_timeseries(steps, ["tops"], ax=ax)
    spans = [p for p in ax.patches if p.get_label() == "tops at the ceiling"]
    assert len(spans) == 1
    x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
    # from halfway to the step before the first to halfway to the step after the last (steps every 2)
    assert (x0, x1) == (steps.index[5] - 1, steps.index[8] + 1)
    steps["at_ceiling"] = False
    steps.loc[steps.index[3], "at_ceiling"] = True  # one step alone is a band one interval wide
    ax = new_figure().subplots()
    plot_timeseries(steps, ["tops"], ax=ax)
    (span,) = [p for p in ax.patches if p.get_label() == "tops at the ceiling"]
    assert span.get_width() == 2
    ceiling = [line for line in ax.lines if line.get_label() == "lattice ceiling"]
    assert ceiling and ceiling[0].get_ydata()[0] == steps.attrs["ceiling"] == 8.0 + 9
    steps["at_ceiling"] = False
    ax = new_figure().subplots()
    plot_timeseries(steps, ["tops"], ax=ax)
    assert not [p for p in ax.patches if p.get_label() == "tops at the ceiling"]


def test_every_panel_and_the_png(tables, tmp_path):
    fig = plot_timeseries(tables.steps, title="paper", out=tmp_path / "t.png")
    assert len(fig.axes) >= len(PANELS)
    picture = iio.imread(tmp_path / "t.png")
    assert picture.shape[0] > 300 and len(np.unique(picture.reshape(-1, picture.shape[-1]), axis=0)) > 20


def test_size_and_lifetime_distributions(tables, tmp_path):
    ax = new_figure().subplots()
    assert plot_size_distribution(tables.clouds, len(tables.steps), ax=ax) is ax
    lo, hi, density = size_distribution(tables.clouds["size"], len(tables.steps))
    x, y = ax.lines[0].get_data()
    assert np.allclose(x, np.sqrt(lo * hi)) and np.allclose(y, density)
    ax = plot_lifetimes(tables.lifetimes, seconds=False, out=tmp_path / "l.png")
    lines = {line.get_label().split(" ", 1)[1]: line for line in ax.lines}
    assert len(lines) >= 2
    for kind, label in (("whole", "whole clouds (appeared to vanished)"), ("fragment", "fragments (split or merged)"),
                        ("censored", "censored (lower bounds)")):
        chosen = tables.lifetimes[tables.lifetimes["kind"] == kind]
        assert (label in lines) == (len(chosen) > 0)
        if len(chosen):
            lo, hi, density = size_distribution(chosen["lifetime"])
            x, y = lines[label].get_data()
            assert np.allclose(x, np.sqrt(lo * hi)) and np.allclose(y, density)
            assert lines[label].get_label() == f"{len(chosen)} {label}"
    assert (tmp_path / "l.png").stat().st_size > 0
    empty = tables.lifetimes.iloc[:0]
    assert plot_lifetimes(empty).texts[0].get_text() == "no tracks"
    assert plot_size_distribution(tables.clouds.iloc[:0], 1).texts[0].get_text() == "no clouds"


def test_power_law_fit_recovers_an_exact_law():
    sizes = np.repeat(2 ** np.arange(8), (2.0 ** (16 - 2.5 * np.arange(8))).astype(int))
    tau, _ = fit_power_law(*size_distribution(sizes))
    assert tau == pytest.approx(3.5, abs=0.01)


def test_comparison_draws_the_mean_and_spread_of_seeds():
    import dataclasses

    base = cavis.default_scene()
    scenes, steps = {}, {}
    for seed in (1, 2, 3):
        scene = dataclasses.replace(base, seeding=dataclasses.replace(base.seeding, seed=seed))
        scenes[f"s{seed}"] = scene
        steps[f"s{seed}"] = run_statistics(cavis.simulate(scene, 10, every=5)).steps
    other = dataclasses.replace(base, lattice=dataclasses.replace(base.lattice, t_ext=3))
    scenes["other"] = other
    steps["other"] = run_statistics(cavis.simulate(other, 10, every=5)).steps
    groups = group_runs(scenes)
    assert groups["s1"] == groups["s2"] == groups["s3"] == "s1 + 2 seeds" and groups["other"] == "other"
    long = combine(steps, groups)
    summary = summarize(long, ["cover"])
    expected = pd.concat([steps[k]["cover"] for k in ("s1", "s2", "s3")], axis=1)
    assert np.allclose(summary.loc["s1 + 2 seeds", ("cover", "mean")], expected.mean(axis=1))
    assert np.allclose(summary.loc["s1 + 2 seeds", ("cover", "std")], expected.std(axis=1))
    ax = new_figure().subplots()
    plot_comparison(long, ["cover"], ax=ax)
    mean = [line for line in ax.lines if line.get_label() == "s1 + 2 seeds: mean"][0]
    assert np.allclose(mean.get_ydata(), expected.mean(axis=1))
    (band,) = [c for c in ax.collections if c.get_label() == "95% confidence interval of the mean"]
    y = band.get_paths()[0].vertices[:, 1]
    stats = summary.loc["s1 + 2 seeds", "cover"]
    assert np.isclose(y.max(), stats["ci_high"].max()) and np.isclose(y.min(), stats["ci_low"].min())
    assert [line.get_label() for line in ax.lines].count("other") == 1
    with pytest.raises(CavisError, match="no column"):
        plot_comparison(long, ["nope"])


@pytest.mark.parametrize("ext, magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF-"), (".svg", b"<?xml")])
def test_the_format_follows_the_extension_and_repeats_its_bytes(tables, tmp_path, ext, magic):
    first, second = tmp_path / f"a{ext}", tmp_path / f"b{ext.upper()}"
    plot_timeseries(tables.steps, ["cover"], out=first)
    plot_timeseries(tables.steps, ["cover"], out=second)
    data = first.read_bytes()
    assert data.startswith(magic) and data == second.read_bytes()  # no date, no random ids
    if ext == ".svg":
        assert b"<path" in data and b"<image" not in data  # vector lines, not a picture of them
    if ext == ".pdf":
        assert b"/Subtype /Image" not in data


@pytest.mark.parametrize("name", ["cover.jpg", "cover", "cover.png.txt"])
def test_another_extension_is_refused_and_writes_nothing(tables, tmp_path, name):
    with pytest.raises(CavisError, match=r"a plot is written as \.png, \.pdf, \.svg"):
        plot_lifetimes(tables.lifetimes, out=tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_profiles_time_height_and_cloud_heights(tables, tmp_path):
    profiles, heights = tables.profiles, tables.heights
    ax = plot_profiles(profiles, out=tmp_path / "p.png")
    (mean,) = [line for line in ax.lines if line.get_label() == "mean"]
    assert np.allclose(mean.get_xdata(), mean_profile(profiles)) and np.allclose(mean.get_ydata(), heights["z"])
    assert np.allclose(mean.get_xdata(), heights["cloud_fraction"])
    ax = plot_time_height(profiles, out=tmp_path / "t.png")
    (mesh,) = ax.collections
    image = np.asarray(mesh.get_array()).reshape(len(heights), len(tables.steps))
    assert np.allclose(image[:, 7], profiles[profiles["step"] == tables.steps.index[7]]["cloud_fraction"])
    left, right = ax.get_xlim()
    assert (left, right) == (-1.0, tables.steps.index[-1] + 1.0)  # records every 2 steps: one step either side
    assert ax.get_ylim() == (heights["z"].iloc[0] - 0.5, heights["z"].iloc[-1] + 0.5)
    ax = plot_cloud_heights(heights, out=tmp_path / "h.png")
    bases = [bar.get_width() for bar in ax.patches[:len(heights)]]  # the bases' bars come first
    assert np.allclose(bases, heights["base_fraction"]) and heights["base_fraction"].sum() == pytest.approx(1)
    for name in ("p", "t", "h"):
        assert iio.imread(tmp_path / f"{name}.png").shape[0] > 250


def test_the_layer_plots_of_a_cloudless_run_and_of_tables_read_back(tmp_path):
    empty = run_statistics(cavis.simulate(cavis.CloudAutomaton((6, 5, 3)).scene, 2))
    ax = plot_cloud_heights(empty.heights)
    assert [t.get_text() for t in ax.texts] == ["no clouds"] and not ax.patches
    plot_time_height(empty.profiles)
    empty.profiles.to_csv(tmp_path / "profiles.csv", index=False)
    read = pd.read_csv(tmp_path / "profiles.csv")  # no attrs: the spacing comes from the z values
    assert plot_time_height(read).get_ylim() == plot_time_height(empty.profiles).get_ylim()
