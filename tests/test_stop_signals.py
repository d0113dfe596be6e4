"""Ctrl-C, SIGTERM and SIGHUP at random moments never change an earlier output (issue 31).

Each verb that writes (``simulate --out RUN.nc``, ``stats``, ``view``,
``render``) first makes a complete output, then runs again over it with
other inputs while a stop signal arrives at a random moment: delays are
spread evenly (one random delay in each of ``TRIALS`` equal slices) from 0 s
to past the command's measured end, so they land in the interpreter's
start-up, the imports, the work and the final rename; the signals cycle
through SIGINT, SIGTERM and SIGHUP. A trial either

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
unchanged, the video included.

``cavis explore`` writes no output; stopped while it simulates a scene it
must leave no ``cavis-explore-XXXX`` folder in TMPDIR, and stopped while it
serves (it prints its URL, then serves until Ctrl-C) it exits as any other
verb: 128 + the signal's number, one line.
"""

import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from cavis.gl import available_backends

from faults import STOP_SIGNALS, snapshot
from test_pipeline import SMALL, write_scene

pytestmark = [pytest.mark.slow, pytest.mark.trials]

#: trials per verb (at least 20, a multiple of the three signals)
TRIALS = 21
#: delays reach this many times the command's measured duration
PAST_THE_END = 1.3

needs_gl = pytest.mark.skipif(not available_backends(), reason="no OpenGL library")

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


def _default_stop_signals():
    """In the child: the stop signals' default actions, whatever this process ignores.

    A background job (``pytest ... &``) ignores SIGINT and ``nohup`` SIGHUP;
    the command keeps an ignored signal ignored, so a trial with it would
    test nothing.
    """
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_DFL)


