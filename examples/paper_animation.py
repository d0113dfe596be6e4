"""
An animation of the paper's scene with the VTK billboard actor, offscreen
=========================================================================

Renders the first seconds of the built-in paper scene (80 x 80 x 10 lattice,
400 x 300) with the default configuration — the VTK billboard actor on a
float32 framebuffer — into ``OUT_DIR/default/frames/frame_*.png`` and
``OUT_DIR/default/animation.gif``, then the same frames with the paper-faithful
configuration (the paper's sequential sun pass, 32 texture levels, an 8-bit
framebuffer) beside it, and a contact sheet of both. Frames between two
automaton steps interpolate the metaball densities. A rerun skips frames
that are already complete.

Usage::

    python examples/paper_animation.py [OUT_DIR] [SECONDS]    # default ./out/animation, 2 s
"""

# %% set-up
# sphinx_gallery_thumbnail_number = 2
import sys
import time
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from cavis.pipeline import render_animation
from cavis.scene import default_scene

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/animation")
seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 2.0
scene = default_scene()
n_frames = round(seconds * scene.animation.fps)

# %% the default configuration: VTK billboards, float32 buffer
t0 = time.perf_counter()
default = render_animation(scene, out / "default", n_frames=n_frames, video="gif")
print(f"default: {default['rendered']} frames in {time.perf_counter() - t0:.1f} s -> {default['video']}")

# %% the paper-faithful configuration: sequential sun pass, 32 levels, 8-bit buffer
paper_scene = scene.replace(**{"render.sun_pass": "paper", "render.levels": 32, "render.framebuffer": "uint8"})
t0 = time.perf_counter()
paper = render_animation(paper_scene, out / "paper", n_frames=n_frames)
print(f"paper-faithful: {paper['rendered']} frames in {time.perf_counter() - t0:.1f} s -> {paper['video']}")

# %% contact sheet: every sixth frame, default above, paper-faithful below
picks = list(range(0, n_frames, max(1, n_frames // 4)))[:4]
rows = [np.concatenate([iio.imread(run["frames"][f]) for f in picks], axis=1) for run in (default, paper)]
iio.imwrite(out / "contact_sheet.png", np.concatenate(rows, axis=0))
print(f"contact sheet of frames {picks}: {out / 'contact_sheet.png'}")
