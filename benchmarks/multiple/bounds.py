"""What bounds the fast multiple scattering's error on each scene (issue 30): brightness against shape.

Usage (from the checkout's root; a minute or two, no Mitsuba render unless ``--single-spp``)::

    nice -n 10 python benchmarks/multiple/bounds.py [--names NAME ...] [--single-spp N] [--out DIR]

Every scene of ``scenes.py`` with a stored reference is drawn by the renderer
``auto`` picks for it (as ``evaluate.py``), and its image is split into parts,
each drawn once more with one source of the model turned off (the renderers
are linear in their sources):

* ``S``: single scattering with the sky's first order (``optics.sky_light``),
  the part of the multiple mode's image that is not multiple scattering;
* ``C_oct``, ``C_fwd``, ``C_iso``, ``C_sky``: the sun's octaves ((1 - w) O),
  the diffusion's forward part (w (1 - v) phi, with p_m), its isotropic part
  with its direction (W_d = w v phi and F_J . omega_e) and the sky's octaves
  (:mod:`cavis.render.multiple`);
  ``M = F - S`` (F the multiple mode's image) is their sum (the residual
  ``F - S - sum C`` is reported: it should be ~0).

Per scene, each error is the relative RMSE against the reference's mean with
its noise taken out (``evaluate.corrected``), over the whole image:

* (a) ``F`` as it is, and its mean ratio over the cloud pixels;
* (b) ``S + s M``, one least-squares scale of the multiple part (``s``):
  what is left is an error of shape, not of brightness;
* (c) one scale per pixel class: by the diffusion's share of the pixel's
  multiple part (``C_fwd + C_iso`` over ``M``, luminance; "thin" under 0.5,
  "thick" at least), and by the single part's share of the pixel
  (``S / F``, "lit" at least 0.25, "deep" under); and one non-negative scale
  per component (``C_oct``, ``C_fwd``, ``C_iso``, ``C_sky``; NNLS);
* (d) with ``--single-spp N``: Mitsuba's first order (``render.max_order =
  1``, sun and sky, two seeds of N spp, NOT cached) against ``S``, over the
  pixels where it is at least half of Mitsuba's every-order image, and the
  error of ``S1 + M`` and ``S1 + s M`` (S1 Mitsuba's first order in place of S):
  how much of the error is single scattering's (``--single-cache DIR`` keeps
  those images, so that a later run with a changed model renders none).

Nothing here is fitted to be adopted: the scales are diagnostics.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import evaluate  # noqa: E402
import scenes  # noqa: E402

from cavis.bench import _report  # noqa: E402
from cavis.render import lightvolume, make_renderer, multiple, setcache  # noqa: E402
from cavis.render.auto import estimate  # noqa: E402
from cavis.render.background import background_image  # noqa: E402
from cavis.render.camera import EyeCamera  # noqa: E402
from cavis.render.image import cloud_mask  # noqa: E402

LUMA = evaluate.LUMA
PARTS = ("oct", "fwd", "iso", "sky")


@contextlib.contextmanager
def without(part):
    """The model with one source off: ``part`` in :data:`PARTS` (or None for none)."""
    wf, sw, fw = multiple.weight_factors, multiple.sky_weight, multiple.flux_weight

    def weight_factors(size, fluence, optics, *args):
        o, f, i = wf(size, fluence, optics, *args)
        return (o * 0 if part == "oct" else o, f * 0 if part == "fwd" else f, i * 0 if part == "iso" else i)

    def sky_weight(depth_up, depth_down, meet, *args, **kwargs):
        return sw(depth_up, depth_down, None if part == "sky" else meet, *args, **kwargs)

    def flux_weight(size, flux, optics):  # the isotropic part's direction goes with it
        out = fw(size, flux, optics)
        return out * 0 if part == "iso" else out

    patches = {(m, name): f for m in (multiple, lightvolume)
               for name, f in (("weight_factors", weight_factors), ("sky_weight", sky_weight))}
    with scenes.patched({**patches, (multiple, "flux_weight"): flux_weight}):
        yield


def draw(scene, balls):
    from cavis.gl import require_gl

    require_gl()
    setcache.clear()
    with make_renderer(scene) as r:
        return np.asarray(r.render(balls), dtype=np.float64)


def err(image, ref):
    raw = _report.rel_rmse(image, ref["mean"])
    return evaluate.corrected(raw, ref["noise"])


def scale(base, parts, target, mask=None):
    """Least-squares scale of ``parts`` (a list) so that ``base + sum s_k parts_k`` meets ``target`` (NNLS), over ``mask``."""
    from scipy.optimize import nnls

    sel = (slice(None),) if mask is None else (mask,)
    a = np.stack([p[sel].ravel() for p in parts], axis=1)
    b = (target - base)[sel].ravel()
    if not np.any(a):
        return [1.0] * len(parts)
    return list(nnls(a, b)[0])


def per_class(base, m, target, classes):
    """``base + s_c m`` with one scale per class of pixels (``classes``: boolean (H, W) masks, disjoint, covering)."""
    out = base.copy()
    scales = []
    for c in classes:
        if not c.any():
            scales.append(float("nan"))
            continue
        s = scale(base, [m], target, c)[0]
        out[c] = base[c] + s * m[c]
        scales.append(s)
    return out, scales


def first_order(case, balls, spp, cache):
    """Mitsuba's first order (sun and sky), two seeds of ``spp``: (mean, noise, CPU s), cached under ``cache``."""
    from cavis.render.mitsuba import MitsubaRenderer

    path = Path(cache) / f"{case.name}-order1-{spp}.npz" if cache else None
    if path is not None and path.exists():
        z = np.load(path)
        return z["mean"], float(z["noise"]), float(z["cpu"])
    t0 = time.process_time()
    sc = case.scene.replace(**{"render.max_order": 1, "render.spp": int(spp)})
    seeds = [np.asarray(MitsubaRenderer(sc, seed=9000 + k).render(balls), dtype=np.float64) for k in (1, 2)]
    mean, noise, cpu = 0.5 * (seeds[0] + seeds[1]), _report.rel_rmse(seeds[0], seeds[1]) / 2, time.process_time() - t0
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, mean=mean, noise=noise, cpu=cpu)
    return mean, noise, cpu


