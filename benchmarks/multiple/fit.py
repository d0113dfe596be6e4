"""Fit the fast multiple scattering's constants to the training set's cached Mitsuba references (issues 29 and 30).

Usage (from the checkout's root; 10 to 20 minutes on 2 cores, no Mitsuba render)::

    nice -n 10 python benchmarks/multiple/fit.py [--params NAME ...] [--scenes NAME ...] [--sweeps N]
                                                 [--quick] [--no-bound] [--out DIR]

The fitted constants (:data:`PARAMETERS`) are those of
:mod:`cavis.render.multiple` (``OCTAVES`` a, b, n; ``SKY_OCTAVES`` a, b, n;
``SIZE_RADIUS``, ``BLEND``, ``ISOTROPY``, ``PHASE_POWER``) and of
:mod:`cavis.render.diffusion` (``BOUNDARY``, ``LEAK``, ``CELL_DEPTH``, ``EDGE``). The
fit reads the cached references of the TRAINING set alone
(``scenes.TRAINING``: paper, back-lit, solid, low-sun at the fit's sizes;
:func:`training_references` refuses any other scene), never the evaluation
set's, and renders nothing with Mitsuba.

**Renderer.** Each training scene is drawn by ``auto`` (the default
renderer) with ``optics.scattering = "multiple"``: the billboards for paper
and low-sun, the OpenGL march for back-lit and solid (``evaluate.py``'s
"auto draws with"). The errors documented beside the constants
(docs/guide/renderers.md: paper 0.145, low sun 0.078 and so on) are the
default renderer's, so the original fit most plausibly used it; the model is
the same in every renderer, the billboards draw it slightly differently.

**Objective** (:func:`objective`): per scene the noise-corrected relative
RMSE of the linear image against the reference's mean,
``sqrt(max(raw^2 - noise^2, 0))`` with ``raw = rel_rmse(image, reference)``
and the reference's recorded noise (``evaluate.corrected``,
``cavis.bench._report.rel_rmse``); the objective is the LARGEST over the
training scenes (the docstrings' "minimizing the largest relative RMSE"),
the mean over them breaking ties: maxima that round to the same multiple
of :data:`TIE` count as equal (:func:`rank`). With a finer tie (1e-4) the
search trades the mean for the last ten-thousandths of the largest error:
on this training set it moved three more constants, each lowering the
largest error by at most 0.0002 and one raising the mean by 0.006 (low-sun
from 0.079 to 0.114), differences far below what references of noise 0.03
to 0.10 resolve. Every render starts from empty per-set
caches (``cavis.render.setcache.clear()``): they hold the diffusion's
fluence and the diffuse fields, which the constants change.

**Search** (:func:`search`): coordinate descent from the constants in cavis
(the start point) over a fixed grid per parameter (:data:`PARAMETERS`; each
holds the current value). A sweep takes the parameters in order; for each it
evaluates every grid value with the others held, and moves to the value of
the lowest :func:`rank` (the current one on a tie). It stops after a sweep
without a move or after ``--sweeps`` sweeps (default :data:`SWEEPS`). No
randomness: the same references give the same trail. Every evaluated point
is kept, so none is rendered twice. One evaluation (4 renders) costs about
1.8 s on the quiet 2-core test machine (2.4 to 2.6 s beside other work); a
sweep over every grid renders 93 points (3 minutes); on the model with the
sky's bound the full run converged after 2 sweeps, 152 points, in 4 minutes
(fit_results.md; the same trail from two clones). The
grids are coarse where the objective is steep (the octaves, the phase
power) and finer about the values in cavis.

**Constraint** (:func:`half_space`, unless ``--no-bound``): a move is taken
only if the point keeps the check of tests/render/test_multiple.py: a
conservative, isotropic half-space lit and seen from the zenith sends back
no more than ``E H(1)^2 / (8 pi)`` (Chandrasekhar), no less than single
scattering, and (the NumPy march, kappa >= 1) at least :data:`DEEP_SHARE` of
that bound; otherwise the next value in rank is tried.

``--quick`` searches the start value and its two neighbors in each grid, one
sweep (a smoke test), and writes only where ``--out`` says. ``--params``
fits a subset (the others stay at cavis's values), ``--scenes`` a subset of
the training scenes.

Writes ``fit_results.md`` and ``fit_results.json`` (machine and versions,
the objective per scene at the start and at the optimum, the optimum's
constants, every evaluation and every move), and prints the optimum's
constants as Python to paste into cavis. It never writes a cavis source
file.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import evaluate  # noqa: E402
import scenes  # noqa: E402

from cavis import default_scene  # noqa: E402
from cavis.bench import _report  # noqa: E402
from cavis.bench.machine import describe  # noqa: E402
from cavis.metaball import MetaballSet  # noqa: E402
from cavis.render import diffusion, make_renderer, multiple, setcache  # noqa: E402
from cavis.render.auto import estimate  # noqa: E402

#: the renderer the fit draws with (see the module docstring)
RENDERER = "auto"
#: maxima of the corrected error that round to the same multiple of this count as equal; the mean then decides
TIE = 1e-3
#: the most sweeps of a full run
SWEEPS = 8
#: the training scenes' names, the only references the fit may read
TRAINING_NAMES = tuple(case.name for case in scenes.TRAINING)


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One fitted constant: where it lives and the grid it is searched over.

    Attributes
    ----------
    name : str
        As the report writes it: the module constant, ``.a`` (and so on) for a field of an
        :class:`~cavis.render.multiple.Octaves`.
    module : module
        :mod:`cavis.render.multiple` or :mod:`cavis.render.diffusion`.
    attribute : str
        The module constant.
    field : str or None
        The field of the :class:`~cavis.render.multiple.Octaves`, None for a plain number.
    grid : tuple
        The values searched (the current value among them).
    """

    name: str
    module: object
    attribute: str
    field: str | None
    grid: tuple

    def value(self):
        """The value in cavis now."""
        held = getattr(self.module, self.attribute)
        return getattr(held, self.field) if self.field else held


