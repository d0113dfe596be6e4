"""How long each interaction of ``cavis explore`` takes, on the paper lattice and beyond.

A script of the checkout, not part of the package: it drives the page with
the tests' browser driver (``tests/explore/browser.py``, loaded by path).

Usage::

    python benchmarks/explore.py [--lattice 80x80x10,256x256x64] [--steps N] [--every K]
                                 [--repeats N] [--no-browser]

Two measurements of each interaction, on a run of the paper scene spread
over each lattice of ``--lattice`` (default the paper's own 80 x 80 x 10;
``256x256x64`` is a research size; :func:`cavis.bench.stats.scaled_scene`), ``--steps``
steps, every ``--every``-th saved:

- **server**: in this process, the :class:`~cavis.explore.session.Explorer`
  setter, then the images it changes rendered and read back and encoded as
  PNG (what the server does before sending), and the plot; each from an
  idle Explorer (its read-ahead done, :meth:`~cavis.explore.session.Explorer.settle`),
  as a user's next interaction finds it. ``step`` is the step next to the
  one shown (read ahead), ``jump`` one 7 saved steps away (read then);
- **browser** (where Chromium and chromedriver are installed): from a key
  press on the page's slider in headless Chromium to the last change of the
  views it affects in the page (``Page.latency`` of the driver), with
  ``cavis explore`` serving in another process.

A bad option is one line on stderr and exit code 2, before any work or
output, as for ``cavis bench``; the goal (benchmarks/goals.py): every
interaction within 500 ms.
"""

from __future__ import annotations

import importlib.util
import io
import math
import signal
import statistics as stat
import sys
import tempfile
import time
from pathlib import Path

from cavis import interrupt
from cavis.automaton import CloudAutomaton, estimate_bytes
from cavis.bench.machine import describe, load_line
from cavis.bench.stats import scaled_scene
from cavis.cli import Parser
from cavis.cli.bench import count, lattice_sizes
from cavis.errors import CavisError, one_line
from cavis.limits import MAX_STEPS
from cavis.run import open_run, write_run

#: the tests' browser driver, which this script loads by path
DRIVER = Path(__file__).resolve().parents[1] / "tests" / "explore" / "browser.py"

#: the paper scene's lattice, the default of ``--lattice``
PAPER = (80, 80, 10)

#: saved steps a ``jump`` moves: not a neighbor of the step shown, so not read ahead
JUMP = 7
#: interaction -> (setter of the Explorer at repeat i, the views it changes)
_SERVER = {
    "step": (lambda e, i: e.set_index(e.index - 1 if e.index else len(e.steps) - 1), ("lattice", "clouds", "plot")),
    "jump": (lambda e, i: e.set_index((e.index + JUMP) % len(e.steps)), ("lattice", "clouds", "plot")),
    "slice": (lambda e, i: e.set_slice("y", (e.slices["y"] + 7) % e.geometry.shape[1]), ("lattice",)),
    "variable": (lambda e, i: e.set_variable(("cld", "age", "combined", "hum")[i % 4]), ("lattice",)),
    "level": (lambda e, i: e.set_level(0.25 + 0.05 * (i % 8)), ("lattice",)),
    "camera": (lambda e, i: e.share_camera(not e.shared_camera), ("clouds",)),
    "turn": (lambda e, i: e.lattice.camera.Azimuth(10), ("lattice",)),
}

#: interaction -> (slider, the views it changes) in the page; the keys go left and right by turns
_BROWSER = {
    "step": ("step", ("lattice", "clouds", "plot", "label")),
    "slice": ("slice_y", ("lattice",)),
    "level": ("level", ("lattice",)),
}


def load_driver(path=DRIVER):
    """The module ``tests/explore/browser.py`` of this checkout (``Page``, ``ServedExplorer``, ``browser_missing``)."""
    spec = importlib.util.spec_from_file_location("cavis_test_browser", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def add_arguments(parser):
    """The script's options."""
    parser.add_argument("--repeats", metavar="N", default=9, help="timed interactions of each kind, >= 3 (default: 9)")
    parser.add_argument("--steps", metavar="N", default=120,
                        help=f"steps of the paper run, in [1, {MAX_STEPS}] (default: 120)")
    parser.add_argument("--every", metavar="K", default=2, help="keep every K-th step, K in [1, N] (default: 2)")
    parser.add_argument("--lattice", metavar="NXxNYxNZ[,...]", default="x".join(map(str, PAPER)),
                        help="comma-separated lattice sizes of the runs (default: 80x80x10, the paper scene; "
                             "e.g. 80x80x10,256x256x64)")
    parser.add_argument("--no-browser", action="store_true", help="only the server-side timings")


def memory_needed(shape):
    """Bytes the benchmark needs at one lattice size, at its peak (an upper bound).

    The automaton writing the run (:func:`cavis.automaton.estimate_bytes`)
    and 256 bytes a cell for the Explorer: the step's variables, the
    metaballs' float64 q, the sun pass's padded convolution and the density
    grid of the isosurface.
    """
    return estimate_bytes(shape, 5) + 256 * math.prod(shape)


def _png(pixels):
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="png")
    return out.getvalue()


