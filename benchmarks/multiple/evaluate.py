"""The fast multiple scattering against the cached Mitsuba references, training and evaluation sets apart (issue 30).

Usage (from the checkout's root; a minute or two, no Mitsuba render)::

    nice -n 10 python benchmarks/multiple/evaluate.py [--frames N] [--names NAME ...] [--no-sheets]

For each scene of ``scenes.py`` with a stored reference
(``references/<name>.npz``; a missing one is reported, never rendered), the
metaballs are built and drawn by the fast renderers with
``optics.scattering = "multiple"`` (:data:`MULTIPLE`: ``auto``, the default,
and ``vtk``, ``vtk-march``, ``numpy-march``) and by ``auto`` with single
scattering, the baseline. Per scene and renderer:

* relative RMSE of linear radiance against the reference's mean (two seeds),
  **raw** and **noise-corrected** ``sqrt(max(raw^2 - noise^2, 0))``, with
  ``noise = rel_rmse(seed 1, seed 2) / 2`` (the reference's own error);
* the **mean ratio** (brightness bias): mean fast / mean reference over the
  CLOUD PIXELS (those where the fast single- or multiple-scattering image
  differs from the background-only image, ``cavis.render.image.cloud_mask``),
  all three channels; the whole image's ratio is in ``results.json``;
* frame time: the median of ``--frames`` frames, each after
  ``cavis.render.setcache.clear()`` (a **new set** of metaballs, as in an
  animation: the diffusion solve and the per-set fields recomputed), and the
  median of as many frames over the same set (a **camera move**: the per-set
  fields reused), after one untimed frame; multiple against single scattering.
  The scenes' images are small (80 x 60) and the per-set work (the
  diffusion solve on the lattice) does not shrink with the image, so
  ``auto``'s two frames are also timed at 400 x 300, the paper's size
  (``--no-large`` skips it).

Writes ``benchmarks/multiple/results.md`` (the tables) and ``results.json``,
and one sheet per scene, ``docs/images/multiple/<name>.png``: single
scattering, the fast multiple scattering (``auto``) and Mitsuba, one
exposure (``cavis.render.image.auto_exposure`` of the Mitsuba image's cloud
pixels, no tone curve, as the renderers' PNGs encode), and the signed
relative difference of each against Mitsuba (luminance), with the
reference's own noise for scale.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scenes  # noqa: E402

from cavis.bench import _report  # noqa: E402
from cavis.bench import machine  # noqa: E402
from cavis.bench.machine import describe  # noqa: E402
from cavis.render import make_renderer, setcache  # noqa: E402
from cavis.render.auto import estimate  # noqa: E402
from cavis.render.background import background_image  # noqa: E402
from cavis.render.camera import EyeCamera  # noqa: E402
from cavis.render.image import auto_exposure, cloud_mask, to_srgb8  # noqa: E402

ROOT = scenes.HERE.parents[1]
SHEETS = ROOT / "docs" / "images" / "multiple"
#: the fast renderers measured with multiple scattering; "auto" (the default) first
MULTIPLE = ("auto", "vtk", "vtk-march", "numpy-march")
#: the single-scattering baseline
SINGLE = "auto"
LUMA = np.array([0.2126, 0.7152, 0.0722])


def _load_line():
    """The bench's closing line on the CPU's load over the run (its name changed: load_line, before steal_line)."""
    line = getattr(machine, "load_line", None) or getattr(machine, "steal_line", None)
    return line() if line else ""


def corrected(raw, noise):
    """``sqrt(max(raw^2 - noise^2, 0))``: the error with the reference's own noise taken out."""
    return math.sqrt(max(raw * raw - noise * noise, 0.0))


