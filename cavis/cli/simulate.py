"""``cavis simulate``: run the cloud automaton and save its state, or its run as a netCDF file."""

from __future__ import annotations

import argparse
import math
import shlex
import warnings
from pathlib import Path

import numpy as np

from ..atomic import atomic_set, check_output_file
from ..automaton import CloudAutomaton, estimate_bytes
from ..automaton.bitplane import words_per_row
from ..automaton.io import inspect_state, load_state, pack_state, save_packed_series, save_state, state_seed
from ..automaton.rules import BOUNDARIES
from ..errors import CavisError, CavisWarning
from ._options import integer, shown
from ..limits import available_memory, check_seed, check_steps, check_t_ext, gib
from ..run import SEEDED, saved_steps, write_run
from ..run.schema import DENSITY, VARIABLES
from ..scene import default_scene, load_scene
from . import VERBS

DESCRIPTION = """\
Run the cloud automaton N steps and save the final state (OUT.npz) or the
run (RUN.nc).

  cavis simulate --init STATE.npz --steps N [--t-ext T] [--boundary B] --out OUT.npz
      start from a saved state; without --scene every probability is 0 and
      the run is deterministic
  cavis simulate --scene SCENE.toml --steps N --out OUT.npz [--save-every K]
      the scene gives shape, T_ext, boundary, seed and the control points
      (neither --init nor --scene: the built-in paper scene, 80 x 80 x 10)
  cavis simulate --scene SCENE.toml --steps N --out RUN.nc [--save-every K]
      a run file: the states of steps 0, K, 2K, ... and N. Without
      --save-every every step is kept, as tracking clouds and their
      lifetimes needs (cavis stats); where the run file, built in memory
      and written at the end, could outgrow half the memory available, the
      smallest K that fits is taken instead and a warning says so

--t-ext, --boundary and --seed override the scene's values. With both --init
and --scene the state's shape must be the scene's. With --init and no seed
(neither --seed nor the scene's seeding.seed) the seed is derived from the
state's contents (a hash), so one command gives the same files every time.

State files (--init, --out): one .npz with boolean arrays hum, act, cld, ext
of one shape (nx, ny, nz) and optionally an integer array age (0 where
absent); the output always holds age (uint16).

Run file (--out RUN.nc): a netCDF-4 file (CF conventions) with variables
hum, act, cld, ext (uint8 0/1) and age (uint16) on dimensions (step, z, y, x),
coordinates step, time (seconds: step / animation.steps_per_second) and x, y,
z (world units: origin + spacing * index), and the effective scene (TOML) in
its attribute "scene": one scene and seed give the same file. Read it with
cavis.open_run or xarray.open_dataset; its step 0 is --init's state if given.

Series file (.npz --out, --save-every K): the states at steps 0, K, 2K, ...
<= N in one compressed .npz (default: OUT with the suffix .series.npz):
"format" ("cavis-series-1"), "shape" (nx, ny, nz), "steps" (m,),
hum/act/cld/ext as packed uint64 bit-planes (m, nz, ny, ceil(nx/64)) (cell x
is bit x % 64 of word x // 64), "age" as packed bit-planes (m, nb, nz, ny,
ceil(nx/64)) of its binary digits. Read it with cavis.automaton.load_series.

Bad input is reported in one line with exit code 2, before anything is
written. Files are written atomically, a state and its series together: a
failed or interrupted run leaves both as they were.
"""