def stop(args, *, delay, signum, cwd=None, env=None, after=None, timeout=90):
    """Start ``cavis ARGS`` and send ``signum`` ``delay`` s after it started (or after ``after`` shows on stdout).

    Returns a :class:`Stopped`; ``serving`` says whether ``after`` (or
    ``"serving "``) had been printed when the signal was sent.
    """
    proc = subprocess.Popen([sys.executable, "-m", "cavis", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd, env=env, preexec_fn=_default_stop_signals)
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


def before_cavis(result, signum):
    """Whether a SIGINT landed before cavis could take it over: in the interpreter's start-up.

    Python's own handler is in place until ``import cavis`` installs cavis's
    (:func:`cavis.interrupt.hold_at_start`, its first statement): a Ctrl-C
    there is CPython's ``Fatal Python error: init_import_site`` (exit 1) or a
    ``KeyboardInterrupt`` traceback (killed by SIGINT) whose frames are all
    the interpreter's, the site's, or the import of :mod:`cavis.interrupt`.
    Nothing of cavis ran, so nothing can have been written.
    """
    if signum != signal.SIGINT or result.code not in (1, -signal.SIGINT):
        return False
    lines = result.err.strip().splitlines()
    if not lines or lines[-1] != "KeyboardInterrupt":
        return False
    if result.code == 1 and not lines[0].startswith("Fatal Python error: init_import_site"):
        return False
    for i, line in enumerate(lines):
        if not (line.lstrip().startswith("File ") and f"{os.sep}cavis{os.sep}" in line):
            continue
        code = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if line.endswith(f"{os.sep}cavis{os.sep}__init__.py\", line 16, in <module>") or code.startswith(
                "from . import interrupt"):
            continue  # the import of cavis.interrupt, the first statement of cavis
        if f"{os.sep}cavis{os.sep}interrupt.py" in line and line.endswith("in <module>"):
            continue  # cavis.interrupt's own imports, before its handlers exist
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


def run_trials(tmp_path, earlier, args, duration, seed, check_new, env=None):
    """The trials of one verb: each in a copy of ``earlier`` (a folder), ``args`` run with cwd in it.

    ``check_new(folder, before)`` checks a finished trial's folder, and an
    interrupted one's when the verb may keep completed parts (render). Returns
    the outcomes (code per trial) for the summary.
    """
    before = snapshot(earlier)
    outcomes, failed = [], []
    for i, (delay, signum) in enumerate(spread(TRIALS, PAST_THE_END * duration, seed)):
        work = tmp_path / f"trial-{i:02d}"
        shutil.copytree(earlier, work, symlinks=True)
        assert snapshot(work) == before
        result = stop(args, delay=delay, signum=signum, cwd=work, env=env)
        try:
            interrupted = check_said(result, signum)  # a signal after the outcome is ignored (cli._settled)
            check_new(work, before, interrupted=interrupted)
        except AssertionError as exc:
            failed.append(f"trial {i}: {signal.Signals(signum).name} after {delay:.2f} s of {duration:.2f} s; "
                          f"{result}\n{exc}")
        outcomes.append(result.code)
        shutil.rmtree(work)
    assert not failed, f"{len(failed)} of {TRIALS} trials went wrong:\n" + "\n\n".join(failed)
    return outcomes


# --------------------------------------------------------------------------
# inputs, made once
# --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """Two scenes (A: the small scene, B: another seed) and their runs."""
    where = tmp_path_factory.mktemp("inputs")
    scenes = {"A": where / "a.toml", "B": where / "b.toml"}
    write_scene(scenes["A"], SMALL)
    write_scene(scenes["B"], dict(SMALL, seeding=dict(SMALL["seeding"], seed=11)))
    runs = {}
    for name, scene in scenes.items():
        runs[name] = where / f"{name}.nc"
        timed(["simulate", "--scene", scene, "--steps", 6, "--save-every", 2, "--out", runs[name]])
    return {"where": where, "scenes": scenes, "runs": runs}


def made(tmp_path, name, args):
    """A folder ``name`` where ``cavis ARGS`` ran (cwd) to its end; returns (folder, wall time)."""
    folder = tmp_path / name
    folder.mkdir()
    return folder, timed(args, cwd=folder)


# --------------------------------------------------------------------------
# the verbs that write
# --------------------------------------------------------------------------
def test_simulate_over_an_older_run(tmp_path, inputs):
    from cavis.run import open_run

    args = ["simulate", "--scene", inputs["scenes"]["A"], "--steps", 8, "--save-every", 1, "--out", "run.nc"]
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    shutil.copy(inputs["runs"]["B"], earlier / "run.nc")  # an older run of another scene, 4 states
    reference, duration = made(tmp_path, "reference", args)
    with open_run(reference / "run.nc") as ref:
        ref = ref.load()

    def check(folder, before, interrupted):
        if interrupted:
            same(snapshot(folder), before)
            return
        assert sorted(p.name for p in folder.iterdir()) == ["run.nc"]
        with open_run(folder / "run.nc") as ds:
            assert list(ds.step.values) == list(ref.step.values)
            for name in ref.data_vars:
                np.testing.assert_array_equal(ds[name].values, ref[name].values)

    outcomes = run_trials(tmp_path, earlier, args, duration, seed=1, check_new=check)
    assert any(code != 0 for code in outcomes)


def test_stats_over_an_earlier_stats_folder(tmp_path, inputs):
    runs = inputs["runs"]
    earlier, _ = made(tmp_path, "earlier", ["stats", runs["A"], "--out", "D", "--no-progress"])
    reference, duration = made(tmp_path, "reference", ["stats", runs["B"], "--out", "D", "--no-progress"])
    new = snapshot(reference)
    assert new != snapshot(earlier)

    def check(folder, before, interrupted):
        same(snapshot(folder), before if interrupted else new)

    outcomes = run_trials(tmp_path, earlier, ["stats", runs["B"], "--out", "D", "--no-progress"], duration,
                          seed=2, check_new=check)
    assert any(code != 0 for code in outcomes)


@needs_gl
def test_view_over_an_earlier_view(tmp_path, inputs):
    run = inputs["runs"]["A"]
    common = ["--iso", 0.5, "--vti", "v.vti", "--out", "v.png"]
    earlier, _ = made(tmp_path, "earlier", ["view", run, "--step", 2, *common])
    assert sorted(p.name for p in earlier.iterdir()) == ["v.png", "v.vti", "v_density.vti"]
    reference, duration = made(tmp_path, "reference", ["view", run, *common])
    new = snapshot(reference)

    def check(folder, before, interrupted):
        same(snapshot(folder), before if interrupted else new)

    # no trial may crash: a signal raised in the first import of a VTK module (vtkPythonUtil::AddModule
    # dereferences the NULL result of its call into Python) was a SIGSEGV in about 1 trial of 693 (2 of the
    # 350 SIGINT and SIGTERM trials sent in the command's first half) until cavis.interrupt deferred those
    # imports; none since in 342 trials with new seeds, 210 of them sent at 25 to 40 % of the command, the
    # imports' time
    outcomes = run_trials(tmp_path, earlier, ["view", run, *common], duration, seed=3, check_new=check)
    assert any(code != 0 for code in outcomes)


def without_lock(snap):
    """A snapshot without the lock file (its bytes are the last run's process id)."""
    return {k: v for k, v in snap.items() if os.path.basename(k) != LOCK}


def test_render_over_an_earlier_render(tmp_path, inputs):
    scene = inputs["scenes"]["A"]
    args = ["render", scene, "--out", "R", "--video", "mp4", "--no-progress"]
    earlier, _ = made(tmp_path, "earlier", [*args, "--frames", 2])
    reference, duration = made(tmp_path, "reference", args)
    new = without_lock(snapshot(reference))
    frames = {k for k in new if k.startswith("R/frames/frame_")}
    assert len(frames) == 6

    def check(folder, before, interrupted):
        now = snapshot(folder)
        assert (f"R/{LOCK}" in now) == (f"R/{LOCK}" in before)  # the lock file stays, as after any run
        now, old = without_lock(now), without_lock(before)
        if not interrupted:
            same(now, new)
            return
        for path, entry in old.items():  # every earlier file as it was (the video of 2 frames included)
            assert now.get(path) == entry, path
        for path in now.keys() - old.keys():  # only whole frames of the new run beside them
            assert path in frames and now[path] == new[path], path

    outcomes = run_trials(tmp_path, earlier, args, duration, seed=4, check_new=check)
    assert any(code != 0 for code in outcomes)


# --------------------------------------------------------------------------
# explore
# --------------------------------------------------------------------------
def _needs_trame():
    from cavis.explore import NEEDS
    import importlib.util

    missing = [m for m in NEEDS if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"cavis explore needs {missing[0]}")


def ready_time(args, env, cwd):
    """Seconds until ``cavis explore ARGS`` prints its URL (then it is stopped with SIGINT)."""
    start = time.monotonic()
    result = stop(args, delay=0, signum=signal.SIGINT, env=env, cwd=cwd, after="serving ")
    took = time.monotonic() - start
    assert result.serving, result
    return took


@pytest.mark.parametrize("what", ["scene", "run"])
def test_explore_stopped_while_it_starts_simulates_or_serves(tmp_path, inputs, what):
    _needs_trame()
    scratch = tmp_path / "tmpdir"
    scratch.mkdir()
    env = {**os.environ, "TMPDIR": str(scratch)}
    if what == "scene":  # simulated first (about a second), into a cavis-explore-XXXX folder of TMPDIR
        args = ["explore", inputs["scenes"]["A"], "--steps", 3000, "--save-every", 100, "--no-progress"]
    else:
        args = ["explore", inputs["runs"]["A"]]
    ready = ready_time(args, env, tmp_path)
    assert list(scratch.iterdir()) == []
    serving = 0
    for i, (delay, signum) in enumerate(spread(TRIALS, ready + 1.5, seed=5 if what == "scene" else 6)):
        result = stop(args, delay=delay, signum=signum, env=env, cwd=tmp_path)
        context = f"trial {i}: {signal.Signals(signum).name} after {delay:.2f} s (ready at {ready:.2f} s); {result}"
        assert not result.finished, context
        try:
            assert check_said(result, signum), "exit 0: a stop signal must not look like success"
            assert list(scratch.iterdir()) == [], "left in TMPDIR"
        except AssertionError as exc:
            raise AssertionError(f"{context}\n{exc}") from None
        serving += result.serving
    # and some surely while serving: the signal sent a moment after the URL was printed
    for i, signum in enumerate(STOP_SIGNALS):
        result = stop(args, delay=0.3 * i, signum=signum, env=env, cwd=tmp_path, after="serving ")
        context = f"serving, {signal.Signals(signum).name}; {result}"
        assert check_said(result, signum) and result.code == 128 + signum, context
        assert list(scratch.iterdir()) == [], context
    assert serving, "no trial reached the server"
