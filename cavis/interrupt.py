"""Signals that stop a command: SIGINT (Ctrl-C), SIGTERM and SIGHUP, never lost.

Python raises :class:`KeyboardInterrupt` wherever the main thread is when a
signal arrives. Inside a finalizer or a weak-reference callback (h5py and
xarray run many) that exception is *ignored* (``Exception ignored in ...``)
and the program goes on: a run interrupted there used to finish and replace
an older file.

:func:`handle_stop_signals` installs handlers that first *record* the signal
and then raise :class:`Interrupted` (a :class:`KeyboardInterrupt`). Where
that exception is swallowed, the record stays: :func:`check` raises it again
at the next checkpoint, and :func:`cavis.atomic.atomic_path` calls
:func:`check` before it renames anything onto a destination, so an
interrupted command never replaces an output, wherever the signal landed.
Swallowed interruptions print nothing (a ``sys.unraisablehook`` filter).

:func:`commit` blocks the stop signals for the few system calls that put
finished outputs in place, so those happen wholly or not at all.

Two more moments need care:

- *start-up*: the command's first few dozen milliseconds import cavis and
  its command line before :func:`cavis.cli.main` can catch anything. When the
  process is the ``cavis`` command (:func:`is_command`), ``import cavis``
  calls :func:`hold_at_start` first thing, whose handlers only record a
  signal; ``main`` raises it as soon as it runs. A second signal meanwhile
  raises at once, so a program that is not the command stays stoppable.
- *an event loop* (``cavis explore`` serving): an exception amid a server's
  callbacks would tear it down anywhere. Within :func:`delivered_to` a stop
  signal is recorded and handed to a callback that stops the loop cleanly;
  :func:`check` raises it afterwards.

VTK calls back into Python from C++ and cannot always take an exception
there: :func:`deferred` holds a stop signal off for such a block: its
pipelines' executions (a render, a writer), wrapped where cavis calls them,
and the first import of each extension module, wherever it happens. An
extension's initialization may run Python code, and an exception there breaks
it: a VTK module's calls ``vtkmodules.on_vtk_module_init`` and dereferences
the result unchecked (``vtkPythonUtil::AddModule``, a segfault); pybind11's
turns it into ``ImportError: initialization failed``, which a library probing
an optional dependency (colour-science probing Matplotlib) swallows, and the
half-made module then aborted Python at exit ("Fatal Python error:
PyThreadState_Get" in a stop-signal trial). :func:`handle_stop_signals`
therefore puts a finder first on ``sys.meta_path`` that imports every
extension module, and ``vtkmodules`` with its modules (``_DEFERRED_IMPORTS``),
with the stop signals deferred.
"""

from __future__ import annotations

import contextlib
import signal
import sys
from importlib.machinery import ExtensionFileLoader

__all__ = ["Interrupted", "STOP_SIGNALS", "check", "commit", "deferred", "delivered_to", "exit_code", "handle_stop_signals",
           "hold_at_start", "installed", "is_command", "received", "reset"]

#: the signals a command stops on, cleaning up: Ctrl-C, ``kill``, a closed terminal
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

# packages imported with the stop signals deferred (:func:`handle_stop_signals`), each with its modules:
# VTK's extension modules call Python while they initialize and crash on an exception there
_DEFERRED_IMPORTS = ("vtkmodules",)

_received = None  # the first stop signal's number, once one arrived
_deliver = None  # while set (delivered_to), a stop signal is handed to it instead of raised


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
    if _deliver is not None:
        _deliver(signum)
        return
    raise Interrupted(signum)


def _held(signum, frame):
    """A stop signal at start-up: recorded for :func:`cavis.cli.main`; a second one raises at once."""
    global _received
    if _received is not None:
        raise Interrupted(_received)
    _received = signum


def is_command():
    """Whether this process is the ``cavis`` command (``cavis ...`` or ``python -m cavis ...``).

    While ``python -m cavis`` imports the package, ``sys.argv[0]`` is
    ``"-m"``, and once it runs, ``__main__`` is the module ``cavis.__main__``;
    the console script is the ``__main__`` module, named ``cavis``.
    """
    argv0 = sys.argv[0] if sys.argv else ""
    if argv0 == "-m":
        orig = list(getattr(sys, "orig_argv", ()))
        return any(a == "-m" and b == "cavis" for a, b in zip(orig, orig[1:]))
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if getattr(spec, "name", None) == "cavis.__main__":  # python -m cavis, once it runs (argv[0] is its path)
        return True
    import os

    main = getattr(sys.modules.get("__main__"), "__file__", None)
    name = os.path.basename(argv0)
    return main is not None and main == argv0 and name.removesuffix(".exe").removesuffix("-script.py") == "cavis"


def hold_at_start():
    """For the ``cavis`` command's start-up: install handlers that record a stop signal, raising nothing.

    Called by ``import cavis`` when :func:`is_command`, before anything else
    is imported, so a Ctrl-C in the imports is not a traceback: ``main``
    installs the real handlers (:func:`handle_stop_signals`, which keeps what
    these recorded) and raises the signal at once. Does nothing outside the
    main thread or when the handlers are installed already.
    """
    for signum in STOP_SIGNALS:  # (threading is not imported yet: signal.signal refuses other threads)
        if signal.getsignal(signum) in (signal.SIG_IGN, _handler, _held):
            continue
        try:
            signal.signal(signum, _held)
        except ValueError:  # not the main thread
            return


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
    forgotten (:func:`reset`), except one that :func:`hold_at_start`'s
    handlers recorded: :func:`check` raises it.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGINT) is not _held and signal.getsignal(signal.SIGTERM) is not _held:
        reset()
    for signum in STOP_SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, _handler)
    _DeferredImports.first()
    if not getattr(sys.unraisablehook, "_cavis", False):
        sys.unraisablehook = _unraisable(sys.unraisablehook)
        sys.unraisablehook._cavis = True


