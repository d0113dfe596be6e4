"""
The paper's scene with the ground truth and the NumPy billboard renderer
========================================================================

Runs the automaton of the built-in paper scene (80 x 80 x 10 lattice) for its
warm-up steps, turns the cloud into metaballs and renders the 400 x 300 view
twice: with the single-scattering ray marcher (the ground truth) and with the
paper's billboard method in NumPy. Writes both images, their absolute
difference (scaled so the largest difference is white) and prints the
relative RMSE and the timings.

Usage::

    python examples/paper_image.py [OUT_DIR]     # default ./out/
"""

# %% set-up
import sys
import time
from pathlib import Path

import numpy as np

from cavis.automaton import CloudAutomaton
from cavis.metaball import MetaballSet
from cavis.render.billboard import NumpyBillboardRenderer
from cavis.render.groundtruth import GroundTruthRenderer
from cavis.render.image import write_png
from cavis.scene import default_scene

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
scene = default_scene()

# %% the cloud: warm-up steps of the automaton, then metaballs
automaton = CloudAutomaton(scene=scene)
automaton.step(scene.animation.warmup_steps)
lat = scene.lattice
metaballs = MetaballSet.from_lattice(automaton.state()["cld"], scene.metaball.radius, lat.spacing, lat.origin)
print(f"{metaballs} after {scene.animation.warmup_steps} steps")

# %% billboards (the paper's method, in NumPy)
billboard = NumpyBillboardRenderer(scene)
start = time.perf_counter()
light = billboard.sun_light(metaballs)
billboard_image = billboard.render(metaballs, light)
print(f"billboards ({scene.render.sun_pass} sun pass): {time.perf_counter() - start:.2f} s")

# %% ground truth (single scattering, exact sun transmittance)
start = time.perf_counter()
truth = GroundTruthRenderer(scene).render(metaballs)
print(f"ground truth: {time.perf_counter() - start:.1f} s")

# %% the pictures and their difference
exposure = scene.render.exposure
write_png(out / "paper_billboard.png", billboard_image, exposure)
write_png(out / "paper_groundtruth.png", truth, exposure)
difference = np.abs(billboard_image - truth).max(axis=-1)
scale = max(float(difference.max()), 1e-12)
write_png(out / "paper_difference.png", np.repeat(difference[..., None] / scale, 3, axis=-1))
rmse = np.sqrt(np.mean((billboard_image - truth) ** 2)) / np.sqrt(np.mean(truth**2))
print(f"relative RMSE billboard vs ground truth: {rmse:.4f}; largest difference {scale:.3f} (white in the map)")
print(f"wrote {out}/paper_billboard.png, paper_groundtruth.png, paper_difference.png")
