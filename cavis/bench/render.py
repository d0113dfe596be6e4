"""``cavis bench render``: speed against error of every renderer configuration.

For each scene (:func:`bench_scene`) the automaton runs the scene's warm-up
steps (the solid scenes: :func:`solid_cloud`); that one state is rendered
once by the ground-truth ray marcher (cached in ``DIR/cache/<hash>.npy``,
the hash covering the scene, the state and the march step) and then by every
configuration: the median time per frame of ``render`` over ``--frames``
frames after one warm-up frame, and the errors of :mod:`cavis.bench._report`
against the ground truth.

Scenes: ``paper``, ``large`` (:func:`cavis.bench.frame.big_scene`),
``low-sun`` (elevation 5 degrees), ``back-lit`` (the sun 15 degrees up
straight ahead of the camera, g = 0.9), ``dense`` (kappa 20 per cell),
``solid`` (a filled ellipsoid, 70 % of its cells cloudy, kappa 1.5 per cell,
D = 2 cells) and ``solid-back-lit``. ``--quick`` renders smaller images
(paper 200x150, the others 160x120, large 320x180) with fewer configurations and frames.

The ground truth marches with step ``GT_STEP`` (a fraction of D, finer for
small and thick scenes); ``--check-step`` also renders each scene's ground
truth with half the step at the quick size and reports their relative RMSE,
the evidence that the step has converged well below the errors measured.

Also measured: ``--sweeps kappa g``, the error of the default, the
billboards, the paper-faithful configuration, the marcher and
``add_volume`` against kappa (solid scene) and against g (back-lit scene),
with "auto"'s thresholds (:data:`~cavis.bench.render.SWEEPS`); and, unless ``--no-scaling``,
frame time against the fraction of lattice cells with cloud (1 %, 10 %,
50 %; compact random blobs on the paper lattice) and against image size.

Files in DIR: ``report.md``, ``results.csv``, ``results.json`` (with the
machine, each scene's size and reference noise, and the scaling:
:func:`cavis.bench._report.write_json`), ``pareto_<scene>.png``,
``images_<scene>.png`` (with error maps), ``sweep_<name>.png``, ``scaling.png``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import math
import time
from functools import partial
from importlib import metadata
from pathlib import Path

import numpy as np

from ..atomic import atomic_path, atomic_set
from ..automaton.bitplane import unpack
from ..cli.bench import count, output_files, output_folder
from ..errors import CavisError
from ..gl import require_gl
from ..limits import MAX_SPP
from ..metaball import MetaballSet
from ..pipeline import scene_hash, simulate_cld
from ..render import auto, make_renderer
from ..render.auto import MARCHERS, estimate
from ..render.billboard import NumpyBillboardRenderer, uint8_floor
from ..render.groundtruth import GroundTruthRenderer
from ..render.image import scene_exposure
from ..render.mitsuba import MitsubaRenderer
from ..scene import SCATTERING, Render, default_scene
from . import _report
from ._volume import VolumePeer
from .frame import big_scene
from .machine import describe

#: the benchmark's scenes, in the report's order
SCENES = ("paper", "large", "low-sun", "back-lit", "dense", "solid", "solid-back-lit")
#: the solid cloud's lattice
SOLID_LATTICE = (64, 64, 24)
#: the solid cloud's ellipsoid: center and semi-axes (cells)
SOLID_ELLIPSOID = ((31.5, 31.5, 11.5), (24.0, 18.0, 10.0))
#: fraction of the solid cloud's cells that are cloudy
SOLID_FILL = 0.7
RENDERERS = ("numpy", "vtk", "numpy-march", "vtk-march", "auto", "add_volume")
FULL_SIZE = {"paper": (400, 300), "large": (1280, 720)}
QUICK_SIZE = {"paper": (200, 150), "large": (320, 180)}
OTHER_FULL, OTHER_QUICK = (400, 300), (160, 120)
#: ground-truth march step as a fraction of D per scene (else DEFAULT_STEP; see --check-step)
GT_STEP = {"large": 0.5, "dense": 0.0625, "solid": 0.125, "solid-back-lit": 0.125}
DEFAULT_STEP = 0.25
FAITHFUL = "vtk paper-after/32/64/uint8"
"""The paper-faithful configuration: paper sun pass read after, 32 levels, 8-bit buffer."""


def bench_scene(name, quick=False):
    """The scene ``name`` of :data:`~cavis.bench.render.SCENES`, at the full or the quick image size."""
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
    elif name in ("solid", "solid-back-lit"):
        (cx, cy, cz), _ = SOLID_ELLIPSOID
        sc = base.replace(**{"lattice.shape": SOLID_LATTICE, "optics.kappa": 1.5, "metaball.radius": 2.0,
                             "camera.position": (cx, cy - 56.0, cz - 4.0), "camera.focal_point": (cx, cy, cz)})
        if name == "solid-back-lit":
            sc = sc.replace(**{"sun.elevation": 15.0, "sun.azimuth": 90.0, "optics.g": 0.9})
    else:
        raise CavisError(f"bench render: unknown scene {name!r} (known: {', '.join(SCENES)})")
    w, h = (QUICK_SIZE if quick else FULL_SIZE).get(name, OTHER_QUICK if quick else OTHER_FULL)
    return sc.replace(**{"camera.width": w, "camera.height": h})


@dataclasses.dataclass(frozen=True)
class Config:
    """One renderer configuration.

    Billboards: sun pass, levels, texture size, framebuffer; marchers: the
    step (fraction of D) and the light volume's samples per cell; ``"auto"``
    and ``add_volume`` take none.
    """

    renderer: str
    sun: str = "exact"  # "paper-after", "paper-before", "slabs-K", "exact" or "exact-self" (self_shadow on)
    levels: int | None = None
    texture: int = 64
    framebuffer: str = "float32"
    step: float = Render.march_step
    samples: int = Render.volume_samples
    single: bool = False  # single scattering in a report of multiple scattering (--scattering multiple)

    @property
    def label(self):
        """Short name, e.g. ``vtk paper-after/32/64/uint8`` (``-`` for no quantization), ``vtk-march 0.25/2``."""
        if self.single:
            return dataclasses.replace(self, single=False).label + " (single)"
        if self.renderer == "add_volume":
            return "pyvista add_volume"
        if self.renderer == "auto":
            return "auto"
        if self.renderer in MARCHERS:
            return f"{self.renderer} {self.step:g}/{self.samples}"
        lev = "-" if self.levels is None else str(self.levels)
        return f"{self.renderer} {self.sun}/{lev}/{self.texture}/{self.framebuffer}"

    def apply(self, scene):
        """``scene`` with this configuration's render options."""
        kind, _, arg = self.sun.partition("-")
        values = {"render.renderer": self.renderer, "render.sun_pass": kind, "render.levels": self.levels,
                  "render.texture_size": self.texture, "render.framebuffer": self.framebuffer,
                  "render.march_step": self.step, "render.volume_samples": self.samples}
        if kind == "paper":
            values["render.sun_read"] = arg
        elif kind == "slabs":
            values["render.slabs"] = int(arg)
        elif kind == "exact":
            values["render.self_shadow"] = arg == "self"
        if self.single:
            values["optics.scattering"] = "single"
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
        out.append(Config("numpy-march"))
    marches = ((0.5, 4), (0.25, 4), (0.25, 8)) if quick else ((0.5, 2), (0.5, 4), (0.25, 4), (0.25, 8), (0.125, 8))
    out += [Config("vtk-march", step=a, samples=b) for a, b in marches]
    out += [Config("auto"), Config("add_volume")]
    return out