def _octaves(attribute, a, b, n):
    return [Parameter(f"{attribute}.{f}", multiple, attribute, f, g) for f, g in (("a", a), ("b", b), ("n", n))]


#: the fitted constants and their grids, in the order a sweep takes them
PARAMETERS = tuple(
    _octaves("OCTAVES", (0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.9), (0.7, 0.75, 0.8, 0.825, 0.85, 0.875, 0.9, 0.95),
             (2, 4, 6, 7, 8, 9, 10, 12, 16))
    + _octaves("SKY_OCTAVES", (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9),
               (0.6, 0.65, 0.7, 0.725, 0.75, 0.775, 0.8, 0.85, 0.9), (2, 4, 6, 8, 10, 12, 16))
    + [Parameter("SIZE_RADIUS", multiple, "SIZE_RADIUS", None, (0.5, 0.625, 0.75, 0.875, 1.0, 1.25, 1.5, 2.0)),
       Parameter("BLEND", multiple, "BLEND", None, (2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 16.0, 24.0, 32.0)),
       Parameter("ISOTROPY", multiple, "ISOTROPY", None, (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)),
       Parameter("PHASE_POWER", multiple, "PHASE_POWER", None, (1.0, 1.5, 2.0, 2.5, 2.75, 3.0, 3.25, 3.5, 4.0, 5.0)),
       Parameter("BOUNDARY", diffusion, "BOUNDARY", None, (0.3, 0.5, 0.7, 0.9, 1.0, 1.2, 1.4, 1.7, 2.0, 2.8)),
       Parameter("LEAK", diffusion, "LEAK", None, (0.3, 0.5, 0.6, 0.65, 0.7, 0.75, 0.8, 1.0, 1.4)),
       Parameter("CELL_DEPTH", diffusion, "CELL_DEPTH", None, (0.8, 1.0, 1.15, 1.3, 1.5, 2.0)),
       Parameter("EDGE", diffusion, "EDGE", None, (0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0, 1.5))])
BY_NAME = {p.name: p for p in PARAMETERS}


def current():
    """The constants in cavis now, ``{name: value}`` over :data:`PARAMETERS`."""
    return {p.name: p.value() for p in PARAMETERS}


@contextlib.contextmanager
def injected(values):
    """Set the module constants to ``values`` (``{name: value}``, any subset) for the block, then restore them.

    The per-set caches are emptied on entry and on exit: they hold fields computed with the old constants.
    """
    new = {}
    for name, value in values.items():
        p = BY_NAME[name]
        key = (p.module, p.attribute)
        held = new.get(key, getattr(*key))
        new[key] = dataclasses.replace(held, **{p.field: value}) if p.field else value
    with scenes.patched(new):
        yield