def measure(case, ref, single_spp=None, cache=None):
    balls = case.metaballs()
    scene = case.scene
    renderer = "auto"  # as evaluate.py: its blend of two renderers is linear in the sources too
    method = estimate(scene, balls).method
    multi = scene.replace(**{"render.renderer": renderer, "optics.scattering": "multiple"})
    single = scene.replace(**{"render.renderer": renderer, "optics.scattering": "single", "optics.sky_light": True})
    target = ref["mean"]
    full = draw(multi, balls)
    s_img = draw(single, balls)
    parts = {}
    for p in PARTS:
        with without(p):
            parts[p] = full - draw(multi, balls)
    m = full - s_img
    residual = float(np.sqrt(np.mean((m - sum(parts.values())) ** 2)) / max(np.sqrt(np.mean(m * m)), 1e-300))
    cam = EyeCamera.from_scene(scene.camera)
    background = background_image(scene.background, cam, scene.sun)
    mask = cloud_mask(s_img, background) | cloud_mask(full, background)
    row = {"scene": case.name, "set": case.set, "renderer": method, "noise": ref["noise"], "residual": residual,
           "cloud": float(mask.mean())}
    row["a"] = err(full, ref)
    row["ratio"] = evaluate.mean_ratio(full, target, mask)
    row["single_share"] = float(np.mean(s_img[mask]) / max(np.mean(target[mask]), 1e-300))
    row["multiple_ratio"] = float(np.mean(m[mask]) / max(np.mean((target - s_img)[mask]), 1e-300))
    s = scale(s_img, [m], target)[0]
    row["b_s"], row["b"] = s, err(s_img + s * m, ref)
    lum = lambda x: x @ LUMA  # noqa: E731
    diff_share = lum(parts["fwd"] + parts["iso"]) / np.maximum(lum(m), 1e-300)
    thick = mask & (diff_share >= 0.5)
    thin = mask & ~thick
    img, (s_thin, s_thick) = per_class(s_img, m, target, [thin, thick | ~mask])
    row["c_w"] = err(img, ref)
    row["c_w_s"] = (s_thin, s_thick)
    row["c_w_thick"] = float(thick.sum() / max(mask.sum(), 1))
    lit_share = lum(s_img) / np.maximum(lum(full), 1e-300)
    lit = mask & (lit_share >= 0.25)
    img, (s_lit, s_deep) = per_class(s_img, m, target, [lit, ~lit])
    row["c_lit"] = err(img, ref)
    row["c_lit_s"] = (s_lit, s_deep)
    row["c_lit_share"] = float(lit.sum() / max(mask.sum(), 1))
    ks = scale(s_img, [parts[p] for p in PARTS], target)
    row["c_parts_s"] = dict(zip(PARTS, map(float, ks)))
    row["c_parts"] = err(s_img + sum(k * parts[p] for k, p in zip(ks, PARTS)), ref)
    row["part_share"] = {p: float(np.mean(parts[p][mask]) / max(np.mean(m[mask]), 1e-300)) for p in PARTS}
    if single_spp:
        s1, noise1, row["d_cpu"] = first_order(case, balls, single_spp, cache)
        dominated = mask & (lum(s1) >= 0.5 * lum(target))
        row["d_noise"] = noise1
        row["d_dominated"] = float(dominated.sum() / max(mask.sum(), 1))
        row["d_single_all"] = evaluate.corrected(_report.rel_rmse(s_img, s1), noise1)
        row["d_single_ratio"] = evaluate.mean_ratio(s_img, s1, mask)
        if dominated.any():
            row["d_single_dom"] = evaluate.corrected(_report.rel_rmse(s_img[dominated], s1[dominated]), noise1)
            row["d_single_dom_ratio"] = evaluate.mean_ratio(s_img, s1, dominated)
        # S1 in place of S; the noise of S1 adds to the reference's
        n = float(np.hypot(ref["noise"], noise1 * np.sqrt(np.mean(s1 ** 2) / np.mean(target ** 2))))
        row["d_oracle"] = evaluate.corrected(_report.rel_rmse(s1 + m, target), n)
        so = scale(s1, [m], target)[0]
        row["d_oracle_s"], row["d_oracle_b"] = so, evaluate.corrected(_report.rel_rmse(s1 + so * m, target), n)
    return row


