"""
Analyzing the paper's scene: slices, voxels, isosurfaces and cloud statistics
=============================================================================

Runs the built-in default scene (the paper's 80 x 80 x 10 lattice, seeded at
drifting control points), records the cloud statistics of every step on the
bit-planes, keeps every tenth state, and writes into ``argv[1]`` (default
``./out/analysis``):

- ``slices.png``: combined-state slices of the last state (z = 3 from above,
  y = 40 from the side) with the cld voxels and density isosurfaces;
- ``variables.png``: the same z slice, one panel per variable;
- ``montage.png`` and ``slices.gif``: the z = 3 slice over time;
- ``stats.csv``, ``cloud_sizes.csv``, ``timeseries.png``, ``size_distribution.png``;
- ``state.vti`` and ``density.vti`` for ParaView.

Run: ``.venv/bin/python examples/analysis.py [OUT]``.
"""

# %% set-up
import sys
from pathlib import Path

from cavis import CloudAutomaton, default_scene
from cavis.analysis import density_image, lattice_grid, statistics
from cavis.analysis.plots import plot_size_distribution, plot_timeseries
from cavis.analysis.series import animate, montage
from cavis.analysis.stats import write_csv, write_sizes_csv
from cavis.analysis.panels import view
from cavis.atomic import atomic_path
from cavis.metaball import MetaballSet

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/analysis")
out.mkdir(parents=True, exist_ok=True)
scene = default_scene()
geometry = dict(spacing=scene.lattice.spacing, origin=scene.lattice.origin)
STEPS, KEEP_EVERY = 160, 20

# %% run the scene: statistics of every step, every KEEP_EVERY-th state kept
kept_steps, kept_states = [], []


def keep(step, automaton):
    if step % KEEP_EVERY == 0:
        kept_steps.append(step)
        kept_states.append(automaton.state())


automaton = CloudAutomaton(scene.lattice.shape, scene=scene)
stats = statistics(automaton, STEPS, radius=scene.metaball.radius, callback=keep, **geometry)
print(f"step {STEPS}: cover {stats['cover'][-1]:.3f}, {stats['n_clouds'][-1]} clouds, "
      f"largest {stats['size_max'][-1]} cells, {stats['n_metaballs'][-1]} metaballs")

# %% views of the last state: slices, cld voxels, isosurfaces of the density
state = kept_states[-1]
metaballs = MetaballSet.from_lattice(state["cld"], scene.metaball.radius, **geometry)
view(state, slices=["z=3", "y=40"], threshold=True, iso=[0.2, 0.5], metaballs=metaballs,
     columns=2, **geometry, out=out / "slices.png")
view(state, slices=["z=3"], layout="variables", **geometry, out=out / "variables.png")

# %% the same slice over time
montage(kept_steps, kept_states, axis="z", index=3, columns=3, **geometry, out=out / "montage.png")
animate(kept_steps, kept_states, out / "slices.gif", axis="z", index=3, fps=2, **geometry)

# %% statistics: CSV and plots
write_csv(stats, out / "stats.csv")
write_sizes_csv(stats, out / "cloud_sizes.csv")
plot_timeseries(stats, out / "timeseries.png", title="paper scene")
plot_size_distribution(stats, out / "size_distribution.png", title="cloud sizes, paper scene")

# %% for ParaView: the lattice (cell data) and the density (point data)
with atomic_path(out / "state.vti") as tmp:
    lattice_grid(state, metaballs=metaballs, **geometry).save(tmp)
with atomic_path(out / "density.vti") as tmp:
    density_image(metaballs, samples_per_cell=2).save(tmp)
print(f"wrote {out}")