def training_references(names, folder=scenes.REFERENCES):
    """The cached references of the training scenes ``names``, ``{name: reference}`` (``scenes.read_reference``).

    Raises ValueError for a scene outside the training set (the evaluation set must take no part
    in the fit), a missing reference or one rendered for another scene or state.
    """
    out = {}
    for name in names:
        if name not in TRAINING_NAMES:
            raise ValueError(f"{name!r} is not a training scene: the fit reads only {', '.join(TRAINING_NAMES)}")
        ref = scenes.read_reference(name, folder)
        if ref is None:
            raise ValueError(f"no stored reference for {name!r} (run make_references.py)")
        if not scenes.stored_key_matches(scenes.CASES[name], ref):
            raise ValueError(f"the stored reference of {name!r} is stale: its scene or state changed")
        out[name] = ref
    return out


@dataclasses.dataclass(frozen=True)
class Training:
    """A training scene ready to draw: its case, metaballs and reference."""

    case: scenes.Case
    balls: MetaballSet
    reference: dict


def load(names, folder=scenes.REFERENCES):
    """The training scenes ``names`` (:class:`Training`), their references read by :func:`training_references`."""
    refs = training_references(names, folder)
    return [Training(scenes.CASES[name], scenes.CASES[name].metaballs(), refs[name]) for name in names]


def render(case, balls):
    """The fast multiple scattering's image of ``case`` (:data:`RENDERER`) from empty per-set caches, float64."""
    if RENDERER == "auto" or RENDERER.startswith("vtk"):
        from cavis.gl import require_gl

        require_gl()
    setcache.clear()
    with make_renderer(case.scene.replace(**{"render.renderer": RENDERER, "optics.scattering": "multiple"})) as r:
        return np.asarray(r.render(balls), dtype=np.float64)


def scene_error(image, reference):
    """``{"raw", "corrected"}``: the relative RMSE of ``image`` against the reference's mean, and with its noise out."""
    raw = _report.rel_rmse(image, reference["mean"])
    return {"raw": raw, "corrected": evaluate.corrected(raw, reference["noise"])}


def scene_errors(data, values):
    """:func:`scene_error` of every scene of ``data`` drawn with the constants ``values``: ``{name: error}``."""
    with injected(values):
        return {t.case.name: scene_error(render(t.case, t.balls), t.reference) for t in data}


def objective(errors):
    """``(largest, mean)`` corrected error over the scenes of ``errors`` (:func:`scene_errors`)."""
    corrected = [e["corrected"] for e in errors.values()]
    return max(corrected), statistics.fmean(corrected)


def rank(largest, mean):
    """The key the search minimizes: the largest error rounded to a multiple of :data:`TIE`, then the mean."""
    return round(largest / TIE), mean


#: the half-space check's optical thicknesses per cell, its deep share and H(1) of conservative
#: isotropic scattering (Chandrasekhar 1960): what tests/render/test_multiple.py asserts
HALF_SPACE_KAPPAS = (0.01, 0.1, 1.0, 10.0, 100.0)
DEEP_SHARE = 0.8
H1 = 2.9078


def _half_space_scene(kappa, renderer, scattering):
    """A wide filled lattice of conservative isotropic scatterers under the sun, seen from the zenith (orthographic)."""
    return default_scene().replace(**{
        "camera.position": (20.0, 20.0, 41.0), "camera.focal_point": (20.0, 20.0, 11.0), "camera.up": (0.0, 1.0, 0.0),
        "camera.width": 6, "camera.height": 6, "camera.projection": "orthographic", "camera.parallel_scale": 2.0,
        "background.kind": "constant", "background.color": (0.0, 0.0, 0.0),
        "sun.elevation": 90.0, "sun.color": (1.0, 1.0, 1.0), "sun.intensity": 1.0,
        "optics.kappa": kappa, "optics.albedo": 1.0, "optics.phase": "isotropic",
        "render.renderer": renderer, "optics.scattering": scattering})


