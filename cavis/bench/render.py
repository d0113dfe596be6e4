"""``cavis bench render``: speed against error of every renderer configuration.

For each scene the automaton runs the scene's warm-up steps; that one state
is rendered once by the ground-truth ray marcher (cached in
``DIR/cache/<hash>.npy``, the hash covering the scene, the state and the
march step) and then by every configuration. Per configuration: the median
time per frame of ``sun_light`` + ``render`` (the volume peer: density grid +
volume render) over ``--frames`` frames after one warm-up frame, and the
errors of :mod:`cavis.bench._report` against the ground truth.

Scenes (:func:`bench_scene`): ``paper`` (80x80x10, 400x300), ``large``
(256x256x32, 1280x720, :func:`cavis.bench.frame.big_scene`), ``low-sun``
(elevation 5 degrees), ``back-lit`` (the sun 15 degrees up straight ahead of
the camera, behind the clouds, Henyey-Greenstein g = 0.9) and ``dense``
(kappa 20 per cell). ``--quick`` renders smaller images (paper 200x150, the
others 160x120, large 320x180) with fewer configurations and frames.

The ground truth marches with step ``STEP_FRACTION * D`` (finer for small
scenes); ``--check-step`` also renders each scene's ground truth with half
the step at the quick size and reports their relative RMSE, the evidence that
the step has converged well below the errors measured.

Also measured (``--scaling``): frame time against the fraction of lattice
cells with cloud (1 %, 10 %, 50 %; compact random blobs on the paper
lattice) and against image size.

Files in DIR: ``report.md`` (the Markdown tables), ``results.csv``,
``pareto_<scene>.png``, ``images_<scene>.png`` (side by side with error
maps) and ``scaling.png``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from pathlib import Path

import numpy as np

from ..errors import CavisError
from ..scene import Render, default_scene
from . import _report
from .machine import describe

SCENES = ("paper", "large", "low-sun", "back-lit", "dense")
RENDERERS = ("numpy", "vtk", "add_volume")
FULL_SIZE = {"paper": (400, 300), "large": (1280, 720)}
QUICK_SIZE = {"paper": (200, 150), "large": (320, 180)}
OTHER_FULL, OTHER_QUICK = (400, 300), (160, 120)
#: ground-truth march step as a fraction of D per scene (else DEFAULT_STEP; see --check-step)
GT_STEP = {"large": 0.5, "dense": 0.125}
DEFAULT_STEP = 0.25
FAITHFUL = "vtk paper-after/32/64/uint8"
"""The paper-faithful configuration: paper sun pass read after, 32 levels, 8-bit buffer."""


def bench_scene(name, quick=False):
    """The scene ``name`` of :data:`SCENES`, at the full or the quick image size."""
    from .frame import big_scene

    base = default_scene()
    if name == "large":
        sc = big_scene(base)
    elif name == "paper":
        sc = base
    elif name == "low-sun":
        sc = base.replace(**{"sun.elevation": 5.0})
    elif name == "back-lit":
        # the camera looks along +y and 9 degrees up: the sun straight ahead, 15 degrees up
        sc = base.replace(**{"sun.elevation": 15.0, "sun.azimuth": 90.0, "optics.g": 0.9})
    elif name == "dense":
        sc = base.replace(**{"optics.kappa": 20.0 / base.lattice.spacing})
    else:
        raise CavisError(f"bench render: unknown scene {name!r} (known: {', '.join(SCENES)})")
    w, h = (QUICK_SIZE if quick else FULL_SIZE).get(name, OTHER_QUICK if quick else OTHER_FULL)
    return sc.replace(**{"camera.width": w, "camera.height": h})


@dataclasses.dataclass(frozen=True)
class Config:
    """One renderer configuration: renderer, sun pass, levels, texture size, framebuffer."""

    renderer: str
    sun: str = "exact"  # "paper-after", "paper-before", "slabs-K", "exact" or "exact-self" (self_shadow on)
    levels: int | None = None
    texture: int = 64
    framebuffer: str = "float32"

    @property
    def label(self):
        """Short name, e.g. ``vtk paper-after/32/64/uint8`` (``-`` for no quantization)."""
        if self.renderer == "add_volume":
            return "pyvista add_volume"
        lev = "-" if self.levels is None else str(self.levels)
        return f"{self.renderer} {self.sun}/{lev}/{self.texture}/{self.framebuffer}"

    def apply(self, scene):
        """``scene`` with this configuration's render options."""
        kind, _, arg = self.sun.partition("-")
        values = {"render.renderer": self.renderer, "render.sun_pass": kind, "render.levels": self.levels,
                  "render.texture_size": self.texture, "render.framebuffer": self.framebuffer}
        if kind == "paper":
            values["render.sun_read"] = arg
        elif kind == "slabs":
            values["render.slabs"] = int(arg)
        elif kind == "exact":
            values["render.self_shadow"] = arg == "self"
        return scene.replace(**values)


