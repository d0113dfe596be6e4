"""
Analyzing a run: a Dataset, DataFrames, views and plots
=======================================================

Runs the built-in paper scene (80 x 80 x 10, six control points) for 160
steps and saves every second state as a run file, then works from that file
alone, as a researcher coming back to a run would: the run opens as an
xarray Dataset that carries its own geometry, time and scene; statistics come
back as pandas DataFrames; views and plots take their geometry from the run.
Writes into ``argv[1]`` (default ``./out/analysis``):

- ``run.nc``: the run (netCDF-4, readable with plain ``xarray.open_dataset``);
- ``stats.csv``, ``clouds.csv``, ``lifetimes.csv``: the tables;
- ``timeseries.png`` (with a rolling mean drawn onto its cover panel),
  ``sizes_and_lifetimes.png`` (two plots on one figure through ``ax=``);
- ``slices.png``: slices (the side one with vertical exaggeration), voxels
  and isosurfaces of the last step; ``montage.png`` and ``slices.gif``: a
  slice over time; ``isosurfaces.gif``: the density over time;
- ``lattice.vti`` and ``density.vti``: one step for ParaView, in world units.

Run: ``.venv/bin/python examples/analysis.py [OUT]`` (about 11 s on a 2-core
machine with Mesa's software OpenGL; the run and its statistics take 2 s).
"""

# %% set-up
# sphinx_gallery_thumbnail_number = 6
import sys
import time
from pathlib import Path

import cavis
from cavis import analysis
from cavis.analysis.plots import new_figure, save_figure
from cavis.run import write_run

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/analysis")
out.mkdir(parents=True, exist_ok=True)
start = time.perf_counter()

# %% run the scene once, saving every second state
automaton = cavis.CloudAutomaton(scene=cavis.default_scene())
write_run(out / "run.nc", automaton, 160, every=2)

# %% the run is a self-describing Dataset
run = cavis.open_run(out / "run.nc")
print(run)
print("world z of the lattice points:", run.z.values, "| time of the last state:", float(run.time[-1]), "s")

# %% statistics as DataFrames, geometry from the run
tables = analysis.run_statistics(run)
steps = tables.steps
print(steps[["time", "cover", "n_clouds", "top_mean", "at_ceiling"]].tail())
developed = steps[steps["time"] >= 10]  # after the build-up
print(f"developed field: cover {developed['cover'].mean():.3f} +- {developed['cover'].std():.3f}, "
      f"{developed['n_clouds'].mean():.0f} clouds of {developed['size_mean'].mean():.1f} cells on average")
complete = tables.lifetimes[~tables.lifetimes["censored"]]
print(f"{len(complete)} complete cloud tracks, median lifetime {complete['lifetime_s'].median():.2f} s; "
      f"how they end: {complete['end'].astype(str).value_counts().to_dict()}")
for name in ("stats", "clouds", "lifetimes"):
    analysis.write_table(getattr(tables, {"stats": "steps"}.get(name, name)), out / f"{name}.csv")

# %% plots: the ready-made panels, then our own additions on their Axes
fig = analysis.plot_timeseries(steps, title="paper scene")
cover_ax = fig.axes[1]
cover_ax.plot(steps.index, steps["cover"].rolling(10, center=True).mean(), color="tab:red", lw=2,
              label="cover, rolling mean of 10")
cover_ax.legend(fontsize="small")
save_figure(fig, out / "timeseries.png")
fig = new_figure(11, 4.5)
left, right = fig.subplots(1, 2)
analysis.plot_size_distribution(tables.clouds, len(steps), ax=left)
analysis.plot_lifetimes(tables.lifetimes, ax=right)
save_figure(fig, out / "sizes_and_lifetimes.png")

# %% views of the last step: slices, voxels, isosurfaces, in the run's world units
analysis.view(run, slices=["z[3]", "y[40]"], threshold=True, iso=[0.2, 0.5], exaggeration=2.0, columns=2,
              out=out / "slices.png")
every_tenth = run.isel(step=slice(None, None, 10))
analysis.montage(every_tenth, axis="z", index=3, columns=3, out=out / "montage.png")
analysis.animate(every_tenth, out / "slices.gif", axis="z", index=3, fps=2)
analysis.animate(every_tenth, out / "isosurfaces.gif", kind="isosurface", levels=[0.3], fps=2)

# %% one step for ParaView: lattice cells and the metaball density in the same world coordinates
blocks = analysis.to_pyvista(run, metaballs=True, step=100)
analysis.write_vti(blocks["lattice"], out / "lattice.vti")
analysis.write_vti(blocks["density"], out / "density.vti")
run.close()
print(f"wrote {out} in {time.perf_counter() - start:.1f} s")