def fmt(rows, with_d):
    head = ("| scene | set | drawn by | (a) corr. RMSE | mean ratio | single share | M ratio | (b) s | (b) RMSE | "
            "(c) w-class s thin / thick (thick %) | RMSE | (c) lit/deep s (lit %) | RMSE | "
            "(c) parts s oct / fwd / iso / sky | RMSE | M shares oct / fwd / iso / sky |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        ps, sh = r["c_parts_s"], r["part_share"]
        lines.append(
            f"| {r['scene']} | {r['set'][:5]} | {r['renderer']} | {r['a']:.3f} | {r['ratio']:.3f} | "
            f"{r['single_share']:.2f} | {r['multiple_ratio']:.2f} | {r['b_s']:.2f} | {r['b']:.3f} | "
            f"{r['c_w_s'][0]:.2f} / {r['c_w_s'][1]:.2f} ({100 * r['c_w_thick']:.0f}) | {r['c_w']:.3f} | "
            f"{r['c_lit_s'][0]:.2f} / {r['c_lit_s'][1]:.2f} ({100 * r['c_lit_share']:.0f}) | {r['c_lit']:.3f} | "
            f"{' / '.join(f'{ps[p]:.2f}' for p in PARTS)} | {r['c_parts']:.3f} | "
            f"{' / '.join(f'{sh[p]:.2f}' for p in PARTS)} |")
    if with_d:
        lines += ["", "| scene | Mitsuba order-1 noise | CPU s | single-dominated % of cloud | S vs S1: all, "
                  "corr. (mean ratio) | S vs S1 where single dominates (mean ratio) | S1 + M | S1 + s M (s) |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|"]
        for r in rows:
            if "d_noise" not in r:
                continue
            dom = (f"{r['d_single_dom']:.3f} ({r['d_single_dom_ratio']:.3f})" if "d_single_dom" in r else "-")
            lines.append(f"| {r['scene']} | {r['d_noise']:.3f} | {r['d_cpu']:.0f} | {100 * r['d_dominated']:.0f} | "
                         f"{r['d_single_all']:.3f} ({r['d_single_ratio']:.3f}) | {dom} | {r['d_oracle']:.3f} | "
                         f"{r['d_oracle_b']:.3f} ({r['d_oracle_s']:.2f}) |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--names", nargs="*", default=None)
    parser.add_argument("--single-spp", type=int, default=0, help="Mitsuba order-1 spp a seed (0: none)")
    parser.add_argument("--single-names", nargs="*", default=None, help="scenes of the order-1 renders (default all)")
    parser.add_argument("--single-cache", default=None, help="folder where the order-1 images are kept")
    parser.add_argument("--out", default=None, help="folder of bounds.md and bounds.json")
    args = parser.parse_args(argv)
    names = args.names if args.names is not None else list(scenes.CASES)
    rows = []
    for name in names:
        ref = scenes.read_reference(name)
        if ref is None:
            print(f"{name}: no reference", flush=True)
            continue
        spp = args.single_spp if args.single_names is None or name in args.single_names else 0
        t0 = time.perf_counter()
        row = measure(scenes.CASES[name], ref, spp, args.single_cache)
        rows.append(row)
        print(f"{name:16s} a {row['a']:.3f} ratio {row['ratio']:.3f} b {row['b']:.3f} (s {row['b_s']:.2f}) "
              f"c_w {row['c_w']:.3f} c_parts {row['c_parts']:.3f} residual {row['residual']:.1e} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    text = fmt(rows, args.single_spp > 0)
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bounds.md").write_text(text + "\n", encoding="utf-8")
        (out / "bounds.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
