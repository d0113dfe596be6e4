"""The scenes on which the fast multiple scattering is measured: the training set and a held-out evaluation set.

Issue 30. The fast multiple-scattering mode (``optics.scattering =
"multiple"``, :mod:`cavis.render.multiple`) has parameters fitted by grid
search to Mitsuba 3's every-order images of four scenes of ``cavis bench
render`` at small sizes: paper (100 x 75), back-lit (80 x 60), solid (80 x 60)
and low-sun (100 x 75). Those are the TRAINING set (:data:`TRAINING`), built
here exactly as the bench builds them (:func:`cavis.bench.render.bench_scene`
at its quick size, then the fit's image size; :func:`cavis.bench.render.scene_state`).

The EVALUATION set (:data:`EVALUATION`) took no part in choosing any
parameter: every scene differs from each training scene in its scene or its
state (another automaton seed or step, sun, phase function, shape, lattice).
Its kinds (:data:`KINDS`) are those issue 30 asks for: thin, paper-like, a
low sun, back-lit at g 0.85 - 0.9, the opaque solid cloud front-lit and
back-lit (kappa 1.5 per cell, D = 2 cells, HG g = 0.6, albedo 1), the dense
scene, a wide flat stratus-like layer and one small cumulus seen from below.

Every scene is a :class:`Case`: a cavis :class:`~cavis.scene.Scene` with the
reference settings (``optics.scattering = "multiple"``, ``render.renderer =
"mitsuba"``, ``render.max_order = None``: every order) and a :class:`State`
saying how its metaballs are made. :func:`read_reference` reads a cached
reference (``references/<name>.npz``, written by ``make_references.py``);
nothing here renders.

A script of the checkout, not part of the package: the other scripts and the
tests load it by path.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
from pathlib import Path

import numpy as np

from cavis import default_scene
from cavis.automaton.bitplane import unpack
from cavis.bench import _report
from cavis.bench.render import bench_scene, scene_state, state_key
from cavis.metaball import MetaballSet
from cavis.pipeline import simulate_cld
from cavis.render import setcache
from cavis.scene import scene_to_dict

HERE = Path(__file__).resolve().parent
#: where the cached references live, one ``<name>.npz`` per scene
REFERENCES = HERE / "references"
#: the two Mitsuba seeds: two independent estimates, their mean the reference, their difference its noise
SEEDS = (1, 2)
#: the noise of the mean a reference must reach (relative RMSE, ``rel_rmse(a, b) / 2``)
NOISE_GOAL = 0.03
#: the model's goal on every evaluation scene (relative RMSE, noise taken out); not this bench's to reach
ERROR_GOAL = 0.10

#: the settings every reference renders with (Russian roulette is off in cavis.render.mitsuba: rr_depth 2^30)
REFERENCE = {"render.renderer": "mitsuba", "optics.scattering": "multiple", "render.max_order": None}

#: the kinds of scene issue 30 asks the evaluation set to cover
KINDS = ("thin", "paper-like", "low-sun", "back-lit", "solid-front-lit", "solid-back-lit", "dense", "stratus",
         "cumulus-below")

#: the fit's image sizes of the training scenes (docs/guide/renderers.md, the multiple.py docstring)
FIT_SIZE = {"paper": (100, 75), "back-lit": (80, 60), "solid": (80, 60), "low-sun": (100, 75)}


@dataclasses.dataclass(frozen=True)
class State:
    """How a scene's metaballs are made.

    ``kind``:

    ``"automaton"``
        The scene's automaton run for ``steps`` steps (its seed is the scene's ``seeding.seed``).
    ``"bench-solid"``
        ``cavis.bench.render.scene_state(scene, solid=True)``: the bench's solid cloud.
    ``"ellipsoid"``
        The lattice cells inside the ellipsoid ``center``, ``axes`` (cells), each cloudy with
        probability ``fill`` (random generator ``seed``).
    ``"slab"``
        The cells of the layers ``k`` in ``layers`` (a range, cells) across the whole lattice, each
        cloudy with probability ``fill`` (``seed``).
    ``"ball"``
        The cells within ``axes[0]`` cells of ``center`` (a single small cloud), each cloudy with
        probability ``fill`` (``seed``).
    """

    kind: str
    steps: int | None = None
    center: tuple | None = None
    axes: tuple | None = None
    layers: tuple | None = None
    fill: float = 1.0
    seed: int = 0

    def describe(self):
        """One line for the tables."""
        if self.kind == "automaton":
            return f"automaton, {self.steps} steps"
        if self.kind == "bench-solid":
            return "the bench's solid cloud"
        if self.kind == "ellipsoid":
            return f"ellipsoid, semi-axes {'x'.join(f'{a:g}' for a in self.axes)} cells, {100 * self.fill:.0f} % filled"
        if self.kind == "slab":
            return f"layer k {self.layers[0]}-{self.layers[1] - 1}, {100 * self.fill:.0f} % filled"
        return f"ball of radius {self.axes[0]:g} cells, {100 * self.fill:.0f} % filled"


@dataclasses.dataclass(frozen=True)
class Case:
    """One scene of the bench: its name, set, kind, the cavis scene (reference settings) and its state."""

    name: str
    set: str  # "training" or "evaluation"
    kind: str
    scene: object
    state: State
    note: str = ""

    def metaballs(self):
        """The metaballs of the scene (:class:`cavis.metaball.MetaballSet`)."""
        return make_metaballs(self.scene, self.state)

    def scene_toml(self):
        """The scene as TOML text (what the reference stores)."""
        from cavis.scene import scene_to_toml

        return scene_to_toml(self.scene)

    def key(self):
        """Scene (but its ``render.spp``) and state as one JSON text: two cases with one key render one image."""
        scene = scene_to_dict(self.scene.replace(**{"render.spp": 1}))
        return json.dumps({"scene": scene, "state": dataclasses.asdict(self.state)}, sort_keys=True, default=str)


def _cells(shape, inside, fill, seed):
    return inside & (np.random.default_rng(seed).random(shape) < fill)


def make_metaballs(scene, state):
    """The metaballs of ``scene`` in ``state`` (see :class:`State`)."""
    lat = scene.lattice
    if state.kind == "bench-solid":
        return scene_state(scene, solid=True)
    if state.kind == "automaton":
        cld = unpack(simulate_cld(scene, state.steps)[-1], lat.shape[0])
    else:
        grid = np.indices(lat.shape).transpose(1, 2, 3, 0).astype(np.float64)
        if state.kind == "ellipsoid":
            inside = np.sum(((grid - np.asarray(state.center)) / np.asarray(state.axes)) ** 2, axis=-1) <= 1.0
        elif state.kind == "ball":
            inside = np.sum((grid - np.asarray(state.center)) ** 2, axis=-1) <= state.axes[0] ** 2
        elif state.kind == "slab":
            lo, hi = state.layers
            inside = (grid[..., 2] >= lo) & (grid[..., 2] < hi)
        else:
            raise ValueError(f"unknown state kind {state.kind!r}")
        cld = _cells(lat.shape, inside, state.fill, state.seed)
    return MetaballSet.from_lattice(cld, scene.metaball.radius, lat.spacing, lat.origin)


def _sized(scene, size):
    return scene.replace(**{"camera.width": size[0], "camera.height": size[1], **REFERENCE})


def training_cases():
    """The four fit scenes, built as ``cavis bench render --quick`` builds them, at the fit's sizes."""
    out = []
    for name, size in FIT_SIZE.items():
        sc = _sized(bench_scene(name, quick=True), size)
        state = State("bench-solid") if name.startswith("solid") else State("automaton",
                                                                             steps=sc.animation.warmup_steps)
        out.append(Case(name, "training", name, sc, state, "fit scene of cavis.render.multiple"))
    return out


