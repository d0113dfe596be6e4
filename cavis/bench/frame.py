"""``cavis bench frame``: per-stage timings of one animation frame.

A frame is: one automaton step, the center densities (unpacking ``cld`` and
:meth:`cavis.metaball.MetaballSet.from_lattice`), the sun pass
(``sun_light``), the view pass (``render`` with that light) and the sRGB PNG
written to a temporary folder. Each configuration gets the median end-to-end
frame and frames per second: ``paper`` (the paper scene, 80x80x10 at 400x300,
with its default sun pass), ``paper-sun`` (the same with the sequential
``"paper"`` sun pass), ``big`` (a 256x256x32 lattice at 1280x720 with the
default sun pass: the paper scene scaled by 3.2 about the origin, lattice,
control points and camera, so the clouds fill the view the same way) and
``realistic`` (``default_scene("realistic")``: every scattering order, sky
light, metered exposure, the filmic curve; ``--scattering`` does not change it).

The automaton first runs the scene's warm-up steps (not timed); each timed
frame then advances it by one step, so the clouds change from frame to frame
as in an animation. Times are medians over the frames. For ``paper`` it also
times the same clouds in a PyVista plotter (:func:`cavis.render.add_clouds`):
a render after a camera move and one after ``update`` with new clouds.

With ``--animation N`` (default 24; every configuration but ``big``) the VTK
renderer also renders the first N frames of the scene's animation through
the loop of ``cavis render`` (metaballs interpolated between automaton steps,
each PNG written while the next frame renders) and prints the mean time a
frame, the end-to-end rate of an animation (the automaton's run before it
excluded). ``--scattering multiple`` times the same frames with the fast
multiple scattering (:mod:`cavis.render.multiple`): each frame is a new set
of metaballs, so its diffusion and diffuse fields are computed each time.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from ..automaton import CloudAutomaton
from ..automaton.bitplane import unpack
from ..cli.bench import count
from ..metaball import MetaballSet
from ..pipeline import FrameSource, Timeline, render_frames, simulate_cld
from ..render import make_renderer
from ..render.image import scene_exposure, write_png
from ..scene import SCATTERING, default_scene
from .machine import describe

CONFIGS = {
    "paper": "paper scene, default sun pass",
    "paper-sun": 'paper scene, "paper" sun pass',
    "big": "256x256x32 lattice at 1280x720, default sun pass",
    "realistic": "the realistic scene (its own multiple scattering, sky light, metered exposure, filmic curve)",
}
STAGES = ("step", "densities", "sun pass", "view pass", "png")


def add_arguments(parser):
    parser.add_argument("--frames", metavar="N", default=8, help="timed frames per configuration, >= 1 (default 8)")
    parser.add_argument("--configs", nargs="+", choices=tuple(CONFIGS), default=list(CONFIGS),
                        help="configurations to run (default: all)")
    parser.add_argument("--renderers", nargs="+", choices=("vtk", "numpy"), default=["vtk"],
                        help="renderers to time, interleaved frame by frame (default: vtk)")
    parser.add_argument("--framebuffer", choices=("float32", "uint8"), default="float32",
                        help="VTK framebuffer precision (default float32)")
    parser.add_argument("--animation", default=24, metavar="N",
                        help="also time N frames of the animation loop, at most the scene's frames less one "
                             "(all but big; 0: skip)")
    parser.add_argument("--scattering", choices=SCATTERING, default="single",
                        help="optics.scattering of the scenes (default single, the paper's)")


def big_scene(scene, factor=3.2):
    """``scene`` scaled by ``factor`` about the origin: lattice, control points, camera; 1280x720.

    The lattice becomes ``round(shape * factor)`` cells of the same spacing
    (256x256x32 for the paper scene) and keeps D, so there are ``factor^3``
    times more metaballs.
    """
    def scaled(point):
        return tuple(factor * x for x in point)

    lat, cam = scene.lattice, scene.camera
    control = tuple(
        dataclasses.replace(cp, keyframes=tuple(
            dataclasses.replace(kf, position=scaled(kf.position),
                                radius=None if kf.radius is None else factor * kf.radius)
            for kf in cp.keyframes))
        for cp in scene.seeding.control
    )
    return scene.replace(**{
        "lattice.shape": tuple(int(round(n * factor)) for n in lat.shape), "lattice.origin": scaled(lat.origin),
        "seeding.control": control, "camera.position": scaled(cam.position),
        "camera.focal_point": scaled(cam.focal_point), "camera.parallel_scale": factor * cam.parallel_scale,
        "camera.width": 1280, "camera.height": 720,
    })


def time_frames(scene, frames, out_dir, renderers=("vtk",)):
    """Run the scene's warm-up, then time ``frames`` frames stage by stage.

    With several renderers each frame is rendered by each in turn (the
    automaton stages are shared), so load from other processes affects them alike.

    Returns
    -------
    times : dict
        Renderer name -> stage name -> list of seconds, one per frame.
    info : dict
        ``metaballs`` (median count), ``renders`` (median GPU sun-pass renders, or None).
    """
    lat = scene.lattice
    ca = CloudAutomaton(scene=scene)
    ca.step(scene.animation.warmup_steps)
    made = {name: make_renderer(scene.replace(**{"render.renderer": name})) for name in renderers}
    times = {name: {s: [] for s in STAGES} for name in renderers}
    counts, renders = [], []
    try:
        for f in range(frames + 1):  # frame 0 warms caches and shaders, not reported
            t0 = time.perf_counter()
            ca.step()
            t1 = time.perf_counter()
            cld = unpack(ca.planes["cld"], lat.shape[0])
            balls = MetaballSet.from_lattice(cld, scene.metaball.radius, lat.spacing, lat.origin)
            t2 = time.perf_counter()
            for name, renderer in made.items():
                t3 = time.perf_counter()
                light = renderer.sun_light(balls)
                t4 = time.perf_counter()
                image = renderer.render(balls, light)
                t5 = time.perf_counter()
                write_png(Path(out_dir) / "frame.png", image, exposure=scene_exposure(scene, image))
                t6 = time.perf_counter()
                if f == 0:
                    continue
                for stage, sec in zip(STAGES, [t1 - t0, t2 - t1, t4 - t3, t5 - t4, t6 - t5]):
                    times[name][stage].append(float(sec))
                sun = getattr(renderer, "gpu_sun_pass", None)
                if sun is not None:
                    renders.append(sun.renders)
            if f:
                counts.append(len(balls))
    finally:
        for renderer in made.values():
            if hasattr(renderer, "close"):
                renderer.close()
    return times, {"metaballs": int(np.median(counts)), "renders": int(np.median(renders)) if renders else None}


def time_animation(scene, frames, out_dir):
    """Mean seconds a frame of ``cavis render``'s loop over the animation's frames 1 to ``frames`` (VTK).

    Frame 0, untimed, warms the shaders, so the scene must have ``frames + 1`` frames.
    """
    timeline = Timeline.from_scene(scene, frames + 1)
    source = FrameSource(scene, simulate_cld(scene, timeline.last_step), timeline)
    with make_renderer(scene.replace(**{"render.renderer": "vtk"})) as renderer:
        exposure = scene_exposure(scene, lambda: renderer.render(source.metaballs(0)))  # warms the shaders too
        render_frames(renderer, source, out_dir, [0], exposure)  # warm shaders
        start = time.perf_counter()
        render_frames(renderer, source, out_dir, range(1, frames + 1), exposure)
        return (time.perf_counter() - start) / frames


def time_plotter(scene, frames):
    """Median seconds of a render of the scene's clouds in a PyVista plotter (:func:`cavis.render.add_clouds`).

    The plotter has the scene's camera and image size and shows the clouds
    under the scene's sky. Returns ``(moved, changed)``: a render after the
    camera turned by one degree (billboards re-oriented and re-sorted, no
    sun pass), and one after the next automaton step's clouds were given
    with ``update`` (sun pass too).
    """
    import pyvista as pv

    from ..render import add_clouds  # pyvista/VTK: cavis.render._vtk.clouds imports VTK's OpenGL classes

    lat, cam = scene.lattice, scene.camera
    ca = CloudAutomaton(scene=scene)
    ca.step(scene.animation.warmup_steps)

    def clouds():
        ca.step()
        return MetaballSet.from_lattice(ca.state()["cld"], scene.metaball.radius, lat.spacing, lat.origin)

    plotter = pv.Plotter(off_screen=True, window_size=(cam.width, cam.height))
    try:
        plotter.camera.position, plotter.camera.focal_point = cam.position, cam.focal_point
        plotter.camera.up, plotter.camera.view_angle = cam.up, cam.fov
        actor = add_clouds(plotter, clouds(), scene, sky=True)
        window = plotter.render_window  # its Render(): PyVista's render() waits for a first show()
        window.Render()  # shaders and buffers
        moved, changed = [], []
        for _ in range(frames):
            plotter.camera.azimuth += 1.0
            t0 = time.perf_counter()
            window.Render()
            moved.append(time.perf_counter() - t0)
            balls = clouds()
            t0 = time.perf_counter()
            actor.update(balls)
            window.Render()
            changed.append(time.perf_counter() - t0)
        actor.close()
    finally:
        plotter.close()
    return float(np.median(moved)), float(np.median(changed))


def run(args):
    """Run the benchmark and print a table per configuration; returns 0."""
    frames = count(args.frames, "--frames")
    base = default_scene().replace(**{"render.framebuffer": args.framebuffer, "optics.scattering": args.scattering})
    animation = count(args.animation, "--animation", 0, Timeline.from_scene(base).n_frames - 1,
                      "the scene's frames less the untimed first")
    print(describe())
    print(f"timings: medians over {frames} frames (after one untimed frame), {args.scattering} scattering; "
          "other processes may share the CPU")
    scenes = {
        "paper": base,
        "paper-sun": base.replace(**{"render.sun_pass": "paper"}),
        "big": big_scene(base),
        "realistic": default_scene("realistic").replace(**{"render.framebuffer": args.framebuffer}),
    }
    with tempfile.TemporaryDirectory(prefix="cavis-bench-") as out:
        for name in args.configs:
            label = CONFIGS[name]
            sc = scenes[name]
            times, info = time_frames(sc, frames, out, args.renderers)
            lat, cam = sc.lattice.shape, sc.camera
            print(f"\n{label}: lattice {lat[0]}x{lat[1]}x{lat[2]}, {cam.width}x{cam.height}, "
                  f"sun pass {sc.render.sun_pass!r}, {sc.render.framebuffer} buffer; "
                  f"{info['metaballs']} metaballs (median)"
                  + (f", {info['renders']} sun-view renders" if info["renders"] is not None else ""))
            print(f"  {'stage':10s}" + "".join(f"{r:>12s}" for r in args.renderers))
            for stage in STAGES:
                print(f"  {stage:10s}" + "".join(f"{np.median(times[r][stage]) * 1e3:9.1f} ms" for r in args.renderers))
            totals = {r: float(np.median(np.sum([times[r][s] for s in STAGES], axis=0))) for r in args.renderers}
            print(f"  {'frame':10s}" + "".join(f"{totals[r] * 1e3:9.1f} ms" for r in args.renderers))
            for r in args.renderers:
                print(f"  {r}: {1 / totals[r]:.1f} frames/s")
            if animation and name != "big":
                frames_dir = Path(out) / name
                (frames_dir / "frames").mkdir(parents=True, exist_ok=True)
                sec = time_animation(sc, animation, frames_dir)
                print(f"  animation (cavis render's loop, vtk): {sec * 1e3:.1f} ms a frame over {animation} frames, "
                      f"{1 / sec:.1f} frames/s")
            if name == "paper":
                moved, changed = time_plotter(sc, frames)
                print(f"  in a PyVista plotter (add_clouds, with the sky): {moved * 1e3:.1f} ms a render after a "
                      f"camera move, {changed * 1e3:.1f} ms after update() with the next step's clouds")
            if len(args.renderers) > 1:
                a, b = args.renderers[:2]
                for stage in ("sun pass", "view pass"):
                    ratio = np.median(times[b][stage]) / np.median(times[a][stage])
                    print(f"  {stage}: {b} / {a} = {ratio:.2f}")
    print("\nthe paper: 3 s per frame on a 266 MHz Pentium II")
    return 0