def frame_times(scene, balls, frames):
    """The first image and the median ms of a new-set frame and of a camera-move frame."""
    if scene.render.renderer.startswith("vtk") or scene.render.renderer == "auto":
        from cavis.gl import require_gl

        require_gl()
    renderer = make_renderer(scene)
    try:
        setcache.clear()
        image = renderer.render(balls)
        fresh, moved = [], []
        for _ in range(frames):
            setcache.clear()
            t0 = time.perf_counter()
            renderer.render(balls)
            fresh.append(time.perf_counter() - t0)
        for _ in range(frames):
            t0 = time.perf_counter()
            renderer.render(balls)
            moved.append(time.perf_counter() - t0)
    finally:
        if hasattr(renderer, "close"):
            renderer.close()
    return np.asarray(image, dtype=np.float64), 1e3 * statistics.median(fresh), 1e3 * statistics.median(moved)


def mean_ratio(image, reference, mask=None):
    """Mean fast over mean reference (all channels), over ``mask``'s pixels or the whole image."""
    if mask is not None:
        image, reference = image[mask], reference[mask]
    den = float(np.mean(reference))
    return float(np.mean(image)) / den if den > 0 else float("nan")


def evaluate_case(case, ref, frames, large=(400, 300)):
    """The row of one scene: the reference's figures and every renderer's."""
    balls = case.metaballs()
    reference = ref["mean"]
    noise = ref["noise"]
    cam = EyeCamera.from_scene(case.scene.camera)
    background = background_image(case.scene.background, cam, case.scene.sun)
    est = estimate(case.scene, balls)
    runs = {}
    for name in MULTIPLE:
        sc = case.scene.replace(**{"render.renderer": name, "optics.scattering": "multiple"})
        runs[name] = frame_times(sc, balls, frames)
    sc = case.scene.replace(**{"render.renderer": SINGLE, "optics.scattering": "single"})
    runs["single"] = frame_times(sc, balls, frames)
    mask = cloud_mask(runs["single"][0], background) | cloud_mask(runs["auto"][0], background)
    row = {"scene": case.name, "set": case.set, "kind": case.kind, "note": case.note,
           "state": case.state.describe(), "width": case.scene.camera.width, "height": case.scene.camera.height,
           "metaballs": len(balls), "spp": ref["spp"], "noise": noise, "flagged": ref["flagged"],
           "reference_seconds": ref["seconds"], "reference_cpu_seconds": ref["cpu_seconds"],
           "stale": not scenes.stored_key_matches(case, ref), "cloud_fraction": float(mask.mean()),
           "auto_draws": est.renderer, "thickness": float(est.thickness), "phase_peak": float(est.phase_peak),
           "renderers": {}}
    for name, (image, fresh, moved) in runs.items():
        raw = _report.rel_rmse(image, reference)
        row["renderers"][name] = {
            "raw": raw, "corrected": corrected(raw, noise), "mean_ratio": mean_ratio(image, reference, mask),
            "image_mean_ratio": mean_ratio(image, reference), "ms_new_set": fresh, "ms_camera_move": moved,
            "finite": bool(np.all(np.isfinite(image)))}
    if large is not None:  # the same frame at a picture's size: the per-set work weighs less against the pixels'
        w, h = large
        big = {}
        for kind in ("multiple", "single"):
            sc = case.scene.replace(**{"render.renderer": "auto", "optics.scattering": kind,
                                       "camera.width": w, "camera.height": h})
            _, fresh, moved = frame_times(sc, balls, frames)
            big[kind] = {"ms_new_set": fresh, "ms_camera_move": moved}
        row["large"] = {"width": w, "height": h, **big}
    row["_images"] = {"single": runs["single"][0], "multiple": runs["auto"][0], "reference": reference,
                      "seeds": ref["images"], "background": background, "mask": mask}
    return row