def server_times(run, repeats):
    """Median milliseconds of each interaction in ``_SERVER``, and the first view's."""
    from cavis.explore.session import Explorer  # VTK: imported once the options are checked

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
                explorer.settle()
                t = time.perf_counter()
                change(explorer, i)
                for view in views:
                    images[view](explorer)
                times.append(1e3 * (time.perf_counter() - t))
            out[name] = stat.median(times)
    return out


def browser_times(driver, path, repeats):
    """Median milliseconds of each interaction in ``_BROWSER``, in headless Chromium (``driver``: :func:`load_driver`).

    An interaction whose views do not change within the page's timeout
    (the driver's ``Page.latency``, 10 s) once is infinite (printed as a
    timeout), and its repeats end there.
    """
    out = {}
    with driver.ServedExplorer(path) as served, driver.Page(served.url) as page:
        page.wait_views()
        for name, (control, views) in _BROWSER.items():
            keys = ("ARROW_LEFT", "ARROW_RIGHT")  # from the last step, back and forth: each press moves
            try:
                out[name] = stat.median(page.latency(control, keys[i % 2], views) for i in range(repeats))
            except TimeoutError:
                out[name] = math.inf
    return out


def run(args):
    """Run the benchmark and print the table, one per lattice size."""
    repeats = count(args.repeats, "--repeats", 3)
    steps = count(args.steps, "--steps", 1, MAX_STEPS)
    every = count(args.every, "--every", 1, steps, "--steps")
    shapes = lattice_sizes(args.lattice, "--lattice", memory_needed)
    print(describe(("numpy", "vtk", "pyvista", "matplotlib", "trame", "trame-rca", "selenium")))
    missing = None if not args.no_browser else "--no-browser"
    driver = load_driver()
    missing = missing or driver.browser_missing()
    worst = 0.0
    for shape in shapes:
        name = "x".join(map(str, shape))
        with tempfile.TemporaryDirectory(prefix="cavis-bench-explore-") as tmp:
            path = Path(tmp) / f"{name}.nc"
            write_run(path, CloudAutomaton(scene=scaled_scene(shape)), steps, every=every)
            with open_run(path) as ds:
                n = ds.sizes["step"]
                server = server_times(ds, repeats)
            browser = browser_times(driver, path, repeats) if missing is None else {}
        kind = "paper scene" if shape == PAPER else "paper scene spread over"
        print(f"{kind} {name}, {n} saved steps; median of {repeats} interactions, milliseconds")
        print(f"{'interaction':>12} {'server':>8} {'browser':>8}")
        for what in server:
            shown = f"{'-':>8}" if what not in browser else \
                f"{browser[what]:8.0f}" if math.isfinite(browser[what]) else f"{'timeout':>8}"
            print(f"{what:>12} {server[what]:8.0f} {shown}", flush=True)
        worst = max([worst] + [v for k, v in server.items() if k != "first view"] + list(browser.values()))
    if missing:
        print(f"browser: not measured ({missing})")
    slowest = f"{worst:.0f} ms" if math.isfinite(worst) else "a browser timeout"
    print(f"slowest interaction: {slowest}")
    return 0


def main(argv=None):
    """Check the options and run; a bad option is one line and exit code 2, a stop signal one line and 128 + it."""
    interrupt.handle_stop_signals()
    parser = Parser(prog="benchmarks/explore.py", description=__doc__.splitlines()[0].replace("``", ""))
    add_arguments(parser)
    try:
        code = run(parser.parse_args(argv))
    except CavisError as exc:
        print(f"{parser.prog}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", interrupt.received() or signal.SIGINT)
        print(f"{parser.prog}: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return interrupt.exit_code(signum)
    line = load_line()
    if line:
        print(line)
    return code


if __name__ == "__main__":
    sys.exit(main())
