"""
Thick clouds: billboards, the light-volume march and the ground truth
=====================================================================

A solid cloud (a filled ellipsoid, 70 % of its cells cloudy) with the
extinction of a real cumulus scale, kappa 1.5 per cell: each metaball is
about two mean free paths wide, so the paper's billboards, one light value
per metaball, darken and blotch it, while the light-volume ray marcher
resolves the sunlit skin. ``render.renderer = "auto"`` (the default) sees the
thickness and marches. Writes into ``argv[1]`` (default ``./out/thick``):

- ``comparison.png``: ground truth, auto (the march), billboards, side by side;
- ``errors.txt``: each renderer's relative RMSE against the ground truth and
  its time.

Run: ``.venv/bin/python examples/thick_clouds.py [OUT]`` (about 15 s on a
2-core machine with Mesa's software OpenGL, most of it the ground truth).
"""

# %% set-up
import sys
import time
from pathlib import Path

import numpy as np

from cavis.bench.render import bench_scene, scene_state
from cavis.render import make_renderer
from cavis.render.auto import estimate
from cavis.render.image import write_png

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/thick")
out.mkdir(parents=True, exist_ok=True)
scene = bench_scene("solid", quick=True)  # 160 x 120
balls = scene_state(scene, solid=True)
print(f"{len(balls)} metaballs; auto's estimate: {estimate(scene, balls)}")

# %% three renderers of one frame
images, lines = {}, []
for name in ("groundtruth", "auto", "vtk"):
    with make_renderer(scene.replace(**{"render.renderer": name})) as renderer:
        t0 = time.perf_counter()
        images[name] = renderer.render(balls)
        seconds = time.perf_counter() - t0
        if name == "auto":
            print(f"auto drew with {renderer.last.renderer}")
    lines.append(f"{name}: {seconds:.2f} s")

truth = images["groundtruth"].astype(np.float64)
for name in ("auto", "vtk"):
    err = np.sqrt(np.mean((images[name] - truth) ** 2)) / np.sqrt(np.mean(truth**2))
    lines.append(f"{name}: relative RMSE {err:.4f} against the ground truth")

# %% write
write_png(out / "comparison.png", np.concatenate([images[k] for k in ("groundtruth", "auto", "vtk")], axis=1),
          exposure=scene.render.exposure)
(out / "errors.txt").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
