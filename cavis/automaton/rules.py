"""The step kernel: the transition rules of PAPER.md section 2 on bit-planes.

The four bits of a cell (``hum`` water vapour, ``act`` phase transition about
to happen, ``cld`` cloud, ``ext`` extinction about to happen) live in
bit-planes (layout: :mod:`cavis.automaton.bitplane`), all planes of a state
in one array ``(nplanes, nz, nw + 1, ny + 4)`` in the order of
:data:`PLANES`, followed by ``L`` (the lock mask ``cld & (age < T_ext)``)
when ``T_ext > 0``. The rules, with ``f`` the 11-neighbour OR (face
neighbours, two cells away along x and y both ways, two cells below)::

    act' = ~act & hum & f(act)          hum' = hum & ~act
    ext' = ~ext & cld & f(ext)          cld' = ~ext & (cld | act)

A locked cell keeps its four bits, and ``age' = min(age + 1, T_ext)`` where
``cld`` and ``cld'`` are both 1, else 0. ``age`` matters only while a cell
is locked, so it is kept as a ring of ``T_ext`` planes ``N_k``
(k = 0 .. T_ext - 1): the clouds that formed k steps ago (disjoint, their
union is ``L``; every other cloud cell has age T_ext). A step writes one ring
slot, the newest clouds ``N_0' = cld' & ~cld``, over the oldest ``N_{T-1}``,
which leaves the lock: ``L' = (L ^ N_{T-1}) | N_0'``; the other planes move
one place by renaming (memory: one plane per step of lifetime).

How it is fast
--------------
- ``f`` may include the cell itself: ``act'`` and ``ext'`` are ANDed with
  ``~act`` and ``~ext``, so the centre never matters. That lets the x part
  reuse one partial OR: ``a = v | v[x-1]``, then ``f_x = a[x-1] | a[x+2]``
  (three shifts with carries instead of four); y does the same with
  ``b = v | v[y+1]``.
- ``act`` and ``ext`` are adjacent planes, so every step of ``f`` is one NumPy
  call on both; ``hum`` and ``cld`` are adjacent too, for ``f & (hum, cld)``.
- Every neighbour is a fixed offset in the flattened planes (the guard row of
  each slice takes the carries out of the last word), so every operation is
  one NumPy call on contiguous memory (strided views cost NumPy several times
  more), writing into preallocated scratch (``out=``). The lattice is
  processed in z-blocks that keep the working set in L2 cache, and the blocks
  are shared among threads (NumPy releases the GIL inside each call). A step
  reads one state array and writes the other, so blocks are independent.
- Lock fast path: in every state reachable by the rules and seeding, a locked
  cell is a fresh cloud with ``hum = act = ext = 0`` (it formed from ``act``,
  which turned ``act`` and ``hum`` off, and seeding skips locked cells). Then
  the plain rules already keep ``hum, act, cld`` of locked cells, and only
  ``ext'`` needs ``cld & ~L``. A state set from outside that breaks this
  invariant runs the general kernel, which selects old bits under ``L``.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .bitplane import HALO, WORD, words_per_row

#: the cell bits, in their storage order (act, ext adjacent; hum, cld adjacent)
PLANES = ("act", "ext", "hum", "cld")
ACT, EXT, HUM, CLD, LOCK = 0, 1, 2, 3, 4
#: target words per plane and z-block; 16 Ki words = 128 KiB keeps a block's
#: ~15 planes of inputs, outputs and scratch within a 2 MiB L2 cache
BLOCK_WORDS = 16384
#: the largest T_ext (``age`` is reported as uint16)
MAX_T_EXT = 65535

_pool = None
_pool_lock = threading.Lock()


def _thread_pool():
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=os.cpu_count() or 1, thread_name_prefix="cavis-ca")
        return _pool


def n_planes(t_ext):
    """Number of planes of one state array: the four bits, plus the lock when ``t_ext > 0``."""
    return 4 if t_ext == 0 else 5


class _Scratch:
    """Per-thread temporaries for one z-block of up to ``n`` words a plane."""

    def __init__(self, n):
        self.f = np.zeros((2, n), np.uint64)  # f(act), f(ext)
        self.s = np.zeros_like(self.f)
        self.c = np.zeros_like(self.f)
        self.n = np.zeros_like(self.f)
        self.t = np.zeros((3, n), np.uint64)

    def take(self, n):
        """Views for a block of ``n`` words a plane."""
        return (self.f[:, :n], self.s[:, :n], self.c[:, :n], self.n[:, :n], self.t[:, :n])


class StepKernel:
    """One step of the rules from a state array to another, blocked and threaded.

    Parameters
    ----------
    shape : tuple of int
        (nx, ny, nz).
    t_ext : int
        Lifetime T_ext >= 0.
    periodic : bool
        Wrap x and y (boundary ``"periodic-xy"``); otherwise outside cells read 0.
    threads : int, optional
        Worker threads; default: one per core when the lattice has at least
        two blocks, else 1.
    block_words : int
        Target words per plane in one z-block.
    """

    def __init__(self, shape, t_ext, periodic, *, threads=None, block_words=BLOCK_WORDS):
        self.nx, self.ny, self.nz = (int(s) for s in shape)
        self.t_ext = int(t_ext)
        self.periodic = bool(periodic)
        self.nw = words_per_row(self.nx)
        self.nyp = self.ny + 2 * HALO
        self.slice = (self.nw + 1) * self.nyp  # words of one z-slice of a plane
        self.nplanes = n_planes(self.t_ext)
        zb = max(1, min(self.nz, int(block_words) // self.slice))
        blocks = [(z, min(z + zb, self.nz)) for z in range(0, self.nz, zb)]
        if threads is None:
            threads = (os.cpu_count() or 1) if len(blocks) >= 2 else 1
        threads = max(1, min(int(threads), len(blocks)))
        per = -(-len(blocks) // threads)  # contiguous runs of blocks, one per thread
        self.chunks = [blocks[i : i + per] for i in range(0, len(blocks), per)]
        self._scratch = [_Scratch(zb * self.slice) for _ in self.chunks]
        ny = self.ny
        self._halo_lo = HALO + (np.arange(-HALO, 0) % ny)
        self._halo_hi = HALO + (np.arange(ny, ny + HALO) % ny)

    def allocate(self, planes=None):
        """Return zeroed planes ``(planes, nz, nw + 1, ny + 4)`` (default: one state array)."""
        n = self.nplanes if planes is None else planes
        return np.zeros((n, self.nz, self.nw + 1, self.nyp), np.uint64)

    def step(self, cur, nxt, oldest=None, *, general=False):
        """Apply the rules to state ``cur``, writing state ``nxt``.

        Parameters
        ----------
        cur, nxt : numpy.ndarray
            Arrays from :meth:`allocate` (distinct). ``cur``'s y halos of
            act and ext are refreshed first when periodic.
        oldest : numpy.ndarray, optional
            With T_ext > 0: the ring plane ``N_{T-1}`` (one plane of
            :meth:`allocate`), overwritten in place with ``N_0'``.
        general : bool
            Use the general lock kernel (needed when a locked cell may hold
            ``hum``, ``act`` or ``ext``; see the module notes).
        """
        if self.periodic:
            ae = cur[ACT : EXT + 1]
            ae[..., :HALO] = ae[..., self._halo_lo]
            ae[..., HALO + self.ny :] = ae[..., self._halo_hi]
        curf = cur.reshape(self.nplanes, -1)
        nxtf = nxt.reshape(self.nplanes, -1)
        ring = None if oldest is None else oldest.reshape(-1)
        if len(self.chunks) == 1:
            self._run(curf, nxtf, ring, self.chunks[0], self._scratch[0], general)
            return
        pool = _thread_pool()
        futures = [
            pool.submit(self._run, curf, nxtf, ring, chunk, scratch, general)
            for chunk, scratch in zip(self.chunks, self._scratch)
        ]
        for fut in futures:
            fut.result()

    def _run(self, curf, nxtf, ring, blocks, scratch, general):
        sl = self.slice
        for z0, z1 in blocks:
            f, s, c, n, t = scratch.take((z1 - z0) * sl)
            self._neighbour_or(curf, z0, z1, f, s, c)
            pb, qb = curf[:, z0 * sl : z1 * sl], nxtf[:, z0 * sl : z1 * sl]
            if self.t_ext == 0:
                self._plain(pb, qb, f, n, t, False)
            else:
                if general:
                    self._general(pb, qb, f, n)
                else:
                    self._plain(pb, qb, f, n, t, True)
                self._age(pb, qb, ring[z0 * sl : z1 * sl])

    # ------------------------------------------------------------------
    def _neighbour_or(self, curf, z0, z1, f, s, c):
        """``f = f(act), f(ext)`` (centre included) for slices ``z0:z1``, on flattened planes."""
        sl, r = self.slice, self.nyp  # offsets of one z-slice, one word row
        ae = curf[ACT : EXT + 1]
        v = ae[:, z0 * sl : z1 * sl]
        # x: a = v | v[x-1]  (shift left one bit; bit 63 carries into the next
        # word row; a row's first word reads the zero guard row before it)
        np.left_shift(v, 1, out=s)
        np.right_shift(v[:, :-r], 63, out=c[:, r:])
        np.bitwise_or(s[:, r:], c[:, r:], out=s[:, r:])
        np.bitwise_or(s, v, out=s)
        # f = a[x-1] | a[x+2]  (the guard row of a holds a[64 nw] = v[64 nw - 1])
        np.left_shift(s, 1, out=f)
        np.right_shift(s[:, :-r], 63, out=c[:, r:])
        np.bitwise_or(f[:, r:], c[:, r:], out=f[:, r:])
        np.right_shift(s, 2, out=c)
        np.bitwise_or(f, c, out=f)
        np.left_shift(s[:, r:], 62, out=c[:, :-r])
        np.bitwise_or(f[:, :-r], c[:, :-r], out=f[:, :-r])
        if self.periodic and self.nx > 1:
            self._wrap_x(v, f, c, s, z1 - z0)  # a is no longer needed
        # y: b = v | v[y+1]; f |= b[y-2] | b[y+1]  (what crosses a row end
        # lands in halo cells, which no real cell reads)
        np.bitwise_or(v[:, :-1], v[:, 1:], out=s[:, :-1])
        np.bitwise_or(f[:, 2:], s[:, :-2], out=f[:, 2:])
        np.bitwise_or(f[:, :-2], s[:, 1:-1], out=f[:, :-2])
        # z: f |= v[z-1] | v[z+1] | v[z-2]  (outside z reads 0)
        for dz in (-1, 1, -2):
            lo, hi = max(z0, -dz), min(z1, self.nz - dz)
            if lo < hi:
                tgt = f[:, (lo - z0) * sl : (hi - z0) * sl]
                np.bitwise_or(tgt, ae[:, (lo + dz) * sl : (hi + dz) * sl], out=tgt)

    def _wrap_x(self, v, f, c, s, zb):
        """Add the x neighbours that wrap around (periodic), for cells 0, 1, nx-2, nx-1."""
        nx, shape = self.nx, (2, zb, self.nw + 1, self.nyp)
        v, f = v.reshape(shape), f.reshape(shape)
        t1, t2 = c.reshape(shape)[:, :, 0], s.reshape(shape)[:, :, 0]

        def bit(x, out):
            w, b = divmod(x, WORD)
            np.right_shift(v[:, :, w], b, out=out)
            np.bitwise_and(out, 1, out=out)

        def add(x, t):
            w, b = divmod(x, WORD)
            np.left_shift(t, b, out=t)
            np.bitwise_or(f[:, :, w], t, out=f[:, :, w])

        # cell 0 reads nx-1 and nx-2, cell 1 reads nx-1 (two to its left)
        bit(nx - 1, t1)
        bit(nx - 2, t2)
        np.bitwise_or(t1, t2, out=t2)
        add(0, t2)
        add(1, t1)
        # cell nx-1 reads 0 and 1, cell nx-2 reads 0 (two to its right)
        bit(0, t1)
        bit(1, t2)
        np.bitwise_or(t1, t2, out=t2)
        add(nx - 1, t2)
        add(nx - 2, t1)

    # ------------------------------------------------------------------
    @staticmethod
    def _plain(pb, qb, f, n, t, locked):
        """The plain rules (``locked``: with ``ext'`` masked by ``~L``, the fast lock path)."""
        np.invert(pb[ACT : EXT + 1], out=n)  # ~act, ~ext
        if locked:
            np.bitwise_xor(pb[CLD], pb[LOCK], out=t[0])  # cld & ~L (L is inside cld)
            np.bitwise_and(f[0], pb[HUM], out=f[0])
            np.bitwise_and(f[1], t[0], out=f[1])
        else:
            np.bitwise_and(f, pb[HUM : CLD + 1], out=f)
        np.bitwise_and(f, n, out=qb[ACT : EXT + 1])
        np.bitwise_and(pb[HUM], n[0], out=qb[HUM])
        np.bitwise_or(pb[CLD], pb[ACT], out=qb[CLD])
        np.bitwise_and(qb[CLD], n[1], out=qb[CLD])

    @staticmethod
    def _general(pb, qb, f, n):
        """The rules with the lock applied to every bit (any state)."""
        lock = pb[LOCK]
        np.invert(pb[ACT : EXT + 1], out=n)
        np.bitwise_and(f, pb[HUM : CLD + 1], out=f)
        np.bitwise_and(f, n, out=f)  # act', ext' of unlocked cells
        np.bitwise_or(pb[CLD], pb[ACT], out=qb[CLD])
        np.bitwise_and(qb[CLD], n[1], out=qb[CLD])
        np.bitwise_or(qb[CLD], lock, out=qb[CLD])
        np.bitwise_or(n[0], lock, out=n[0])
        np.bitwise_and(pb[HUM], n[0], out=qb[HUM])
        # new ^ ((new ^ old) & L): old bits where locked
        np.bitwise_xor(f, pb[ACT : EXT + 1], out=n)
        np.bitwise_and(n, lock, out=n)
        np.bitwise_xor(f, n, out=qb[ACT : EXT + 1])

    @staticmethod
    def _age(pb, qb, oldest):
        """The ring step: ``L' = (L ^ N_{T-1}) | N_0'`` with ``N_0' = cld' & ~cld`` written over ``N_{T-1}``."""
        np.bitwise_xor(pb[LOCK], oldest, out=qb[LOCK])
        np.bitwise_xor(pb[CLD], qb[CLD], out=oldest)
        np.bitwise_and(oldest, qb[CLD], out=oldest)
        np.bitwise_or(qb[LOCK], oldest, out=qb[LOCK])
