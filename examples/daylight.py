"""
The paper's model and the realistic scene, front-lit and back-lit
=================================================================

cavis ships two scenes. ``default_scene()`` is the paper's: single scattering
of the sun under a gradient sky, at a fixed exposure. ``default_scene("realistic")``
(``cavis demo --scene realistic``) is the same automaton, sun and camera with
every scattering order, Preetham's daylight sky lighting the clouds, an
exposure metered on the first frame and the filmic tone curve. Back-lit (the
sun ahead of the camera, 12 degrees up, a forward phase g = 0.85), the paper's
model leaves the cores black: nothing but the sun lights them, and the sun's
light is spent before it reaches them. Writes into ``argv[1]`` (default
``./out/daylight``):

- ``comparison.png``: the paper's model (top) and the realistic scene
  (bottom), front-lit (left) and back-lit (right), frame 0 of each at 400 x 300;
- ``pixels.txt``: per frame, its exposure, the share of cloud pixels that clip
  (code 255 in a channel) and that are darker than 30/255 in every channel.

Run: ``.venv/bin/python examples/daylight.py [OUT]`` (about 15 s on a 2-core machine).
"""

# %% set-up
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

import cavis
from cavis.pipeline import FrameSource, Timeline, simulate_cld
from cavis.render import make_renderer
from cavis.render.background import background_image
from cavis.render.camera import EyeCamera
from cavis.render.image import cloud_mask, scene_exposure, to_srgb8

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/daylight")
out.mkdir(parents=True, exist_ok=True)
BACK_LIT = {"sun.azimuth": 90.0, "sun.elevation": 12.0, "optics.g": 0.85}

# %% frame 0 of each scene, as cavis render writes it (its exposure and tone map)
tiles, lines = [], []
for name in ("paper", "realistic"):
    row = []
    for light in ("front-lit", "back-lit"):
        scene = cavis.default_scene(name)
        scene = scene.replace(**BACK_LIT) if light == "back-lit" else scene
        timeline = Timeline.from_scene(scene, 1)
        source = FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)
        with make_renderer(scene) as renderer:
            image = renderer.render(source.metaballs(0))
        sky = background_image(scene.background, EyeCamera.from_scene(scene.camera), scene.sun)
        exposure = scene_exposure(scene, image, sky)
        pixels = to_srgb8(image, exposure, scene.render.tone_map)
        cloud = cloud_mask(image, sky)
        clipped = np.any(pixels == 255, axis=-1)[cloud].mean()
        dark = (pixels.max(axis=-1) < 30)[cloud].mean()
        lines.append(f"{name:9s} {light:9s} exposure {exposure:7.4f}  clipped {100 * clipped:5.1f} %  "
                     f"darker than 30/255 {100 * dark:5.1f} %")
        tile = Image.fromarray(pixels)
        ImageDraw.Draw(tile).text((8, 6), f"{name}, {light}", fill=(0, 0, 0))
        row.append(tile)
    tiles.append(row)

# %% the 2 x 2 picture and the numbers
w, h = tiles[0][0].size
sheet = Image.new("RGB", (2 * w, 2 * h))
for i, row in enumerate(tiles):
    for j, tile in enumerate(row):
        sheet.paste(tile, (j * w, i * h))
sheet.save(out / "comparison.png")
(out / "pixels.txt").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