def configurations(quick=False):
    """The configurations of the report (one axis varied at a time around ``exact/-/64/float32``)."""
    out = []
    for r in ("numpy", "vtk"):
        suns = ("paper-after", "slabs-8", "exact-self", "exact") if quick else (
            "paper-after", "paper-before", "slabs-2", "slabs-8", "slabs-32", "exact-self", "exact")
        out += [Config(r, sun=s) for s in suns]
        out += [Config(r, levels=n) for n in ((32,) if quick else (8, 32, 256))]
        if not quick:
            out += [Config(r, levels=32, texture=t) for t in (16, 256)]
        out.append(Config(r, sun="paper-after", levels=32))
    out += [Config("vtk", framebuffer="uint8"), Config("vtk", sun="paper-after", levels=32, framebuffer="uint8")]
    if not quick:
        out.append(Config("vtk", sun="slabs-8", levels=32, framebuffer="uint8"))
    out.append(Config("add_volume"))
    return out


def scene_state(scene):
    """The metaballs of ``scene`` after its warm-up steps."""
    from ..automaton.bitplane import unpack
    from ..metaball import MetaballSet
    from ..pipeline import simulate_cld

    lat = scene.lattice
    cld = unpack(simulate_cld(scene, scene.animation.warmup_steps)[-1], lat.shape[0])
    return MetaballSet.from_lattice(cld, scene.metaball.radius, lat.spacing, lat.origin)


def ground_truth(scene, metaballs, step_fraction, cache_dir):
    """The ground-truth image of the state, from ``cache_dir`` when rendered before.

    Returns
    -------
    image : numpy.ndarray
    seconds : float or None
        Render time, None when read from the cache.
    """
    from ..pipeline import scene_hash
    from ..render.groundtruth import GroundTruthRenderer

    # the render options do not change the ground truth: leave them out of the key
    neutral = dataclasses.replace(scene, render=Render())
    key = f"{scene_hash(neutral)}-{step_fraction!r}-{len(metaballs)}-{float(np.sum(metaballs.q))!r}"
    path = Path(cache_dir) / f"{hashlib.sha256(key.encode()).hexdigest()[:20]}.npy"
    if path.exists():
        return np.load(path), None
    t0 = time.perf_counter()
    image = GroundTruthRenderer(scene, step=step_fraction * metaballs.radius).render(metaballs)
    seconds = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    from ..atomic import atomic_path

    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.save(fh, image)
    return image, seconds


def make(config, scene):
    """The renderer of ``config`` for ``scene`` and its frame function ``metaballs -> image``."""
    if config.renderer == "add_volume":
        from ._volume import VolumePeer

        peer = VolumePeer(scene)
        return peer, peer.render
    from ..render import make_renderer

    if config.renderer == "vtk":
        from ..gl import require_gl

        require_gl()
    renderer = make_renderer(config.apply(scene))
    return renderer, lambda balls: renderer.render(balls, renderer.sun_light(balls))


def time_config(config, scene, metaballs, frames):
    """Median seconds per frame after one warm-up frame, and the last image."""
    renderer, frame = make(config, scene)
    try:
        image = frame(metaballs)
        times = []
        for _ in range(frames):
            t0 = time.perf_counter()
            image = frame(metaballs)
            times.append(time.perf_counter() - t0)
    finally:
        if hasattr(renderer, "close"):
            renderer.close()
    return float(np.median(times)), image


def fraction_state(scene, fraction, seed=0):
    """Compact random blobs (balls of radius 3 cells) covering ``fraction`` of the lattice cells."""
    from ..metaball import MetaballSet

    lat = scene.lattice
    rng = np.random.default_rng(seed)
    cld = np.zeros(lat.shape, dtype=bool)
    grid = np.indices(lat.shape).reshape(3, -1).T
    target = fraction * cld.size
    while cld.sum() < target:
        c = rng.uniform(0, lat.shape)
        cld.ravel()[np.sum((grid - c) ** 2, axis=1) < 9.0] = True
    return MetaballSet.from_lattice(cld, scene.metaball.radius, lat.spacing, lat.origin)