def scene_state(scene, solid=False):
    """The metaballs of ``scene``: the state after its warm-up steps, or (``solid``) the solid cloud."""
    lat = scene.lattice
    if solid:
        cld = solid_cloud(lat.shape, seed=scene.seeding.seed)
    else:
        cld = unpack(simulate_cld(scene, scene.animation.warmup_steps)[-1], lat.shape[0])
    return MetaballSet.from_lattice(cld, scene.metaball.radius, lat.spacing, lat.origin)


def solid_cloud(shape, seed=0):
    """The solid cloud: the cells of :data:`~cavis.bench.render.SOLID_ELLIPSOID`, each cloudy with probability :data:`~cavis.bench.render.SOLID_FILL`."""
    center, axes = (np.asarray(v) for v in SOLID_ELLIPSOID)
    grid = np.indices(shape).transpose(1, 2, 3, 0)
    inside = np.sum(((grid - center) / axes) ** 2, axis=-1) <= 1.0
    return inside & (np.random.default_rng(seed).random(shape) < SOLID_FILL)


def state_key(metaballs):
    """A digest of a metaball set's centers and center densities (a cache key of its images)."""
    return hashlib.sha256(np.ascontiguousarray(metaballs.centers).tobytes()
                          + np.ascontiguousarray(metaballs.q).tobytes()).hexdigest()


