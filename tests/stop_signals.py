"""The stop-signal trials' helpers: Ctrl-C, SIGTERM and SIGHUP at random moments never change an earlier output.

Each verb that writes (``simulate --out RUN.nc``, ``stats``, ``view``,
``render``) first makes a complete output, then runs again over it with
other inputs while a stop signal arrives at a random moment: delays are
spread evenly (one random delay in each of ``TRIALS`` equal slices) from 0 s
to past the command's measured end, so they land in the interpreter's
start-up, the imports, the work and the final rename; the signals cycle
through SIGINT, SIGTERM and SIGHUP. The trials run in chunks of three (one
of each signal), a test each (:func:`run_chunk`), so that the suite shows
progress every few seconds and a failure names the moments it hit. The
tests are ``tests/test_stop_signals*.py``, three files (the writers, the
GL writers, explore) so that the workers share them. A trial either

- was stopped: exit 128 + the signal's number with exactly one line
  ``cavis: interrupted (SIGxxx)`` (or killed by the signal, with nothing
  said, before Python installed its handlers), no traceback and no
  ``Exception ignored``, and the folder exactly as before: no byte changed,
  nothing left beside it; or
- had finished: exit 0 and the folder exactly the new result (as a run of
  the same command into a fresh folder leaves it), nothing else.

``cavis render`` keeps the frames it completed, by design, so that a rerun
resumes: an interrupted render may add whole frames of the new run (each
the same bytes as the reference's) and nothing else; every earlier file is
unchanged, the video included, except the manifest once every new frame is
whole (it is written before the video, and is then the new run's).

``cavis explore`` writes no output; stopped while it simulates a scene it
must leave no ``cavis-explore-XXXX`` folder in TMPDIR, and stopped while it
serves (it prints its URL, then serves until Ctrl-C) it exits as any other
verb: 128 + the signal's number, one line.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import pytest

from faults import STOP_SIGNALS, default_stop_signals, snapshot
from test_pipeline import SMALL, write_scene

#: trials per verb (at least 20, a multiple of the three signals)
TRIALS = 21
#: trials a test runs: one of each signal
CHUNK = len(STOP_SIGNALS)
#: the chunks of a verb's trials, a test each
CHUNKS = range(TRIALS // CHUNK)
#: delays reach this many times the command's measured duration
PAST_THE_END = 1.3

LOCK = ".cavis-lock"


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------
def spread(n, high, seed):
    """``n`` (delay, signal) pairs: one random delay in each of ``n`` equal slices of [0, high] s."""
    rng = random.Random(seed)
    return [(high * (i + rng.random()) / n, STOP_SIGNALS[i % len(STOP_SIGNALS)]) for i in range(n)]


def timed(args, cwd=None, env=None, timeout=120):
    """Run ``cavis ARGS`` to its end; returns its wall time in seconds (asserting exit 0)."""
    start = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "cavis", *map(str, args)], capture_output=True, text=True,
                         cwd=cwd, env=env, timeout=timeout)
    assert run.returncode == 0, run.stderr
    return time.monotonic() - start


class Stopped:
    """What a command sent a stop signal did: ``code``, ``out``, ``err``, ``finished`` (exited before the signal)."""

    def __init__(self, code, out, err, finished, serving):
        self.code, self.out, self.err, self.finished, self.serving = code, out, err, finished, serving

    def __repr__(self):
        return f"Stopped(code={self.code}, finished={self.finished}, serving={self.serving}, err={self.err!r})"


def stop(args, *, delay, signum, cwd=None, env=None, after=None, timeout=90):
    """Start ``cavis ARGS`` and send ``signum`` ``delay`` s after it started (or after ``after`` shows on stdout).

    Returns a :class:`Stopped`; ``serving`` says whether ``after`` (or
    ``"serving "``) had been printed when the signal was sent.
    """
    proc = subprocess.Popen([sys.executable, "-m", "cavis", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd, env=env, preexec_fn=default_stop_signals)
    lines, seen = [], threading.Event()
    marker = after or "serving "

    def read():
        for line in proc.stdout:
            lines.append(line)
            if marker in line:
                seen.set()

    errors = []
    readers = [threading.Thread(target=read, daemon=True),
               threading.Thread(target=lambda: errors.append(proc.stderr.read()), daemon=True)]
    for reader in readers:
        reader.start()
    try:
        if after is not None:
            assert seen.wait(timeout), f"{marker!r} never printed"
        time.sleep(delay)
        finished = proc.poll() is not None
        serving = seen.is_set()
        if not finished:
            proc.send_signal(signum)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"cavis {' '.join(map(str, args))} still running {timeout} s after {signum!r}")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    for reader in readers:
        reader.join(10)
    return Stopped(proc.returncode, "".join(lines), "".join(errors), finished, serving)


def _class_bodies(module):
    """The names of the classes ``module`` defines at its top level: their bodies run as frames of those names."""
    tree = ast.parse(Path(importlib.util.find_spec(module).origin).read_text())
    return {node.name for node in tree.body if isinstance(node, ast.ClassDef)}


#: the frames of a traceback that can end in a KeyboardInterrupt before cavis's handlers are in place: the
#: package's first statements (up to the call of hold_at_start) and cavis.interrupt's imports (the bodies of
#: its classes too), is_command and hold_at_start itself (a SIGINT between its call and its signal.signal)
START_UP_FRAMES = {"interrupt.py": {"<module>", "is_command", "hold_at_start", *_class_bodies("cavis.interrupt")},
                   "__init__.py": {"<module>"}}
FRAME = re.compile(r'^\s*File "(?P<path>[^"]*)", line (?P<line>\d+), in (?P<name>\S+)')


def hold_line():
    """The line of ``cavis/__init__.py`` that calls :func:`cavis.interrupt.hold_at_start`."""
    import cavis

    source = Path(cavis.__file__).read_text().splitlines()
    return next(i for i, text in enumerate(source, 1) if text.strip() == "_interrupt.hold_at_start()")


def before_cavis(result, signum):
    """Whether a SIGINT landed before cavis could take it over: in the interpreter's start-up.

    Python's own handler is in place until ``import cavis`` installs cavis's
    (:func:`cavis.interrupt.hold_at_start`, its first statements): a Ctrl-C
    there is CPython's ``Fatal Python error: init_import_site`` (exit 1) or a
    ``KeyboardInterrupt`` traceback (killed by SIGINT) whose frames of cavis
    are all in :data:`START_UP_FRAMES`, and in ``cavis/__init__.py`` no
    later than the call of ``hold_at_start``. Nothing of cavis ran, so
    nothing can have been written.
    """
    if signum != signal.SIGINT or result.code not in (1, -signal.SIGINT):
        return False
    lines = result.err.strip().splitlines()
    if not lines or lines[-1] != "KeyboardInterrupt":
        return False
    if result.code == 1 and not lines[0].startswith("Fatal Python error: init_import_site"):
        return False
    package = f"{os.sep}cavis{os.sep}"
    for line in lines:
        frame = FRAME.match(line)
        if frame is None or package not in frame["path"]:
            continue
        inside = frame["path"].rsplit(package, 1)[1]
        if frame["name"] not in START_UP_FRAMES.get(inside, ()):
            return False
        if inside == "__init__.py" and int(frame["line"]) > hold_line():
            return False
    return True


def check_said(result, signum):
    """A stopped command's exit code and stderr; returns True when it was interrupted, False when it finished."""
    err = result.err
    if before_cavis(result, signum):
        return True
    assert "Traceback" not in err and "Exception ignored" not in err, result
    if result.code == 0:
        return False
    lines = err.strip().splitlines()
    name = signal.Signals(signum).name
    if result.code == 128 + signum:
        assert lines == [f"cavis: interrupted ({name})"], result
    else:
        # killed by the signal before Python reached cavis (interpreter start-up): it said nothing
        assert result.code == -signum and not lines, result
    return True


