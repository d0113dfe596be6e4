"""Error metrics, the Pareto front and the files of ``cavis bench render``.

Errors of an image against the ground truth:

``rel_rmse``
    ``sqrt(mean((L - L_gt)^2)) / sqrt(mean(L_gt^2))`` over all pixels and
    channels of the *linear* radiance.
``psnr``, ``ssim``
    scikit-image's ``peak_signal_noise_ratio`` and ``structural_similarity``
    (``channel_axis=2``, data range 255) of the sRGB 8-bit images
    (:func:`cavis.render.image.to_srgb8` with the scene's exposure).
"""

from __future__ import annotations

import csv
import json

import numpy as np

from ..atomic import atomic_path
from ..render.image import to_srgb8

#: the columns of the benchmark's CSV table, in order
COLUMNS = ("scene", "config", "renderer", "time_ms", "rel_rmse", "psnr", "ssim", "pareto", "note")


def rel_rmse(image, reference):
    """Relative RMSE of linear radiance; 0 for two black images, inf for a black reference only."""
    a, b = np.asarray(image, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    num = float(np.sqrt(np.mean((a - b) ** 2)))
    den = float(np.sqrt(np.mean(b * b)))
    if den == 0.0:
        return 0.0 if num == 0.0 else float("inf")
    return num / den


def image_errors(image, reference, exposure):
    """``(rel_rmse, psnr, ssim)`` of ``image`` against ``reference`` (both linear (H, W, 3))."""
    from skimage.metrics import peak_signal_noise_ratio, structural_similarity

    a, b = to_srgb8(image, exposure), to_srgb8(reference, exposure)
    with np.errstate(divide="ignore"):
        psnr = float(peak_signal_noise_ratio(b, a, data_range=255)) if np.any(a != b) else float("inf")
    ssim = float(structural_similarity(b, a, channel_axis=2, data_range=255, win_size=min(7, *a.shape[:2]) | 1))
    return rel_rmse(image, reference), psnr, ssim


def pareto_front(times, errors):
    """Mask of the points no other point beats in both time and error (ties kept).

    Parameters
    ----------
    times, errors : array_like
        (n,) each; smaller is better.

    Returns
    -------
    numpy.ndarray of bool
    """
    t, e = np.asarray(times, dtype=float), np.asarray(errors, dtype=float)
    front = np.ones(len(t), dtype=bool)
    for i in range(len(t)):
        beaten = (t <= t[i]) & (e <= e[i]) & ((t < t[i]) | (e < e[i]))
        front[i] = not beaten.any()
    return front


def write_csv(path, rows):
    """Write the result rows (dicts with :data:`~cavis.bench._report.COLUMNS`)."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k, "") for k in COLUMNS})


def write_json(path, report):
    """Write the whole report as JSON: the machine, the scenes (size, the reference's noise), the rows, the scaling.

    The numbers only, for a script of the user's own to judge (the project's
    goals are judged so by ``benchmarks/goals.py`` in its checkout).
    """
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


def markdown_table(rows):
    """The rows as a Markdown table (Pareto points in bold)."""
    lines = ["| scene | configuration | time / frame (ms) | rel. RMSE | PSNR (dB) | SSIM | note |",
             "|---|---|---:|---:|---:|---:|---|"]
    for r in rows:
        name = f"**{r['config']}**" if r.get("pareto") else r["config"]
        lines.append(f"| {r['scene']} | {name} | {r['time_ms']:.1f} | {r['rel_rmse']:.4f} | "
                     f"{r['psnr']:.1f} | {r['ssim']:.3f} | {r.get('note', '')} |")
    return "\n".join(lines)


def _pyplot():
    """matplotlib's pyplot, drawing off screen (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi):
    """Write ``fig`` to ``path`` as a PNG of ``dpi``, atomically, and close it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    _pyplot().close(fig)


def plot_pareto(path, scene_rows, title):
    """Log-log time against relative RMSE of one scene's rows, the Pareto front joined."""
    plt = _pyplot()
    t = np.array([r["time_ms"] for r in scene_rows])
    e = np.maximum(np.array([r["rel_rmse"] for r in scene_rows]), 1e-6)
    front = np.array([bool(r["pareto"]) for r in scene_rows])
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    colors = {"numpy": "tab:blue", "vtk": "tab:orange", "numpy-march": "tab:purple", "vtk-march": "tab:red",
              "auto": "black", "add_volume": "tab:green"}
    for rend, c in colors.items():
        m = np.array([r["renderer"] == rend for r in scene_rows])
        if m.any():
            ax.scatter(t[m], e[m], color=c, label=rend, zorder=3)
    order = np.argsort(t[front])
    ax.plot(t[front][order], e[front][order], "k--", lw=1, label="Pareto front", zorder=2)
    for r, ti, ei in zip(scene_rows, t, e):
        ax.annotate(r["config"], (ti, ei), fontsize=6, xytext=(3, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median time per frame (ms)")
    ax.set_ylabel("relative RMSE of linear radiance vs ground truth")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path, 110)


def plot_images(path, reference, images, exposure, title, reference_name="ground truth"):
    """The reference (``reference_name``) and each image with its per-pixel error map (``|L - L_gt|`` summed over RGB)."""
    plt = _pyplot()
    n = len(images)
    fig, axes = plt.subplots(2, n + 1, figsize=(2.6 * (n + 1), 4.4), squeeze=False)
    ref = np.asarray(reference, dtype=np.float64)
    scale = max(float(ref.sum(axis=2).max()), 1e-12)
    axes[0, 0].imshow(to_srgb8(reference, exposure))
    axes[0, 0].set_title(reference_name, fontsize=7)
    axes[1, 0].axis("off")
    for k, (label, image) in enumerate(images.items(), start=1):
        axes[0, k].imshow(to_srgb8(image, exposure))
        axes[0, k].set_title(label, fontsize=6)
        err = np.abs(np.asarray(image, dtype=np.float64) - ref).sum(axis=2) / scale
        im = axes[1, k].imshow(err, cmap="magma", vmin=0.0, vmax=0.25)
        axes[1, k].set_title(f"|error| / max (rel. RMSE {rel_rmse(image, reference):.3f})", fontsize=6)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    fig.subplots_adjust(right=0.93)
    fig.colorbar(im, cax=fig.add_axes([0.945, 0.12, 0.008, 0.3]))  # beside the grid, not in it
    fig.suptitle(title, fontsize=9)
    _save(fig, path, 100)


def plot_scaling(path, fractions, frac_ms, sizes, size_ms, title):
    """Frame time against cloud fraction and against image size (two log-log panels)."""
    plt = _pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.8))
    for label, ms in frac_ms.items():
        a.plot(100 * np.asarray(fractions), ms, "o-", label=label)
    a.set_xlabel("cloud cells (% of the lattice)")
    for label, ms in size_ms.items():
        b.plot([w * h for w, h in sizes], ms, "o-", label=label)
    b.set_xlabel("pixels")
    for ax in (a, b):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel("median time per frame (ms)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    _save(fig, path, 110)


def plot_sweep(path, x, errors, xlabel, threshold, title, labels=None):
    """Relative RMSE against one scene parameter, one line per configuration, "auto"'s threshold marked.

    Parameters
    ----------
    x : sequence of float
        Where each point sits (log axis): the parameter, or "auto"'s estimate.
    errors : dict
        Configuration label -> relative RMSE per point.
    xlabel : str
    threshold : float
        "auto"'s threshold on the x axis.
    labels : sequence of str, optional
        A note at each x (e.g. the parameter when x is the estimate).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for label, e in errors.items():
        auto = label == "auto"
        ax.plot(x, np.maximum(e, 1e-6), "o-", label=label, color="black" if auto else None, lw=2.5 if auto else 1.2,
                zorder=3 if auto else 2)
    ax.axvline(threshold, color="grey", ls=":", lw=1)
    ax.text(threshold, 0.03, f" auto's threshold {threshold:.3g}", transform=ax.get_xaxis_transform(), fontsize=7,
            rotation=90, va="bottom", color="grey")
    ax.axhline(0.10, color="tab:red", ls="--", lw=0.8)
    ax.axhline(0.05, color="tab:red", ls=":", lw=0.8)
    if labels is not None:
        for xi, text in zip(x, labels):
            ax.text(xi, 0.97, text, transform=ax.get_xaxis_transform(), fontsize=6, rotation=90, ha="center", va="top")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("relative RMSE of linear radiance vs ground truth")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="center right")
    fig.tight_layout()
    _save(fig, path, 110)