def cached_image(cache_dir, key, render):
    """The image cached in ``cache_dir`` under ``key``, or ``render()`` written there atomically.

    Returns
    -------
    image : numpy.ndarray
    seconds : float or None
        Render time, None when read from the cache.
    """
    path = Path(cache_dir) / f"{hashlib.sha256(key.encode()).hexdigest()[:20]}.npy"
    if path.exists():
        return np.load(path), None
    t0 = time.perf_counter()
    image = render()
    seconds = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.save(fh, image)
    return image, seconds


def ground_truth(scene, metaballs, step_fraction, cache_dir):
    """The ground-truth image of the state, from ``cache_dir`` when rendered before: as :func:`cached_image`."""
    # the render options do not change the ground truth: leave them out of the key
    neutral = dataclasses.replace(scene, render=Render())
    key = f"{scene_hash(neutral)}-{step_fraction!r}-{state_key(metaballs)}"
    return cached_image(cache_dir, key,
                        lambda: GroundTruthRenderer(scene, step=step_fraction * metaballs.radius).render(metaballs))


#: the Mitsuba reference's cache version: raise it when cavis.render.mitsuba's mapping changes
REFERENCE_VERSION = 1


def mitsuba_reference(scene, metaballs, cache_dir, seeds=(1, 2)):
    """Mitsuba's every-order images of the state (``scene``'s ``render.spp``), from ``cache_dir`` when rendered before.

    Returns
    -------
    images : list of numpy.ndarray
        One per seed: independent estimates (their mean is the reference,
        their difference its noise).
    seconds : float or None
        Render time of all of them, None when all came from the cache.
    """
    neutral = dataclasses.replace(scene, render=Render(max_order=scene.render.max_order, spp=scene.render.spp))
    base = f"mitsuba-{REFERENCE_VERSION}-{metadata.version('mitsuba')}-{scene_hash(neutral)}-{state_key(metaballs)}"
    images, seconds = [], None
    for seed in seeds:
        image, sec = cached_image(cache_dir, f"{base}-{seed}",
                                  lambda seed=seed: MitsubaRenderer(scene, seed=seed).render(metaballs))
        images.append(image)
        if sec is not None:
            seconds = (seconds or 0.0) + sec
    return images, seconds