def half_space(values):
    """Whether the constants ``values`` keep the conservative half-space's bound (module docstring).

    Returns
    -------
    dict
        ``ok``; ``brightest`` and ``deepest``, the largest radiance over the bound (at most 1) and the
        NumPy march's smallest at kappa >= 1 (at least :data:`DEEP_SHARE`); ``below_single``, whether a
        pixel was darker than single scattering.
    """
    bound = H1**2 / (8 * math.pi)
    slab = MetaballSet.from_lattice(np.ones((40, 40, 12), bool), 2.0, 1.0, (0.0, 0.0, 0.0))
    brightest, deepest, below = 0.0, math.inf, False
    with injected(values):
        for renderer in ("numpy-march", "numpy"):
            for kappa in HALF_SPACE_KAPPAS:
                setcache.clear()
                image = make_renderer(_half_space_scene(kappa, renderer, "multiple")).render(slab)
                single = make_renderer(_half_space_scene(kappa, renderer, "single")).render(slab)
                brightest = max(brightest, float(image.max()) / bound)
                below = below or bool(np.any(image < single))
                if kappa >= 1.0 and renderer == "numpy-march":
                    deepest = min(deepest, float(image.min()) / bound)
    return {"ok": brightest <= 1.0 and deepest >= DEEP_SHARE and not below, "brightest": brightest,
            "deepest": deepest, "below_single": below}


def _key(values):
    return tuple(sorted(values.items()))


def search(data, grids, start, sweeps=SWEEPS, bound=True, log=print):
    """Coordinate descent of :func:`rank` over ``grids`` from ``start`` (module docstring).

    Parameters
    ----------
    data : list of Training
        The training scenes (:func:`load`).
    grids : dict
        ``{name: values}``, the parameters searched in this order; each grid must hold ``start[name]``.
    start : dict
        The start point, every parameter of :data:`PARAMETERS` (:func:`current`).
    sweeps : int
        The most sweeps.
    bound : bool
        Whether a move must keep the half-space's bound (:func:`half_space`).
    log : callable
        Called with a line per evaluation and per move.

    Returns
    -------
    dict
        ``start`` and ``optimum`` (each ``values``, ``errors`` per scene, ``largest``, ``mean``),
        ``evaluations`` (every point in the order rendered: sweep, parameter, value, the objective,
        each scene's corrected error, seconds), ``moves``, ``coordinates`` (per sweep and
        parameter, the value held, the value chosen and the objective at each grid value),
        ``bound_checks``, ``sweeps`` (those run) and ``converged``.
    """
    for name, grid in grids.items():
        if start[name] not in grid:
            raise ValueError(f"the grid of {name} does not hold the start value {start[name]!r}")
    seen, evaluations, checks, moves, coordinates = {}, [], {}, [], []

    def point(values, sweep, name):
        key = _key(values)
        if key not in seen:
            t0 = time.perf_counter()
            errors = scene_errors(data, values)
            largest, mean = objective(errors)
            seen[key] = {"values": dict(values), "errors": errors, "largest": largest, "mean": mean}
            evaluations.append({"sweep": sweep, "parameter": name, "value": values.get(name), "largest": largest,
                                "mean": mean, "corrected": {n: e["corrected"] for n, e in errors.items()},
                                "seconds": time.perf_counter() - t0})
            log(f"sweep {sweep} {name or 'start'} = {values.get(name, '')}: largest {largest:.4f}, mean {mean:.4f} "
                f"({evaluations[-1]['seconds']:.1f} s)")
        return seen[key]

    def feasible(values):
        key = _key(values)
        if key not in checks:
            checks[key] = {"values": dict(values), **half_space(values)}
            log(f"  half-space check: {'ok' if checks[key]['ok'] else 'FAILS'} (brightest "
                f"{checks[key]['brightest']:.3f} of the bound, deepest {checks[key]['deepest']:.3f})")
        return checks[key]["ok"]

    here = dict(start)
    first = point(here, 0, None)
    run, converged = 0, False
    while run < sweeps and not converged:
        run += 1
        moved = False
        for name, grid in grids.items():
            held = here[name]
            tried = []
            for value in grid:
                r = point({**here, name: value}, run, name)
                tried.append((rank(r["largest"], r["mean"]), value != held, value, r))
            for _, _, value, r in sorted(tried, key=lambda t: t[:3]):  # on a tie the held value first
                if value == held:
                    break
                if not bound or feasible({**here, name: value}):
                    moves.append({"sweep": run, "parameter": name, "from": held, "to": value,
                                  "largest": r["largest"], "mean": r["mean"]})
                    log(f"  move {name} {held} -> {value}: largest {r['largest']:.4f}, mean {r['mean']:.4f}")
                    here[name] = value
                    moved = True
                    break
            coordinates.append({"sweep": run, "parameter": name, "held": held, "chosen": here[name],
                                "tried": [{"value": v, "largest": r["largest"], "mean": r["mean"]}
                                          for _, _, v, r in tried]})
        converged = not moved
    return {"start": first, "optimum": seen[_key(here)], "evaluations": evaluations, "moves": moves,
            "coordinates": coordinates, "bound_checks": list(checks.values()), "sweeps": run,
            "converged": converged}


