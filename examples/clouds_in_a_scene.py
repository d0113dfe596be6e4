"""
Clouds in a PyVista scene: a terrain, the lattice outline and an orbiting camera
================================================================================

The paper's scene is run past its warm-up, its clouds are added to an
ordinary ``pyvista.Plotter`` with :func:`cavis.render.add_clouds` (the
billboard actor, lit by the scene's sun, seen through the plotter's own
camera), over a terrain-like ground mesh colored by elevation and the
lattice's outline. The camera orbits the scene in 36 steps of 10 degrees;
the sun pass runs once, only the billboards' orientation and order follow
the camera. Writes into ``argv[1]`` (default ``./out/clouds_in_a_scene``):

- ``orbit.gif``: the 36 frames (480 x 320);
- ``frame_00.png``, ``frame_09.png``: two of them.

Run: ``.venv/bin/python examples/clouds_in_a_scene.py [OUT]``; about 6 s on
the 2-core test machine with Mesa's llvmpipe (about 1 s of it start-up and
the automaton, 0.1 s a frame).
"""

# %% set-up
import sys
import time
from pathlib import Path

import numpy as np
import pyvista as pv
from scipy import ndimage

from cavis import CloudAutomaton, default_scene
from cavis.metaball import MetaballSet
from cavis.render import add_clouds

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/clouds_in_a_scene")
out.mkdir(parents=True, exist_ok=True)
start = time.perf_counter()

# %% the clouds: the paper scene, 60 steps past its warm-up, drawn by the billboards throughout:
# "auto" would march the views that face the sun on the orbit (add_clouds switches, without a cross-fade)
scene = default_scene().replace(**{"render.renderer": "vtk"})
lattice = scene.lattice
automaton = CloudAutomaton(scene=scene)
automaton.step(scene.animation.warmup_steps + 60)
clouds = MetaballSet.from_lattice(automaton.state()["cld"], scene.metaball.radius,
                                  spacing=lattice.spacing, origin=lattice.origin)
low = np.asarray(lattice.origin, dtype=float)
high = low + lattice.spacing * (np.asarray(lattice.shape) - 1)

# %% a terrain-like ground under the lattice: smoothed noise, hills up to 7 units
rng = np.random.default_rng(7)
n = 241
x = np.linspace(low[0] - 100.0, high[0] + 100.0, n)
y = np.linspace(low[1] - 100.0, high[1] + 100.0, n)
hills = ndimage.gaussian_filter(rng.standard_normal((n, n)), 6.0)
hills = 7.0 * (hills - hills.min()) / np.ptp(hills)
gx, gy = np.meshgrid(x, y, indexing="ij")
ground = pv.StructuredGrid(gx, gy, hills)
ground["elevation"] = hills.ravel(order="F")

# %% the scene: ground, lattice outline, clouds under the scene's sky
plotter = pv.Plotter(off_screen=True, window_size=(480, 320))
plotter.add_mesh(ground, scalars="elevation", cmap="gist_earth", clim=(-3.0, 12.0),
                 show_scalar_bar=False, smooth_shading=True)
plotter.add_mesh(pv.Box(bounds=(low[0], high[0], low[1], high[1], low[2], high[2])).outline(), color="white")
actor = add_clouds(plotter, clouds, scene, sky=True)
center = (low + high) / 2.0
plotter.camera.focal_point = tuple(center)
plotter.camera.position = tuple(center + np.array([0.0, -150.0, 45.0]))
plotter.camera.up = (0.0, 0.0, 1.0)
plotter.camera.view_angle = 40.0

# %% orbit: 36 frames, 10 degrees apart
plotter.open_gif(str(out / "orbit.gif"), fps=12)
for frame in range(36):
    plotter.reset_camera_clipping_range()
    plotter.write_frame()
    if frame in (0, 9):
        plotter.screenshot(str(out / f"frame_{frame:02d}.png"))
    plotter.camera.azimuth += 10.0
actor.close()
plotter.close()
print(f"{out / 'orbit.gif'}: 36 frames, sun pass computed {actor.sun_passes} time(s), "
      f"{time.perf_counter() - start:.1f} s")