def make(config, scene):
    """The renderer of ``config`` for ``scene`` and its frame function ``metaballs -> image``."""
    if config.renderer == "add_volume":
        peer = VolumePeer(scene)
        return peer, peer.render
    if config.renderer.startswith("vtk") or config.renderer == "auto":
        require_gl()
    renderer = make_renderer(config.apply(scene))
    return renderer, renderer.render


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
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the report and the cache")
    parser.add_argument("--scenes", nargs="*", choices=SCENES, default=None,
                        help="scenes to run (default: all; --quick: all but large; none with no names)")
    parser.add_argument("--quick", action="store_true", help="small images, fewer configurations and frames")
    parser.add_argument("--frames", metavar="N", default=None,
                        help="timed frames per configuration, >= 1 (default 5, quick 3)")
    parser.add_argument("--check-step", action="store_true",
                        help="also compare each ground truth with one of half the step (quick size)")
    parser.add_argument("--sweeps", nargs="*", choices=tuple(SWEEPS), default=[],
                        help="also measure the error against kappa (solid scene) and g (back-lit), quick size")
    parser.add_argument("--no-scaling", action="store_true",
                        help="skip frame time against cloud fraction and image size")
    parser.add_argument("--scattering", choices=SCATTERING, default="single",
                        help="multiple: every configuration with optics.scattering = multiple, against Mitsuba 3's "
                             "every-order images (needs cavis[mitsuba]; use with --quick, minutes per scene)")
    parser.add_argument("--reference-spp", default=128, metavar="N",
                        help=f"paths per pixel of each of the two Mitsuba references, in [1, {MAX_SPP}] "
                             "(--scattering multiple)")
    parser.add_argument("--renderers", nargs="+", choices=RENDERERS, default=list(RENDERERS),
                        help="renderers to measure (default: all; the NumPy renderer takes minutes "
                             "a frame on the large scene)")


def run_scene(name, args, out, log):
    """All configurations of one scene; returns the scene, its rows, the images, the reference and its noise.

    The noise is the Mitsuba reference's relative RMSE (of the mean of its two
    renders); 0 for the ground truth.
    """
    scene = bench_scene(name, args.quick)
    multiple = args.scattering == "multiple"
    if multiple:
        scene = scene.replace(**{"optics.scattering": "multiple", "render.max_order": None,
                                 "render.spp": args.reference_spp})
    t0 = time.perf_counter()
    balls = scene_state(scene, name.startswith("solid"))
    log(f"\n## {name}: lattice {'x'.join(map(str, scene.lattice.shape))}, "
        f"{scene.camera.width}x{scene.camera.height}, {len(balls)} metaballs "
        + ("(the solid cloud" if name.startswith("solid") else f"(state after {scene.animation.warmup_steps} steps")
        + f", {time.perf_counter() - t0:.1f} s)")
    frac = GT_STEP.get(name, DEFAULT_STEP)
    if multiple:
        estimates, gt_sec = mitsuba_reference(scene, balls, out / "cache")
        reference = np.mean(estimates, axis=0)
        noise = _report.rel_rmse(estimates[0], estimates[1]) / 2  # of their mean
        log(f"reference: Mitsuba 3, every order, mean of 2 x {scene.render.spp} spp, "
            + ("from the cache" if gt_sec is None else f"{gt_sec:.1f} s")
            + f"; its noise (relative RMSE of the mean) {noise:.4f}")
    else:
        noise = 0.0
        reference, gt_sec = ground_truth(scene, balls, frac, out / "cache")
        log(f"ground truth: step D*{frac:g}, " + ("from the cache" if gt_sec is None else f"{gt_sec:.1f} s"))
    if args.check_step and not multiple:
        small = bench_scene(name, quick=True)
        coarse, _ = ground_truth(small, balls, frac, out / "cache")
        fine, _ = ground_truth(small, balls, frac / 2, out / "cache")
        log(f"step check at {small.camera.width}x{small.camera.height}: rel. RMSE(step D*{frac:g} vs "
            f"D*{frac / 2:g}) = {_report.rel_rmse(coarse, fine):.2e}")
    frames = args.frames or (3 if args.quick or name == "large" else 5)
    rows, images = [], {}
    configs = [c for c in configurations(args.quick or name == "large") if c.renderer in args.renderers]
    if multiple:  # add_volume has no multiple scattering; the default with single scattering is the baseline
        configs = [c for c in configs if c.renderer != "add_volume"] + [Config("auto", single=True)]
    for config in configs:
        sec, image = time_config(config, scene, balls, frames)
        rmse, psnr, ssim = _report.image_errors(image, reference, scene_exposure(scene, reference))
        finite = bool(np.all(np.isfinite(image)))
        note = "" if finite else "non-finite pixels"
        if config.framebuffer == "uint8":
            floor = uint8_floor(NumpyBillboardRenderer(Config("numpy").apply(scene)), balls)
            note = f"{100 * floor['fraction']:.0f} % of cloud pixels below the 1/255 floor"
        if config.renderer == "auto":
            est = estimate(scene, balls)
            note = f"drew with {est.renderer}: thickness {est.thickness:.2f}, phase peak {est.phase_peak:.1f}"
        rows.append({"scene": name, "config": config.label, "renderer": config.renderer,
                     "time_ms": 1e3 * sec, "rel_rmse": rmse, "psnr": psnr, "ssim": ssim,
                     "note": note})
        images[config.label] = image
        log(f"  {config.label:34s} {1e3 * sec:9.1f} ms  rel.RMSE {rmse:.4f}  PSNR {psnr:5.1f}  SSIM {ssim:.3f}")
    front = _report.pareto_front([r["time_ms"] for r in rows], [r["rel_rmse"] for r in rows])
    for r, f in zip(rows, front):
        r["pareto"] = bool(f)
    return scene, rows, images, reference, noise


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
DEFAULT = Config("auto").label
#: the default before "auto" (the billboards with the exact sun pass): the time reference of thin scenes
BILLBOARDS = Config("vtk").label
def without_noise(error, noise):
    """``sqrt(e^2 - noise^2)``: a relative RMSE against a noisy reference with the reference's own noise taken out.

    The reference's noise and the renderer's error are independent, so their
    squares add; 0 where the error is within the noise.
    """
    return math.sqrt(max(error * error - noise * noise, 0.0))