def quick_grid(parameter, value):
    """The start value and its neighbors in the parameter's grid (``--quick``)."""
    grid = parameter.grid
    i = grid.index(value)
    return grid[max(i - 1, 0):i + 2]


def paste(values):
    """The constants ``values`` (every parameter) as the Python lines of cavis's modules."""
    def octaves(attribute):
        return f"{attribute} = Octaves(a={values[attribute + '.a']!r}, b={values[attribute + '.b']!r}, " \
               f"n={values[attribute + '.n']!r})"

    lines = ["# cavis/render/multiple.py", octaves("OCTAVES"), octaves("SKY_OCTAVES")]
    lines += [f"{n} = {values[n]!r}" for n in ("SIZE_RADIUS", "BLEND", "ISOTROPY", "PHASE_POWER")]
    lines += ["# cavis/render/diffusion.py"] + [f"{n} = {values[n]!r}" for n in ("BOUNDARY", "LEAK", "CELL_DEPTH")]
    return "\n".join(lines)


def _scene_table(data, result):
    lines = ["| scene | size | auto draws with | reference noise | start: raw / corrected | "
             "optimum: raw / corrected |", "|---|---|---|---:|---:|---:|"]
    for t in data:
        name = t.case.name
        s, o = result["start"]["errors"][name], result["optimum"]["errors"][name]
        cam = t.case.scene.camera
        lines.append(f"| {name} | {cam.width}x{cam.height} | {estimate(t.case.scene, t.balls).renderer} | "
                     f"{t.reference['noise']:.3f} | {s['raw']:.4f} / {s['corrected']:.4f} | "
                     f"{o['raw']:.4f} / {o['corrected']:.4f} |")
    for label, key in (("**largest (the objective)**", "largest"), ("mean (the tie-breaker)", "mean")):
        lines.append(f"| {label} | | | | {result['start'][key]:.4f} | {result['optimum'][key]:.4f} |")
    return "\n".join(lines)


def _constant_table(grids, result):
    lines = ["| constant | in cavis (start) | optimum | grid |", "|---|---:|---:|---|"]
    for p in PARAMETERS:
        s, o = result["start"]["values"][p.name], result["optimum"]["values"][p.name]
        grid = grids.get(p.name)
        edge = " (grid's edge)" if grid and o in (grid[0], grid[-1]) and len(grid) > 1 else ""
        mark = f"**{o!r}**{edge}" if o != s else f"{o!r}{edge}"
        lines.append(f"| {p.name} | {s!r} | {mark} | {', '.join(map(repr, grid)) if grid else 'not fitted'} |")
    return "\n".join(lines)


def _trail(result):
    """Per sweep and parameter, the largest error at each grid value, the chosen one bold."""
    lines = []
    for c in result["coordinates"]:
        cells = [f"**{t['value']!r}: {t['largest']:.4f}**" if t["value"] == c["chosen"] else
                 f"{t['value']!r}: {t['largest']:.4f}" for t in c["tried"]]
        move = f"{c['held']!r} -> {c['chosen']!r}" if c["chosen"] != c["held"] else f"stays {c['held']!r}"
        lines.append(f"- sweep {c['sweep']}, {c['parameter']} ({move}): " + ", ".join(cells))
    return lines