def add_parser(sub, words=None):
    p = sub.add_parser(
        "simulate",
        help=VERBS["simulate"],
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    # values are checked in run(), so that every bad input is one line and exit code 2
    p.add_argument("--init", metavar="STATE.npz", help="start from this state")
    p.add_argument("--scene", metavar="SCENE.toml", help="scene file (default: the built-in paper scene)")
    p.add_argument("--steps", metavar="N", help="number of steps (>= 0), required")
    p.add_argument("--t-ext", metavar="T", help="cloud lifetime T_ext (>= 0)")
    p.add_argument("--boundary", metavar="B", help=f"boundary: {' or '.join(BOUNDARIES)}")
    p.add_argument("--seed", metavar="SEED",
                   help="random seed (integer; default: the scene's, else with --init one derived from the "
                        "state, else a fresh one)")
    p.add_argument("--out", metavar="OUT.npz|RUN.nc",
                   help="where to write the final state (.npz) or the run (.nc), required")
    p.add_argument("--save-every", metavar="K",
                   help="keep the state of every K-th step (K >= 1; default for a run file 1, what tracking "
                        "needs, for an .npz only the final state)")
    p.add_argument("--density", action="store_true",
                   help="a run file also stores each saved state's metaball density at the lattice points "
                        "(variable density, float32)")
    p.add_argument("--series", metavar="SERIES.npz",
                   help="series file of --save-every with an .npz --out (default: OUT.series.npz)")
    p.set_defaults(func=run)


def run_state_bytes(shape, density=False):
    """Most bytes one saved state takes in a run file as it is built in memory: uncompressed (an upper bound)."""
    dtypes = [dtype for dtype, _ in VARIABLES.values()] + ([DENSITY[0]] if density else [])
    return math.prod(shape) * sum(np.dtype(dtype).itemsize for dtype in dtypes)


def _default_every(shape, steps, density=False):
    """``--save-every`` of a run file given none: 1, or the smallest K whose states fit in half the memory available."""
    room = available_memory() // 2
    every = 1
    while every < max(steps, 1) and len(saved_steps(0, steps, every)) * run_state_bytes(shape, density) > room:
        every *= 2
    if every > 1:
        warnings.warn(f"saving the state every {every} steps (--save-every {every}): the run file of every step could "
                      f"need up to {gib(len(saved_steps(0, steps, 1)) * run_state_bytes(shape, density))} of memory, "
                      f"more than half the {gib(2 * room)} available", CavisWarning, stacklevel=2)
    return every


def _check_memory(shape, t_ext, *, snapshots, run_states, loading, controls, density=False):
    nx, ny, nz = shape
    cells = nx * ny * nz
    need = estimate_bytes(shape, t_ext)
    if loading:
        need += 5 * cells  # the state file's arrays as loaded
    if controls:
        need += 48 * cells  # the probability field on its support (at most every cell)
    need += snapshots * (4 + max(1, t_ext).bit_length()) * words_per_row(nx) * ny * nz * 8  # packed series
    need += run_states * run_state_bytes(shape, density)  # a run file, built in memory
    have = available_memory()
    if need > have:
        raise CavisError(
            f"lattice {nx}x{ny}x{nz} needs about {gib(need)} of memory, only {gib(have)} available"
        )


def _command_line(args):
    """The command line of ``args`` (the options given, in a fixed order), for the run's ``history``.

    A file name that is not UTF-8 is given with U+FFFD (netCDF text is UTF-8).
    """
    words = ["cavis", "simulate"]
    for name in ("init", "scene", "steps", "t_ext", "boundary", "seed", "save_every", "out"):
        value = getattr(args, name, None)
        if value is not None:
            words += ["--" + name.replace("_", "-"), shown(str(value))]
    if getattr(args, "density", False):
        words.append("--density")
    return shlex.join(words)


def run(args):
    if args.steps is None:
        raise CavisError("--steps N is required")
    if args.out is None:
        raise CavisError("--out OUT.npz (or RUN.nc) is required")
    steps = check_steps(integer(args.steps, "--steps", 0), "--steps")
    t_ext = None if args.t_ext is None else integer(args.t_ext, "--t-ext", 0)
    seed = None if args.seed is None else check_seed(integer(args.seed, "--seed", 0), "--seed")
    every = None if args.save_every is None else check_steps(integer(args.save_every, "--save-every", 1),
                                                             "--save-every")
    if args.boundary is not None and args.boundary not in BOUNDARIES:
        raise CavisError(f"unknown boundary {args.boundary!r} (known: {', '.join(BOUNDARIES)})")
    out = Path(args.out)
    check_output_file(out, suffixes=(".npz", ".nc"), what="--out")
    as_run = out.suffix.lower() == ".nc"
    series = None
    if args.density and not as_run:
        raise CavisError("--density is for a run file (--out RUN.nc); an .npz holds the automaton's bits only")
    if as_run:
        if args.series:
            raise CavisError("--series is for an .npz --out; a .nc run file holds every saved step itself")
    elif every is not None:
        series = Path(args.series) if args.series else out.with_name(out.name.removesuffix(".npz") + ".series.npz")
        check_output_file(series, suffixes=(".npz",), what="--series")
        if series.resolve() == out.resolve():
            raise CavisError("--series must differ from --out")
    elif args.series:
        raise CavisError("--series needs --save-every K")

    scene = load_scene(args.scene) if args.scene else (None if args.init else default_scene())
    if args.init:
        shape = inspect_state(args.init)
        if scene is not None and tuple(scene.lattice.shape) != shape:
            raise CavisError(
                f"state {args.init!r} has shape {shape}, the scene's lattice.shape is {tuple(scene.lattice.shape)}"
            )
    else:
        shape = tuple(scene.lattice.shape)
    effective_t_ext = t_ext if t_ext is not None else (scene.lattice.t_ext if scene else 0)
    check_t_ext(effective_t_ext, "--t-ext" if t_ext is not None else "scene: lattice.t_ext")
    if as_run and every is None:
        every = _default_every(shape, steps, args.density)
    _check_memory(
        shape,
        effective_t_ext,
        snapshots=0 if every is None or as_run else steps // every + 1,
        run_states=len(saved_steps(0, steps, every)) if as_run else 0,
        density=args.density,
        loading=bool(args.init),
        controls=bool(scene and scene.seeding.control),
    )

    initial = load_state(args.init) if args.init else None
    if initial is not None and seed is None and (scene is None or scene.seeding.seed is None):
        seed = state_seed(initial)  # the same command gives the same files
    ca = CloudAutomaton(shape, t_ext=t_ext, boundary=args.boundary, seed=seed, scene=scene)
    if initial is not None:
        ca.set_state(**initial)
    if as_run:
        initial = f"the state file {args.init!r}" if args.init else SEEDED
        state = write_run(out, ca, steps, every=every, history=_command_line(args), initial_state=initial,
                          density=args.density)
        wrote = f"wrote {len(saved_steps(0, steps, every))} states to {shown(out)}"
        state = {name: value.transpose(2, 1, 0) for name, value in state.items()}  # (nx, ny, nz)
    else:
        kept_steps, kept = [], []
        for t in range(steps + 1):
            if t:
                ca.step()
            if every is not None and t % every == 0:
                kept_steps.append(t)
                kept.append(pack_state(ca.state()))
        state = ca.state()
        with atomic_set():  # the state and its series, or neither
            if series is not None:
                save_packed_series(series, shape, kept_steps, kept)
            save_state(out, state)
        wrote = f"wrote {shown(out)}" + (f" and {len(kept)} states to {shown(series)}" if series is not None else "")
    cover = float(state["cld"].any(axis=2).mean())
    print(
        f"cavis simulate: {steps} steps of {'x'.join(map(str, shape))} (T_ext {ca.t_ext}, {ca.boundary}): "
        f"{int(state['cld'].sum())} cloud cells, cloud cover {100 * cover:.1f} %; {wrote}"
    )
    return 0