#: the solid cloud's lattice and camera (as the bench's): 64 x 64 x 24, kappa 1.5 per cell, D = 2 cells
_SOLID_CENTER = (31.5, 31.5, 11.5)


def _solid(base, g, elevation, azimuth):
    cx, cy, cz = _SOLID_CENTER
    return base.replace(**{"lattice.shape": (64, 64, 24), "optics.kappa": 1.5, "metaball.radius": 2.0,
                           "optics.albedo": 1.0, "optics.phase": "henyey-greenstein", "optics.g": g,
                           "camera.position": (cx, cy - 56.0, cz - 4.0), "camera.focal_point": (cx, cy, cz),
                           "sun.elevation": elevation, "sun.azimuth": azimuth})


def evaluation_cases():
    """The held-out scenes (see the module docstring); none took part in the fit."""
    base = default_scene()
    size = (80, 60)
    c = []
    # thin: the paper's automaton with another seed, a third of the paper's kappa
    c.append(Case("thin", "evaluation", "thin", _sized(base.replace(**{
        "seeding.seed": 7, "optics.kappa": 0.13}), size), State("automaton", steps=20),
        "paper lattice, automaton seed 7, kappa 0.13 per cell (paper 0.4)"))
    # paper-like: the paper's seed 40 steps on, seen from the east, the sun behind the camera's left shoulder
    c.append(Case("paper-step40", "evaluation", "paper-like", _sized(base.replace(**{
        "camera.position": (102.0, 40.0, 3.0), "camera.focal_point": (40.0, 40.0, 16.0),
        "sun.elevation": 40.0, "sun.azimuth": -30.0}), size), State("automaton", steps=40),
        "paper scene, state after 40 steps, camera in the east, sun elevation 40, azimuth -30"))
    # a low sun from the other side (the fit's: elevation 5, azimuth -60)
    c.append(Case("low-sun-east", "evaluation", "low-sun", _sized(base.replace(**{
        "seeding.seed": 2001, "sun.elevation": 7.0, "sun.azimuth": 0.0}), size), State("automaton", steps=20),
        "automaton seed 2001, sun elevation 7, azimuth 0 (side-lit)"))
    # back-lit at g 0.85 (the fit's: g 0.9, the sun straight ahead at 15 degrees)
    c.append(Case("back-lit-g085", "evaluation", "back-lit", _sized(base.replace(**{
        "seeding.seed": 2002, "sun.elevation": 20.0, "sun.azimuth": 100.0, "optics.g": 0.85}), size),
        State("automaton", steps=30),
        "automaton seed 2002 after 30 steps, sun elevation 20 ahead (azimuth 100), HG g 0.85"))
    # the opaque solid cloud, another shape, g 0.6, front-lit and back-lit
    shape = State("ellipsoid", center=_SOLID_CENTER, axes=(20.0, 16.0, 9.0), fill=0.7, seed=5)
    c.append(Case("solid-front-g06", "evaluation", "solid-front-lit",
                  _sized(_solid(base, 0.6, 25.0, -75.0), size), shape,
                  "solid cloud 40x32x18 cells, kappa 1.5, D 2, g 0.6, sun behind the camera (elevation 25)"))
    c.append(Case("solid-back-g06", "evaluation", "solid-back-lit",
                  _sized(_solid(base, 0.6, 15.0, 90.0), size), shape,
                  "the same solid cloud, g 0.6, the sun ahead of the camera (elevation 15)"))
    # dense: kappa 20 per cell on another automaton seed
    c.append(Case("dense", "evaluation", "dense", _sized(base.replace(**{
        "seeding.seed": 2003, "optics.kappa": 20.0}), (40, 30)), State("automaton", steps=20),
        "automaton seed 2003, kappa 20 per cell"))
    # a wide flat layer: cells k 3-4 across the whole paper lattice
    c.append(Case("stratus", "evaluation", "stratus", _sized(base.replace(**{
        "sun.elevation": 40.0, "sun.azimuth": -30.0}), size), State("slab", layers=(3, 5), fill=0.6, seed=4),
        "80x80-cell layer 2 cells thick, 60 % of its cells cloudy, seen from below"))
    # one small cumulus overhead, the camera below looking up, the sun high above it
    c.append(Case("cumulus-below", "evaluation", "cumulus-below", _sized(base.replace(**{
        "lattice.shape": (24, 24, 14), "lattice.origin": (0.0, 0.0, 20.0),
        "camera.position": (11.5, 3.0, 0.0), "camera.focal_point": (11.5, 11.5, 27.0),
        "camera.up": (0.0, 1.0, 0.0), "camera.fov": 50.0,
        "sun.elevation": 60.0, "sun.azimuth": 30.0}), size),
        State("ball", center=(11.5, 11.5, 7.0), axes=(4.5,), fill=0.8, seed=6),
        "a ball of radius 4.5 cells, 80 % filled, 20 cells overhead, sun elevation 60"))
    return c