def report(data, grids, result, args, seconds):
    """The Markdown text and the JSON object of a fit."""
    rows = [{"mitsuba": t.reference["mitsuba"], "variant": t.reference["variant"],
             "reference_cpu_seconds": t.reference["cpu_seconds"]} for t in data]
    evals = [e["seconds"] for e in result["evaluations"]]
    header = evaluate.header(rows)[:3] + [
        f"fit: {len(evals)} evaluations in {seconds / 60:.1f} min ({statistics.fmean(evals):.2f} s each, "
        f"{len(data)} render(s) from empty caches), {result['sweeps']} sweep(s), "
        + ("converged (a sweep without a move)" if result["converged"] else "stopped at --sweeps before converging")
        + f"; {len(result['bound_checks'])} half-space checks" + ("" if args.bound else " (--no-bound: none)"),
        evaluate._load_line()]
    header = [x for x in header if x]
    same = result["optimum"]["values"] == result["start"]["values"]
    text = ["# Fit of the fast multiple scattering's constants: results", "",
            "Made by `benchmarks/multiple/fit.py`" + (" --quick" if args.quick else "")
            + (f" --params {' '.join(args.params)}" if args.params else "")
            + (f" --scenes {' '.join(args.scenes)}" if args.scenes else "")
            + f" from the TRAINING set's cached references only ({', '.join(t.case.name for t in data)}); "
            "the evaluation set took no part.", "", "```", *header, "```", "",
            "Objective: the largest noise-corrected relative RMSE over the training scenes, "
            "`sqrt(max(raw^2 - noise^2, 0))` with `raw = rel_rmse(image, reference mean)`, images of the "
            f"default renderer (`{RENDERER}`, `optics.scattering = \"multiple\"`); maxima that round to the same "
            f"multiple of {TIE:g} tie and the mean decides. Search: coordinate descent from cavis's constants over "
            "the grids below"
            + (", each move keeping the conservative half-space's bound (tests/render/test_multiple.py)."
               if args.bound else "."), "",
            "## Training scenes: start (cavis's constants) and optimum", "", _scene_table(data, result), "",
            "The search " + ("stayed at the start point: on these grids cavis's constants are the optimum."
                             if same else "moved: the optimum differs from cavis's constants (bold below)."), "",
            "## Constants", "", _constant_table(grids, result), "",
            "## The optimum as Python", "", "```python", paste(result["optimum"]["values"]), "```", "",
            "## Trail", "", "Moves:", ""]
    text += [f"- sweep {m['sweep']}: {m['parameter']} {m['from']!r} -> {m['to']!r} (largest {m['largest']:.4f}, "
             f"mean {m['mean']:.4f})" for m in result["moves"]] or ["- none"]
    text += ["", "The largest error at each value tried (every evaluation, with every scene's error, is in "
             "fit_results.json):", ""] + _trail(result) + [""]
    if result["bound_checks"]:
        text += ["Half-space checks (radiance over the bound, at most 1; the deep slab's share, at least "
                 f"{DEEP_SHARE:g}):", ""]
        start = result["start"]["values"]
        for c in result["bound_checks"]:
            diff = {k: v for k, v in c["values"].items() if v != start[k]} or "the start point"
            text.append(f"- {diff}: {'ok' if c['ok'] else 'FAILS'}, brightest {c['brightest']:.3f}, deepest "
                        f"{c['deepest']:.3f}" + (", darker than single scattering" if c["below_single"] else ""))
        text.append("")
    data_json = {"header": header, "renderer": RENDERER, "tie": TIE, "bound": args.bound, "quick": args.quick,
                 "scenes": [t.case.name for t in data],
                 "noise": {t.case.name: t.reference["noise"] for t in data}, "grids": grids,
                 "seconds": seconds, **result}
    return "\n".join(text), data_json


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--params", nargs="+", choices=list(BY_NAME), default=None,
                        help="the constants to fit (default: all); the others stay at cavis's values")
    parser.add_argument("--scenes", nargs="+", choices=list(TRAINING_NAMES), default=None,
                        help="training scenes to fit on (default: all four)")
    parser.add_argument("--sweeps", type=int, default=None, help=f"the most sweeps (default {SWEEPS}; --quick 1)")
    parser.add_argument("--quick", action="store_true",
                        help="the start value and its two grid neighbors, one sweep; writes only with --out")
    parser.add_argument("--no-bound", dest="bound", action="store_false",
                        help="moves need not keep the conservative half-space's bound")
    parser.add_argument("--out", default=None,
                        help="folder of fit_results.md and .json (default: benchmarks/multiple; --quick: none)")
    parser.add_argument("--references", default=str(scenes.REFERENCES), help="folder of the stored references")
    args = parser.parse_args(argv)
    describe()  # starts the steal-time counters
    started = time.perf_counter()
    start = current()
    names = args.params or [p.name for p in PARAMETERS]
    grids = {n: quick_grid(BY_NAME[n], start[n]) if args.quick else BY_NAME[n].grid for n in names}
    sweeps = args.sweeps if args.sweeps is not None else 1 if args.quick else SWEEPS
    data = load(args.scenes or TRAINING_NAMES, args.references)
    result = search(data, grids, start, sweeps, args.bound, log=lambda line: print(line, flush=True))
    text, out = report(data, grids, result, args, time.perf_counter() - started)
    folder = args.out if args.out is not None else None if args.quick else scenes.HERE
    if folder is not None:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "fit_results.md").write_text(text, encoding="utf-8")
        (folder / "fit_results.json").write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    print(text)
    print("\n" + paste(result["optimum"]["values"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
