"""Signals that stop a command: SIGINT (Ctrl-C), SIGTERM and SIGHUP, never lost.

Python raises :class:`KeyboardInterrupt` wherever the main thread happens to
be when a signal arrives. Inside a finalizer or a weak-reference callback
(h5py and xarray run many) that exception is *ignored*: printed as
``Exception ignored in ...`` and dropped, and the program goes on as if
nothing happened. A run interrupted there used to finish and replace an
older file.

:func:`handle_stop_signals` installs handlers that first *record* the signal
and then raise :class:`Interrupted` (a :class:`KeyboardInterrupt`). Where
that exception is swallowed, the record stays: :func:`check` raises it again
at the next checkpoint, and :func:`cavis.atomic.atomic_path` calls
:func:`check` before it renames anything onto a destination, so an
interrupted command never replaces an output, wherever the signal landed.
Swallowed interruptions print nothing (a ``sys.unraisablehook`` filter).

:func:`commit` blocks the stop signals for the few system calls that put
finished outputs in place, so those happen wholly or not at all.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading

__all__ = ["Interrupted", "STOP_SIGNALS", "check", "commit", "exit_code", "handle_stop_signals", "received", "reset"]

#: the signals a command stops on, cleaning up: Ctrl-C, ``kill``, a closed terminal
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

_received = None  # the first stop signal's number, once one arrived


class Interrupted(KeyboardInterrupt):
    """A stop signal arrived; ``signum`` is its number."""

    def __init__(self, signum=signal.SIGINT):
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)


def received():
    """The number of the stop signal that arrived, or None."""
    return _received


def check():
    """Raise :class:`Interrupted` if a stop signal arrived (even one whose exception was swallowed)."""
    if _received is not None:
        raise Interrupted(_received)


def exit_code(signum):
    """The shell's exit code for a command stopped by ``signum`` (128 + its number: 130 for Ctrl-C)."""
    return 128 + int(signum)


def _handler(signum, frame):
    global _received
    if _received is None:
        _received = signum
    raise Interrupted(signum)


def _unraisable(previous):
    def hook(unraisable):
        if isinstance(unraisable.exc_value, Interrupted) or (
            _received is not None and isinstance(unraisable.exc_value, KeyboardInterrupt)
        ):
            return  # recorded in _received: check() raises it again
        previous(unraisable)

    return hook


def handle_stop_signals():
    """Install the stop-signal handlers (main thread only; idempotent).

    A signal whose default action is ignore (a ``nohup`` SIGHUP, a
    background job's SIGINT) stays ignored. Outside the main thread, where
    Python delivers no signals, it does nothing. A signal recorded before is
    forgotten (:func:`reset`).
    """
    if threading.current_thread() is not threading.main_thread():
        return
    reset()
    for signum in STOP_SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, _handler)
    if not getattr(sys.unraisablehook, "_cavis", False):
        sys.unraisablehook = _unraisable(sys.unraisablehook)
        sys.unraisablehook._cavis = True


def reset():
    """Forget a received signal (for a long-lived process that handled it, and for tests)."""
    global _received
    _received = None


@contextlib.contextmanager
def commit():
    """Block the stop signals for the block, after a last :func:`check`.

    Use it around the renames that put finished outputs in place: a signal
    that arrives meanwhile is delivered when the block ends, after the
    outputs are whole.
    """
    if sys.platform == "win32":  # pragma: no cover - no signal masks
        check()
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        check()
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