def add_arguments(parser):
    """Options of ``cavis bench render``."""
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the report and the cache")
    parser.add_argument("--scenes", nargs="+", choices=SCENES, default=None,
                        help="scenes to run (default: all; --quick: all but large)")
    parser.add_argument("--quick", action="store_true", help="small images, fewer configurations and frames")
    parser.add_argument("--frames", type=int, default=None, help="timed frames per configuration (default 5, quick 3)")
    parser.add_argument("--check-step", action="store_true",
                        help="also compare each ground truth with one of half the step (quick size)")
    parser.add_argument("--no-scaling", action="store_true",
                        help="skip frame time against cloud fraction and image size")
    parser.add_argument("--renderers", nargs="+", choices=RENDERERS, default=list(RENDERERS),
                        help="renderers to measure (default: all; the NumPy renderer takes minutes "
                             "a frame on the large scene)")


def run_scene(name, args, out, log):
    """All configurations of one scene; returns its rows and the images."""
    scene = bench_scene(name, args.quick)
    t0 = time.perf_counter()
    balls = scene_state(scene)
    log(f"\n## {name}: lattice {'x'.join(map(str, scene.lattice.shape))}, "
        f"{scene.camera.width}x{scene.camera.height}, {len(balls)} metaballs "
        f"(state after {scene.animation.warmup_steps} steps, {time.perf_counter() - t0:.1f} s)")
    frac = GT_STEP.get(name, DEFAULT_STEP)
    reference, gt_sec = ground_truth(scene, balls, frac, out / "cache")
    log(f"ground truth: step D*{frac:g}, " + ("from the cache" if gt_sec is None else f"{gt_sec:.1f} s"))
    if args.check_step:
        small = bench_scene(name, quick=True)
        coarse, _ = ground_truth(small, balls, frac, out / "cache")
        fine, _ = ground_truth(small, balls, frac / 2, out / "cache")
        log(f"step check at {small.camera.width}x{small.camera.height}: rel. RMSE(step D*{frac:g} vs "
            f"D*{frac / 2:g}) = {_report.rel_rmse(coarse, fine):.2e}")
    frames = args.frames or (3 if args.quick or name == "large" else 5)
    rows, images = [], {}
    configs = [c for c in configurations(args.quick or name == "large") if c.renderer in args.renderers]
    for config in configs:
        sec, image = time_config(config, scene, balls, frames)
        rmse, psnr, ssim = _report.image_errors(image, reference, scene.render.exposure)
        finite = bool(np.all(np.isfinite(image)))
        note = "" if finite else "non-finite pixels"
        if config.framebuffer == "uint8":
            from ..render.billboard import NumpyBillboardRenderer, uint8_floor

            floor = uint8_floor(NumpyBillboardRenderer(Config("numpy").apply(scene)), balls)
            note = f"{100 * floor['fraction']:.0f} % of cloud pixels below the 1/255 floor"
        rows.append({"scene": name, "config": config.label, "renderer": config.renderer,
                     "time_ms": 1e3 * sec, "rel_rmse": rmse, "psnr": psnr, "ssim": ssim,
                     "note": note})
        images[config.label] = image
        log(f"  {config.label:34s} {1e3 * sec:9.1f} ms  rel.RMSE {rmse:.4f}  PSNR {psnr:5.1f}  SSIM {ssim:.3f}")
    front = _report.pareto_front([r["time_ms"] for r in rows], [r["rel_rmse"] for r in rows])
    for r, f in zip(rows, front):
        r["pareto"] = bool(f)
    return scene, rows, images, reference


def knee(rows):
    """The most accurate configuration within 2x the fastest time (the rule of thumb for a default).

    Returns
    -------
    dict
        The chosen row.
    """
    fastest = min(r["time_ms"] for r in rows)
    near = [r for r in rows if r["time_ms"] <= 2.0 * fastest]
    return min(near, key=lambda r: r["rel_rmse"])


#: the configuration a scene gets when its [render] table says nothing
DEFAULT = Config("vtk").label


