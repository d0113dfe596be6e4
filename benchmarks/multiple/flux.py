"""An experiment, not the model: the diffused light given the angular shape of P1, ``(phi + 3 g J . omega) / (4 pi)``.

Usage (from the checkout's root; about three minutes, no Mitsuba render)::

    nice -n 10 python benchmarks/multiple/flux.py [--names NAME ...] [--out DIR]

``bounds.md`` found the angular shape of the diffused light to bound several
scenes: today's model sends the diffusion's light toward the eye isotropically
(its share v) or with the phase p_m about the sun's direction (the rest). In
the diffusion (P1) approximation the radiance is ``(phi + 3 J . omega) / (4 pi)``
with the net flux J, and a phase function of mean cosine g scatters it toward
the eye (direction omega_e) as ``(phi + 3 g J . omega_e) / (4 pi)``. This
script adds that flux term to the NumPy march (the reference of the OpenGL
march), without changing cavis, in the variants:

``model``
    today's model (``numpy-march``, ``optics.scattering = "multiple"``);
``+J``
    the model plus ``3 g w J . omega_e`` per unit of ``omega E_sun / (4 pi)``, with
    Fick's flux ``J = -D grad phi`` (D the diffusion coefficient of the solve,
    :func:`cavis.render.diffusion.sun_fluence`; ``|J| <= phi / 3``, so that the
    P1 radiance is nowhere negative) and w the diffusion's share;
``+J source``
    the same with the source's first moment, ``J = -D grad phi + 3 D g Q0 d``;
``+vJ``
    the flux term on the isotropic share alone (``w v`` in place of w);
``P1``, ``P1 source``
    the diffusion's light as P1 alone: the octaves, ``w phi`` isotropic and the
    flux term, without the forward share (no ISOTROPY, no p_m for the diffusion).

The variant is chosen on the TRAINING set alone (lowest mean error, then the
lowest largest); the evaluation set is reported beside it and takes no part in
the choice. Each march of the flux is linear in its field, so one march per axis
gives ``sum over the ray of (fraction) w J_k``, and the pixel's ray direction
dots them. Nothing here is adopted: the figures say whether carrying J through
the three renderers is worth it (BENCHMARKS.md, 'Tried: the P1 flux').
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import evaluate  # noqa: E402
import scenes  # noqa: E402

from cavis.bench import _report  # noqa: E402
from cavis.render import diffusion, multiple, setcache  # noqa: E402
from cavis.render.grid import depth_grid, resample  # noqa: E402
from cavis.render.march import NumpyMarchRenderer  # noqa: E402
from cavis.render.optics import mean_cosine  # noqa: E402
from cavis.render.sun import light_direction  # noqa: E402

VARIANTS = ("model", "+J", "+J source", "+vJ", "P1", "P1 source")


def flux(metaballs, scene):
    """Fick's flux ``-D grad phi`` and the source's ``3 D g Q0 d`` on the fluence grid, (Q..., 3) each, per unit E_sun.

    D, Q0 and the grid are those of :func:`cavis.render.multiple.fluence_field`'s solve. Both are
    scaled so that their sum (and Fick's alone) is at most ``phi / 3``: the P1 radiance
    ``phi + 3 J . omega`` is then nowhere negative.
    """
    phi, origin, h = multiple.fluence_field(metaballs, scene)
    density, _, _, _, fine_origin, fine_spacing = multiple._diffuse_grid(metaballs)
    d = light_direction(scene.sun)
    rho = multiple.coarsen(density)
    depth = multiple.coarsen(depth_grid(metaballs, d, 2, density, fine_origin, fine_spacing))
    opt = scene.optics
    kappa, omega, g = float(opt.kappa), float(opt.albedo), mean_cosine(opt)
    sigma_tr = kappa * rho * (1.0 - g * omega)
    floor = diffusion.BOUNDARY / float(metaballs.radius)
    coefficient = 1.0 / (3.0 * np.clip(sigma_tr, floor, diffusion.CELL_DEPTH / h))
    q0 = omega * diffusion.first_scattering(rho, h, depth, kappa)
    fick = -coefficient[..., None] * np.stack(np.gradient(phi, h), axis=-1)
    source = (3.0 * coefficient * g * q0)[..., None] * d

    def limited(j):
        size = np.linalg.norm(j, axis=-1)
        return np.where(size > phi / 3, phi / 3 / np.maximum(size, 1e-300), 1.0)[..., None]

    return fick * limited(fick), (fick + source) * limited(fick + source) - fick * limited(fick), origin, h


def images(case):
    """Every variant's image of one scene (H, W, 3) float64."""
    balls = case.metaballs()
    sc = case.scene.replace(**{"render.renderer": "numpy-march", "optics.scattering": "multiple"})
    setcache.clear()
    r = NumpyMarchRenderer(sc)
    vol = r.light_volume(balls)
    out = {"model": np.asarray(r.render(balls, vol), np.float64)}
    fick, source, j_origin, j_spacing = flux(balls, sc)
    size, _, _, corner, step = multiple.diffuse_fields(balls)
    phi, phi_origin, phi_spacing = multiple.fluence_field(balls, sc)
    onto = (vol.origin, vol.spacing, vol.shape)
    size = resample(size, corner, step, *onto)
    opt = sc.optics
    w, v = multiple.diffusion_share(size, opt), multiple.isotropic_share(size, opt)
    octave, forward, _ = multiple.weight_factors(size, resample(phi, phi_origin, phi_spacing, *onto), opt)
    fields = vol.multiple.copy()
    fields[..., 0] = multiple.multiple_weight(vol.sun_depth, octave, 0 * forward, opt.kappa)  # the octaves alone
    fields[..., 2] = w * resample(phi, phi_origin, phi_spacing, *onto)
    p1 = np.asarray(r.render(balls, dataclasses.replace(vol, multiple=fields.astype(np.float32))), np.float64)
    _, directions = (a.reshape(-1, 3) for a in r.camera.rays())
    g = mean_cosine(opt)

    def term(j, share):  # 3 g sum(fraction share J) . omega_e, as an image (omega E_sun / (4 pi) the march's factor)
        total = np.zeros(len(directions))
        for k in range(3):
            f = np.zeros_like(vol.multiple)
            f[..., 2] = share * resample(j[..., k], j_origin, j_spacing, *onto)
            sums, _ = r.integrate(dataclasses.replace(vol, multiple=f.astype(np.float32)), float(balls.radius))
            total -= sums.reshape(-1, 4)[:, 3] * directions[:, k]  # omega_e = -the ray's direction
        return ((3.0 * g * total)[:, None] * r._terms[4]).reshape(out["model"].shape)

    j_fick, j_source = term(fick, w), term(source, w)
    out["+J"] = out["model"] + j_fick
    out["+J source"] = out["+J"] + j_source
    out["+vJ"] = out["model"] + term(fick, w * v)
    out["P1"] = p1 + j_fick
    out["P1 source"] = p1 + j_fick + j_source
    return out


def choose(rows):
    """The variant of lowest mean error on the training rows, then of lowest largest error."""
    train = [r for r in rows if r["set"] == "training"]
    return min(VARIANTS, key=lambda k: (round(np.mean([r[k]["corrected"] for r in train]), 4),
                                        max(r[k]["corrected"] for r in train)))


def report(rows, chosen, seconds):
    lines = ["# The P1 flux term for the diffused light: an experiment (not the model)", "",
             f"Chosen on the training set alone: **{chosen}**. Errors are relative RMSE against Mitsuba's every "
             "order with the reference's noise taken out; the mean ratio (over the whole image) beside it. "
             f"NumPy march; {seconds:.0f} s.", ""]
    for which in ("training", "evaluation"):
        part = [r for r in rows if r["set"] == which]
        lines += [f"## {which.capitalize()} set", "", "| scene | " + " | ".join(VARIANTS) + " |",
                  "|---|" + "---:|" * len(VARIANTS)]
        for r in part:
            lines.append(f"| {r['scene']} | " + " | ".join(
                f"{r[k]['corrected']:.3f} ({r[k]['ratio']:.2f})" for k in VARIANTS) + " |")
        lines.append("| **mean** | " + " | ".join(f"**{np.mean([r[k]['corrected'] for r in part]):.3f}**"
                                                for k in VARIANTS) + " |")
        lines.append("| within 0.10 | " + " | ".join(
            f"{sum(r[k]['corrected'] <= scenes.ERROR_GOAL for r in part)} of {len(part)}" for k in VARIANTS) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--names", nargs="*", default=None, help="scenes (default: all with a reference)")
    parser.add_argument("--out", default=str(scenes.HERE), help="folder of flux.md and flux.json")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    rows = []
    for name in args.names or list(scenes.CASES):
        case = scenes.CASES[name]
        ref = scenes.read_reference(name)
        if ref is None:
            print(f"{name}: no stored reference; left out", flush=True)
            continue
        row = {"scene": name, "set": case.set}
        for k, image in images(case).items():
            row[k] = {"corrected": evaluate.corrected(_report.rel_rmse(image, ref["mean"]), ref["noise"]),
                      "ratio": evaluate.mean_ratio(image, ref["mean"])}
        rows.append(row)
        print(f"{name:16s} " + "  ".join(f"{k} {row[k]['corrected']:.3f}" for k in VARIANTS), flush=True)
    chosen = choose(rows) if any(r["set"] == "training" for r in rows) else None
    text = report(rows, chosen, time.perf_counter() - started)
    out = Path(args.out)
    (out / "flux.md").write_text(text + "\n", encoding="utf-8")
    (out / "flux.json").write_text(json.dumps({"chosen": chosen, "rows": rows}, indent=1) + "\n", encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