TRAINING = tuple(training_cases())
EVALUATION = tuple(evaluation_cases())
CASES = {case.name: case for case in TRAINING + EVALUATION}


@contextlib.contextmanager
def patched(values):
    """Set module attributes, ``{(module, name): value}``, for the block, then restore them.

    The per-set caches are emptied on entry and on exit: they hold fields
    computed with the attributes as they were (the fit's constants, the
    bounds' model with a source off).
    """
    saved = {key: getattr(*key) for key in values}
    try:
        for (module, name), value in values.items():
            setattr(module, name, value)
        setcache.clear()
        yield
    finally:
        for (module, name), value in saved.items():
            setattr(module, name, value)
        setcache.clear()


def reference_path(name, folder=REFERENCES):
    return Path(folder) / f"{name}.npz"


def noise_of_mean(a, b):
    """The reference's noise: the relative RMSE of the mean of two estimates, ``rel_rmse(a, b) / 2``."""
    return _report.rel_rmse(a, b) / 2


def read_reference(name, folder=REFERENCES):
    """The cached reference of scene ``name``: a dict, or None where none is stored.

    Keys: ``images`` (2, H, W, 3) float32 (one per seed), ``mean`` (their
    mean, float64), ``noise`` (recorded), ``spp`` (per seed), ``seeds``,
    ``seconds`` (wall time of both), ``cpu_seconds``, ``flagged`` (True where
    the noise goal was not reached), ``mitsuba``, ``variant``, ``commit``,
    ``scene_toml``, ``state``, ``key`` (:meth:`Case.key` when rendered).
    Never renders.
    """
    path = reference_path(name, folder)
    if not path.exists():
        return None
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in z.files}
    images = out["images"]
    ref = {"images": images, "mean": images.astype(np.float64).mean(axis=0)}
    for k in ("noise", "seconds", "cpu_seconds"):
        ref[k] = float(out[k])
    for k in ("spp", "chunk_spp"):
        ref[k] = int(out[k])
    ref["seeds"] = tuple(int(s) for s in out["seeds"])
    ref["flagged"] = bool(out["flagged"])
    for k in ("mitsuba", "variant", "commit", "scene_toml", "state", "key", "roulette"):
        ref[k] = str(out[k])
    return ref


def stored_key_matches(case, ref):
    """Whether the reference was rendered for this case's scene and state."""
    return ref is not None and ref["key"] == case.key()


__all__ = ["TRAINING", "EVALUATION", "CASES", "KINDS", "SEEDS", "NOISE_GOAL", "ERROR_GOAL", "Case", "State",
           "make_metaballs", "read_reference", "noise_of_mean", "reference_path", "state_key"]