def summary_multiple(rows, noise=0.0):
    """Lines giving the default's time and error on one scene with multiple scattering, against single scattering.

    ``noise``: the reference's relative RMSE (of the mean of its two
    renders); the errors are also given without it (:func:`without_noise`).
    """
    by = {r["config"]: r for r in rows}
    d, s = by.get(DEFAULT), by.get(Config("auto", single=True).label)
    if d is None or s is None:
        return []
    ratio = d["time_ms"] / s["time_ms"]
    error, single = without_noise(d["rel_rmse"], noise), without_noise(s["rel_rmse"], noise)
    return [f"default `{DEFAULT}` with multiple scattering ({d['note']}): {d['time_ms']:.1f} ms, relative RMSE "
            f"{d['rel_rmse']:.4f}, {error:.4f} without the reference's noise {noise:.4f}",
            f"single scattering: relative RMSE {s['rel_rmse']:.4f}, {single:.4f} without the noise",
            f"time {ratio:.2f}x single scattering's {s['time_ms']:.1f} ms"]


def summary(rows):
    """Lines giving the default configuration's time and error on one scene, against the billboards and add_volume."""
    by = {r["config"]: r for r in rows}
    d = by.get(DEFAULT)
    if d is None:
        return []
    lines = [f"default `{DEFAULT}` ({d['note']}): {d['time_ms']:.1f} ms, relative RMSE {d['rel_rmse']:.4f}"]
    b = by.get(BILLBOARDS)
    if b is not None:
        ratio = d["time_ms"] / b["time_ms"]
        lines.append(f"time {ratio:.2f}x the billboards' `{BILLBOARDS}` ({b['time_ms']:.1f} ms, relative RMSE "
                     f"{b['rel_rmse']:.4f})")
    vol = by.get("pyvista add_volume")
    if vol is not None:
        lines.append(f"add_volume: {vol['time_ms']:.1f} ms, relative RMSE {vol['rel_rmse']:.4f}")
    return lines


@dataclasses.dataclass(frozen=True)
class Sweep:
    """One parameter of a scene varied, every :data:`SWEEP_CONFIGS` measured at each value (quick size)."""

    scene: str
    key: str
    values: tuple


