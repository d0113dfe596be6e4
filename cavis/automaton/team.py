"""Share each automaton step among worker processes, so that every core works.

Threads do not help here: a step is some 35 NumPy calls per z-block, and two
threads that release and retake the GIL around every call wait for each
other (measured on the 2-core machine of BENCHMARKS.md: two threads were
slower than one). Worker processes have no GIL to share. The two state
arrays and the age ring of an automaton live in one shared memory map,
anonymous (``memfd_create``, or a temporary file unlinked at once where
there is none) and handed to the workers as a file descriptor over their
socket, so no name ever exists that a killed process could leave behind;
each process computes its own contiguous range of z-slices of every
step; a step reads one state array and writes the other, so the ranges are
independent and no halo is exchanged.

The workers are started once per Python process, on first need, as
``python -m cavis.automaton._worker`` (not through :mod:`multiprocessing`,
which would re-import the user's ``__main__``), and serve every automaton
of that process. Parent and workers wait for each other by polling their
socket for a short while before they block: waking a sleeping process costs
a few hundred microseconds on a virtual machine, as much as a whole step of
a mid-sized lattice. Seeding follows the same split: the parent draws the
step's random positions while the workers compute the rules (the draws do
not depend on the state), hands each worker the positions of its slices
through a second shared map, and every process sets its own bits (the
parent takes fewer slices in those steps, see :meth:`Stepper._balance`).

``CAVIS_CA_WORKERS`` sets the default number of processes (1: none are
started); :mod:`cavis.distributed` gives its workers their share of the
cores. A process forked from one with shared automata continues each of
them alone, on a private copy (:func:`_before_fork`).
"""

from __future__ import annotations

import atexit
import collections
import mmap
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from ..errors import CavisError
from .rules import BLOCK_WORDS, StepKernel
from .seeding import SeedTarget

#: a lattice with fewer words per plane than this runs in one process (the
#: hand-over costs more than the second process saves; see BENCHMARKS.md)
MIN_PARALLEL_WORDS = BLOCK_WORDS
#: seconds a waiting side polls before it blocks
SPIN_SECONDS = 0.002
#: environment variable giving the default number of processes
ENV_WORKERS = "CAVIS_CA_WORKERS"
_FORKED = "the process forked during an automaton step: this copy of it is unfinished"


class WorkerLost(CavisError):
    """A worker process exited or its socket broke: where it was in the exchange is unknown."""


def wait_readable(conn, spin=SPIN_SECONDS):
    """Poll ``conn`` for up to ``spin`` seconds, then block until it has data (or is closed)."""
    end = time.perf_counter() + spin
    while not conn.poll(0):
        if time.perf_counter() > end:
            conn.poll(None)
            return


def default_workers(kernel):
    """Processes a step of ``kernel``'s lattice should use by default.

    ``CAVIS_CA_WORKERS`` if set, else one per core available to this
    process; 1 for lattices under :data:`MIN_PARALLEL_WORDS` words a plane
    and where processes cannot share memory this way (not POSIX).
    """
    text = os.environ.get(ENV_WORKERS)
    if text is not None:
        try:
            return max(1, int(text))
        except ValueError:
            raise CavisError(f"{ENV_WORKERS} must be an integer, got {text!r}") from None
    if os.name != "posix" or kernel.nz * kernel.slice < MIN_PARALLEL_WORDS:
        return 1
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, cores or 1)


def split_z(nz, parts):
    """Split ``range(nz)`` into ``parts`` contiguous ``(z0, z1)`` ranges of near-equal size."""
    parts = max(1, min(int(parts), nz))
    edges = [round(i * nz / parts) for i in range(parts + 1)]
    return list(zip(edges[:-1], edges[1:]))


def map_fd(fd, shape, dtype=np.uint64):
    """Map the shared memory ``fd`` as a writable array of ``shape`` (8-byte items); ``fd`` stays open."""
    buf = mmap.mmap(fd, int(np.prod(shape)) * 8)
    return np.frombuffer(buf, dtype).reshape(shape)