def goals(rows, default_label):
    """Lines stating how the default configuration meets its time and error goals on one scene."""
    by = {r["config"]: r for r in rows}
    d = by.get(default_label)
    if d is None:
        return []
    fastest = min(rows, key=lambda r: r["time_ms"])
    lines = [f"default `{default_label}`: {d['time_ms']:.1f} ms = {d['time_ms'] / fastest['time_ms']:.2f}x the fastest "
             f"(`{fastest['config']}`, {fastest['time_ms']:.1f} ms; goal <= 2x)"]
    if FAITHFUL in by:
        f = by[FAITHFUL]
        lines.append(f"relative RMSE {d['rel_rmse']:.4f} = {d['rel_rmse'] / f['rel_rmse']:.2f}x the paper-faithful "
                     f"`{FAITHFUL}` ({f['rel_rmse']:.4f}; goal <= 0.5x)")
    vol = by.get("pyvista add_volume")
    if vol is not None:
        lines.append(f"against add_volume ({vol['time_ms']:.1f} ms, rel. RMSE {vol['rel_rmse']:.4f}): time "
                     f"{d['time_ms'] / vol['time_ms']:.2f}x (goal <= 1), RMSE {d['rel_rmse'] / vol['rel_rmse']:.2f}x "
                     "(goal <= 0.25)")
    return lines


def scaling(args, log):
    """Frame time against cloud fraction and image size on the paper lattice; returns plot data."""
    base = bench_scene("paper", args.quick)
    frames = args.frames or 3
    configs = [Config("numpy"), Config("vtk"), Config("vtk", sun="slabs-8", levels=32)]
    fractions = (0.01, 0.1, 0.5)
    frac_ms = {c.label: [] for c in configs}
    log(f"\n## frame time against cloud fraction ({base.camera.width}x{base.camera.height}, paper lattice)")
    for f in fractions:
        balls = fraction_state(base, f)
        for c in configs:
            sec, _ = time_config(c, base, balls, frames)
            frac_ms[c.label].append(1e3 * sec)
        log(f"  {100 * f:4.0f} % cloud, {len(balls):6d} metaballs: "
            + ", ".join(f"{k} {v[-1]:.1f} ms" for k, v in frac_ms.items()))
    for k, v in frac_ms.items():
        log(f"  {k}: 1 % / 50 % = {v[0] / v[-1]:.3f} (goal <= 0.1)")
    sizes = ((100, 75), (200, 150), (400, 300)) if args.quick else ((100, 75), (200, 150), (400, 300), (800, 600))
    size_ms = {c.label: [] for c in configs}
    balls = scene_state(base)
    log(f"\n## frame time against image size (paper state, {len(balls)} metaballs)")
    for w, h in sizes:
        sc = base.replace(**{"camera.width": w, "camera.height": h})
        for c in configs:
            sec, _ = time_config(c, sc, balls, frames)
            size_ms[c.label].append(1e3 * sec)
        log(f"  {w}x{h}: " + ", ".join(f"{k} {v[-1]:.1f} ms" for k, v in size_ms.items()))
    return fractions, frac_ms, sizes, size_ms


def run(args):
    """Run the report; returns 0."""
    if args.frames is not None and args.frames < 1:
        raise CavisError(f"--frames must be >= 1, got {args.frames}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = args.scenes or ([s for s in SCENES if s != "large"] if args.quick else list(SCENES))
    lines = []

    def log(text):
        print(text, flush=True)
        lines.append(text)

    log(describe())
    log("timings: medians per frame (sun pass + view pass) after one warm-up frame; "
        "other processes may share the CPU" + (" (--quick)" if args.quick else ""))
    started = time.perf_counter()
    all_rows, summary = [], []
    for name in names:
        scene, rows, images, reference = run_scene(name, args, out, log)
        all_rows += rows
        summary.append((name, knee(rows)["config"], goals(rows, DEFAULT)))
        _report.plot_pareto(out / f"pareto_{name}.png", rows,
                            f"{name}: {scene.camera.width}x{scene.camera.height}, time against error")
        shown = [r["config"] for r in rows if r["pareto"]][:5]
        shown += [c for c in (FAITHFUL, "pyvista add_volume") if c not in shown]
        _report.plot_images(out / f"images_{name}.png", reference, {k: images[k] for k in shown},
                            scene.render.exposure, f"{name}: ground truth, Pareto configurations, paper-faithful, add_volume")
    if not args.no_scaling:
        data = scaling(args, log)
        _report.plot_scaling(out / "scaling.png", *data, "model only what a scene needs (paper lattice)")
    log("\n## results (Pareto configurations in bold)\n")
    log(_report.markdown_table(all_rows))
    log(f"\n## the default configuration (`{DEFAULT}`) and the goals\n")
    for name, best, goal_lines in summary:
        log(f"- {name}: " + "; ".join(goal_lines) + f"; most accurate within 2x the fastest: `{best}`")
    log(f"\ntotal {time.perf_counter() - started:.0f} s")
    _report.write_csv(out / "results.csv", all_rows)
    (out / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return 0