def reset():
    """Forget a received signal (for a long-lived process that handled it, and for tests)."""
    global _received
    _received = None


@contextlib.contextmanager
def delivered_to(callback):
    """For the block, a stop signal is recorded and handed to ``callback(signum)`` instead of raised.

    For an event loop that must stop cleanly (a web server): the callback
    asks it to stop, e.g. with ``loop.call_soon_threadsafe``; after the
    block, :func:`check` raises the signal. Needs the handlers of
    :func:`handle_stop_signals`; the callback must not raise. A signal
    recorded before the block is handed to the callback at once.
    """
    global _deliver
    previous, _deliver = _deliver, callback
    try:
        if _received is not None:
            callback(_received)
        yield
    finally:
        _deliver = previous


@contextlib.contextmanager
def deferred():
    """For the block, a stop signal waits; it is raised when the block ends.

    For code that calls back into Python from C++, where an exception must
    not land: VTK ends the process (``exit(1)``, "Caught a Ctrl-C within
    python") when a :class:`KeyboardInterrupt` leaves one of its observers.
    The stop signals are also blocked (POSIX), so none interrupts a system
    call of VTK's or Mesa's, and threads started inside (llvmpipe's) never
    take one; a signal another thread takes meanwhile is only recorded. Keep
    such blocks short: the stop waits for them.

    Inside another deferred or a :func:`delivered_to` block it raises nothing
    when it ends: the signal is the outer block's, which may be around a C++
    call that runs this one in a callback (a VTK module imported in a Python
    observer), or an event loop that stops itself.
    """
    outer = _deliver  # None: outside, a stop signal raises; so does this block, when it ends
    arrived = []  # a signal that another thread took while the block was open: handled here, kept for after
    with _blocked(), delivered_to(arrived.append):
        yield
    if outer is None:
        check()
    elif arrived:
        outer(arrived[0])  # the outer block's: a delivered_to callback must still hear of it


class _DeferredImports:
    """The finder of :func:`handle_stop_signals`: extension modules and the packages of ``_DEFERRED_IMPORTS`` import deferred.

    First on ``sys.meta_path``, it asks the finders after it for each module
    and wraps the loader of an extension module (``ExtensionFileLoader``,
    VTK's included) or of a module of those packages in a
    :class:`_DeferredLoader`; any other spec it returns as found. VTK's own
    finder (``vtkmodules.VTKMetaHook``) puts itself first when ``vtkmodules``
    is imported, so after each import this one steps in front again (:meth:`first`).
    """

    @classmethod
    def first(cls):
        """Put the finder first on ``sys.meta_path`` (once there, moved back to the front)."""
        mine = [finder for finder in sys.meta_path if isinstance(finder, cls)]
        if mine and sys.meta_path[0] is mine[0]:
            return
        for finder in mine:
            sys.meta_path.remove(finder)
        sys.meta_path.insert(0, mine[0] if mine else cls())

    @staticmethod
    def covers(name):
        return any(name == package or name.startswith(package + ".") for package in _DEFERRED_IMPORTS)

    def find_spec(self, name, path=None, target=None):
        for finder in list(sys.meta_path):
            find = getattr(finder, "find_spec", None)
            if finder is self or isinstance(finder, type(self)) or find is None:
                continue
            spec = find(name, path, target)
            if spec is not None:
                loader = spec.loader
                if hasattr(loader, "exec_module") and (
                        isinstance(loader, ExtensionFileLoader) or self.covers(name)):
                    spec.loader = _DeferredLoader(loader)
                return spec
        return None


class _DeferredLoader:
    """A module's loader whose ``create_module`` and ``exec_module`` run :func:`deferred` (in the main thread).

    Other threads get no stop signal's exception (Python raises them in the
    main thread only): there it only delegates.
    """

    def __init__(self, loader):
        self.loader = loader

    def __getattr__(self, name):  # get_source, is_package, get_resource_reader, ... of the loader
        if name == "loader":  # not set yet (a copy being made)
            raise AttributeError(name)
        return getattr(self.loader, name)

    def _deferred(self):
        import threading

        if threading.current_thread() is threading.main_thread():
            return deferred()
        return contextlib.nullcontext()

    def create_module(self, spec):
        with self._deferred():
            return self.loader.create_module(spec)

    def exec_module(self, module):
        try:
            with self._deferred():
                self.loader.exec_module(module)
        finally:
            _DeferredImports.first()  # in front of a finder the module put first (VTK's)


def installed():
    """Whether the stop-signal handlers of :func:`handle_stop_signals` are installed (the ``cavis`` command)."""
    return any(signal.getsignal(signum) is _handler for signum in STOP_SIGNALS)


@contextlib.contextmanager
def commit():
    """Block the stop signals for the block, after a last :func:`check`.

    Use it around the renames that put finished outputs in place: a signal
    that arrives meanwhile is delivered when the block ends, after the
    outputs are whole.
    """
    with _blocked():
        check()
        yield


@contextlib.contextmanager
def _blocked():
    """The stop signals blocked in this thread for the block (POSIX; Windows has no signal masks).

    A signal that arrives meanwhile is delivered when the block ends (raised there, by the handlers).
    """
    if sys.platform == "win32":  # pragma: no cover - no signal masks
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a pending signal is raised here, after the block