#: parameter sweeps: name -> the scene key and the values it takes
SWEEPS = {
    "kappa": Sweep("solid", "optics.kappa", (0.01, 0.03, 0.1, 0.3, 0.6, 1.0, 1.5, 3.0, 10.0, 20.0)),  # the thickness
    "g": Sweep("back-lit", "optics.g", (0.0, 0.3, 0.5, 0.7, 0.8, 0.85, 0.9, 0.95)),  # the phase peak
}
#: configurations of the sweeps
SWEEP_CONFIGS = (Config("vtk"), Config("vtk", sun="paper-after", levels=32, framebuffer="uint8"),
                 Config("vtk-march"), Config("auto"), Config("add_volume"))


def sweep_step(scene_name, kappa):
    """Ground-truth step (fraction of D) of a sweep: the scene's, finer where a step would be optically thick."""
    frac = GT_STEP.get(scene_name, DEFAULT_STEP)
    return min(frac, frac * 1.5 / kappa)


def run_sweep(name, args, out, log):
    """Error of every sweep configuration at each value of :data:`~cavis.bench.render.SWEEPS` ``[name]``; returns the rows."""
    sw = SWEEPS[name]
    base = bench_scene(sw.scene, quick=True)
    balls = scene_state(base, sw.scene.startswith("solid"))
    log(f"\n## {name} sweep: {sw.scene}, {sw.key} varied, {base.camera.width}x{base.camera.height}, "
        f"{len(balls)} metaballs")
    configs = [c for c in SWEEP_CONFIGS if c.renderer in args.renderers]
    rows = []
    for value in sw.values:
        sc = base.replace(**{sw.key: value})
        reference, _ = ground_truth(sc, balls, sweep_step(sw.scene, sc.optics.kappa), out / "cache")
        est = estimate(sc, balls)
        row = {"value": value, "thickness": est.thickness, "phase_peak": est.phase_peak, "auto": est.renderer}
        for c in configs:
            _, image = time_config(c, sc, balls, 1)
            row[c.label] = _report.rel_rmse(image, reference)
        rows.append(row)
        log(f"  {sw.key} {value:6g} (thickness {est.thickness:6.3f}, phase peak {est.phase_peak:7.1f}, auto: "
            f"{est.renderer}): " + ", ".join(f"{c.label} {row[c.label]:.4f}" for c in configs))
    return configs, rows


def plot_sweep(name, configs, rows, out):
    """The plot of one sweep: error against kappa (kappa sweep) or against the phase peak (g sweep)."""
    sw = SWEEPS[name]
    errors = {c.label: [r[c.label] for r in rows] for c in configs}
    if name == "kappa":
        x = [r["value"] for r in rows]
        # the thickness grows linearly with kappa: the threshold in kappa
        threshold = auto.THICKNESS * x[-1] / rows[-1]["thickness"]
        xlabel, labels = f"kappa (per unit length); auto marches above thickness {auto.THICKNESS:g}", None
    else:
        x = [r["phase_peak"] for r in rows]
        threshold, xlabel = auto.PHASE_PEAK, "phase peak over the image (4 pi p, relative to isotropic)"
        labels = [f"g {r['value']:g}" for r in rows]
    _report.plot_sweep(out / f"sweep_{name}.png", x, errors, xlabel, threshold,
                       f"{sw.scene}: error against {sw.key} (single-scattering ground truth)", labels)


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
        log(f"  {k}: 1 % / 50 % = {v[0] / v[-1]:.3f}")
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


def report_files(names, sweeps, scaling):
    """Names of the files the report writes in its folder, for ``names`` (scenes), ``sweeps`` and ``scaling`` (bool)."""
    files = ["report.md", "results.csv", "results.json"]
    files += [f"{kind}_{name}.png" for name in names for kind in ("pareto", "images")]
    files += [f"sweep_{name}.png" for name in sweeps]
    return files + (["scaling.png"] if scaling else [])