def _shared_memory(items):
    """A new anonymous shared memory of ``items`` zeroed 8-byte items: its file descriptor.

    The pages are reserved now, so running out of memory fails here
    (ENOSPC) and not later as SIGBUS when a process first writes a page.
    """
    if hasattr(os, "memfd_create"):
        fd = os.memfd_create("cavis-ca", getattr(os, "MFD_CLOEXEC", 0))
    else:
        fd, path = tempfile.mkstemp(prefix="cavis-ca-")
        os.unlink(path)
    try:
        if hasattr(os, "posix_fallocate"):
            os.posix_fallocate(fd, 0, int(items) * 8)
        else:
            os.ftruncate(fd, int(items) * 8)
    except BaseException:
        os.close(fd)
        raise
    return fd


class _Worker:
    """One worker process and the socket to it."""

    def __init__(self):
        ours, theirs = socket.socketpair()
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])
        if root not in _site_dirs():  # a source checkout, perhaps not installed: the child must find it
            env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "cavis.automaton._worker", str(theirs.fileno())],
                pass_fds=(theirs.fileno(),),
                stdin=subprocess.DEVNULL,
                env=env,
                start_new_session=True,  # Ctrl-C goes to the parent's group, not to the workers
            )
        finally:
            theirs.close()
        self.sock = ours  # file descriptors go through it, messages through conn
        self.conn = Connection(os.dup(ours.fileno()))

    def send(self, message, fd=None):
        """Send a message, and after it the file descriptor ``fd`` if given."""
        try:
            self.conn.send(message)
            if fd is not None:
                socket.send_fds(self.sock, [b"\0"], [fd])
        except OSError:
            raise self._died() from None

    def reply(self):
        """Wait for the worker's answer to the last message; raise its error."""
        try:
            wait_readable(self.conn)
            answer = self.conn.recv()
        except (EOFError, OSError):
            raise self._died() from None
        if answer is not None:
            raise CavisError(f"automaton worker process {self.proc.pid}: {answer}")

    def alive(self):
        return self.proc.poll() is None

    def _died(self):
        try:
            code = self.proc.wait(timeout=1)
        except subprocess.TimeoutExpired:
            code = "unknown"
        return WorkerLost(f"automaton worker process {self.proc.pid} exited unexpectedly (exit code {code})")

    def _close(self):
        self.conn.close()
        self.sock.close()

    def stop(self):
        self._close()  # the worker sees EOF and exits
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.kill()

    def kill(self):
        """End the worker now (its place in the protocol is unknown)."""
        self._close()
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def _site_dirs():
    """The site-packages folders of this interpreter (resolved)."""
    import site

    dirs = list(site.getsitepackages()) + [site.getusersitepackages()]
    return {str(Path(d).resolve()) for d in dirs}


class _Team:
    """The worker processes of this Python process (grown on demand)."""

    def __init__(self):
        self.lock = threading.RLock()  # one step or attach on the team at a time
        self.workers = []
        self._keys = 0
        # (workers, key) of automata gone: sent by flush(), between two exchanges,
        # never in the middle of one (a finaliser may run inside a step, from the GC)
        self.gone = collections.deque()
        self.busy = False  # an exchange is under way (set with the lock held)

    def take(self, n):
        """``n`` live workers (started as needed) and a fresh key."""
        with self.lock:
            self.flush()
            self.workers = [w for w in self.workers if w.alive()]
            while len(self.workers) < n:
                self.workers.append(_Worker())
            self._keys += 1
            return self.workers[:n], self._keys

    def flush(self):
        """Tell the workers to drop the arrays of automata gone (call with the lock held)."""
        while self.gone:
            workers, key = self.gone.popleft()
            for worker in workers:
                if worker in self.workers:
                    try:
                        worker.send(("detach", key))
                    except CavisError:
                        self.discard([worker])

    def discard(self, workers):
        """Kill ``workers`` and take them out of the team (their protocol state is unknown)."""
        with self.lock:
            for worker in workers:
                worker.kill()
            self.workers = [w for w in self.workers if w not in workers]

    def stop(self):
        with self.lock:
            for worker in self.workers:
                worker.stop()
            self.workers = []


_team = _Team()
atexit.register(_team.stop)
#: steppers whose planes live in a shared map (see _before_fork)
_shared = weakref.WeakSet()


