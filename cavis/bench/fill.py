"""``cavis bench fill``: what bounds the VTK view pass on this OpenGL.

One frame's billboards (after the scene's warm-up) are drawn by the VTK
renderer's view pass four ways, interleaved, each timed render followed by
the read-back:

``shader``
    as rendered (the closed-form R and A);
``constant``
    the same triangles with a fragment shader that writes a constant: the
    cost of the fragments themselves (rasterizing and blending), whatever
    the shader computes;
``tiny``
    the same billboards shrunk to 5 % of their size: about as many
    primitives and almost no fragments;
``empty``
    no billboards: the fixed cost of a render and its read-back.

It also estimates the fragments drawn (the triangles' areas in pixels, from
each billboard's projected radius), so ``(constant - tiny) / fragments`` is
the time per fragment, and ``fragments x that`` is a floor of the view pass
that no shader or data layout can go under on this machine.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from ..cli.bench import count
from ..render.billboard import eye_billboards
from ..render.sunpass import sun_light
from ..scene import default_scene
from .frame import big_scene
from .machine import describe
from .render import scene_state

#: fragment shader body of the ``constant`` variant (replaces the billboard value and output)
CONSTANT_BODY = "\n  gl_FragData[0] = vec4(0.001, 0.001, 0.001, 0.999);\n"
VARIANTS = ("shader", "constant", "tiny", "empty")


def add_arguments(parser):
    parser.add_argument("--big", action="store_true", help="the 256x256x32 lattice at 1280x720 instead of the paper scene")
    parser.add_argument("--repeats", metavar="N", default=7, help="renders per variant, >= 1 (default 7)")


def _fragments(renderer, c, radius):
    """Pixels covered by the drawn triangles, summed (inradius = projected radius)."""
    cam = renderer.camera
    r_px = radius * (0.5 * cam.height / cam.half_extent[1]) / cam.depth(c)  # pixels per unit at unit depth
    return float(3.0 * np.sqrt(3.0) * np.sum(r_px**2))


def run(args):
    """Run the benchmark and print the table; returns 0."""
    from ..render._vtk.renderer import VTKBillboardRenderer  # pyvista/VTK: imports VTK's OpenGL classes, only when drawing

    repeats = count(args.repeats, "--repeats")
    print(describe())
    scene = default_scene()  # closed-form billboards (no atlas): what draw() restores
    assert scene.render.levels is None
    if args.big:
        scene = big_scene(scene)
    balls = scene_state(scene)  # after the scene's warm-up
    light = sun_light(balls, scene)
    times = {v: [] for v in VARIANTS}
    with VTKBillboardRenderer(scene) as renderer:
        renderer.render(balls, light)  # builds the actor, compiles the shader
        actor, view = renderer._actor, renderer.view
        c, q, _, u, v, intensity = eye_billboards(renderer.camera, scene, balls, light)
        radius = float(balls.radius)
        shader = actor.GetShaderProperty()

        def draw(variant):
            actor.radius = radius * (0.05 if variant == "tiny" else 1.0)
            m = 0 if variant == "empty" else len(c)
            actor.set_billboards(c[:m], u[:m], v[:m], q[:m], intensity[:m])
            body = CONSTANT_BODY if variant == "constant" else None
            if body is not None:
                shader.AddFragmentShaderReplacement("//VTK::Light::Impl", True, body, False)
            start = time.perf_counter()
            view.render()
            view.read()
            seconds = time.perf_counter() - start
            if body is not None:  # back to the billboard shader
                actor.set_atlas(None)
            return seconds

        for variant in VARIANTS:  # compile each shader once, untimed
            draw(variant)
        for _ in range(repeats):
            for variant in VARIANTS:
                times[variant].append(draw(variant))
        actor.radius = radius
        fragments = _fragments(renderer, c, radius)
    med = {v: statistics.median(t) for v, t in times.items()}
    cam = scene.camera
    print(f"view pass of one frame: {cam.width}x{cam.height}, {len(c)} billboards, "
          f"~{fragments / 1e6:.1f}M fragments (depth complexity ~{fragments / (cam.width * cam.height):.0f}); "
          f"medians of {repeats} interleaved renders, each with its read-back")
    for variant in VARIANTS:
        print(f"  {variant:9s} {med[variant] * 1e3:8.1f} ms")
    per = max(med["constant"] - med["tiny"], 0.0) / fragments
    print(f"  fragments alone: {per * 1e9:.1f} ns each ({1e-6 / per if per else float('inf'):.0f}M fragments/s); "
          f"primitives and fixed cost (tiny): {med['tiny'] * 1e3:.1f} ms")
    print(f"  floor of this view pass on this OpenGL: {(med['tiny'] + per * fragments) * 1e3:.0f} ms "
          f"(the billboard shader adds {(med['shader'] - med['constant']) * 1e3:.0f} ms)")
    return 0