def run(args):
    """Run the report; returns 0.

    Every option is checked, and the folder and the files it will write,
    before any work; the checked numbers replace their texts in ``args``,
    which the scenes, sweeps and scaling read.
    """
    args.frames = None if args.frames is None else count(args.frames, "--frames")
    args.reference_spp = count(args.reference_spp, "--reference-spp", 1, MAX_SPP)
    names = args.scenes if args.scenes is not None else (
        [s for s in SCENES if s != "large"] if args.quick else list(SCENES))
    out = output_folder(args.out, "--out")
    output_files(out, report_files(names, args.sweeps, not args.no_scaling), "--out")
    output_folder(out / "cache", "--out cache")
    if args.scattering == "multiple" and importlib.util.find_spec("mitsuba") is None:
        raise CavisError("--scattering multiple needs Mitsuba 3 for its reference: pip install 'cavis[mitsuba]'")
    out.mkdir(parents=True, exist_ok=True)
    lines = []

    def log(text):
        print(text, flush=True)
        lines.append(text)

    log(describe())
    log("timings: medians per frame (billboards: sun pass + view pass; marchers: light volume + march) after "
        "one warm-up frame; "
        "other processes may share the CPU" + (" (--quick)" if args.quick else ""))
    started = time.perf_counter()
    all_rows, summaries, scenes, scaled = [], [], {}, None
    figures = []  # drawn at the end, with the tables, as one set of files
    for name in names:
        scene, rows, images, reference, noise = run_scene(name, args, out, log)
        all_rows += rows
        multiple = args.scattering == "multiple"
        best = knee(rows)["config"]
        summaries.append((name, best, summary_multiple(rows, noise) if multiple else summary(rows)))
        scenes[name] = {"width": scene.camera.width, "height": scene.camera.height, "noise": noise, "knee": best}
        figures.append(partial(_report.plot_pareto, out / f"pareto_{name}.png", rows,
                               f"{name}: {scene.camera.width}x{scene.camera.height}, time against error"))
        shown = [c for c in (DEFAULT, BILLBOARDS) if c in images]
        shown += [r["config"] for r in rows if r["pareto"] and r["config"] not in shown][:4]
        shown += [c for c in (FAITHFUL, "pyvista add_volume") if c in images and c not in shown]
        if multiple:
            shown = [Config("auto", single=True).label] + [c for c in shown if c != "pyvista add_volume"][:4]
        figures.append(partial(
            _report.plot_images, out / f"images_{name}.png", reference, {k: images[k] for k in shown},
            scene_exposure(scene, reference),
            f"{name}: " + ("Mitsuba (every order), single scattering, the default (auto), the "
                           "billboards, Pareto configurations" if multiple else
                           "ground truth, the default (auto), the billboards, Pareto "
                           "configurations, paper-faithful, add_volume"),
            "Mitsuba, every order" if multiple else "ground truth"))
    for name in args.sweeps:
        configs, rows = run_sweep(name, args, out, log)
        figures.append(partial(plot_sweep, name, configs, rows, out))
    if not args.no_scaling:
        data = scaling(args, log)
        fractions, frac_ms, sizes, size_ms = data
        scaled = {"fractions": list(fractions), "fraction_ms": frac_ms, "sizes": [list(s) for s in sizes],
                  "size_ms": size_ms}
        figures.append(partial(_report.plot_scaling, out / "scaling.png", *data,
                               "model only what a scene needs (paper lattice)"))
    log("\n## results (Pareto configurations in bold)\n")
    log(_report.markdown_table(all_rows))
    log(f"\n## the default configuration (`{DEFAULT}`)\n")
    for name, best, lines_ in summaries:
        log(f"- {name}: " + "; ".join(lines_ + [f"most accurate within 2x the fastest: `{best}`"]))
    log(f"\ntotal {time.perf_counter() - started:.0f} s")
    with atomic_set():  # the report's files go in place together: a stopped or failed run leaves the last whole
        for draw in figures:
            draw()
        _report.write_csv(out / "results.csv", all_rows)
        _report.write_json(out / "results.json", {
            "machine": describe(), "quick": bool(args.quick), "scattering": args.scattering, "default": DEFAULT,
            "billboards": BILLBOARDS, "scenes": scenes, "rows": all_rows, "scaling": scaled})
        with atomic_path(out / "report.md") as tmp:
            tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return 0