def same(now, expected, what="the folder"):
    """Assert two snapshots are equal, naming the paths that differ."""
    differ = sorted(k for k in now.keys() | expected.keys() if now.get(k) != expected.get(k))
    assert not differ, f"{what} differs at " + "; ".join(f"{k}: {expected.get(k)} -> {now.get(k)}" for k in differ)


@dataclasses.dataclass(frozen=True)
class Case:
    """One verb's trials: ``args`` run (cwd) in copies of the folder ``earlier``.

    ``duration`` is the command's measured wall time, ``seed`` the delays'.
    ``check(folder, before, interrupted)`` checks a finished trial's folder,
    and an interrupted one's (against the snapshot ``before``).
    """

    earlier: object
    args: list
    duration: float
    seed: int
    check: Callable
    env: dict | None = None


def run_chunk(tmp_path, case, chunk):
    """Trials ``CHUNK * chunk`` to ``CHUNK * (chunk + 1) - 1`` of ``case``, each in a copy of its earlier folder.

    The first chunk's delays land in the command's first fifth: at least one
    of its trials must have been stopped, or the trials test nothing.
    """
    before = snapshot(case.earlier)
    trials = spread(TRIALS, PAST_THE_END * case.duration, case.seed)
    codes, failed = [], []
    for i in range(CHUNK * chunk, CHUNK * (chunk + 1)):
        delay, signum = trials[i]
        work = tmp_path / f"trial-{i:02d}"
        shutil.copytree(case.earlier, work, symlinks=True)
        assert snapshot(work) == before
        result = stop(case.args, delay=delay, signum=signum, cwd=work, env=case.env)
        try:
            interrupted = check_said(result, signum)  # a signal after the outcome is ignored (cli._settled)
            case.check(work, before, interrupted=interrupted)
        except AssertionError as exc:
            failed.append(f"trial {i}: {signal.Signals(signum).name} after {delay:.2f} s of {case.duration:.2f} s; "
                          f"{result}\n{exc}")
        codes.append(result.code)
        shutil.rmtree(work)
    assert not failed, f"{len(failed)} of {CHUNK} trials went wrong:\n" + "\n\n".join(failed)
    if chunk == 0:
        assert any(code != 0 for code in codes), "no trial sent in the command's first fifth stopped it"