def sheet(path, row):
    """One scene's sheet: single, multiple (auto), Mitsuba; their signed relative differences; the reference's noise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cavis.atomic import atomic_path

    im = row["_images"]
    ref = im["reference"]
    exposure = auto_exposure(ref, im["background"], "none")
    lum_ref = np.maximum(ref @ LUMA, 1e-12)

    def rel(image):
        return (np.asarray(image) @ LUMA - lum_ref) / lum_ref

    a, b = im["seeds"].astype(np.float64)
    r = row["renderers"]
    s, m = r["single"], r["auto"]
    fig, axes = plt.subplots(2, 3, figsize=(9.6, 5.6))
    tops = [(im["single"], f"single scattering (auto)\nrel. RMSE {s['raw']:.3f}, mean ratio {s['mean_ratio']:.2f}"),
            (im["multiple"], f"fast multiple (auto: {row['auto_draws']})\nrel. RMSE {m['raw']:.3f} "
                             f"({m['corrected']:.3f} noise out), mean ratio {m['mean_ratio']:.2f}"),
            (ref, f"Mitsuba 3, every order\n2 x {row['spp']} spp, noise {row['noise']:.3f}"
                  + (" (FLAGGED)" if row["flagged"] else ""))]
    for ax, (image, title) in zip(axes[0], tops):
        ax.imshow(to_srgb8(image, exposure, "none"), interpolation="nearest")
        ax.set_title(title, fontsize=8)
    bottoms = [(rel(im["single"]), "single - Mitsuba, relative (luminance)"),
               (rel(im["multiple"]), "fast multiple - Mitsuba, relative"),
               (((a - b) / 2) @ LUMA / lum_ref, "Mitsuba's noise: (seed 1 - seed 2) / 2, relative")]
    for ax, (diff, title) in zip(axes[1], bottoms):
        shown = ax.imshow(diff, cmap="RdBu_r", vmin=-0.5, vmax=0.5, interpolation="nearest")
        ax.set_title(title, fontsize=8)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    fig.subplots_adjust(left=0.01, right=0.9, top=0.86, bottom=0.02, wspace=0.04, hspace=0.22)
    bar = fig.colorbar(shown, cax=fig.add_axes([0.915, 0.04, 0.015, 0.36]), extend="both")
    bar.set_label("(fast - Mitsuba) / Mitsuba", fontsize=7)
    bar.ax.tick_params(labelsize=7)
    fig.suptitle(f"{row['scene']} ({row['set']}, {row['kind']}): {row['note'] or row['state']}\n"
                 f"{row['width']}x{row['height']}, exposure {exposure:.3g} (99th percentile of Mitsuba's cloud "
                 "pixels), no tone curve; blue: darker than Mitsuba, red: brighter", fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)


def table(rows):
    """The main table of one set (the default renderer, auto)."""
    lines = ["| scene | kind | size | reference: spp a seed, noise | single: raw / corrected | "
             "**multiple (auto): raw / corrected** | mean ratio multiple / single | auto draws with | "
             "ms multiple / single, new set (ratio) | camera move ratio | at 400x300: new set, camera move ratio |",
             "|---|---|---|---|---:|---:|---:|---|---:|---:|---:|"]
    for r in rows:
        m, s = r["renderers"]["auto"], r["renderers"]["single"]
        flag = " **flagged**" if r["flagged"] else ""
        stale = " (STALE reference)" if r["stale"] else ""
        lines.append(
            f"| {r['scene']}{stale} | {r['kind']} | {r['width']}x{r['height']} | {r['spp']}, "
            f"{r['noise']:.3f}{flag} | {s['raw']:.3f} / {s['corrected']:.3f} | "
            f"**{m['raw']:.3f} / {m['corrected']:.3f}** | {m['mean_ratio']:.3f} / {s['mean_ratio']:.3f} | "
            f"{r['auto_draws']} | {m['ms_new_set']:.0f} / {s['ms_new_set']:.0f} "
            f"({m['ms_new_set'] / s['ms_new_set']:.2f}x) | {m['ms_camera_move'] / s['ms_camera_move']:.2f}x | "
            + (f"{_ratio(r['large'], 'ms_new_set'):.2f}x, {_ratio(r['large'], 'ms_camera_move'):.2f}x |"
               if "large" in r else "- |"))
    return "\n".join(lines)


def _ratio(large, key):
    return large["multiple"][key] / large["single"][key]


def renderer_table(rows):
    """Every renderer of one set: raw and corrected error, both mean ratios, both frame times."""
    lines = ["| scene | renderer | raw | corrected | mean ratio (cloud pixels) | mean ratio (image) | "
             "ms new set | ms camera move |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        for name, v in r["renderers"].items():
            label = f"{SINGLE} (single)" if name == "single" else name
            note = "" if v["finite"] else " (non-finite pixels)"
            lines.append(f"| {r['scene']} | {label}{note} | {v['raw']:.3f} | {v['corrected']:.3f} | "
                         f"{v['mean_ratio']:.3f} | {v['image_mean_ratio']:.3f} | {v['ms_new_set']:.1f} | "
                         f"{v['ms_camera_move']:.1f} |")
    return "\n".join(lines)


def summary(rows, goal):
    """Lines on one set: mean and worst corrected error of auto, the scenes over the goal, bias, time."""
    if not rows:
        return ["no scene with a reference"]
    err = [r["renderers"]["auto"]["corrected"] for r in rows]
    over = [(r["scene"], r["renderers"]["auto"]["corrected"]) for r in rows
            if r["renderers"]["auto"]["corrected"] > goal]
    ratios = [r["renderers"]["auto"]["ms_new_set"] / r["renderers"]["single"]["ms_new_set"] for r in rows]
    big = [_ratio(r["large"], "ms_new_set") for r in rows if "large" in r]
    bias = [r["renderers"]["auto"]["mean_ratio"] for r in rows]
    return [f"auto, noise-corrected relative RMSE: mean {np.mean(err):.3f}, largest {max(err):.3f} "
            f"({rows[int(np.argmax(err))]['scene']})",
            f"over {goal:g}: " + (", ".join(f"{n} {e:.3f} (+{e - goal:.3f})" for n, e in over) or "none")
            + f" ({len(over)} of {len(rows)})",
            f"mean ratio over the cloud pixels: {min(bias):.3f} to {max(bias):.3f}",
            f"frame time multiple / single (new set): {min(ratios):.2f}x to {max(ratios):.2f}x, "
            f"{sum(x <= 2.0 for x in ratios)} of {len(rows)} within 2x"
            + (f"; at 400x300 {min(big):.2f}x to {max(big):.2f}x, {sum(x <= 2.0 for x in big)} of {len(big)} "
               "within 2x" if big else ""),
            "references flagged (noise over " f"{scenes.NOISE_GOAL:g}): "
            + (", ".join(f"{r['scene']} {r['noise']:.3f}" for r in rows if r["flagged"]) or "none")]


def header(rows):
    import platform

    refs = {(r["mitsuba"], r["variant"]) for r in rows}
    variants = ", ".join(f"Mitsuba {m} {v}" for m, v in sorted(refs)) or "none"
    cpu = sum(r["reference_cpu_seconds"] for r in rows)
    import subprocess

    def git(*args):
        try:
            return subprocess.run(["git", *args], capture_output=True, text=True, cwd=ROOT, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return "unknown"

    dirty = " (cavis/ has uncommitted changes)" if git("status", "--porcelain", "--", "cavis") else ""
    return [describe().rstrip(),
            f"cavis {metadata.version('cavis')} at commit {git('rev-parse', '--short', 'HEAD')}{dirty}, "
            f"Python {platform.python_version()}",
            f"references: {variants}, every order (render.max_order = None), Russian roulette OFF "
            "(volpath rr_depth = 2**30, cavis.render.mitsuba.NO_ROULETTE), two seeds (1, 2) each the mean of "
            f"chunks; made by benchmarks/multiple/make_references.py in {cpu / 60:.0f} CPU minutes together",
            "noise: rel_rmse(seed 1, seed 2) / 2, the relative RMSE of their mean; corrected = "
            "sqrt(max(raw^2 - noise^2, 0)); mean ratio over the cloud pixels (fast / Mitsuba)",
            "frame times: medians after one untimed frame, new set = caches cleared each frame; "
            "other processes may share the CPU"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=5, help="timed frames per renderer and kind (default 5)")
    parser.add_argument("--names", nargs="*", default=None, help="scenes (default: all)")
    parser.add_argument("--no-sheets", action="store_true", help="write no image sheets")
    parser.add_argument("--no-large", action="store_true",
                        help="skip the frame times of auto at 400x300 (multiple against single)")
    parser.add_argument("--out", default=str(scenes.HERE), help="folder of results.md and results.json")
    parser.add_argument("--references", default=str(scenes.REFERENCES), help="folder of the stored references")
    parser.add_argument("--sheets", default=str(SHEETS), help="folder of the image sheets")
    args = parser.parse_args(argv)
    names = args.names if args.names is not None else list(scenes.CASES)
    out = Path(args.out)
    describe()  # starts the steal-time counters
    rows, missing = [], []
    started = time.perf_counter()
    for name in names:
        case = scenes.CASES[name]
        ref = scenes.read_reference(name, args.references)
        if ref is None:
            missing.append(name)
            print(f"{name}: no stored reference (run make_references.py); left out", flush=True)
            continue
        row = evaluate_case(case, ref, args.frames, None if args.no_large else (400, 300))
        row["mitsuba"], row["variant"], row["commit"] = ref["mitsuba"], ref["variant"], ref["commit"]
        rows.append(row)
        m = row["renderers"]["auto"]
        print(f"{name:16s} noise {row['noise']:.3f}  auto {m['raw']:.3f} / {m['corrected']:.3f}  ratio "
              f"{m['mean_ratio']:.3f}  single {row['renderers']['single']['raw']:.3f}  "
              f"{m['ms_new_set']:.0f} / {row['renderers']['single']['ms_new_set']:.0f} ms", flush=True)
        if not args.no_sheets:
            Path(args.sheets).mkdir(parents=True, exist_ok=True)
            sheet(Path(args.sheets) / f"{name}.png", row)
    lines = header(rows) + [f"evaluated in {time.perf_counter() - started:.0f} s", _load_line()]
    text = ["# Multiple scattering on held-out scenes: results", "", "```", *[x for x in lines if x], "```", ""]
    for which, title in (("training", "Training set (the fit's scenes: NOT an evaluation)"),
                         ("evaluation", "Evaluation set (held out: no part in any fit)")):
        part = [r for r in rows if r["set"] == which]
        text += [f"## {title}", "", table(part), ""]
        text += [f"- {x}" for x in summary(part, scenes.ERROR_GOAL)] + [""]
        text += ["Every renderer:", "", renderer_table(part), ""]
        text += ["Scenes:", ""] + [f"- {r['scene']}: {r['note'] or ''} ({r['state']}; {r['metaballs']} metaballs, "
                                   f"{100 * r['cloud_fraction']:.0f} % cloud pixels; reference "
                                   f"{r['reference_seconds']:.0f} s wall, {r['reference_cpu_seconds']:.0f} CPU s)"
                                   for r in part] + [""]
    if missing:
        text += [f"No reference stored for: {', '.join(missing)}", ""]
    (out / "results.md").write_text("\n".join(text), encoding="utf-8")
    clean = [{k: v for k, v in r.items() if k != "_images"} for r in rows]
    (out / "results.json").write_text(json.dumps({"header": lines, "rows": clean, "missing": missing,
                                                  "error_goal": scenes.ERROR_GOAL,
                                                  "noise_goal": scenes.NOISE_GOAL}, indent=1) + "\n",
                                      encoding="utf-8")
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
