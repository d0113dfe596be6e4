"""``cavis explore RUN.nc | SCENE.toml --steps N``: explore a run in a web browser."""

from __future__ import annotations

import argparse
import contextlib
import ipaddress
import os
import shutil
import sys
import tempfile
from pathlib import Path

from .. import interrupt
from ..automaton import CloudAutomaton
from ..errors import CavisError, CavisFailure
from ..explore import require_trame
from ..explore.app import LOOPBACK, ExplorerApp, free_port
from ..explore.session import Explorer
from ..run import open_run, write_run
from ..run.legacy import is_npz
from ..run.reader import not_a_run
from ..scene import load_scene
from . import VERBS
from ._options import integer, step_bar

DESCRIPTION = """\
Explore a run interactively in a web browser: a time slider (and play), slices
of the lattice at x, y and z with the variable they show (combined, hum, act,
cld, ext, age), the metaball density isosurface at a chosen level, the clouds
of the step rendered on the server, and the cloud cover and count against
time with a marker at the step.

  cavis explore RUN.nc [--port P] [--host ADDRESS]
      a run file of cavis simulate --out RUN.nc (every saved step)
  cavis explore SCENE.toml --steps N [--save-every K] [--port P] [--host ADDRESS]
      simulates the scene first (N steps, every K-th kept, default every one),
      with a progress bar, into a temporary run file (in a new folder of
      TMPDIR, removed when the command ends, however it ends)

The URL is printed once the server listens; it serves until Ctrl-C. The
server listens on the loopback address (127.0.0.1) unless --host names
another: the application has NO AUTHENTICATION, so anyone who can reach a
non-loopback address can use it. Bad input (a missing or damaged run file, a
busy port) is reported in one line with exit code 2 before the server starts.
Needs the optional dependencies: pip install 'cavis[explore]'.
"""


def add_parser(sub, words=None):
    p = sub.add_parser("explore", help=VERBS["explore"],
                       description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", metavar="RUN.nc|SCENE.toml", help="a run file, or a scene to simulate first")
    p.add_argument("--steps", metavar="N", help="with a scene: steps to simulate (required)")
    p.add_argument("--save-every", metavar="K", help="with a scene: keep every K-th step (default: 1)")
    p.add_argument("--port", metavar="P", help="port to listen on (default: a free one)")
    p.add_argument("--host", metavar="ADDRESS", default=None,
                   help="address to listen on (default: 127.0.0.1, this machine only; another address "
                        "makes the app, which has no authentication, reachable from elsewhere)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar while simulating")
    p.set_defaults(func=run)


def _is_loopback(host):
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def run(args):
    source = Path(args.source)
    scene_file = source.suffix.lower() == ".toml"
    if scene_file and args.steps is None:
        raise CavisError(f"{args.source}: a scene is simulated first: give --steps N")
    if not scene_file:
        if is_npz(source):
            raise not_a_run(repr(args.source))
        for flag, value in (("--steps", args.steps), ("--save-every", args.save_every)):
            if value is not None:
                raise CavisError(f"{flag} applies to a scene (SCENE.toml); a run file has its steps")
    steps = integer(args.steps, "--steps", 1) if scene_file else None
    every = integer(args.save_every, "--save-every", 1) if args.save_every is not None else 1
    port = integer(args.port, "--port", 0) if args.port is not None else None
    if port is not None and port > 65535:
        raise CavisError(f"--port must be <= 65535, got {port}")
    if args.host is not None and not args.host.strip():
        raise CavisError("--host must name an address (e.g. 127.0.0.1 or 0.0.0.0), got an empty one")
    host = LOOPBACK if args.host is None else args.host
    require_trame()
    port = free_port(host, port)  # a busy port or an unknown address: before any work
    if scene_file:
        scene = load_scene(source)
        with _simulated(scene, steps, every, args) as ds:
            return _serve(ds, args.source, host, port)
    with open_run(source) as ds:
        return _serve(ds, source.name, host, port)


@contextlib.contextmanager
def _simulated(scene, steps, every, args):
    """The run of ``scene`` over ``steps`` steps (every ``every``-th saved), in a temporary file while in use."""
    with _scratch_folder() as tmp:
        path = tmp / "run.nc"
        with step_bar(steps, args, desc="simulating") as bar:
            write_run(path, CloudAutomaton(scene=scene), steps, every=every,
                      progress=lambda done, total: bar.update(done - bar.n))
        with open_run(path) as ds:
            yield ds


@contextlib.contextmanager
def _scratch_folder():
    """A new folder ``cavis-explore-XXXX`` in TMPDIR, removed on leaving, whatever stops the command.

    The folder is made and removed with the stop signals held off, so a
    signal never lands between its making and the ``try`` that removes it,
    nor in the middle of its removal. TMPDIR is used as given: a folder
    there that cannot be made is a one-line failure, not a silent fallback
    to another folder (as :func:`tempfile.gettempdir` does).
    """
    parent = os.environ.get("TMPDIR") or tempfile.gettempdir()
    tmp = None
    try:
        with interrupt._blocked():
            try:
                tmp = Path(tempfile.mkdtemp(prefix="cavis-explore-", dir=parent))
            except OSError as exc:
                raise CavisFailure(f"cannot make a temporary folder in {parent!r} (TMPDIR): "
                                   f"{exc.strerror or exc}") from None
        yield tmp
    finally:
        if tmp is not None:
            with interrupt._blocked():
                shutil.rmtree(tmp, ignore_errors=True)


def _serve(ds, title, host, port):
    with contextlib.ExitStack() as stack:
        with interrupt.deferred():  # VTK ends the process if a stop signal's exception leaves its callbacks
            explorer = stack.enter_context(Explorer(ds))
            app = ExplorerApp(explorer, title=f"cavis explore: {title}")
        if not _is_loopback(host):
            print(f"cavis explore: listening on {host}: reachable from other machines, and the app has "
                  "no authentication", file=sys.stderr)

        def ready(url):
            print(f"cavis explore: serving {url} (Ctrl-C to stop)", flush=True)

        app.serve(host, port, ready=ready)
    return 0