def _before_fork():
    """Snapshot every shared stepper's planes (between steps) for the child about to be made.

    The child inherits the parent's shared maps (``MAP_SHARED``) and its
    sockets to the workers; stepping there would write the parent's states
    and talk to the parent's workers, and the parent may change the shared
    states before the child could copy them. So the parent copies them here,
    and the child continues alone on that private copy.
    """
    _team.lock.acquire()
    for stepper in list(_shared):
        try:
            stepper._snapshot = np.array(stepper._planes)
        except MemoryError:  # the child's copy of this automaton will refuse to step
            stepper._snapshot = None


def _after_fork_in_parent():
    for stepper in list(_shared):
        stepper._snapshot = None
    _team.lock.release()


def _after_fork_in_child():
    _team.workers = []
    _team.gone.clear()
    _team.lock = threading.RLock()
    _team.busy = False
    for stepper in list(_shared):
        try:
            stepper._unshare()
        except Exception as exc:  # never leave the child on the parent's planes
            stepper._refuse(f"this automaton could not be moved into this forked process: {exc}")
    _shared.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_before_fork, after_in_parent=_after_fork_in_parent, after_in_child=_after_fork_in_child)


def _detach(workers, key):
    """An automaton's finaliser: its workers may drop its arrays.

    The message is queued, and sent now only when no exchange is under way
    (finalisers run wherever the GC does, also inside a step).
    """
    _team.gone.append((workers, key))
    if not _team.busy and _team.lock.acquire(blocking=False):
        try:
            if not _team.busy:
                _team.flush()
        finally:
            _team.lock.release()


