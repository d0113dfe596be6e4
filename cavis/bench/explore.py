"""``cavis bench explore``: how long each interaction of ``cavis explore`` takes on the paper scene.

Two measurements of each interaction, on a run of the built-in paper scene
(80 x 80 x 10; ``--steps`` steps, every ``--every``-th saved):

- **server**: in this process, the :class:`~cavis.explore.session.Explorer`
  setter, then the images it changes rendered and read back and encoded as
  PNG (what the server does before sending), and the plot;
- **browser** (where Chromium and chromedriver are installed): from a key
  press on the page's slider in headless Chromium to the last change of the
  views it affects in the page (:meth:`cavis.explore.browser.Page.latency`),
  with ``cavis explore`` serving in another process.
"""

from __future__ import annotations

import io
import statistics as stat
import tempfile
import time
from pathlib import Path

from ..cli.bench import count
from ..limits import MAX_STEPS
from .machine import describe

TARGET = "target: every interaction within 500 ms"

#: interaction -> (setter of the Explorer at repeat i, the views it changes)
_SERVER = {
    "step": (lambda e, i: e.set_index(e.index - 1 if e.index else len(e.steps) - 1), ("lattice", "clouds", "plot")),
    "slice": (lambda e, i: e.set_slice("y", (e.slices["y"] + 7) % e.geometry.shape[1]), ("lattice",)),
    "variable": (lambda e, i: e.set_variable(("cld", "age", "combined", "hum")[i % 4]), ("lattice",)),
    "level": (lambda e, i: e.set_level(0.25 + 0.05 * (i % 8)), ("lattice",)),
    "camera": (lambda e, i: e.share_camera(not e.shared_camera), ("clouds",)),
}

#: interaction -> (slider, the views it changes) in the page; the keys go left and right by turns
_BROWSER = {
    "step": ("step", ("lattice", "clouds", "plot", "label")),
    "slice": ("slice_y", ("lattice",)),
    "level": ("level", ("lattice",)),
}


def add_arguments(parser):
    """Options of ``cavis bench explore``."""
    parser.add_argument("--repeats", metavar="N", default=9, help="timed interactions of each kind, >= 3 (default: 9)")
    parser.add_argument("--steps", metavar="N", default=120,
                        help=f"steps of the paper run, in [1, {MAX_STEPS}] (default: 120)")
    parser.add_argument("--every", metavar="K", default=2, help="keep every K-th step, K in [1, N] (default: 2)")
    parser.add_argument("--no-browser", action="store_true", help="only the server-side timings")


def _png(pixels):
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="png")
    return out.getvalue()


def server_times(run, repeats):
    """Median milliseconds of each interaction in ``_SERVER``, and the first view's."""
    from ..explore.session import Explorer

    images = {"lattice": lambda e: _png(e.lattice_image()), "clouds": lambda e: _png(e.clouds_image()),
              "plot": lambda e: e.plot_png()}
    out = {}
    with Explorer(run) as explorer:
        t = time.perf_counter()
        for view in images.values():
            view(explorer)
        out["first view"] = 1e3 * (time.perf_counter() - t)
        for name, (change, views) in _SERVER.items():
            times = []
            for i in range(repeats):
                t = time.perf_counter()
                change(explorer, i)
                for view in views:
                    images[view](explorer)
                times.append(1e3 * (time.perf_counter() - t))
            out[name] = stat.median(times)
    return out


def browser_times(path, repeats):
    """Median milliseconds of each interaction in ``_BROWSER``, in headless Chromium."""
    from ..explore.browser import Page, ServedExplorer

    out = {}
    with ServedExplorer(path) as served, Page(served.url) as page:
        page.wait_views()
        for name, (control, views) in _BROWSER.items():
            keys = ("ARROW_LEFT", "ARROW_RIGHT")  # from the last step, back and forth: each press moves
            out[name] = stat.median(page.latency(control, keys[i % 2], views) for i in range(repeats))
    return out


def run(args):
    """Run the benchmark and print the table."""
    from ..automaton import CloudAutomaton
    from ..explore.browser import browser_missing
    from ..run import open_run, write_run
    from ..scene import default_scene

    repeats = count(args.repeats, "--repeats", 3)
    steps = count(args.steps, "--steps", 1, MAX_STEPS)
    every = count(args.every, "--every", 1, steps, "--steps")
    print(describe(("numpy", "vtk", "pyvista", "matplotlib", "trame", "trame-rca", "selenium")))
    missing = None if not args.no_browser else "--no-browser"
    missing = missing or browser_missing()
    with tempfile.TemporaryDirectory(prefix="cavis-bench-explore-") as tmp:
        path = Path(tmp) / "paper.nc"
        write_run(path, CloudAutomaton(scene=default_scene()), steps, every=every)
        with open_run(path) as ds:
            n = ds.sizes["step"]
            server = server_times(ds, repeats)
        browser = browser_times(path, repeats) if missing is None else {}
    print(f"paper scene 80x80x10, {n} saved steps; median of {repeats} interactions, milliseconds")
    print(f"{'interaction':>12} {'server':>8} {'browser':>8}")
    for name in server:
        shown = f"{browser[name]:8.0f}" if name in browser else f"{'-':>8}"
        print(f"{name:>12} {server[name]:8.0f} {shown}")
    if missing:
        print(f"browser: not measured ({missing})")
    worst = max([v for k, v in server.items() if k != "first view"] + list(browser.values()))
    print(f"{TARGET}: slowest {worst:.0f} ms ({'met' if worst <= 500 else 'NOT met'})")
    return 0
