"""
Multiple scattering: the paper's single scattering, the fast approximation and Mitsuba 3
=========================================================================================

The paper (and cavis by default) keeps only the sunlight scattered once, so
its clouds come out grey. ``optics.scattering = "multiple"`` adds the light
scattered more than once (``cavis.render.multiple``), at little cost in the
default renderers; Mitsuba 3's path tracer (``render.renderer = "mitsuba"``,
``pip install 'cavis[mitsuba]'``) traces every order and is the reference.
Writes into ``argv[1]`` (default ``./out/multiple``):

- ``comparison.png``: single scattering, the fast multiple scattering and
  Mitsuba's every order, side by side (Mitsuba only where it is installed),
  at exposure 0.15, so that the brightest clouds do not clip to white;
- ``errors.txt``: each one's time and relative RMSE against Mitsuba.

Run: ``.venv/bin/python examples/multiple_scattering.py [OUT]`` (about 30 s
on a 2-core machine, most of it Mitsuba at 64 paths per pixel).
"""

# %% set-up
import sys
import time
from pathlib import Path

import numpy as np

from cavis.bench.render import bench_scene, scene_state
from cavis.errors import CavisError
from cavis.render import make_renderer
from cavis.render.image import write_png

#: every order is about twice as bright as the first: the clouds would clip at the scene's exposure 1
EXPOSURE = 0.15
out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/multiple")
out.mkdir(parents=True, exist_ok=True)
scene = bench_scene("paper", quick=True)  # 200 x 150, the paper's scene after its warm-up
balls = scene_state(scene)

# %% the same frame three ways
variants = {"single": {}, "multiple": {"optics.scattering": "multiple"}}
try:
    from cavis.render.mitsuba import require_mitsuba

    require_mitsuba()
    variants["mitsuba"] = {"optics.scattering": "multiple", "render.renderer": "mitsuba", "render.spp": 64}
except CavisError as exc:  # not installed, or it cannot load
    print(f"no reference: {exc}")
images, seconds = {}, {}
for name, values in variants.items():
    with make_renderer(scene.replace(**values)) as renderer:
        t0 = time.perf_counter()
        images[name] = renderer.render(balls)
        seconds[name] = time.perf_counter() - t0

# %% errors against every order, and the picture
lines = []
for name, image in images.items():
    line = f"{name}: {seconds[name]:.2f} s"
    if "mitsuba" in images and name != "mitsuba":
        ref = images["mitsuba"].astype(np.float64)
        err = np.sqrt(np.mean((image - ref) ** 2)) / np.sqrt(np.mean(ref**2))
        line += f", relative RMSE {err:.3f} against Mitsuba's every order"
    lines.append(line)
write_png(out / "comparison.png", np.concatenate(list(images.values()), axis=1), exposure=EXPOSURE)
(out / "errors.txt").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
