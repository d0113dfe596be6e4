"""Helpers for tests that treat cavis as a hostile or careless user would: the CLI in a subprocess.

- :func:`cavis` runs ``python -m cavis ARGS`` with a timeout;
- :func:`one_line` checks the exit code and the single stderr line;
- :func:`snapshot` records every path under a folder with its kind, size and
  bytes' hash, to prove nothing was created, changed or left behind;
- :func:`small_disk` mounts a real, tiny file system (tmpfs, as root) and
  :func:`fill_to` fills it to a given free space: a full disk as the kernel
  makes it (ENOSPC), not a simulated one;
- :func:`stop_at_random` starts a command, sends it a stop signal at a random
  moment and returns what it did.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import random
import signal
import stat
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

#: the stop signals cavis handles (cavis.interrupt.STOP_SIGNALS)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def default_stop_signals():
    """In a child process (``preexec_fn``): the stop signals' default actions, whatever this process ignores.

    A background job (``pytest ... &``) ignores SIGINT and ``nohup`` SIGHUP;
    cavis keeps an ignored signal ignored, so a test sending it to a child
    that inherited that would test nothing.
    """
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_DFL)


def cavis(*args, timeout=120, limit_file_size=None, env=None, cwd=None):
    """Run ``cavis ARGS``; returns the CompletedProcess (text).

    With ``limit_file_size`` (bytes, RLIMIT_FSIZE) the run writes no bytecode:
    Python writes a ``.pyc`` with one unchecked ``write``, which the limit cuts
    short, and would leave a truncated file in the cache for every later import
    to fail on (``EOFError: marshal data too short``).
    """
    if limit_file_size is not None:
        env = {**(os.environ if env is None else env), "PYTHONDONTWRITEBYTECODE": "1"}

    def limit():
        if limit_file_size is not None:
            import resource

            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_file_size, limit_file_size))

    return subprocess.run([sys.executable, "-m", "cavis", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=limit, env=env, cwd=cwd)


def one_line(run, code, *words):
    """The run exited with ``code`` and said one line on stderr containing ``words``; returns the line."""
    lines = run.stderr.strip().splitlines()
    assert run.returncode == code, run.stderr
    assert len(lines) == 1, run.stderr
    assert "Traceback" not in run.stderr
    prefix = {2: "cavis: error: ", 1: "cavis: failed: "}.get(code, "cavis: interrupted")
    assert lines[0].startswith(prefix), lines[0]
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def snapshot(folder):
    """Every path under ``folder``: its kind, size and, for a regular file, the hash of its bytes."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(root) / name
            st = os.lstat(p)
            digest = None
            if stat.S_ISREG(st.st_mode):
                digest = hashlib.blake2b(p.read_bytes(), digest_size=16).hexdigest()
            out[str(p.relative_to(folder))] = (stat.S_IFMT(st.st_mode), st.st_size if digest else 0, digest)
    return out


# --------------------------------------------------------------------------
# a full disk
# --------------------------------------------------------------------------
@contextlib.contextmanager
def small_disk(parent, size_kib):
    """A tmpfs of ``size_kib`` KiB mounted at a new folder under ``parent`` (skips where mount is refused)."""
    where = Path(parent) / f"disk-{uuid.uuid4().hex[:8]}"
    where.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_kib}k,mode=0777", "tmpfs", str(where)],
                             capture_output=True, text=True)
    if mounted.returncode:
        where.rmdir()
        pytest.skip(f"cannot mount a small file system (needs root): {mounted.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)
        with contextlib.suppress(OSError):
            where.rmdir()


def fill_to(disk, free_bytes):
    """Fill the file system of ``disk`` until about ``free_bytes`` are left (a file ``.filler`` there)."""
    filler = Path(disk) / ".filler"
    filler.unlink(missing_ok=True)
    st = os.statvfs(disk)
    have = st.f_bavail * st.f_frsize
    with open(filler, "wb") as fh:
        todo = max(0, have - free_bytes)
        block = b"\0" * 65536
        while todo > 0:
            n = min(todo, len(block))
            try:
                fh.write(block[:n])
                fh.flush()
            except OSError:
                break
            todo -= n
    return filler


def free_levels(n=10, low=4096, high=1_500_000):
    """``n`` free-space levels from ``low`` to ``high`` bytes, spaced evenly in log."""
    import numpy as np

    return [int(v) for v in np.geomspace(low, high, n)]


# --------------------------------------------------------------------------
# stop signals at random moments
# --------------------------------------------------------------------------
def stop_at_random(args, *, delay, signum, cwd=None, timeout=120):
    """Start ``cavis ARGS``, send ``signum`` after ``delay`` s; return (returncode, stderr, finished_first).

    ``finished_first`` is True when the command had exited before the signal
    could be sent.
    """
    proc = subprocess.Popen([sys.executable, "-m", "cavis", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd)
    time.sleep(delay)
    finished = proc.poll() is not None
    if not finished:
        proc.send_signal(signum)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, err, finished


def check_stopped(code, err, signum, finished):
    """A command stopped by ``signum`` exits 128 + its number with one line, or had finished (exit 0).

    Returns True when it was interrupted (its outputs must then be the old ones).
    """
    if code == 0:
        return False  # done before the signal took effect: its outputs must be whole and new
    lines = err.strip().splitlines()
    assert code in (128 + signum, -signum), err
    assert "Traceback" not in err and "Exception ignored" not in err, err
    if code == 128 + signum:
        assert lines == [f"cavis: interrupted ({signal.Signals(signum).name})"], err
    else:
        assert not lines, err  # killed before Python reached cavis (interpreter start-up): said nothing
    return True


def random_trials(n, *, low, high, seed):
    """``n`` (delay, signal) pairs: delays uniform in [low, high] s, signals cycling through the stop signals."""
    rng = random.Random(seed)
    return [(rng.uniform(low, high), STOP_SIGNALS[i % len(STOP_SIGNALS)]) for i in range(n)]
