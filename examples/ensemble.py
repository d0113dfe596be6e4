"""
Statistics of an ensemble: the paper's scene under eight seeds, and a drier variant
===================================================================================

One run of a stochastic automaton is one sample. This example runs the
built-in paper scene under eight seeds and a drier variant of it (every
control point's ``p_hum`` halved) under four, keeps the per-step statistics
of each run (:func:`cavis.analysis.statistics`), stacks them into one long
table grouped by experiment (:func:`cavis.analysis.group_runs`,
:func:`cavis.analysis.combine`) and plots each experiment's mean with one
standard deviation over its seeds (:func:`cavis.analysis.plot_comparison`).
Writes into ``argv[1]`` (default ``./out/ensemble``):

- ``comparison.png``: cover, volume fraction and cloud count against the step;
- ``summary.csv``: the mean, spread, minimum and maximum per experiment and step.

Run: ``.venv/bin/python examples/ensemble.py [OUT]`` (about 10 s on a 2-core
machine; the runs are kept in memory, never written).
"""

# %% set-up
import dataclasses
import sys
import time
from pathlib import Path

import cavis
from cavis import analysis

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/ensemble")
out.mkdir(parents=True, exist_ok=True)
STEPS = 100
start = time.perf_counter()

# %% the experiments: the paper scene, and a drier one, each under several seeds
paper = cavis.default_scene()
drier = paper.replace(seeding=dataclasses.replace(paper.seeding, control=tuple(
    dataclasses.replace(cp, keyframes=tuple(dataclasses.replace(kf, p_hum=kf.p_hum / 2) for kf in cp.keyframes))
    for cp in paper.seeding.control)))
scenes = {f"paper seed {seed}": paper.replace(**{"seeding.seed": seed}) for seed in range(1, 9)}
scenes |= {f"drier seed {seed}": drier.replace(**{"seeding.seed": seed}) for seed in range(1, 5)}

# %% one statistics table per run (each run held in memory by cavis.simulate)
tables = {label: cavis.simulate(scene, STEPS).cavis.statistics() for label, scene in scenes.items()}
print(f"{len(tables)} runs of {STEPS} steps in {time.perf_counter() - start:.1f} s")

# %% stack, group by experiment, summarize and plot
groups = analysis.group_runs(scenes)
long = analysis.combine(tables, groups)
summary = analysis.summarize(long, ["cover", "volume_fraction", "n_clouds"])
analysis.write_table(summary.reset_index(), out / "summary.csv")
fig = analysis.plot_comparison(long, ["cover", "volume_fraction", "n_clouds"],
                               title="the paper scene against a drier one, mean and spread over seeds",
                               out=out / "comparison.png")
late = summary.xs(STEPS, level="step")["cover"]["mean"]
print("cloud cover at the last step, mean over seeds:", {g: round(float(v), 3) for g, v in late.items()})
print(f"wrote {out / 'comparison.png'} and {out / 'summary.csv'} in {time.perf_counter() - start:.1f} s")