# --------------------------------------------------------------------------
# inputs, made once
# --------------------------------------------------------------------------
@pytest.fixture(scope="session")
def inputs(tmp_path_factory):
    """Two scenes (A: the small scene, B: another seed) and their runs, made once a worker."""
    where = tmp_path_factory.mktemp("inputs")
    scenes = {"A": where / "a.toml", "B": where / "b.toml"}
    write_scene(scenes["A"], SMALL)
    write_scene(scenes["B"], dict(SMALL, seeding=dict(SMALL["seeding"], seed=11)))
    runs = {}
    for name, scene in scenes.items():
        runs[name] = where / f"{name}.nc"
        timed(["simulate", "--scene", scene, "--steps", 6, "--save-every", 2, "--out", runs[name]])
    return {"where": where, "scenes": scenes, "runs": runs}


def made(where, name, args):
    """A folder ``where / name`` where ``cavis ARGS`` ran (cwd) to its end; returns (folder, wall time)."""
    folder = where / name
    folder.mkdir()
    return folder, timed(args, cwd=folder)


# --------------------------------------------------------------------------
# explore: no output, but nothing left in TMPDIR and the same exit as any verb
# --------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ExploreCase:
    """``cavis explore ARGS`` run in ``cwd`` with TMPDIR ``scratch``; ``ready``: seconds until it serves."""

    args: list
    cwd: object
    scratch: object
    ready: float
    seed: int

    @property
    def env(self):
        return _with_tmpdir(self.scratch)


def _with_tmpdir(folder):
    """This process's environment with TMPDIR ``folder``."""
    return {**os.environ, "TMPDIR": str(folder)}


def explore_case(where, inputs, what):
    """The case of ``cavis explore`` given a scene (simulated first) or a run file; skips without trame."""
    from cavis.explore import NEEDS
    import importlib.util

    missing = [m for m in NEEDS if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"cavis explore needs {missing[0]}")
    scratch = where / "tmpdir"
    scratch.mkdir()
    if what == "scene":  # simulated first (about a second), into a cavis-explore-XXXX folder of TMPDIR
        args = ["explore", inputs["scenes"]["A"], "--steps", 3000, "--save-every", 100, "--no-progress"]
    else:
        args = ["explore", inputs["runs"]["A"]]
    start = time.monotonic()
    result = stop(args, delay=0, signum=signal.SIGINT, env=_with_tmpdir(scratch), cwd=where, after="serving ")
    ready = time.monotonic() - start
    assert result.serving, result
    assert list(scratch.iterdir()) == []
    return ExploreCase(args, where, scratch, ready, seed=5 if what == "scene" else 6)


def run_explore_chunk(case, chunk):
    """Trials of ``chunk`` with delays up to 1.5 s past ``case.ready``: each stopped, TMPDIR left empty.

    The last chunk's delays are the latest: one of its trials at least must
    have reached the server.
    """
    trials = spread(TRIALS, case.ready + 1.5, case.seed)
    serving = 0
    for i in range(CHUNK * chunk, CHUNK * (chunk + 1)):
        delay, signum = trials[i]
        result = stop(case.args, delay=delay, signum=signum, env=case.env, cwd=case.cwd)
        context = f"trial {i}: {signal.Signals(signum).name} after {delay:.2f} s (ready at {case.ready:.2f} s); {result}"
        assert not result.finished, context
        try:
            assert check_said(result, signum), "exit 0: a stop signal must not look like success"
            assert list(case.scratch.iterdir()) == [], "left in TMPDIR"
        except AssertionError as exc:
            raise AssertionError(f"{context}\n{exc}") from None
        serving += result.serving
    if chunk == CHUNKS[-1]:
        assert serving, "no trial of the last chunk reached the server"


def run_explore_serving(case):
    """A signal of each kind a moment after the URL is printed: surely while serving."""
    for i, signum in enumerate(STOP_SIGNALS):
        result = stop(case.args, delay=0.3 * i, signum=signum, env=case.env, cwd=case.cwd, after="serving ")
        context = f"serving, {signal.Signals(signum).name}; {result}"
        assert check_said(result, signum) and result.code == 128 + signum, context
        assert list(case.scratch.iterdir()) == [], context