class Stepper:
    """The state arrays of an automaton and the step between them, on one or more processes.

    Parameters
    ----------
    shape : tuple of int
        (nx, ny, nz).
    t_ext : int
        Lifetime T_ext.
    periodic : bool
        Boundary ``"periodic-xy"``.
    workers : int, optional
        Processes sharing each step, this one included (default
        :func:`default_workers`). More than 1 needs POSIX (descriptors
        passed over sockets) and memory for the shared map; otherwise it
        runs in this process alone.
    block_words : int
        Words per plane in one z-block of the kernel.

    Attributes
    ----------
    states : tuple of numpy.ndarray
        The two state arrays (see :class:`cavis.automaton.rules.StepKernel`).
    ring : numpy.ndarray
        The ``T_ext`` planes of the age ring.
    workers : int
        Processes actually sharing a step.
    """

    def __init__(self, shape, t_ext, periodic, *, workers=None, block_words=BLOCK_WORDS):
        self.kernel = StepKernel(shape, t_ext, periodic, block_words=block_words)
        k = self.kernel
        if workers is None:
            workers = default_workers(k)
        ranges = split_z(k.nz, workers)
        total = (2 * k.nplanes + k.t_ext, k.nz, k.nw + 1, k.nyp)
        planes, self._team = None, []
        if len(ranges) > 1 and os.name == "posix":
            planes = self._share(total, t_ext, periodic, block_words, ranges)
        if planes is None:
            planes, ranges = k.allocate(total[0]), [(0, k.nz)]
        self._use(planes, ranges)
        self.target = SeedTarget(shape, t_ext)
        self._positions = None  # shared map handing seeded positions to the workers
        self._snapshot = None  # private copy of the planes while this process forks
        self._unusable = None  # why this stepper cannot step, if it cannot
        if self._team:
            _shared.add(self)

    def _use(self, planes, ranges):
        """Take ``planes`` (both states, then the ring) and the z ranges ``ranges`` (this process first)."""
        n = self.kernel.nplanes
        self._planes = planes
        self.states = (planes[:n], planes[n : 2 * n])
        self.ring = planes[2 * n :]
        self._ring_planes = list(self.ring)  # fixed views: the kernel's compiled runs know them by identity
        # the z split of steps without and with seeding (see _balance)
        self._splits = {False: ranges, True: ranges}
        self._t_slice = self._t_draw = None
        self.workers = len(ranges)

    def _unshare(self):
        """Continue in this process alone on the private copy of the planes made before a fork."""
        self._finalizer.detach()  # the workers are the parent's: tell them nothing
        self._team = []
        self._positions = None
        self.kernel._programs.clear()
        planes, self._snapshot = self._snapshot, None
        if planes is None:  # there was no memory for the copy: the shared planes are the parent's
            self._refuse("this automaton's shared states could not be copied into this forked process")
            return
        self._use(planes, [(0, self.kernel.nz)])

    def _refuse(self, reason):
        """Let go of the planes and the workers (a forked child's) and refuse every later use."""
        self._team, self._snapshot = [], None
        self.states, self.ring, self._ring_planes, self._planes = (None, None), None, [], None
        self.workers = 1
        self._unusable = reason

    def _share(self, total, t_ext, periodic, block_words, ranges):
        """Map the planes in shared memory and attach the workers; None if that fails."""
        try:
            fd = _shared_memory(np.prod(total))
        except OSError:
            return None
        try:
            planes = map_fd(fd, total)
            shape = (self.kernel.nx, self.kernel.ny, self.kernel.nz)
            with _team.lock:
                workers, key = _team.take(len(ranges) - 1)
                done = []  # attached, and in step with this process
                _team.busy = True
                try:
                    for worker in workers:
                        worker.send(("attach", key, total, shape, t_ext, periodic, block_words), fd=fd)
                        worker.reply()
                        done.append(worker)
                except CavisError:
                    pass  # a worker could not attach: this automaton runs alone
                finally:
                    _team.busy = False
                    if len(done) < len(workers):  # failed or interrupted: the others' answers are unknown
                        _team.discard([w for w in workers if w not in done])
                        _detach(done, key)
                if len(done) < len(workers):
                    return None
                _team.flush()
        except (OSError, CavisError):
            return None
        finally:
            os.close(fd)  # the mappings keep the memory
        self._team = workers
        self._key = key
        self._finalizer = weakref.finalize(self, _detach, workers, key)
        return planes

    def seed(self, src, strata):
        """Set the bits at ``strata`` (sorted positions, see :mod:`.seeding`) in ``states[src]``, here."""
        flat = self.states[src].reshape(-1)
        for pos in strata:
            self.target.apply(flat, pos)

    def step(self, src, oldest=None, *, general=False, draw=None):
        """Apply the rules to ``states[src]``, writing ``states[1 - src]``, then seed it.

        Parameters
        ----------
        src : {0, 1}
        oldest : int, optional
            With T_ext > 0: the ring plane ``N_{T-1}``, overwritten with ``N_0'``.
        general : bool
            The general lock kernel (see :mod:`cavis.automaton.rules`).
        draw : callable, optional
            Returns the positions to seed after the rules (a list of sorted
            arrays, one step of :meth:`cavis.automaton.seeding.SeedPlan.draw`).
        """
        k = self.kernel
        cur, nxt = self.states[src], self.states[1 - src]
        ring = None if oldest is None else self._ring_planes[oldest]
        k.refresh_halo(cur)
        if self._team:
            with _team.lock:
                if any(w not in _team.workers for w in self._team):
                    self._go_alone()  # another automaton lost a worker we share: theirs is stopped
        if not self._team:
            k.run(cur, nxt, ring, 0, k.nz, general=general)
            if draw is not None:
                self.seed(1 - src, draw())
            return
        seeded = draw is not None
        ranges = self._splits[seeded]
        sent, settled, left = [], False, []
        handed = not seeded  # the workers have their positions (or need none)
        pid = os.getpid()
        with _team.lock:
            _team.flush()
            _team.busy = True
            try:
                for worker, (z0, z1) in zip(self._team, ranges[1:]):
                    worker.send(("step", self._key, src, oldest, general, seeded, z0, z1))
                    sent.append(worker)
                if seeded:
                    start = time.perf_counter()
                    runs = [self.target.z_runs(pos, ranges) for pos in draw()]
                    drawn = time.perf_counter()
                    if os.getpid() != pid:
                        raise CavisError(_FORKED)
                    try:
                        self._hand_over(runs)
                        handed = True
                    except OSError:  # no room for a bigger positions map: set theirs here, after them
                        left = [run for r in runs for run in r[1:]]
                k.run(cur, nxt, ring, *ranges[0], general=general)
                if seeded:
                    ran = time.perf_counter()
                    self.seed(1 - src, [r[0] for r in runs])
            finally:
                # every worker that got the step must answer, whatever happened here
                errors = []
                if os.getpid() != pid:  # a forked child: the workers and the exchange are the parent's
                    raise CavisError(_FORKED)
                try:
                    if not handed:  # they wait for their positions: send none
                        for worker in sent:
                            worker.send(("seed", self._key, None, []))
                    for worker in sent:
                        try:
                            worker.reply()
                        except CavisError as exc:  # an error it reports, or its death
                            errors.append(exc)
                    # in step again only if every worker got the step and none died
                    settled = len(sent) == len(self._team) and not any(isinstance(e, WorkerLost) for e in errors)
                finally:
                    _team.busy = False
                    if not settled:  # a worker's place in the exchange is unknown: stop them all
                        self._abandon()
                    elif errors:
                        self._positions = None  # a worker that failed may not have taken the latest map
                    _team.flush()  # what finalisers queued during the exchange
            if errors:
                raise errors[0]
        if left:
            self.seed(1 - src, left)
        if seeded:
            self._balance(ran - drawn, drawn - start)

    def _abandon(self):
        """Kill this stepper's workers and go on in this process alone (the shared map stays valid)."""
        _team.discard(self._team)
        self._go_alone()

    def _go_alone(self):
        """Stop using the workers: the live ones drop our arrays, this process does every step."""
        self._finalizer()  # queues the detach for those still in the team
        self._team = []
        self._positions = None
        self._splits = {False: [(0, self.kernel.nz)], True: [(0, self.kernel.nz)]}
        self.workers = 1

    def check(self):
        """Raise CavisError if this stepper cannot step or be read (its states were not copied into a forked process).

        Its owner calls it before each use (:class:`cavis.automaton.CloudAutomaton` does).
        """
        if self._unusable:
            raise CavisError(self._unusable)

    def _balance(self, kernel_seconds, draw_seconds):
        """Give this process fewer slices in steps with seeding: it also draws the positions.

        With ``t`` this process's kernel time a slice and ``d`` its draw time
        (moving averages of its own measurements, so a slow worker wake-up
        does not enter), ``m`` slices here and the rest shared by the workers
        end together when ``m t + d = (nz - m) t / (W - 1)``. The split moves
        only when that ``m`` is three slices away (each split needs its own
        compiled runs). The states do not depend on the split.
        """
        nz, w = self.kernel.nz, self.workers
        mine = self._splits[True][0][1]
        t = kernel_seconds / mine
        self._t_slice = t if self._t_slice is None else 0.9 * self._t_slice + 0.1 * t
        self._t_draw = draw_seconds if self._t_draw is None else 0.9 * self._t_draw + 0.1 * draw_seconds
        m = min(max(int(round((nz - (w - 1) * self._t_draw / self._t_slice) / w)), 1), nz - (w - 1))
        if abs(m - mine) >= 3:
            self._splits[True] = [(0, m)] + [(m + a, m + b) for a, b in split_z(nz - m, w - 1)]

    def _hand_over(self, runs):
        """Write each worker's runs of positions into the shared map and send it their places.

        A map too small is replaced, and its file descriptor goes with the
        message. Raises OSError (before anything is sent) when there is no
        memory for a new map.
        """
        need = sum(len(r[i]) for r in runs for i in range(1, self.workers))
        fd, positions = None, self._positions
        if positions is None or len(positions) < need:
            size = max(2 * need, 4096)
            fd = _shared_memory(size)
        try:
            if fd is not None:
                positions = map_fd(fd, (size,), np.int64)
            at = 0
            places = []
            for i in range(1, self.workers):
                places.append([])
                for r in runs:
                    positions[at : at + len(r[i])] = r[i]
                    places[-1].append((at, at + len(r[i])))
                    at += len(r[i])
            for worker, where in zip(self._team, places):
                worker.send(("seed", self._key, None if fd is None else len(positions), where), fd=fd)
        finally:
            if fd is not None:
                os.close(fd)  # the mappings keep the memory
        self._positions = positions
